//! A servo board on a serial port, spoken to in the line protocol of
//! [`phalanx_wire::servo`]: every frame clamped to the board's limits,
//! sent with a sequence number, and acknowledged.

use crate::error::{Error, Result};
use crate::framing::{Framed, LineFramer};
use phalanx_wire::servo::{MAX_CHANNELS, MAX_FRAME_LINE, NackReason, PulseFrame, Reply};
use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// Counts of a bridge session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BridgeStats {
    /// Frames sent.
    pub sent: u64,
    /// Frames the board acknowledged.
    pub acknowledged: u64,
    /// Frames the board refused, by reason: checksum, format, range,
    /// channels.
    pub refused: [u64; 4],
    /// Frames with no answer within the acknowledgement timeout.
    pub unanswered: u64,
    /// Frames unanswered in a row, up to the last answer.
    pub unanswered_in_a_row: u64,
    /// Pulses (rounded to whole µs) moved inside their limits before
    /// sending.
    pub clamped: u64,
    /// Pulses that were not finite and kept the channel's last pulse.
    pub held: u64,
    /// Reply lines that did not decode.
    pub bad_replies: u64,
}

/// Frames unanswered in a row after which the servo board counts as gone
/// ([`BridgeStats::silent`]): a second at 50 frames a second.
pub const BOARD_SILENT_AFTER: u64 = 50;

impl BridgeStats {
    /// Whether the board has left [`BOARD_SILENT_AFTER`] frames in a row
    /// unanswered: unplugged, the wrong port or baud rate, or other
    /// firmware.
    ///
    /// ```
    /// use phalanx_io::BridgeStats;
    /// let mut s = BridgeStats { unanswered_in_a_row: 49, ..BridgeStats::default() };
    /// assert!(!s.silent());
    /// s.unanswered_in_a_row = 50;
    /// assert!(s.silent());
    /// ```
    pub fn silent(&self) -> bool {
        self.unanswered_in_a_row >= BOARD_SILENT_AFTER
    }
}

/// Frames awaiting an answer, at most; older ones count as unanswered.
const MAX_OUTSTANDING: usize = 64;

/// A servo board.
#[derive(Debug)]
pub struct ServoBridge<P> {
    port: P,
    limits: Vec<(u16, u16)>,
    last: Vec<u16>,
    seq: u16,
    ack_timeout: Duration,
    outstanding: VecDeque<(u16, Instant)>,
    framer: LineFramer,
    stats: BridgeStats,
}

impl<P: Read + Write> ServoBridge<P> {
    /// A bridge over `port` (reads on it must time out quickly, a few
    /// milliseconds, so that [`ServoBridge::poll`] does not stall a frame
    /// loop) driving one servo per entry of `limits_us` (inclusive, µs).
    /// Until a frame is sent, each channel's last pulse is its `safe_us`.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for no channels, more than
    /// [`MAX_CHANNELS`], or `safe_us` of another length;
    /// [`Error::InvalidParameter`] for limits with `min > max` or a safe
    /// pulse outside them.
    pub fn new(
        port: P,
        limits_us: Vec<(u16, u16)>,
        safe_us: Vec<u16>,
        ack_timeout: Duration,
    ) -> Result<Self> {
        if limits_us.is_empty() || limits_us.len() > MAX_CHANNELS {
            return Err(Error::LengthMismatch {
                what: "servo channels (1 to 16)",
                expected: MAX_CHANNELS,
                got: limits_us.len(),
            });
        }
        phalanx_math::check::same_len("safe pulses", limits_us.len(), safe_us.len())?;
        for (&(lo, hi), &safe) in limits_us.iter().zip(&safe_us) {
            if lo > hi || safe < lo || safe > hi {
                return Err(Error::InvalidParameter {
                    name: "servo limits",
                    value: f64::from(safe),
                    reason: "need min <= safe pulse <= max, microseconds",
                });
            }
        }
        Ok(Self {
            port,
            last: safe_us,
            limits: limits_us,
            seq: 0,
            ack_timeout,
            outstanding: VecDeque::with_capacity(MAX_OUTSTANDING),
            framer: LineFramer::new(64)?,
            stats: BridgeStats::default(),
        })
    }

    /// The counts so far.
    pub fn stats(&self) -> BridgeStats {
        self.stats
    }

    /// The pulses of the last frame sent (or the safe pulses), µs.
    pub fn last_pulses(&self) -> &[u16] {
        &self.last
    }

    /// Sends one frame of pulse widths (µs, one per channel): each is
    /// clamped to its channel's limits, a non-finite one keeps the
    /// channel's last pulse. Then reads the answers that have arrived.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for another number of pulses than
    /// channels; [`Error::Io`] when the write fails.
    pub fn send(&mut self, pulses_us: &[f64]) -> Result<()> {
        phalanx_math::check::same_len("pulses", self.limits.len(), pulses_us.len())?;
        for ((last, &(lo, hi)), &p) in self.last.iter_mut().zip(&self.limits).zip(pulses_us) {
            if !p.is_finite() {
                self.stats.held += 1;
                continue;
            }
            // Whole µs first: a pulse within rounding of a limit is not
            // counted as clamped.
            let rounded = p.round();
            let clamped = rounded.clamp(f64::from(lo), f64::from(hi));
            self.stats.clamped += u64::from(clamped != rounded);
            // Inside [lo, hi] ⊂ u16: the cast is exact.
            *last = clamped as u16;
        }
        let frame =
            PulseFrame::new(self.seq, &self.last).map_err(|e| Error::Line { line: 0, error: e })?;
        let mut line = [0u8; MAX_FRAME_LINE];
        let n = frame
            .encode(&mut line)
            .map_err(|e| Error::Line { line: 0, error: e })?;
        self.port
            .write_all(&line[..n])
            .map_err(Error::io("writing to the servo board"))?;
        if self.outstanding.len() == MAX_OUTSTANDING {
            self.outstanding.pop_front();
            self.unanswered();
        }
        self.outstanding.push_back((self.seq, Instant::now()));
        self.seq = self.seq.wrapping_add(1);
        self.stats.sent += 1;
        self.poll()
    }

