//! A glove on a real serial port: a pseudo-terminal pair stands for the
//! USB cable, the test writes what a glove's firmware prints on one end,
//! and `SerialGlove` reads the other by a path that survives an unplug.

#![cfg(unix)]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use phalanx_io::wire::{AnalogMax, ErrorKind};
use phalanx_io::{Event, Frame, GloveFormat, GloveSource, Malformed, SerialGlove, SerialSettings};
use serialport::{SerialPort, TTYPort};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// One end for the glove, and a symlink to the other end, as
/// `/dev/serial/by-id/...` would be.
struct Cable {
    glove: TTYPort,
    _host: TTYPort,
}

fn plug(link: &Path) -> Cable {
    let (glove, host) = TTYPort::pair().expect("a pseudo-terminal pair");
    let _ = std::fs::remove_file(link);
    std::os::unix::fs::symlink(host.name().expect("the host end has a path"), link).unwrap();
    Cable { glove, _host: host }
}

fn link(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("phalanx-io-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("glove")
}

fn settings(link: &Path) -> SerialSettings {
    SerialSettings {
        reset_wait: Duration::from_millis(20),
        read_timeout: Duration::from_millis(20),
        reconnect_every: Duration::from_millis(30),
        max_line: 64,
        ..SerialSettings::new(link.to_str().unwrap(), 115_200)
    }
}

fn curls() -> GloveFormat {
    GloveFormat::opengloves(
        AnalogMax::ESP32,
        &["thumb", "index", "middle", "ring", "little"],
    )
    .unwrap()
}

/// Events until `stop` says so or two seconds pass.
fn events_until(
    glove: &mut SerialGlove,
    mut stop: impl FnMut(&Event, &Frame) -> bool,
) -> Vec<(Event, Frame)> {
    let deadline = Instant::now() + Duration::from_secs(2);
    let mut out = Vec::new();
    let mut frame = Frame::default();
    while Instant::now() < deadline {
        let e = glove.next_event(&mut frame).unwrap();
        let done = stop(&e, &frame);
        if !matches!(e, Event::Idle) {
            out.push((e, frame.clone()));
        }
        if done {
            return out;
        }
    }
    panic!("stopped waiting after 2 s; events so far: {out:?}");
}

fn frames(events: &[(Event, Frame)]) -> Vec<Vec<f64>> {
    events
        .iter()
        .filter(|(e, _)| *e == Event::Frame)
        .map(|(_, f)| f.values.clone())
        .collect()
}

#[test]
fn streams_frames_with_rising_timestamps() {
    let link = link("stream");
    let mut cable = plug(&link);
    let mut glove = SerialGlove::open(settings(&link), curls()).unwrap();
    for k in 0..50u32 {
        writeln!(cable.glove, "A{k}B{}C0D0E4095", 2 * k).unwrap();
    }
    let mut n = 0;
    let events = events_until(&mut glove, |e, _| {
        n += u32::from(*e == Event::Frame);
        n == 50
    });
    let got = frames(&events);
    assert_eq!(got.len(), 50);
    for (k, values) in got.iter().enumerate() {
        assert_eq!(values, &[k as f64, 2.0 * k as f64, 0.0, 0.0, 4095.0]);
    }
    let times: Vec<Duration> = events.iter().map(|(_, f)| f.time).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    let stats = glove.stats();
    assert_eq!((stats.frames, stats.malformed), (50, 0));
}

#[test]
fn refuses_garbage_truncated_overlong_and_wrong_maximum_lines_and_goes_on() {
    let link = link("garbage");
    let mut cable = plug(&link);
    let avr = GloveFormat::opengloves(AnalogMax::AVR, &["thumb", "index"]).unwrap();
    let mut glove = SerialGlove::open(settings(&link), avr).unwrap();
    cable.glove.write_all(b"\xff\xfe\x00noise\r\n").unwrap();
    cable.glove.write_all(b"A100B\r\n").unwrap();
    cable.glove.write_all(&[b'7'; 200]).unwrap();
    cable.glove.write_all(b"\nA4095B10\r\n").unwrap();
    cable.glove.write_all(b"A512B256\r\n").unwrap();
    let events = events_until(&mut glove, |e, _| *e == Event::Frame);
    let kinds: Vec<_> = events
        .iter()
        .map(|(e, _)| match e {
            Event::Malformed(Malformed::Decode(w)) => Some(w.kind),
            _ => None,
        })
        .collect();
    assert_eq!(kinds.len(), 5, "{events:?}");
    assert_eq!(kinds[0], Some(ErrorKind::UnexpectedByte(0xff)));
    assert_eq!(kinds[1], Some(ErrorKind::MissingValue));
    assert_eq!(
        events[2].0,
        Event::Malformed(Malformed::TooLong { bytes: 200 })
    );
    assert_eq!(
        kinds[3],
        Some(ErrorKind::AboveMaximum {
            value: 4095,
            max: 1023
        })
    );
    assert_eq!(frames(&events), vec![vec![512.0, 256.0]]);
    let stats = glove.stats();
    assert_eq!((stats.frames, stats.malformed, stats.too_long), (1, 4, 1));
}

#[test]
fn survives_an_unplug_and_goes_on_after_the_replug() {
    let link = link("replug");
    let mut cable = plug(&link);
    let mut glove = SerialGlove::open(settings(&link), curls()).unwrap();
    cable.glove.write_all(b"A1B1C1D1E1\n").unwrap();
    let before = events_until(&mut glove, |e, _| *e == Event::Frame);
    drop(cable);
    let gone = events_until(&mut glove, |e, _| *e == Event::Disconnected);
    assert!(!glove.is_connected());
    assert_eq!(gone.last().unwrap().0, Event::Disconnected);
    // A while unplugged: the source keeps answering, idle, within its timeouts.
    let mut frame = Frame::default();
    let t0 = Instant::now();
    for _ in 0..3 {
        assert_eq!(glove.next_event(&mut frame).unwrap(), Event::Idle);
    }
    assert!(t0.elapsed() < Duration::from_millis(500));
    let mut cable = plug(&link);
    events_until(&mut glove, |e, _| *e == Event::Reconnected);
    cable.glove.write_all(b"A2B2C2D2E2\n").unwrap();
    let after = events_until(&mut glove, |e, _| *e == Event::Frame);
    assert_eq!(frames(&after), vec![vec![2.0; 5]]);
    // One session: the clock went on and the counts add up.
    assert!(after.last().unwrap().1.time > before.last().unwrap().1.time);
    let stats = glove.stats();
    assert_eq!(
        (stats.frames, stats.disconnects, stats.reconnects),
        (2, 1, 1)
    );
    let unplugged = after.last().unwrap().1.time - before.last().unwrap().1.time;
    assert_eq!(
        stats.longest_gap, unplugged,
        "the unplug is the longest gap"
    );
}

#[test]
fn a_missing_port_is_an_error_naming_it() {
    let err = SerialGlove::open(
        SerialSettings::new("/nonexistent/phalanx-glove", 115_200),
        curls(),
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("/nonexistent/phalanx-glove"),
        "{err}"
    );
}

#[test]
fn settings_outside_what_hardware_uses_are_refused_before_opening() {
    let base = SerialSettings::new("/nonexistent/phalanx-glove", 115_200);
    let cases = [
        (
            "baud",
            SerialSettings {
                baud: 0,
                ..base.clone()
            },
        ),
        (
            "baud",
            SerialSettings {
                baud: u32::MAX,
                ..base.clone()
            },
        ),
        (
            "max_line",
            SerialSettings {
                max_line: usize::MAX,
                ..base.clone()
            },
        ),
        (
            "max_line",
            SerialSettings {
                max_line: 0,
                ..base.clone()
            },
        ),
        (
            "reset_wait",
            SerialSettings {
                reset_wait: Duration::MAX,
                ..base.clone()
            },
        ),
        (
            "read_timeout",
            SerialSettings {
                read_timeout: Duration::ZERO,
                ..base.clone()
            },
        ),
        (
            "reconnect_every",
            SerialSettings {
                reconnect_every: Duration::ZERO,
                ..base.clone()
            },
        ),
        (
            "gap",
            SerialSettings {
                gap: Duration::from_secs(1 << 40),
                ..base.clone()
            },
        ),
    ];
    for (name, settings) in cases {
        let err = SerialGlove::open(settings, curls()).unwrap_err();
        assert!(
            matches!(err, phalanx_io::Error::InvalidParameter { name: n, .. } if n == name),
            "{name}: {err}"
        );
    }
    assert!(base.check().is_ok());
}
