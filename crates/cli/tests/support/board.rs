//! The devices the CLI tests play on pseudo-terminals: a cable (one end
//! for the device, a symlink to the other) and an InMoov servo board that
//! checks every frame against its servos' limits, worked out from Table
//! 3.1 and Eq. (3.4) of the InMoov thesis rather than from the code
//! under test. Shared by `end_to_end` and `teleop`.

#![allow(clippy::unwrap_used, dead_code, unreachable_pub)]

use phalanx::io::wire::servo::{NackReason, PulseFrame, Reply};
use serialport::{SerialPort, TTYPort};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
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
