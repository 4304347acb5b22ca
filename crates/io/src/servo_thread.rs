//! A servo board on a thread of its own, so that its serial writes and
//! reads never delay a fast control loop (the teleop robot's 1 kHz
//! deadman): the loop hands over the latest pulses whenever it likes, the
//! thread sends whatever is latest at a fixed frame rate.

use crate::bridge::{BridgeStats, ServoBridge};
use crate::error::{Error, Result};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Frames per second a [`ServoThread`] takes: a serial board at 115 200
/// baud carries about 1 000 frames of 16 channels a second.
pub const SERVO_HZ_RANGE: std::ops::RangeInclusive<u32> = 1..=1000;

/// A [`ServoBridge`] sending the latest pulses on its own thread.
///
/// ```
/// use phalanx_io::{ServoBridge, ServoThread};
/// use std::time::Duration;
///
/// // A board that takes every frame and never answers.
/// struct Sink;
/// impl std::io::Read for Sink {
///     fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
///         Err(std::io::ErrorKind::TimedOut.into())
///     }
/// }
/// impl std::io::Write for Sink {
///     fn write(&mut self, b: &[u8]) -> std::io::Result<usize> { Ok(b.len()) }
///     fn flush(&mut self) -> std::io::Result<()> { Ok(()) }
/// }
///
/// let bridge = ServoBridge::new(Sink, vec![(500, 2500)], vec![1500], Duration::from_millis(20))?;
/// let mut board = ServoThread::start(bridge, 200)?;
/// board.hand(&[1800.0])?;
/// std::thread::sleep(Duration::from_millis(30));
/// let stats = board.stop()?;
/// assert!(stats.sent >= 2);
/// # Ok::<(), phalanx_io::Error>(())
/// ```
#[derive(Debug)]
pub struct ServoThread {
    latest: Arc<Mutex<Vec<f64>>>,
    stats: Arc<Mutex<BridgeStats>>,
    stop: Arc<AtomicBool>,
    /// `None` once the thread has been joined.
    thread: Option<JoinHandle<Result<BridgeStats>>>,
}

impl ServoThread {
    /// Sends `bridge`'s last pulses (its safe pulses, if nothing was sent
    /// yet) once, so that they are the board's first frame whatever is
    /// handed over next, then goes on `hz` frames a second on the thread.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for `hz` outside [`SERVO_HZ_RANGE`];
    /// the bridge's error if that first frame fails.
    pub fn start<P>(mut bridge: ServoBridge<P>, hz: u32) -> Result<Self>
    where
        P: Read + Write + Send + 'static,
    {
        if !SERVO_HZ_RANGE.contains(&hz) {
            return Err(Error::InvalidParameter {
                name: "servo frame rate",
                value: f64::from(hz),
                reason: "1 to 1000 frames per second",
            });
        }
        let first: Vec<f64> = bridge.last_pulses().iter().map(|&p| f64::from(p)).collect();
        bridge.send(&first)?;
        let latest = Arc::new(Mutex::new(first));
        let stats = Arc::new(Mutex::new(bridge.stats()));
        let stop = Arc::new(AtomicBool::new(false));
        let (pulses, counts, stopped) = (latest.clone(), stats.clone(), stop.clone());
        let period = Duration::from_secs(1) / hz;
        let thread = std::thread::spawn(move || {
            let mut next = Instant::now() + period;
            std::thread::sleep(period);
            let mut frame = Vec::new();
            while !stopped.load(Ordering::Relaxed) {
                // Plain numbers behind the locks: a panic elsewhere cannot
                // leave them half written, so a poisoned lock is still good.
                frame.clone_from(&*pulses.lock().unwrap_or_else(PoisonError::into_inner));
                bridge.send(&frame)?;
                *counts.lock().unwrap_or_else(PoisonError::into_inner) = bridge.stats();
                next += period;
                match next.checked_duration_since(Instant::now()) {
                    Some(wait) => std::thread::sleep(wait),
                    None => next = Instant::now(),
                }
            }
            Ok(bridge.stats())
        });
        Ok(Self {
            latest,
            stats,
            stop,
            thread: Some(thread),
        })
    }

