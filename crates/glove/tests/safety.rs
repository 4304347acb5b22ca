//! The actuator promise of docs/reliability.md for the three glove presets: whatever the
//! frame holds, every command is inside its electrical limits, every pulse
//! inside its servo's range, and a bad channel gives the safe value with a
//! fault flag.

#![allow(clippy::unwrap_used)]

use phalanx_glove::{Command, Fault, HandMapping, LinearBend, presets};
use phalanx_learn::{Dataset, Regressor};
use phalanx_math::{AngleUnit, Deg, JsonFormat, Persist};
use proptest::prelude::*;

/// A small untrained 2 → 6 regressor over the flex ranges of the extra-fingers paper.
fn regressor() -> Regressor {
    regressor_from(1)
}

/// The same shape of regressor, its weights drawn from `seed`.
fn regressor_from(seed: u64) -> Regressor {
    let rows: Vec<[f64; 8]> = (0..6)
        .map(|k| {
            let t = k as f64 / 5.0;
            [
                140.0 * t,
                110.0 * (1.0 - t),
                20.0,
                40.0 * t,
                90.0,
                150.0 * t,
                10.0,
                170.0,
            ]
        })
        .collect();
    let data = Dataset::from_rows(2, 6, &rows).unwrap();
    Regressor::fitnet(&data, 5, seed).unwrap()
}

fn presets() -> Vec<(&'static str, HandMapping, usize)> {
    vec![
        ("inmoov", presets::inmoov::mapping(), 5),
        ("telesar", presets::telesar::mapping(), 14),
        (
            "extra fingers",
            presets::extra_fingers::mapping(regressor(), Deg(0.0)).unwrap(),
            3,
        ),
    ]
}

/// Readings of every kind: ordinary, extreme, NaN and infinite.
fn reading() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -5.0f64..5.0,
        2 => -300.0f64..300.0,
        1 => proptest::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e300),
    ]
}

