//! Session files (phalanx-io's recording format) read back as a glove
//! source: any bytes give frames, the end, or an error naming the line,
//! never a panic or a hang, and every frame has one value per channel.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_io::{Event, Frame, GloveSource, Pace, Replay};

fuzz_target!(|data: &[u8]| {
    let reader = std::io::Cursor::new(data.to_vec());
    let Ok(mut replay) = Replay::from_reader(reader, "fuzz", Pace::Fast) else {
        return;
    };
    let channels = replay.channels().len();
    let mut frame = Frame::default();
    // Each call consumes a row: more calls than bytes must have ended.
    for _ in 0..=data.len() {
        match replay.next_event(&mut frame) {
            Ok(Event::Frame) => assert_eq!(frame.values.len(), channels),
            Ok(Event::End) | Err(_) => return,
            Ok(other) => panic!("a fast replay gives frames or the end, not {other:?}"),
        }
    }
    panic!("the replay did not end within {} calls", data.len() + 1);
});
