//! Session files: written as they go, read back frame for frame, and a
//! replay the pipeline cannot tell from the glove.

#![allow(clippy::unwrap_used)]

use phalanx_io::{Error, Event, Frame, GloveSource, Pace, Recorder, Replay};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("phalanx-io-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn names(n: &[&str]) -> Vec<String> {
    n.iter().map(|s| s.to_string()).collect()
}

#[test]
fn frames_round_trip_exactly_and_survive_a_crash() {
    let p = path("roundtrip.csv");
    let mut r = Recorder::create(
        &p,
        &names(&["thumb", "index"]),
        &names(&["thumb"]),
        &names(&["thumb servo"]),
    )
    .unwrap();
    let rows: Vec<(f64, [f64; 2], f64, f64)> = (0..100)
        .map(|k| {
            let k = f64::from(k);
            (
                k * 0.02,
                [612.0 - k, 0.1 * k],
                k / 99.0,
                if k == 50.0 { f64::NAN } else { k * 1.8 },
            )
        })
        .collect();
    for (t, raw, bend, cmd) in &rows {
        r.record(Duration::from_secs_f64(*t), raw, &[*bend], &[*cmd])
            .unwrap();
    }
    // The recorder is still open and never flushed: a reader sees all.
    let mut replay = Replay::open(&p, Pace::Fast).unwrap();
    assert_eq!(replay.channels(), ["thumb", "index"]);
    assert_eq!(replay.bend_names(), ["thumb"]);
    assert_eq!(replay.command_names(), ["thumb servo"]);
    let mut frame = Frame::default();
    for (t, raw, bend, cmd) in &rows {
        assert_eq!(replay.next_event(&mut frame).unwrap(), Event::Frame);
        assert_eq!(frame.time, Duration::from_secs_f64(*t));
        assert_eq!(frame.values, raw);
        let (b, c) = replay.recorded();
        assert_eq!(b, [*bend]);
        assert!(c[0] == *cmd || (c[0].is_nan() && cmd.is_nan()));
    }
    assert_eq!(replay.next_event(&mut frame).unwrap(), Event::End);
    assert_eq!(replay.stats().frames, 100);
    drop(r);
}

#[test]
fn a_row_cut_off_by_a_crash_ends_the_replay() {
    let p = path("cut.csv");
    std::fs::write(&p, "time_s,raw:a\n0,1\n0.01,2\n0.02,3").unwrap();
    let mut replay = Replay::open(&p, Pace::Fast).unwrap();
    let mut frame = Frame::default();
    let mut n = 0;
    while replay.next_event(&mut frame).unwrap() == Event::Frame {
        n += 1;
    }
    assert_eq!(n, 2);
}

#[test]
fn replays_at_the_recorded_pace() {
    let p = path("paced.csv");
    let mut r = Recorder::create(&p, &names(&["a"]), &[], &[]).unwrap();
    for k in 0..6u32 {
        r.record(
            Duration::from_millis(1000 + 30 * u64::from(k)),
            &[f64::from(k)],
            &[],
            &[],
        )
        .unwrap();
    }
    let mut replay = Replay::open(&p, Pace::Recorded).unwrap();
    let mut frame = Frame::default();
    let start = Instant::now();
    let mut frames = 0;
    for _ in 0..100 {
        match replay.next_event(&mut frame).unwrap() {
            Event::Frame => frames += 1,
            Event::End => break,
            _ => {}
        }
    }
    let took = start.elapsed();
    assert_eq!(frames, 6);
    assert!(took >= Duration::from_millis(150), "{took:?}");
    assert!(took < Duration::from_millis(600), "{took:?}");
}