fn check(mapping: &HandMapping, frame: &[f64], commands: &[Command]) -> Result<(), TestCaseError> {
    for (o, c) in mapping.outputs().iter().zip(commands) {
        let (lo, hi) = o.limits().electrical();
        let value = c.value_in(o.unit());
        prop_assert_eq!(c.unit(), o.unit());
        prop_assert!(
            value >= lo && value <= hi,
            "{}: {} outside [{lo}, {hi}] for {frame:?}",
            o.name(),
            value
        );
        if c.fault.is_some() {
            prop_assert_eq!(value, o.safe());
        }
        if let Some(s) = o.servo() {
            let p = c.pulse_us.unwrap();
            let (min, max) = s.pwm().pulse_range_ms();
            prop_assert!(
                p >= 1000.0 * min && p <= 1000.0 * max,
                "{}: pulse {p} µs outside [{min}, {max}] ms at {value}",
                o.name()
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn every_command_is_inside_its_limits(frame in proptest::collection::vec(reading(), 0..16)) {
        for (_, mut mapping, _) in presets() {
            let mut commands = vec![Command::default(); mapping.outputs().len()];
            // Several frames in a row, so the learned mapper both runs and holds.
            for _ in 0..3 {
                mapping.apply(&frame, &mut commands).unwrap();
                check(&mapping, &frame, &commands)?;
            }
        }
    }

    #[test]
    fn output_targets_stay_inside_their_limits(targets in proptest::collection::vec(reading(), 32)) {
        for (_, mapping, _) in presets() {
            let n = mapping.outputs().len();
            let mut commands = vec![Command::default(); n];
            mapping.command_outputs(&targets[..n], &mut commands).unwrap();
            check(&mapping, &targets, &commands)?;
            for ((o, c), t) in mapping.outputs().iter().zip(&commands).zip(&targets) {
                let (lo, hi) = o.limits().electrical();
                let free = !matches!(o.source(), phalanx_glove::OutputSource::Coupled(_) | phalanx_glove::OutputSource::Fixed(_));
                if free && t.is_finite() && (lo..=hi).contains(t) {
                    prop_assert!((c.value_in(o.unit()) - t).abs() < 1e-12, "{}: {} for target {t}", o.name(), c.value_in(o.unit()));
                }
            }
        }
        let mapping = presets::inmoov::mapping();
        let mut commands = vec![Command::default(); 5];
        prop_assert!(mapping.command_outputs(&targets[..4], &mut commands).is_err());
    }
}

#[test]
fn bad_channels_give_the_safe_value_and_a_flag() {
    for (name, mut mapping, channels) in presets() {
        let mut commands = vec![Command::default(); mapping.outputs().len()];
        let report = mapping
            .apply(&vec![f64::NAN; channels], &mut commands)
            .unwrap();
        assert!(report.faults > 0, "{name}");
        let flagged: Vec<_> = commands.iter().filter(|c| c.fault.is_some()).collect();
        assert!(flagged.iter().all(|c| c.deg() == Deg(0.0)), "{name}");
        // A frame that lacks every channel.
        mapping.apply(&[], &mut commands).unwrap();
        let direct = mapping.outputs().iter().zip(&commands).filter(|(o, _)| {
            !matches!(
                o.source(),
                phalanx_glove::OutputSource::Fixed(_) | phalanx_glove::OutputSource::Coupled(_)
            )
        });
        for (o, c) in direct {
            assert!(
                matches!(c.fault, Some(Fault::Missing) | Some(Fault::Rejected)),
                "{name}: {}",
                o.name()
            );
        }
        assert!(mapping.apply(&[0.0], &mut commands[..1]).is_err() || mapping.outputs().len() == 1);
    }
}

#[test]
fn table_3_2_calibration_rows() {
    // "Flat (0°) − voltage difference = fully bent (final angle)", Table 3.2
    // of the InMoov thesis. Thumb, index and middle rows are consistent as printed. The
    // ring row prints 0.634 − 0.304 = 0.300, but 0.634 − 0.304 = 0.330,
    // the bent value of Table 3.1; the pinky row prints 0.552 − 0.252 =
    // 0.300 with the difference and the result swapped (0.552 − 0.300 =
    // 0.252). Both are tested as Table 3.1 has them.
    for (flat, difference, final_deg) in [
        (0.651, 0.296, 90.0),
        (0.651, 0.230, 130.0),
        (0.617, 0.300, 175.0),
        (0.634, 0.304, 130.0),
        (0.552, 0.300, 90.0),
    ] {
        let m = LinearBend::new(flat, flat - difference, final_deg).unwrap();
        assert_eq!(m.angle_deg(flat).unwrap(), 0.0);
        assert!((m.angle_deg(flat - difference).unwrap() - final_deg).abs() < 1e-9);
    }
}

#[test]
fn learned_mapper_runs_at_20_of_50_hz_and_holds() {
    let reg = regressor();
    let mut mapping = presets::extra_fingers::mapping(reg.clone(), Deg(0.0)).unwrap();
    let mut c = [Command::default(); 6];
    // Frame 0 runs the network; frame 1 holds it although the input moved.
    mapping.apply(&[70.0, 55.0, 0.0], &mut c).unwrap();
    let want = reg.predict(&[70.0, 55.0]).unwrap();
    for (c, w) in c.iter().zip(&want) {
        assert!((c.deg().0 - w.clamp(0.0, 180.0)).abs() < 1e-9);
    }
    let first = c;
    mapping.apply(&[10.0, 100.0, 0.0], &mut c).unwrap();
    assert_eq!(c, first);
    // Frame 2 runs it again (0, 2, 5, 7, ... of 50 Hz at 20 Hz).
    mapping.apply(&[10.0, 100.0, 0.0], &mut c).unwrap();
    let want = reg.predict(&[10.0, 100.0]).unwrap();
    assert!((c[0].deg().0 - want[0].clamp(0.0, 180.0)).abs() < 1e-9);
}

#[test]
fn offsets_and_servo_directions() {
    let pwm = phalanx_glove::presets::inmoov::servo_pwm();
    let spec = phalanx_glove::ServoSpec::new(pwm);
    assert!((spec.pulse_us(Deg(0.0)) - 500.0).abs() < 1e-9);
    let spec = spec.reversed();
    assert!((spec.pulse_us(Deg(0.0)) - 2000.0).abs() < 1e-9);
    // Mounted the other way: 45° is the straight servo's 135°.
    assert!((spec.pulse_us(Deg(45.0)) - 1000.0 * pwm.pulse_ms(Deg(135.0))).abs() < 1e-9);
    let spec = spec.with_trim(Deg(-18.0)).unwrap();
    assert!((spec.pulse_us(Deg(0.0)) - 1000.0 * pwm.pulse_ms(Deg(162.0))).abs() < 1e-9);
    assert!(spec.with_trim(Deg(f64::NAN)).is_err());
    // The offset block moves a network output of −30° into range.
    let mut mapping = presets::extra_fingers::mapping(regressor(), Deg(30.0)).unwrap();
    let mut c = [Command::default(); 6];
    mapping.apply(&[70.0, 55.0, 0.0], &mut c).unwrap();
    let raw = regressor().predict(&[70.0, 55.0]).unwrap();
    assert!((c[0].deg().0 - (raw[0] + 30.0).clamp(0.0, 180.0)).abs() < 1e-9);
    assert!(c.iter().all(|c| c.unit() == AngleUnit::Deg));
}

#[test]
fn json_round_trip_and_checked_loading() {
    let dir = std::env::temp_dir().join(format!("phalanx-mapping-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, mapping, _) in presets() {
        let json = mapping.to_json().unwrap();
        let back = HandMapping::from_json(&json).unwrap();
        assert_eq!(back, mapping, "{name}");
        let v2 = json.replacen("\"format_version\": 1", "\"format_version\": 7", 1);
        assert!(matches!(
            HandMapping::from_json(&v2),
            Err(phalanx_math::Error::FormatVersion { found: 7, .. })
        ));
        // Through a file: the same mapping, bit for bit.
        let path = dir.join(format!("{}.json", name.replace(' ', "_")));
        mapping.save(&path).unwrap();
        assert_eq!(HandMapping::load(&path).unwrap(), mapping, "{name}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
    // A safe value outside the limits is refused on load.
    let json = presets::inmoov::mapping().to_json().unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["data"]["outputs"][0]["safe"] = serde_json::json!(500.0);
    assert!(HandMapping::from_json(&value.to_string()).is_err());
    value["data"]["outputs"][0]["safe"] = serde_json::json!(0.0);
    assert!(HandMapping::from_json(&value.to_string()).is_ok());
}

#[test]
fn outputs_and_mappings_keep_what_they_are_given() {
    use phalanx_glove::{OutputSource, OutputSpec, ServoSpec};
    use phalanx_math::{Finger, Limits};
    let limits = Limits::same(Deg(0.0), Deg(90.0)).unwrap();
    let o = OutputSpec::new("thumb", OutputSource::Fixed(10.0), limits, Deg(5.0))
        .unwrap()
        .with_servo(ServoSpec::new(phalanx_glove::presets::inmoov::servo_pwm()))
        .for_finger(Finger::Thumb);
    assert_eq!((o.safe(), o.finger()), (5.0, Some(Finger::Thumb)));
    assert_eq!(
        o.servo().map(|s| *s.pwm()),
        Some(phalanx_glove::presets::inmoov::servo_pwm())
    );
    // A NaN offset or fixed value is refused, each on its own.
    assert!(o.clone().with_offset(Deg(f64::NAN)).is_err());
    assert!(OutputSpec::new("x", OutputSource::Fixed(f64::NAN), limits, Deg(0.0)).is_err());
    // Offsets move fixed and coupled values too, before the limits.
    let held = OutputSpec::new("held", OutputSource::Fixed(10.0), limits, Deg(0.0))
        .unwrap()
        .with_offset(Deg(5.0))
        .unwrap();
    let follow = phalanx_math::Coupling::new("held", 2.0, 1.0).unwrap();
    let follower = OutputSpec::new("follower", OutputSource::Coupled(follow), limits, Deg(0.0))
        .unwrap()
        .with_offset(Deg(3.0))
        .unwrap();
    let mut pair = HandMapping::new(None, None, vec![held, follower]).unwrap();
    let mut c = [Command::default(); 2];
    pair.apply(&[], &mut c).unwrap();
    assert_eq!(
        (c[0].deg(), c[1].deg()),
        (Deg(15.0), Deg(2.0 * 15.0 + 1.0 + 3.0))
    );
    // A calibration set at run time is the one used.
    let mut hand = presets::telesar::mapping();
    let nominal = hand.calibration().cloned();
    assert!(nominal.is_some());
    hand.set_calibration(None).unwrap();
    assert!(hand.calibration().is_none());
    let mut c = vec![Command::default(); hand.outputs().len()];
    // Without a calibration the raw 1.7 V is read as a bend of 1.7,
    // past the arcsin's range: J7 at its bound.
    hand.apply(&[1.7; 14], &mut c).unwrap();
    assert!((c[6].deg().0 - 112.0).abs() < 1e-9);
    hand.set_calibration(nominal).unwrap();
    hand.apply(&[1.7; 14], &mut c).unwrap();
    assert!(c[6].deg().0 < 100.0);
}

#[test]
fn learned_mappers_are_equal_when_their_parts_are() {
    use phalanx_glove::LearnedMapper;
    use phalanx_sensors::RateDivider;
    let rate = RateDivider::new(50, 20).unwrap();
    let a = LearnedMapper::new(regressor(), vec![0, 1], rate).unwrap();
    assert_eq!(
        a,
        LearnedMapper::new(regressor(), vec![0, 1], rate).unwrap()
    );
    assert_ne!(
        a,
        LearnedMapper::new(regressor(), vec![1, 0], rate).unwrap()
    );
    let every = RateDivider::new(50, 50).unwrap();
    assert_ne!(
        a,
        LearnedMapper::new(regressor(), vec![0, 1], every).unwrap()
    );
    let other = regressor_from(2);
    assert_ne!(a, LearnedMapper::new(other, vec![0, 1], rate).unwrap());
}