    fn unanswered(&mut self) {
        self.stats.unanswered += 1;
        self.stats.unanswered_in_a_row += 1;
    }

    /// Reads the answers that have arrived and counts frames unanswered
    /// for longer than the acknowledgement timeout.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] when reading fails for another reason than a timeout.
    pub fn poll(&mut self) -> Result<()> {
        let mut buf = [0u8; 256];
        for _ in 0..16 {
            let n = match self.port.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    break;
                }
                Err(e) => return Err(Error::io("reading from the servo board")(e)),
            };
            let mut input = &buf[..n];
            while let Some(framed) = self.framer.push(&mut input) {
                let reply = match framed {
                    Framed::Line(line) => Reply::decode(line).ok(),
                    Framed::TooLong { .. } => None,
                };
                match reply {
                    Some(r) => self.answer(r),
                    None => self.stats.bad_replies += 1,
                }
            }
        }
        let now = Instant::now();
        while let Some(&(_, sent)) = self.outstanding.front() {
            if now.duration_since(sent) <= self.ack_timeout {
                break;
            }
            self.outstanding.pop_front();
            self.unanswered();
        }
        Ok(())
    }

    fn answer(&mut self, reply: Reply) {
        let seq = match reply {
            Reply::Ack(s) | Reply::Nack(s, _) => s,
        };
        // Answers to frames no longer awaited are ignored.
        let Some(k) = self.outstanding.iter().position(|&(s, _)| s == seq) else {
            return;
        };
        // Frames sent before an answered one were not answered in order.
        for _ in 0..k {
            self.outstanding.pop_front();
            self.unanswered();
        }
        self.outstanding.pop_front();
        self.stats.unanswered_in_a_row = 0;
        match reply {
            Reply::Ack(_) => self.stats.acknowledged += 1,
            Reply::Nack(_, reason) => {
                let i = match reason {
                    NackReason::Checksum => 0,
                    NackReason::Format => 1,
                    NackReason::Range => 2,
                    NackReason::Channels => 3,
                };
                self.stats.refused[i] += 1;
            }
        }
    }

    /// The port back.
    pub fn into_port(self) -> P {
        self.port
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::collections::VecDeque;

    /// A board in memory: what it was sent, the answers it has ready, and
    /// an error its reads return once those are gone (`None`: a timeout).
    #[derive(Default)]
    struct Board {
        sent: Vec<u8>,
        answers: VecDeque<u8>,
        fails: Option<ErrorKind>,
    }

    impl Read for Board {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            if self.answers.is_empty() {
                return Err(self.fails.unwrap_or(ErrorKind::TimedOut).into());
            }
            let n = buf.len().min(self.answers.len());
            for b in &mut buf[..n] {
                *b = self.answers.pop_front().unwrap_or(0);
            }
            Ok(n)
        }
    }

    impl Write for Board {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.sent.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn bridge(timeout: Duration) -> ServoBridge<Board> {
        ServoBridge::new(
            Board::default(),
            vec![(500, 2500); 2],
            vec![1500; 2],
            timeout,
        )
        .unwrap()
    }

    #[test]
    fn pulses_are_clamped_counted_and_kept() {
        let mut b = bridge(Duration::from_secs(3600));
        b.send(&[3000.0, 1200.4]).unwrap();
        assert_eq!(b.last_pulses(), [2500, 1200]);
        b.send(&[f64::NAN, 499.6]).unwrap();
        assert_eq!(b.last_pulses(), [2500, 500]);
        let s = b.stats();
        // 3000 clamped; 499.6 rounds to 500, inside: not clamped.
        assert_eq!((s.clamped, s.held, s.sent), (1, 1, 2));
        assert_eq!(s.unanswered, 0);
    }

    #[test]
    fn answers_bad_replies_and_silence_are_counted() {
        let mut b = bridge(Duration::from_secs(3600));
        b.send(&[1500.0, 1500.0]).unwrap();
        b.port.answers.extend(b"A0\nnonsense\n".iter());
        b.poll().unwrap();
        let s = b.stats();
        assert_eq!((s.acknowledged, s.bad_replies, s.unanswered), (1, 1, 0));
        // No answer within a timeout of zero: unanswered at the next poll.
        let mut quick = bridge(Duration::ZERO);
        quick.send(&[1500.0, 1500.0]).unwrap();
        std::thread::sleep(Duration::from_millis(2));
        quick.poll().unwrap();
        assert_eq!(quick.stats().unanswered, 1);
    }

    #[test]
    fn a_board_that_goes_away_is_an_error() {
        let mut b = bridge(Duration::from_secs(1));
        b.port.fails = Some(ErrorKind::BrokenPipe);
        assert!(matches!(b.send(&[1500.0, 1500.0]), Err(Error::Io { .. })));
    }
}
