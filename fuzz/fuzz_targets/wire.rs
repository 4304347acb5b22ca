//! Every line decoder of phalanx-wire and the framing and channel
//! formats of phalanx-io: any bytes give a value or an error inside the
//! line, never a panic, and what decodes encodes to a line that decodes
//! to the same value.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_io::{Framed, GloveFormat, LineFramer};
use phalanx_wire::alpha::{self, Feedback, MAX_INPUT_LINE};
use phalanx_wire::servo::{MAX_FRAME_LINE, PulseFrame, Reply};
use phalanx_wire::{AnalogMax, Delimited, Packet, legacy};

fn line(data: &[u8]) {
    let within = |offset: usize| assert!(offset <= data.len(), "offset {offset} past {}", data.len());
    let max = AnalogMax::ESP32;
    let mut buf = [0u8; MAX_INPUT_LINE];
    match alpha::decode(data, max) {
        Ok(Packet::Input(i)) => {
            let n = alpha::encode_input(&i, max, &mut buf).unwrap();
            assert_eq!(alpha::decode(&buf[..n], max).unwrap(), Packet::Input(i));
        }
        Ok(Packet::Info(info)) => {
            let n = alpha::encode_info(&info, &mut buf).unwrap();
            assert_eq!(alpha::decode(&buf[..n], max).unwrap(), Packet::Info(info));
        }
        Err(e) => within(e.offset),
    }
    match legacy::decode(data, max) {
        Ok(i) => {
            let n = legacy::encode(&i, max, &mut buf).unwrap();
            assert_eq!(legacy::decode(&buf[..n], max).unwrap(), i);
        }
        Err(e) => within(e.offset),
    }
    match Feedback::decode(data) {
        Ok(f) => {
            let n = f.encode(&mut buf).unwrap();
            let back = Feedback::decode(&buf[..n]).unwrap();
            // Vibration values are sent with two decimals.
            if matches!(f, Feedback::Force(_) | Feedback::GetInfo | Feedback::StartStreaming | Feedback::StopStreaming) {
                assert_eq!(back, f);
            }
        }
        Err(e) => within(e.offset),
    }
    match PulseFrame::decode(data) {
        Ok(f) => {
            let mut out = [0u8; MAX_FRAME_LINE];
            let n = f.encode(&mut out).unwrap();
            assert_eq!(PulseFrame::decode(&out[..n]).unwrap(), f);
        }
        Err(e) => within(e.offset),
    }
    if let Err(e) = Reply::decode(data) {
        within(e.offset);
    }
    let mut values = [0.0; 5];
    match Delimited::COMMA.decode(data, &mut values) {
        Ok(()) => {
            let mut out = [0u8; 5 * 25];
            let n = Delimited::COMMA.encode(&values, &mut out).unwrap();
            let mut back = [0.0; 5];
            Delimited::COMMA.decode(&out[..n], &mut back).unwrap();
            for (a, b) in back.iter().zip(&values) {
                assert!(a == b || (a.is_nan() && b.is_nan()), "{a} vs {b}");
            }
        }
        Err(e) => within(e.offset),
    }
    let channels = ["thumb", "index_splay", "middle_j2", "joy_x", "grab"];
    let f = GloveFormat::opengloves(max, &channels).unwrap();
    let _ = f.decode(data, &mut values);
}

fuzz_target!(|data: &[u8]| {
    let Some((&first, rest)) = data.split_first() else {
        return;
    };
    // The whole input through a framer of a small maximum, each line
    // through every decoder.
    let max_line = usize::from(first).max(1);
    let mut framer = LineFramer::new(max_line).unwrap();
    let mut input = rest;
    for _ in 0..=rest.len() {
        match framer.push(&mut input) {
            Some(Framed::Line(l)) => {
                assert!(l.len() <= max_line);
                let l = l.to_vec();
                line(&l);
            }
            Some(Framed::TooLong { bytes }) => assert!(bytes > max_line),
            None => break,
        }
    }
    line(rest);
});
