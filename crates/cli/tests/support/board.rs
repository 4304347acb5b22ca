//! The devices the CLI tests play on pseudo-terminals: a cable (one end
//! for the device, a symlink to the other) and an InMoov servo board that
//! checks every frame against its servos' limits, worked out from Table
//! 3.1 and Eq. (3.4) of the InMoov thesis rather than from the code
//! under test; and a simulated glove. Shared by `end_to_end`, `teleop`
//! and `console`.

#![allow(clippy::unwrap_used, dead_code, unreachable_pub)]

use phalanx::io::wire::servo::{NackReason, PulseFrame, Reply};
use serialport::{SerialPort, TTYPort};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// Final servo angles of Table 3.1 of the InMoov thesis, thumb to little, degrees.
pub(crate) const FINAL_DEG: [f64; 5] = [90.0, 130.0, 175.0, 130.0, 90.0];

/// Pulse limits of each InMoov servo, µs: 0° to its final angle on the
/// 0.5–2 ms pulse over 180° of Eq. (3.4).
pub(crate) fn inmoov_limits() -> Vec<(u16, u16)> {
    FINAL_DEG
        .iter()
        .map(|d| (500, (500.0 + d / 180.0 * 1500.0).round() as u16))
        .collect()
}

/// One end for the device, and a symlink to the other, as
/// `/dev/serial/by-id/…` would be.
pub(crate) struct Cable {
    pub(crate) device: TTYPort,
    pub(crate) _host: TTYPort,
}

pub(crate) fn plug(link: &Path) -> Cable {
    let (device, host) = TTYPort::pair().unwrap();
    let _ = std::fs::remove_file(link);
    std::os::unix::fs::symlink(host.name().unwrap(), link).unwrap();
    Cable {
        device,
        _host: host,
    }
}

/// What the board saw.
#[derive(Debug, Default)]
pub(crate) struct BoardLog {
    pub(crate) frames: Vec<PulseFrame>,
    /// When each frame's line was complete.
    pub(crate) arrived: Vec<std::time::Instant>,
    pub(crate) outside: usize,
    pub(crate) bad_lines: usize,
}

/// Plays the servo board on `cable` until `stop`: decodes each line,
/// checks it against `limits`, answers when `answer`.
pub(crate) fn board(
    cable: Cable,
    limits: Vec<(u16, u16)>,
    answer: bool,
    stop: Arc<AtomicBool>,
) -> JoinHandle<BoardLog> {
    std::thread::spawn(move || {
        let Cable { mut device, _host } = cable;
        device.set_timeout(Duration::from_millis(20)).unwrap();
        let mut writer = device.try_clone_native().unwrap();
        let mut reader = BufReader::new(device);
        let mut log = BoardLog::default();
        let mut line = Vec::new();
        while !stop.load(Ordering::SeqCst) {
            match reader.read_until(b'\n', &mut line) {
                Ok(0) => break,
                Ok(_) if line.ends_with(b"\n") => {}
                Ok(_) => continue,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
                Err(_) => break,
            }
            let reply = match PulseFrame::decode(&line) {
                Ok(f) => {
                    let r = match f.first_outside(&limits) {
                        None => Reply::Ack(f.seq()),
                        Some(_) => {
                            log.outside += 1;
                            Reply::Nack(f.seq(), NackReason::Range)
                        }
                    };
                    log.frames.push(f);
                    log.arrived.push(std::time::Instant::now());
                    r
                }
                Err(e) => {
                    log.bad_lines += 1;
                    Reply::Nack(0, NackReason::of(&e))
                }
            };
            line.clear();
            if answer {
                let mut buf = [0u8; 16];
                let n = reply.encode(&mut buf).unwrap();
                let _ = writer.write_all(&buf[..n]);
            }
        }
        log
    })
}

/// `phalanx simulate-glove --profile profile` at `rate_hz` on a new
/// pseudo-terminal linked at `link`, for `seconds`; returns once the link
/// is there. The glove runs in its own process, so that when it exits its
/// pseudo-terminal closes, as an unplugged USB cable does (a pair made in
/// this process would stay open in `phalanx map`, which inherits it).
pub(crate) fn simulated_glove(profile: &str, rate_hz: u32, link: &Path, seconds: f64) -> Child {
    let mut child = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args(["simulate-glove", "--profile", profile])
        .args(["--rate", &rate_hz.to_string()])
        .args(["--link", link.to_str().unwrap()])
        .args(["--seconds", &seconds.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let first = first_line(&mut child);
    assert!(first.starts_with("glove on /dev/"), "{first}");
    child
}

/// The first line a child printed on its piped standard output.
pub(crate) fn first_line(child: &mut Child) -> String {
    let mut first = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut first)
        .unwrap();
    first
}
