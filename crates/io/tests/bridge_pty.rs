//! A servo board on a pseudo-terminal: a thread plays the board, checks
//! every frame it receives against its limits, and answers (or not).

#![cfg(unix)]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use phalanx_io::wire::servo::{NackReason, PulseFrame, Reply};
use phalanx_io::{LivePipeline, Profile, ServoBridge, ServoThread};
use serialport::{SerialPort, TTYPort};
use std::io::{BufRead, BufReader, Write};
use std::time::Duration;

const LIMITS: [(u16, u16); 3] = [(1000, 2000), (500, 2500), (900, 2100)];

/// Plays the board until the host end closes or `frames` frames came;
/// returns every frame received, and its end of the cable, still plugged
/// in (a closed end reads as a broken pipe on the host).
fn board(
    port: TTYPort,
    answer: bool,
    frames: usize,
) -> std::thread::JoinHandle<(Vec<PulseFrame>, TTYPort)> {
    std::thread::spawn(move || {
        let mut writer = port.try_clone_native().unwrap();
        let keep = port.try_clone_native().unwrap();
        let mut reader = BufReader::new(port);
        let mut got = Vec::new();
        let mut line = String::new();
        while got.len() < frames {
            line.clear();
            match reader.read_line(&mut line) {
                Ok(0) | Err(_) => break,
                Ok(_) => {}
            }
            let reply = match PulseFrame::decode(line.as_bytes()) {
                Ok(f) => {
                    let r = match f.first_outside(&LIMITS) {
                        None => Reply::Ack(f.seq()),
                        Some(_) => Reply::Nack(f.seq(), NackReason::Range),
                    };
                    got.push(f);
                    r
                }
                Err(e) => Reply::Nack(0, NackReason::of(&e)),
            };
            if answer {
                let mut buf = [0u8; 16];
                let n = reply.encode(&mut buf).unwrap();
                writer.write_all(&buf[..n]).unwrap();
            }
        }
        (got, keep)
    })
}

fn host(port: &TTYPort) -> Box<dyn SerialPort> {
    serialport::new(port.name().unwrap(), 115_200)
        .timeout(Duration::from_millis(2))
        .open()
        .unwrap()
}

#[test]
fn every_pulse_the_board_receives_is_inside_its_limits() {
    let (board_end, host_end) = TTYPort::pair().unwrap();
    let played = board(board_end, true, 200);
    let mut bridge = ServoBridge::new(
        host(&host_end),
        LIMITS.to_vec(),
        vec![1500, 1500, 1500],
        Duration::from_millis(500),
    )
    .unwrap();
    let hostile = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e308,
        -1e308,
        0.0,
        1500.4,
        2600.0,
        -5.0,
        1e-310,
    ];
    for k in 0..200 {
        let p = [
            hostile[k % 10],
            hostile[(k + 3) % 10],
            hostile[(k + 7) % 10],
        ];
        bridge.send(&p).unwrap();
    }
    let (frames, _plugged) = played.join().unwrap();
    assert_eq!(frames.len(), 200);
    for f in &frames {
        assert_eq!(f.first_outside(&LIMITS), None, "{f:?}");
    }
    // Wait for the last answers, bounded.
    for _ in 0..100 {
        if bridge.stats().acknowledged == 200 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
        bridge.poll().unwrap();
    }
    let s = bridge.stats();
    assert_eq!((s.sent, s.acknowledged, s.unanswered), (200, 200, 0));
    assert_eq!(s.held, 200 * 3 * 3 / 10, "NaN and ±inf hold the last pulse");
    assert!(s.clamped > 0);
}

#[test]
fn a_board_that_does_not_answer_is_counted() {
    let (board_end, host_end) = TTYPort::pair().unwrap();
    let played = board(board_end, false, 5);
    let mut bridge = ServoBridge::new(
        host(&host_end),
        LIMITS.to_vec(),
        vec![1500; 3],
        Duration::from_millis(20),
    )
    .unwrap();
    for _ in 0..5 {
        bridge.send(&[1500.0; 3]).unwrap();
    }
    let (frames, _plugged) = played.join().unwrap();
    assert_eq!(frames.len(), 5);
    std::thread::sleep(Duration::from_millis(30));
    bridge.poll().unwrap();
    let s = bridge.stats();
    assert_eq!(
        (s.sent, s.acknowledged, s.unanswered, s.unanswered_in_a_row),
        (5, 0, 5, 5)
    );
}

