//! The live path on the papers' hands: glove lines in, commands and servo
//! lines out, inside the limits whatever the line holds.

#![allow(clippy::unwrap_used)]

use phalanx_glove::presets;
use phalanx_io::wire::Delimited;
use phalanx_io::wire::servo::{MAX_FRAME_LINE, PulseFrame};
use phalanx_io::{GloveFormat, LivePipeline};
use phalanx_math::Deg;
use proptest::prelude::*;

fn inmoov() -> LivePipeline {
    let format = GloveFormat::delimited(
        Delimited::COMMA,
        &["thumb", "index", "middle", "ring", "little"],
    )
    .unwrap();
    LivePipeline::new(format, presets::inmoov::mapping()).unwrap()
}

#[test]
fn inmoov_voltages_become_servo_lines() {
    let mut p = inmoov();
    assert_eq!(
        p.servo_names(),
        [
            "thumb servo",
            "index servo",
            "middle servo",
            "ring servo",
            "little servo"
        ]
    );
    // Eq. (3.4) of the InMoov thesis: 0.5 ms at 0°, 2 ms at 180°, so 500 µs open and
    // 500 + 1500·final/180 µs at the final angles of Table 3.1 (90°,
    // 130°, 175°, 130°, 90°); the open hand is 0°.
    assert_eq!(
        p.pulse_limits_us(),
        [
            (500, 1250),
            (500, 1583),
            (500, 1958),
            (500, 1583),
            (500, 1250)
        ]
    );
    assert_eq!(p.safe_pulses_us(), [500; 5]);
    // Half way between the calibrated bounds of Table 3.3 (thumb 0.62 →
    // 0.36 V, index 0.62 → 0.44, middle 0.58 → 0.30, ring 0.62 → 0.40,
    // little 0.52 → 0.30): Eq. (3.5) gives half of each final angle.
    let report = p
        .map_line(b"0.490,0.530,0.440,0.510,0.410\r\n")
        .unwrap()
        .unwrap();
    assert_eq!(report, phalanx_glove::FrameReport::default());
    let degrees: Vec<f64> = p.commands().iter().map(|c| c.deg().0).collect();
    for (got, want) in degrees.iter().zip([45.0, 65.0, 87.5, 65.0, 45.0]) {
        assert!((got - want).abs() < 1e-9, "{degrees:?}");
    }
    let mut line = [0u8; MAX_FRAME_LINE];
    let n = p.encode_servo_line(7, &mut line).unwrap();
    let frame = PulseFrame::decode(&line[..n]).unwrap();
    assert_eq!(frame.seq(), 7);
    // 500 + 1500·angle/180 µs, rounded.
    assert_eq!(frame.pulses(), [875, 1042, 1229, 1042, 875]);
    // The flat hand of Table 3.1 opens it again, from values as from a
    // line.
    let report = p.map_values(&[0.651, 0.651, 0.617, 0.634, 0.552]).unwrap();
    assert_eq!(report.clamped, 5, "each reading lies past its flat bound");
    assert!(p.commands().iter().all(|c| c.deg() == Deg(0.0)));
    assert_eq!(p.pulses_us(), [500.0; 5]);
    assert!(p.map_values(&[0.5; 4]).is_err());
    // A header line is not a frame; the commands stay.
    let before = p.commands().to_vec();
    assert!(matches!(
        p.map_line(b"thumb,index,middle,ring,little\n"),
        Ok(None)
    ));
    assert_eq!(p.commands(), before.as_slice());
    assert!(p.map_line(b"0.6,0.4\n").is_err());
}

#[test]
fn telesar_joints_have_no_servos() {
    let names: Vec<String> = phalanx_sensors::presets::telesar::CHANNELS
        .iter()
        .map(|s| s.to_string())
        .collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let format = GloveFormat::delimited(Delimited::COMMA, &refs).unwrap();
    let mut p = LivePipeline::new(format, presets::telesar::mapping()).unwrap();
    assert!(p.servo_names().is_empty());
    let line = vec!["1.7"; refs.len()].join(",");
    let report = p.map_line(line.as_bytes()).unwrap().unwrap();
    assert_eq!(report.faults, 0);
    // The pipeline gives what the mapping gives for the same volts, and
    // that is not the safe pose.
    let mut mapping = presets::telesar::mapping();
    let mut direct = vec![phalanx_glove::Command::default(); mapping.outputs().len()];
    mapping.apply(&vec![1.7; refs.len()], &mut direct).unwrap();
    assert_eq!(p.commands(), direct.as_slice());
    let moved = mapping
        .outputs()
        .iter()
        .zip(p.commands())
        .filter(|(o, c)| (c.value_in(o.unit()) - o.safe()).abs() > 1e-3)
        .count();
    assert!(moved >= 10, "{moved} joints moved");
    assert!(p.encode_servo_line(0, &mut [0u8; MAX_FRAME_LINE]).is_err());
}

proptest! {
    #[test]
    fn any_line_gives_pulses_inside_the_limits(
        values in proptest::collection::vec(phalanx_testkit::hostile_f64(), 0..7),
        junk in proptest::collection::vec(any::<u8>(), 0..20),
    ) {
        let mut p = inmoov();
        let mut text: Vec<u8> = values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",").into_bytes();
        text.extend_from_slice(&junk);
        let _ = p.map_line(&text);
        let mut line = [0u8; MAX_FRAME_LINE];
        let n = p.encode_servo_line(0, &mut line).unwrap();
        let frame = PulseFrame::decode(&line[..n]).unwrap();
        prop_assert_eq!(frame.first_outside(p.pulse_limits_us()), None);
        for c in p.commands() {
            prop_assert!(c.deg().0.is_finite());
        }
    }
}
