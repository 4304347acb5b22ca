//! Invariants of every format: no bytes make a decoder panic, an error
//! points inside the line, and what is encoded decodes to itself.

#![allow(clippy::unwrap_used)]

use phalanx_wire::alpha::{self, FORCE_MAX, Feedback, MAX_INPUT_LINE};
use phalanx_wire::servo::{MAX_CHANNELS, MAX_FRAME_LINE, PulseFrame, Reply};
use phalanx_wire::{AnalogMax, Buttons, Delimited, GloveInput, Packet, legacy};
use proptest::prelude::*;

/// Bytes that look like lines of every format, and anything else.
fn line() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        proptest::collection::vec(any::<u8>(), 0..120),
        "[A-Z()0-9&,.*:\\r\\n -]{0,80}".prop_map(String::into_bytes),
    ]
}

fn reading(max: u32) -> impl Strategy<Value = Option<u32>> {
    proptest::option::of(0..=max)
}

fn glove_input(max: u32) -> impl Strategy<Value = GloveInput> {
    (
        proptest::array::uniform5(reading(max)),
        proptest::array::uniform5(reading(max)),
        proptest::array::uniform5(proptest::array::uniform4(reading(max))),
        proptest::array::uniform2(reading(max)),
        reading(max),
        any::<u8>(),
    )
        .prop_map(
            |(curl, splay, joints, joystick, trigger, flags)| GloveInput {
                curl,
                splay,
                joints,
                joystick,
                trigger,
                buttons: Buttons::ALL
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| flags & (1 << k) != 0)
                    .fold(Buttons::NONE, |b, (_, &x)| b.with(x)),
            },
        )
}

fn offset_inside(line: &[u8], offset: usize) {
    assert!(
        offset <= line.len(),
        "offset {offset} past a line of {}",
        line.len()
    );
}

proptest! {
    #[test]
    fn no_line_makes_a_decoder_panic(line in line(), max in 1u32..5000) {
        let max = AnalogMax::new(max).unwrap();
        if let Err(e) = alpha::decode(&line, max) { offset_inside(&line, e.offset) }
        if let Err(e) = legacy::decode(&line, max) { offset_inside(&line, e.offset) }
        if let Err(e) = legacy::decode_force(&line) { offset_inside(&line, e.offset) }
        if let Err(e) = Feedback::decode(&line) { offset_inside(&line, e.offset) }
        let mut out = [0.0; 5];
        if let Err(e) = Delimited::COMMA.decode(&line, &mut out) { offset_inside(&line, e.offset) }
        if let Err(e) = PulseFrame::decode(&line) { offset_inside(&line, e.offset) }
        if let Err(e) = Reply::decode(&line) { offset_inside(&line, e.offset) }
        let _ = Delimited::COMMA.is_header(&line);
    }

    #[test]
    fn decoded_readings_never_exceed_the_maximum(line in line(), max in 1u32..5000) {
        let analog = AnalogMax::new(max).unwrap();
        if let Ok(Packet::Input(i)) = alpha::decode(&line, analog) {
            let all = i.curl.iter().chain(&i.splay).chain(i.joints.iter().flatten())
                .chain(&i.joystick).chain(core::iter::once(&i.trigger));
            for v in all.flatten() {
                prop_assert!(*v <= max);
            }
        }
    }

    #[test]
    fn alpha_round_trips(i in glove_input(4095)) {
        let mut buf = [0u8; MAX_INPUT_LINE];
        let n = alpha::encode_input(&i, AnalogMax::ESP32, &mut buf).unwrap();
        if i == GloveInput::default() {
            // Nothing to send: the line is empty and decodes as such.
            prop_assert!(alpha::decode(&buf[..n], AnalogMax::ESP32).is_err());
        } else {
            prop_assert_eq!(alpha::decode(&buf[..n], AnalogMax::ESP32), Ok(Packet::Input(i)));
        }
    }

    #[test]
    fn legacy_round_trips(curl in proptest::array::uniform5(0u32..=1023),
                          joy in proptest::array::uniform2(0u32..=1023), flags in 0u8..64) {
        let mut i = GloveInput { curl: curl.map(Some), joystick: joy.map(Some), ..GloveInput::default() };
        for (k, b) in [Buttons::JOYSTICK, Buttons::TRIGGER, Buttons::A, Buttons::B, Buttons::GRAB, Buttons::PINCH].into_iter().enumerate() {
            if flags & (1 << k) != 0 { i.buttons = i.buttons.with(b); }
        }
        let mut buf = [0u8; 140];
        let n = legacy::encode(&i, AnalogMax::AVR, &mut buf).unwrap();
        prop_assert_eq!(legacy::decode(&buf[..n], AnalogMax::AVR), Ok(i));
    }

    #[test]
    fn force_lines_round_trip(forces in proptest::array::uniform5(0u16..=FORCE_MAX)) {
        let mut buf = [0u8; 64];
        let n = Feedback::Force(forces).encode(&mut buf).unwrap();
        prop_assert_eq!(Feedback::decode(&buf[..n]), Ok(Feedback::Force(forces)));
        let n = legacy::encode_force(&forces, &mut buf).unwrap();
        prop_assert_eq!(legacy::decode_force(&buf[..n]), Ok(forces));
    }

    #[test]
    fn delimited_round_trips_any_finite_values(values in proptest::collection::vec(any::<f64>().prop_filter("finite", |v| v.is_finite()), 1..12)) {
        let mut buf = vec![0u8; 25 * values.len()];
        let n = Delimited::TAB.encode(&values, &mut buf).unwrap();
        let mut back = vec![0.0; values.len()];
        Delimited::TAB.decode(&buf[..n], &mut back).unwrap();
        prop_assert_eq!(back, values);
    }

    #[test]
    fn servo_frames_round_trip(seq in any::<u16>(), pulses in proptest::collection::vec(any::<u16>(), 1..=MAX_CHANNELS)) {
        let f = PulseFrame::new(seq, &pulses).unwrap();
        let mut buf = [0u8; MAX_FRAME_LINE];
        let n = f.encode(&mut buf).unwrap();
        prop_assert_eq!(PulseFrame::decode(&buf[..n]), Ok(f));
    }
}
