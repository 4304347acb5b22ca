//! What a mapping does with readings a real glove sends when something is
//! wrong: a glitch of a frame, a sensor that stays bad, a reading past its
//! calibration, a glove in other units. Each says so in its command.

#![allow(clippy::unwrap_used)]

use phalanx_glove::{Command, DEFAULT_FAULT_HOLD_FRAMES, Fault, HandMapping, presets};
use phalanx_math::{Deg, JsonFormat, Persist};

fn inmoov() -> (HandMapping, [Command; 5]) {
    (presets::inmoov::mapping(), [Command::default(); 5])
}

#[test]
fn one_bad_frame_holds_the_last_command_instead_of_a_twitch() {
    let (mut hand, mut c) = inmoov();
    // Thumb bounds of Table 3.3: 0.62 V flat, 0.36 V bent, 90° final, so
    // 0.415 V is 71°, 0.426 V 67°.
    hand.apply(&[0.415, 0.5, 0.5, 0.5, 0.5], &mut c).unwrap();
    let before = c[0].deg().0;
    assert!((before - 70.96).abs() < 0.01, "{before}");
    let report = hand.apply(&[f64::NAN, 0.5, 0.5, 0.5, 0.5], &mut c).unwrap();
    assert_eq!((report.faults, report.held), (1, 1));
    assert_eq!(c[0].deg().0, before);
    assert_eq!((c[0].held, c[0].fault), (true, Some(Fault::NonFinite)));
    // The held pulse is the held angle's.
    let pulse = c[0].pulse_us.unwrap();
    assert!((pulse - (500.0 + 1500.0 * before / 180.0)).abs() < 1e-9);
    hand.apply(&[0.426, 0.5, 0.5, 0.5, 0.5], &mut c).unwrap();
    assert!((c[0].deg().0 - 67.15).abs() < 0.01);
    assert_eq!((c[0].held, c[0].fault), (false, None));
}

#[test]
fn a_sensor_that_stays_bad_goes_safe_after_the_hold() {
    let (mut hand, mut c) = inmoov();
    assert_eq!(hand.fault_hold_frames(), DEFAULT_FAULT_HOLD_FRAMES);
    hand.apply(&[0.415, 0.5, 0.5, 0.5, 0.5], &mut c).unwrap();
    let missing = [0.5; 0]; // a line with no values at all
    for frame in 1..=DEFAULT_FAULT_HOLD_FRAMES {
        let report = hand.apply(&missing, &mut c).unwrap();
        assert_eq!((report.faults, report.held), (5, 5), "frame {frame}");
        assert!(c.iter().all(|c| c.fault == Some(Fault::Missing)));
    }
    let report = hand.apply(&missing, &mut c).unwrap();
    assert_eq!((report.faults, report.held), (5, 0));
    assert!(c.iter().all(|c| c.deg() == Deg(0.0) && !c.held));
    // No hold at all: safe at once.
    let mut hand = presets::inmoov::mapping().with_fault_hold(0).unwrap();
    hand.apply(&[0.415, 0.5, 0.5, 0.5, 0.5], &mut c).unwrap();
    hand.apply(&missing, &mut c).unwrap();
    assert_eq!(c[0].deg(), Deg(0.0));
    assert!(presets::inmoov::mapping().with_fault_hold(1001).is_err());
}

#[test]
fn a_bad_first_frame_has_nothing_to_hold() {
    let (mut hand, mut c) = inmoov();
    let report = hand.apply(&[f64::NAN; 5], &mut c).unwrap();
    assert_eq!((report.faults, report.held), (5, 0));
    assert!(c.iter().all(|c| c.deg() == Deg(0.0)));
}

#[test]
fn readings_past_the_calibrated_range_are_counted() {
    let (mut hand, mut c) = inmoov();
    // Thumb and index a little past their bent bounds, the rest inside.
    let report = hand.apply(&[0.30, 0.40, 0.44, 0.51, 0.41], &mut c).unwrap();
    assert_eq!(report.clamped, 2);
    assert_eq!(report.faults, 0);
    assert!(c[0].saturated && c[1].saturated && !c[2].saturated);
    assert_eq!((c[0].deg(), c[1].deg()), (Deg(90.0), Deg(130.0)));
}

