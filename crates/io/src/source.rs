//! Glove sources: anything that yields timestamped frames of named
//! channels, live from a port or replayed from a file, behind one trait.

use crate::error::Result;
use crate::format::{GloveFormat, LineKind};
use phalanx_wire::{Info, WireError};
use std::time::{Duration, Instant};

/// One frame: its time since the session started and a value per
/// channel (NaN for a value the line did not carry).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// Time since the session started (monotonic clock, or the recorded
    /// time on replay).
    pub time: Duration,
    /// One value per channel, in the order of [`GloveSource::channels`].
    pub values: Vec<f64>,
}

/// What a source produced on one call.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A frame was written into the caller's [`Frame`].
    Frame,
    /// The glove sent its info packet.
    Info(Info),
    /// A header line (delimited gloves print their channel names once).
    Header,
    /// A line that did not decode; it is counted and the stream goes on.
    Malformed(Malformed),
    /// Nothing arrived within the read timeout.
    Idle,
    /// The device went away (unplugged, reset, closed); the source tries
    /// to reopen it on later calls.
    Disconnected,
    /// The device is back; the session (clock, counters) goes on.
    Reconnected,
    /// The source has no more frames (end of a replayed file).
    End,
}

/// A line that was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Malformed {
    /// It did not decode: where and why.
    Decode(WireError),
    /// It was longer than the framing's maximum.
    TooLong {
        /// Its length in bytes.
        bytes: usize,
    },
}

impl core::fmt::Display for Malformed {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Malformed::Decode(e) => e.fmt(f),
            Malformed::TooLong { bytes } => {
                write!(f, "line of {bytes} bytes, longer than the maximum")
            }
        }
    }
}

/// Counts of a session.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Frames delivered.
    pub frames: u64,
    /// Lines refused (malformed or too long).
    pub malformed: u64,
    /// Of those, lines longer than the maximum.
    pub too_long: u64,
    /// Intervals between frames longer than the gap threshold.
    pub gaps: u64,
    /// The longest interval between two frames.
    pub longest_gap: Duration,
    /// Disconnections seen.
    pub disconnects: u64,
    /// Successful reconnections.
    pub reconnects: u64,
    /// Bytes read.
    pub bytes: u64,
}

impl Stats {
    /// Counts a frame at `time`, after one at `last` (if any), with gaps
    /// longer than `gap` counted.
    pub(crate) fn frame(&mut self, last: Option<Duration>, time: Duration, gap: Duration) {
        self.frames += 1;
        if let Some(interval) = last.map(|l| time.saturating_sub(l)) {
            self.longest_gap = self.longest_gap.max(interval);
            self.gaps += u64::from(interval > gap);
        }
    }

    pub(crate) fn malformed(&mut self, m: &Malformed) {
        self.malformed += 1;
        self.too_long += u64::from(matches!(m, Malformed::TooLong { .. }));
    }
}

/// A source of glove frames.
pub trait GloveSource {
    /// The channel names, in frame order.
    fn channels(&self) -> &[String];

    /// Waits for the next event, at most the source's read timeout (or,
    /// while reconnecting, its reopen interval), and writes a frame into
    /// `frame` when it returns [`Event::Frame`]. `frame.values` is resized
    /// to the channels once and reused.
    ///
    /// # Errors
    ///
    /// Only what the source cannot go on after (a replayed file that
    /// breaks off mid-way); a device that goes away is an
    /// [`Event::Disconnected`], not an error.
    fn next_event(&mut self, frame: &mut Frame) -> Result<Event>;

    /// The session's counts so far.
    fn stats(&self) -> Stats;

    /// Sends a line to the glove (force feedback, info requests); a
    /// source that cannot send ignores it.
    ///
    /// # Errors
    ///
    /// A write that failed on a connected device.
    fn send(&mut self, line: &[u8]) -> Result<()> {
        let _ = line;
        Ok(())
    }
}

/// The clock and counts of a live session, shared by the live sources.
#[derive(Debug, Clone)]
pub(crate) struct Session {
    started: Instant,
    last_frame: Option<Duration>,
    gap: Duration,
    pub(crate) stats: Stats,
}

impl Session {
    pub(crate) fn new(gap: Duration) -> Self {
        Self {
            started: Instant::now(),
            last_frame: None,
            gap,
            stats: Stats::default(),
        }
    }

    pub(crate) fn malformed(&mut self, m: Malformed) -> Event {
        self.stats.malformed(&m);
        Event::Malformed(m)
    }

    /// Decodes a line into `frame`, stamped with the session's clock.
    pub(crate) fn decode(&mut self, format: &GloveFormat, line: &[u8], frame: &mut Frame) -> Event {
        frame.values.resize(format.channels().len(), f64::NAN);
        match format.decode(line, &mut frame.values) {
            Ok(LineKind::Frame) => {
                let time = self.started.elapsed();
                self.stats.frame(self.last_frame, time, self.gap);
                self.last_frame = Some(time);
                frame.time = time;
                Event::Frame
            }
            Ok(LineKind::Info(info)) => Event::Info(info),
            Ok(LineKind::Header) => Event::Header,
            Err(e) => self.malformed(Malformed::Decode(e)),
        }
    }
}