#[test]
fn broken_files_name_the_line() {
    let cases = [
        ("", "empty"),
        ("t,raw:a\n", "time_s"),
        ("time_s,a\n", "raw:, bend: or cmd:"),
        ("time_s,bend:a\n", "no raw:"),
        // Names the recorder refuses are refused when read back.
        ("time_s,raw:\n", "empty"),
        ("time_s,raw:a,raw:\"b\"\n", "quote"),
    ];
    for (text, want) in cases {
        let p = path("bad.csv");
        std::fs::write(&p, text).unwrap();
        let e = Replay::open(&p, Pace::Fast).unwrap_err();
        assert!(e.to_string().contains(want), "{e}");
    }
    let rows = [
        ("time_s,raw:a\n0,1,2\n", "more than 2 fields"),
        ("time_s,raw:a\n0\n", "1 fields"),
        ("time_s,raw:a\n0,x\n", "\"x\" is not a number"),
        ("time_s,raw:a\nNaN,1\n", "time NaN"),
        ("time_s,raw:a\n-1,1\n", "time -1"),
        // Beyond what a clock holds: an error, not an overflow.
        ("time_s,raw:a\n1e308,1\n", "time 1e308"),
        ("time_s,raw:a\ninf,1\n", "time inf"),
    ];
    for (text, want) in rows {
        let p = path("badrow.csv");
        std::fs::write(&p, text).unwrap();
        let mut replay = Replay::open(&p, Pace::Fast).unwrap();
        let e = replay.next_event(&mut Frame::default()).unwrap_err();
        assert!(matches!(e, Error::Session { line: 2, .. }), "{e}");
        assert!(e.to_string().contains(want), "{e}");
        // From any reader too, named in errors as the caller says.
        let reader = std::io::Cursor::new(text.as_bytes().to_vec());
        let mut replay = Replay::from_reader(reader, "piped", Pace::Recorded).unwrap();
        let e = replay.next_event(&mut Frame::default()).unwrap_err();
        assert!(
            e.to_string().contains("piped") && e.to_string().contains(want),
            "{e}"
        );
    }
    let p = path("names.csv");
    assert!(Recorder::create(&p, &names(&["a,b"]), &[], &[]).is_err());
    assert!(Recorder::create(&p, &names(&[""]), &[], &[]).is_err());
    let mut r = Recorder::create(&p, &names(&["a"]), &[], &[]).unwrap();
    assert!(matches!(
        r.record(Duration::ZERO, &[1.0, 2.0], &[], &[]),
        Err(Error::LengthMismatch { .. })
    ));
    // Time never goes back, in what is written or what is read.
    r.record(Duration::from_millis(20), &[1.0], &[], &[])
        .unwrap();
    let back = r.record(Duration::from_millis(10), &[2.0], &[], &[]);
    assert!(
        matches!(&back, Err(Error::Session { line: 3, reason }) if reason.contains("goes back")),
        "{back:?}"
    );
    assert!(
        r.record(Duration::from_secs(2_000_000_000), &[2.0], &[], &[])
            .is_err()
    );
    r.record(Duration::from_millis(20), &[3.0], &[], &[])
        .unwrap();
    assert_eq!(r.frames(), 2);
    let text = "time_s,raw:a\n0.5,1\n0.5,2\n0.25,3\n";
    let reader = std::io::Cursor::new(text.as_bytes().to_vec());
    let mut replay = Replay::from_reader(reader, "rewound", Pace::Fast).unwrap();
    let mut frame = Frame::default();
    assert!(matches!(replay.next_event(&mut frame), Ok(Event::Frame)));
    assert!(matches!(replay.next_event(&mut frame), Ok(Event::Frame)));
    assert_eq!(frame.values, [2.0]);
    let e = replay.next_event(&mut frame).unwrap_err();
    assert!(matches!(e, Error::Session { line: 4, .. }), "{e}");
    assert!(
        e.to_string()
            .contains("0.25 s goes back from the last frame's 0.5 s"),
        "{e}"
    );
}

#[test]
fn a_row_longer_than_the_cap_is_refused() {
    let long = "1,".repeat(phalanx_io::MAX_ROW / 2 + 8);
    let text = format!("time_s,raw:a\n0,1\n{long}1\n");
    let reader = std::io::Cursor::new(text.into_bytes());
    let mut replay = Replay::from_reader(reader, "long", Pace::Fast).unwrap();
    // Debug names the session.
    assert!(format!("{replay:?}").contains("long"));
    let mut frame = Frame::default();
    assert!(matches!(replay.next_event(&mut frame), Ok(Event::Frame)));
    let e = replay.next_event(&mut frame).unwrap_err();
    assert!(e.to_string().contains("longer than"), "{e}");
}

#[test]
fn a_long_wait_for_the_next_frame_is_idle_time() {
    // Frames 0.35 s apart: the replay answers Idle while it waits (a
    // caller stays responsive) and delivers each frame on time.
    let p = path("gap.csv");
    let mut r = Recorder::create(&p, &names(&["a"]), &[], &[]).unwrap();
    for k in 0..2u32 {
        r.record(
            Duration::from_millis(350 * u64::from(k)),
            &[f64::from(k)],
            &[],
            &[],
        )
        .unwrap();
    }
    let mut replay = Replay::open(&p, Pace::Recorded).unwrap();
    let mut frame = Frame::default();
    let start = Instant::now();
    let (mut idle, mut at) = (0, Vec::new());
    for _ in 0..100 {
        match replay.next_event(&mut frame).unwrap() {
            Event::Frame => at.push(start.elapsed()),
            Event::Idle => idle += 1,
            Event::End => break,
            _ => {}
        }
    }
    assert!(idle >= 2, "{idle} idle events");
    assert_eq!(at.len(), 2);
    // The first frame is due at once, the second not before its time.
    assert!(at[0] < Duration::from_millis(90), "{at:?}");
    assert!(at[1] >= Duration::from_millis(350), "{at:?}");
}

#[test]
fn what_was_recorded_beside_the_channels_is_read_back() {
    let p = path("beside.csv");
    let mut r = Recorder::create(&p, &names(&["a"]), &[], &names(&["c1", "c2", "c3"])).unwrap();
    r.record(Duration::ZERO, &[0.5], &[], &[1.0, 2.0, 3.0])
        .unwrap();
    let mut replay = Replay::open(&p, Pace::Fast).unwrap();
    // Nothing before the first frame.
    assert_eq!(replay.recorded(), (&[][..], &[][..]));
    replay.next_event(&mut Frame::default()).unwrap();
    assert_eq!(replay.recorded(), (&[][..], &[1.0, 2.0, 3.0][..]));
}