#[test]
fn a_glove_in_other_units_is_a_fault_not_a_flat_hand() {
    let (mut hand, mut c) = inmoov();
    // A 0–1023 board's counts on a profile in volts: hundreds of spans out.
    let report = hand
        .apply(&[612.0, 580.0, 433.0, 700.0, 301.0], &mut c)
        .unwrap();
    assert_eq!(report.faults, 5);
    assert!(c.iter().all(|c| c.fault == Some(Fault::FarOutOfRange)));
    assert!(c.iter().all(|c| c.deg() == Deg(0.0)));
    // −1e308 volts is no reading either.
    hand.apply(&[-1e308, 0.5, 0.5, 0.5, 0.5], &mut c).unwrap();
    assert_eq!(c[0].fault, Some(Fault::FarOutOfRange));
    // TELESAR's calibrated glove: 40 V on a 1–2.4 V calibration.
    let mut telesar = presets::telesar::mapping();
    let mut joints = vec![Command::default(); telesar.outputs().len()];
    let mut frame = [1.7; 14];
    frame[0] = 40.0;
    telesar.apply(&frame, &mut joints).unwrap();
    assert_eq!(joints[6].fault, None);
    assert!(joints.iter().any(|j| j.fault == Some(Fault::FarOutOfRange)));
}

#[test]
fn explicit_targets_are_never_held() {
    let (mut hand, mut c) = inmoov();
    hand.apply(&[0.415, 0.5, 0.5, 0.5, 0.5], &mut c).unwrap();
    let report = hand
        .command_outputs(&[f64::NAN, 10.0, 10.0, 10.0, 10.0], &mut c)
        .unwrap();
    assert_eq!((report.faults, report.held), (1, 0));
    assert_eq!(c[0].deg(), Deg(0.0));
}

#[test]
fn the_hold_is_saved_and_older_files_load_with_the_default() {
    let hand = presets::inmoov::mapping().with_fault_hold(7).unwrap();
    let mut text = Vec::new();
    hand.to_writer(&mut text).unwrap();
    let text = String::from_utf8(text).unwrap();
    let back = HandMapping::from_reader(text.as_bytes()).unwrap();
    assert_eq!(back.fault_hold_frames(), 7);
    let older = text.replace(",\n    \"fault_hold_frames\": 7", "");
    assert_ne!(older, text);
    let back = HandMapping::from_reader(older.as_bytes()).unwrap();
    assert_eq!(back.fault_hold_frames(), DEFAULT_FAULT_HOLD_FRAMES);
    let hostile = text.replace(
        "\"fault_hold_frames\": 7",
        "\"fault_hold_frames\": 4000000000",
    );
    assert_ne!(hostile, text);
    assert!(HandMapping::from_reader(hostile.as_bytes()).is_err());
    assert_eq!(HandMapping::FORMAT, "phalanx-glove/HandMapping");
}

#[test]
fn a_calibrated_reading_past_its_range_saturates_and_far_beyond_is_a_fault() {
    // TELESAR V's nominal calibration: 1.0 to 2.4 V (a span of 1.4 V);
    // J7 reads sensor 4 and bends to 112° at the top of the range.
    let mut hand = presets::telesar::mapping();
    let mut c = vec![Command::default(); hand.outputs().len()];
    let j7 = 6;
    for (volts, saturated, fault) in [
        (1.7, false, None),
        (2.6, true, None),
        (0.5, true, None),
        // 1.86 spans past the bent end: still a glove worn past it.
        (5.0, true, None),
        // 2.07 spans past: not a reading of this glove.
        (5.3, false, Some(Fault::FarOutOfRange)),
    ] {
        let mut frame = [1.7; 14];
        frame[4] = volts;
        let report = hand.apply(&frame, &mut c).unwrap();
        assert_eq!(
            (c[j7].saturated, c[j7].fault),
            (saturated, fault),
            "{volts} V"
        );
        assert_eq!(report.clamped, usize::from(saturated), "{volts} V");
    }
    let mut frame = [1.7; 14];
    frame[4] = 2.6;
    hand.apply(&frame, &mut c).unwrap();
    assert!((c[j7].deg().0 - 112.0).abs() < 1e-9);
    // The thumb roll (J3) reads sensors 10, 1, 2 and 3: any one of them
    // past its range is enough to say so.
    for channel in [9, 0, 1, 2] {
        let mut frame = [1.7; 14];
        frame[channel] = 2.6;
        hand.apply(&frame, &mut c).unwrap();
        assert!(
            c[2].saturated && c[2].fault.is_none(),
            "sensor {}",
            channel + 1
        );
    }
}

#[test]
fn coupled_and_fixed_outputs_follow_their_rule_whatever_their_target() {
    let hand = presets::telesar::mapping();
    let n = hand.outputs().len();
    let mut c = vec![Command::default(); n];
    hand.command_outputs(&vec![0.5; n], &mut c).unwrap();
    // J6 is held at 0, the index distal follows J7 by 0.7 (section 3.1
    // of the TELESAR V paper), J14 follows J11.
    assert_eq!(c[5].rad().0, 0.0);
    assert!((c[6].rad().0 - 0.5).abs() < 1e-12);
    assert!((c[16].rad().0 - 0.35).abs() < 1e-12, "{:?}", c[16]);
    assert_eq!(c[13].rad(), c[10].rad());
}