#[test]
fn refusals_are_counted_by_reason() {
    let (board_end, host_end) = TTYPort::pair().unwrap();
    // This board is stricter than the bridge's limits on channel 0.
    let played = std::thread::spawn(move || {
        let mut writer = board_end.try_clone_native().unwrap();
        let mut reader = BufReader::new(board_end);
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        let f = PulseFrame::decode(line.as_bytes()).unwrap();
        let mut buf = [0u8; 16];
        let n = Reply::Nack(f.seq(), NackReason::Range)
            .encode(&mut buf)
            .unwrap();
        writer.write_all(&buf[..n]).unwrap();
        writer
    });
    let mut bridge = ServoBridge::new(
        host(&host_end),
        LIMITS.to_vec(),
        vec![1500; 3],
        Duration::from_millis(500),
    )
    .unwrap();
    bridge.send(&[2000.0, 1500.0, 1500.0]).unwrap();
    let _plugged = played.join().unwrap();
    for _ in 0..100 {
        bridge.poll().unwrap();
        if bridge.stats().refused[2] == 1 {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(bridge.stats().refused, [0, 0, 1, 0]);
}

#[test]
fn settings_are_checked() {
    let (_a, b) = TTYPort::pair().unwrap();
    let t = Duration::from_millis(1);
    assert!(ServoBridge::new(host(&b), vec![], vec![], t).is_err());
    assert!(ServoBridge::new(host(&b), vec![(2000, 1000)], vec![1500], t).is_err());
    assert!(ServoBridge::new(host(&b), vec![(1000, 2000)], vec![2500], t).is_err());
    assert!(ServoBridge::new(host(&b), vec![(1000, 2000)], vec![], t).is_err());
    assert!(ServoBridge::new(host(&b), vec![(1000, 2000); 17], vec![1500; 17], t).is_err());
}

#[test]
fn a_profile_opens_its_board_and_a_thread_drives_it() {
    let (board_end, host_end) = TTYPort::pair().unwrap();
    let profile = Profile::load("inmoov").unwrap();
    let pipeline = LivePipeline::new(
        profile.glove.format().unwrap(),
        profile.mapping(None).unwrap(),
    )
    .unwrap();
    let channels = pipeline.pulse_limits_us().len();
    let limits: Vec<(u16, u16)> = pipeline.pulse_limits_us().to_vec();
    let played = std::thread::spawn(move || {
        let mut reader = BufReader::new(board_end);
        let mut got = Vec::new();
        let mut line = String::new();
        while got.len() < 10 && reader.read_line(&mut line).is_ok_and(|n| n > 0) {
            got.push(PulseFrame::decode(line.as_bytes()).unwrap());
            line.clear();
        }
        (got, reader)
    });
    let bridge = profile
        .bridge
        .open(&pipeline, host_end.name().as_deref().unwrap(), Some(0))
        .unwrap();
    let mut thread = ServoThread::start(bridge, 200).unwrap();
    let wide: Vec<f64> = vec![1e308; channels];
    for _ in 0..200 {
        thread.hand(&wide).unwrap();
        if played.is_finished() {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let (frames, _plugged) = played.join().unwrap();
    let stats = thread.stop().unwrap();
    assert_eq!(frames.len(), 10);
    assert_eq!(frames[0].pulses(), pipeline.safe_pulses_us());
    let max: Vec<u16> = limits.iter().map(|l| l.1).collect();
    assert_eq!(
        frames[9].pulses(),
        max.as_slice(),
        "1e308 is each servo's maximum"
    );
    assert!(stats.sent >= 10 && stats.clamped > 0);
}

#[test]
fn a_port_that_does_not_open_names_itself() {
    let profile = Profile::load("inmoov").unwrap();
    let pipeline = LivePipeline::new(
        profile.glove.format().unwrap(),
        profile.mapping(None).unwrap(),
    )
    .unwrap();
    let e = profile
        .bridge
        .open(&pipeline, "/dev/phalanx-no-such-board", Some(0))
        .unwrap_err();
    assert!(matches!(e, phalanx_io::Error::Serial { .. }), "{e}");
    assert!(e.to_string().contains("/dev/phalanx-no-such-board"), "{e}");
}