    /// Hands over the pulses (µs, one per channel) the next frame carries.
    ///
    /// # Errors
    ///
    /// The board's own error once its thread has ended (unplugged, a
    /// failed write, pulses of the wrong count), then
    /// [`Error::BoardStopped`].
    pub fn hand(&mut self, pulses_us: &[f64]) -> Result<()> {
        if self.thread.as_ref().is_none_or(JoinHandle::is_finished) {
            return Err(match self.join() {
                Err(e) => e,
                Ok(_) => Error::BoardStopped("its thread has ended"),
            });
        }
        let mut latest = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        latest.clear();
        latest.extend_from_slice(pulses_us);
        Ok(())
    }

    /// The board's counts after the last frame sent.
    pub fn stats(&self) -> BridgeStats {
        *self.stats.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Stops the thread after its current frame.
    ///
    /// # Errors
    ///
    /// The board's error if its thread ended on one;
    /// [`Error::BoardStopped`] if it was already reported by
    /// [`ServoThread::hand`].
    pub fn stop(mut self) -> Result<BridgeStats> {
        self.stop.store(true, Ordering::Relaxed);
        self.join()
    }

    fn join(&mut self) -> Result<BridgeStats> {
        let thread = self
            .thread
            .take()
            .ok_or(Error::BoardStopped("its error was reported before"))?;
        thread
            .join()
            .map_err(|_| Error::BoardStopped("its thread panicked"))?
    }
}

impl Drop for ServoThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use phalanx_wire::servo::PulseFrame;

    /// A board in memory that keeps what it was sent and fails its writes
    /// after `fail_after` frames.
    struct Board {
        sent: Arc<Mutex<Vec<u8>>>,
        fail_after: usize,
    }

    impl Read for Board {
        fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
            Err(std::io::ErrorKind::TimedOut.into())
        }
    }

    impl Write for Board {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.fail_after == 0 {
                return Err(std::io::ErrorKind::BrokenPipe.into());
            }
            self.fail_after -= 1;
            self.sent.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn board(fail_after: usize) -> (ServoBridge<Board>, Arc<Mutex<Vec<u8>>>) {
        let sent = Arc::new(Mutex::new(Vec::new()));
        let port = Board {
            sent: sent.clone(),
            fail_after,
        };
        let limits = vec![(500, 2500); 2];
        let bridge = ServoBridge::new(port, limits, vec![1500, 1400], Duration::from_secs(1));
        (bridge.unwrap(), sent)
    }

    /// The pulses of every frame line written.
    fn frames(sent: &Mutex<Vec<u8>>) -> Vec<Vec<u16>> {
        let sent = sent.lock().unwrap();
        sent.split(|&b| b == b'\n')
            .filter(|l| !l.is_empty())
            .map(|l| PulseFrame::decode(l).unwrap().pulses().to_vec())
            .collect()
    }

    #[test]
    fn the_safe_pulses_go_first_then_the_latest_at_the_rate() {
        let (bridge, sent) = board(usize::MAX);
        let mut thread = ServoThread::start(bridge, 100).unwrap();
        std::thread::sleep(Duration::from_millis(35));
        thread.hand(&[1200.0, 1800.0]).unwrap();
        std::thread::sleep(Duration::from_millis(60));
        let during = thread.stats();
        let stats = thread.stop().unwrap();
        let frames = frames(&sent);
        assert_eq!(frames[0], [1500, 1400]);
        assert_eq!(frames.last().unwrap(), &[1200, 1800]);
        // 95 ms at 100 Hz: about ten frames, never hundreds.
        assert!((5..=20).contains(&frames.len()), "{} frames", frames.len());
        assert_eq!(stats.sent, frames.len() as u64);
        assert!(during.sent >= 5 && during.sent <= stats.sent);
    }

    #[test]
    fn a_board_that_fails_is_its_error_then_stopped() {
        let (bridge, _) = board(3);
        let mut thread = ServoThread::start(bridge, 1000).unwrap();
        let mut first = None;
        for _ in 0..500 {
            if let Err(e) = thread.hand(&[1500.0, 1500.0]) {
                first = Some(e);
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!(matches!(first, Some(Error::Io { .. })), "{first:?}");
        assert!(matches!(
            thread.hand(&[1500.0, 1500.0]),
            Err(Error::BoardStopped(_))
        ));
        assert!(matches!(thread.stop(), Err(Error::BoardStopped(_))));
    }

    #[test]
    fn frame_rates_outside_the_range_are_refused() {
        for hz in [0, 1001, u32::MAX] {
            let (bridge, _) = board(usize::MAX);
            assert!(matches!(
                ServoThread::start(bridge, hz),
                Err(Error::InvalidParameter { .. })
            ));
        }
    }
}
