//! Session files: every frame of a session as one CSV row, written as it
//! comes, and read back as a glove source.
//!
//! ```text
//! time_s,raw:thumb,raw:index,bend:thumb,cmd:thumb servo
//! 0.012,612,580,0.41,57.4
//! ```
//!
//! The first column is the frame's time in seconds since the session
//! began; `raw:` columns are the glove's channels as read, `bend:` the
//! processed values and `cmd:` the commands sent, each optional. Values
//! are written in their shortest exact form (`NaN` and `inf` included).

use crate::error::{Error, Result};
use crate::source::{Event, Frame, GloveSource, Stats};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The longest row a session file may hold (1 MiB).
pub const MAX_ROW: usize = 1 << 20;

const PREFIXES: [&str; 3] = ["raw:", "bend:", "cmd:"];

/// Writes a session file a frame at a time. Each row reaches the
/// operating system with one write as soon as it is recorded (no buffer
/// in the process), so a crash of the program keeps every frame up to the
/// last.
#[derive(Debug)]
pub struct Recorder {
    file: File,
    path: PathBuf,
    widths: [usize; 3],
    row: String,
    frames: u64,
    last: Option<f64>,
}

/// Why a column name cannot be written or read back, if it cannot.
fn bad_name(n: &str) -> Option<String> {
    (n.is_empty() || n.contains([',', '"', '\n', '\r']))
        .then(|| format!("column name {n:?} is empty or holds a comma, quote or line end"))
}

fn check_names(names: &[String]) -> Result<()> {
    match names.iter().find_map(|n| bad_name(n)) {
        Some(reason) => Err(Error::Session { line: 1, reason }),
        None => Ok(()),
    }
}

/// Why a frame time cannot follow `previous` in a session, if it cannot:
/// times run from 0 to [`MAX_SESSION_TIME_S`] and never go back.
fn bad_time(t: f64, previous: Option<f64>) -> Option<String> {
    if !(0.0..=MAX_SESSION_TIME_S).contains(&t) {
        Some(format!(
            "time {t:?} is not a number of seconds in [0, {MAX_SESSION_TIME_S:e}]"
        ))
    } else {
        previous
            .filter(|&p| t < p)
            .map(|p| format!("time {t} s goes back from the last frame's {p} s"))
    }
}

impl Recorder {
    /// Creates (or truncates) `path` and writes the header: the time, then
    /// `raw` channels, `bends` and `commands` by name.
    ///
    /// # Errors
    ///
    /// [`Error::Session`] for a name that is empty or holds a comma, quote
    /// or line end; [`Error::Io`] when the file cannot be written.
    pub fn create(
        path: impl AsRef<Path>,
        raw: &[String],
        bends: &[String],
        commands: &[String],
    ) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut header = String::from("time_s");
        for (prefix, names) in PREFIXES.iter().zip([raw, bends, commands]) {
            check_names(names)?;
            for n in names {
                header.push(',');
                header.push_str(prefix);
                header.push_str(n);
            }
        }
        header.push('\n');
        let context = || format!("writing session file {}", path.display());
        let mut file = File::create(&path).map_err(Error::io(context()))?;
        file.write_all(header.as_bytes())
            .map_err(Error::io(context()))?;
        Ok(Self {
            file,
            widths: [raw.len(), bends.len(), commands.len()],
            row: String::with_capacity(header.len() * 2),
            path,
            frames: 0,
            last: None,
        })
    }

    /// Appends one frame.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when a slice does not match its header,
    /// [`Error::Session`] for a time before the last frame's or beyond
    /// [`MAX_SESSION_TIME_S`] (nothing is written then); [`Error::Io`]
    /// when the write fails.
    pub fn record(
        &mut self,
        time: Duration,
        raw: &[f64],
        bends: &[f64],
        commands: &[f64],
    ) -> Result<()> {
        for (what, width, values) in [
            ("raw values", self.widths[0], raw),
            ("bends", self.widths[1], bends),
            ("commands", self.widths[2], commands),
        ] {
            phalanx_math::check::same_len(what, width, values.len())?;
        }
        let t = time.as_secs_f64();
        if let Some(reason) = bad_time(t, self.last) {
            return Err(Error::Session {
                line: self.frames + 2,
                reason,
            });
        }
        self.row.clear();
        // Writing into a String cannot fail.
        let _ = write!(self.row, "{t}");
        for v in raw.iter().chain(bends).chain(commands) {
            let _ = write!(self.row, ",{v}");
        }
        self.row.push('\n');
        self.file
            .write_all(self.row.as_bytes())
            .map_err(Error::io(format!(
                "writing session file {}",
                self.path.display()
            )))?;
        self.frames += 1;
        self.last = Some(t);
        Ok(())
    }

    /// Frames written.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Flushes the file to the disk (a crash of the machine, not only of
    /// the program, then keeps it).
    ///
    /// # Errors
    ///
    /// [`Error::Io`].
    pub fn sync(&self) -> Result<()> {
        self.file.sync_data().map_err(Error::io(format!(
            "syncing session file {}",
            self.path.display()
        )))
    }
}

/// How fast a replay delivers its frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    /// At the recorded times, as the glove sent them.
    Recorded,
    /// As fast as they are asked for.
    Fast,
}

/// Longest sleep in one call of a paced replay.
const MAX_WAIT: Duration = Duration::from_millis(100);

/// A session file read back as a [`GloveSource`]: its `raw:` columns are
/// the channels and its times the frames' times, so the pipeline cannot
/// tell it from the glove.
pub struct Replay {
    reader: Box<dyn BufRead + Send>,
    /// What the session is called in errors: its path.
    name: String,
    channels: Vec<String>,
    bends: Vec<String>,
    commands: Vec<String>,
    /// The row read ahead and its values (time, raw, bends, commands).
    row: Vec<u8>,
    values: Vec<f64>,
    pending: bool,
    line: u64,
    pace: Pace,
    start: Option<(Instant, f64)>,
    previous: Option<Duration>,
    stats: Stats,
}

impl core::fmt::Debug for Replay {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Replay")
            .field("name", &self.name)
            .field("channels", &self.channels)
            .field("line", &self.line)
            .field("pace", &self.pace)
            .finish_non_exhaustive()
    }
}

/// The latest frame time a session may hold, seconds (about 31 years):
/// beyond it, times would overflow the clock.
pub const MAX_SESSION_TIME_S: f64 = 1e9;

/// Intervals between replayed frames longer than this count as gaps, as
/// [`crate::SerialSettings::new`] counts them live.
const REPLAY_GAP: Duration = Duration::from_millis(100);

impl Replay {
    /// Opens a session file.
    ///
    /// # Errors
    ///
    /// [`Error::Io`] when it cannot be read, [`Error::Session`] when its
    /// header is not a session header.
    pub fn open(path: impl AsRef<Path>, pace: Pace) -> Result<Self> {
        let path = path.as_ref();
        let file = File::open(path).map_err(Error::io(format!(
            "reading session file {}",
            path.display()
        )))?;
        Self::from_reader(BufReader::new(file), path.display().to_string(), pace)
    }

    /// Reads a session from any reader; `name` stands for it in errors.
    ///
    /// # Errors
    ///
    /// As [`Replay::open`].
    pub fn from_reader(
        reader: impl BufRead + Send + 'static,
        name: impl Into<String>,
        pace: Pace,
    ) -> Result<Self> {
        let mut replay = Self {
            reader: Box::new(reader),
            name: name.into(),
            channels: Vec::new(),
            bends: Vec::new(),
            commands: Vec::new(),
            row: Vec::new(),
            values: Vec::new(),
            pending: false,
            line: 0,
            pace,
            start: None,
            previous: None,
            stats: Stats::default(),
        };
        let header = match replay.read_row()? {
            Some(h) => String::from_utf8_lossy(&h).into_owned(),
            None => return Err(replay.bad("empty file, no header".into())),
        };
        let mut columns = header.trim_end().split(',');
        if columns.next() != Some("time_s") {
            return Err(replay.bad("the first column must be time_s".into()));
        }
        for c in columns {
            let (target, name) = if let Some(n) = c.strip_prefix(PREFIXES[0]) {
                (&mut replay.channels, n)
            } else if let Some(n) = c.strip_prefix(PREFIXES[1]) {
                (&mut replay.bends, n)
            } else if let Some(n) = c.strip_prefix(PREFIXES[2]) {
                (&mut replay.commands, n)
            } else {
                return Err(replay.bad(format!("column {c:?} is not raw:, bend: or cmd:")));
            };
            if let Some(reason) = bad_name(name) {
                return Err(replay.bad(reason));
            }
            target.push(name.to_string());
        }
        if replay.channels.is_empty() {
            return Err(replay.bad("no raw: columns".into()));
        }
        Ok(replay)
    }

    fn bad(&self, reason: String) -> Error {
        Error::Session {
            line: self.line.max(1),
            reason: format!("{}: {reason}", self.name),
        }
    }

    /// The next whole row, or `None` at the end (a last row without its
    /// line end, cut off by a crash, counts as the end).
    fn read_row(&mut self) -> Result<Option<Vec<u8>>> {
        let mut row = std::mem::take(&mut self.row);
        row.clear();
        let limit = MAX_ROW as u64 + 1;
        let n = (&mut self.reader)
            .take(limit)
            .read_until(b'\n', &mut row)
            .map_err(Error::io(format!("reading session file {}", self.name)))?;
        self.line += 1;
        if n > MAX_ROW {
            return Err(self.bad(format!("row longer than {MAX_ROW} bytes")));
        }
        if n == 0 || row.last() != Some(&b'\n') {
            return Ok(None);
        }
        Ok(Some(row))
    }

    /// The bend names recorded beside the raw channels.
    pub fn bend_names(&self) -> &[String] {
        &self.bends
    }

    /// The command names recorded.
    pub fn command_names(&self) -> &[String] {
        &self.commands
    }

    /// The bends and commands recorded with the last frame delivered.
    pub fn recorded(&self) -> (&[f64], &[f64]) {
        let raw_end = 1 + self.channels.len();
        let bends_end = raw_end + self.bends.len();
        if self.values.len() < bends_end + self.commands.len() {
            return (&[], &[]);
        }
        (&self.values[raw_end..bends_end], &self.values[bends_end..])
    }

    /// Reads and parses the next row into `values`; false at the end.
    fn advance(&mut self) -> Result<bool> {
        let Some(row) = self.read_row()? else {
            return Ok(false);
        };
        let text = std::str::from_utf8(&row).map_err(|_| self.bad("not UTF-8".into()))?;
        let width = 1 + self.channels.len() + self.bends.len() + self.commands.len();
        self.values.clear();
        for field in text.trim_end().split(',') {
            let v: f64 = field
                .trim()
                .parse()
                .map_err(|_| self.bad(format!("{field:?} is not a number")))?;
            if self.values.len() == width {
                return Err(self.bad(format!("more than {width} fields")));
            }
            self.values.push(v);
        }
        if self.values.len() != width {
            return Err(self.bad(format!(
                "{} fields where the header has {width}",
                self.values.len()
            )));
        }
        let previous = self.previous.map(|p| p.as_secs_f64());
        if let Some(reason) = bad_time(self.values[0], previous) {
            return Err(self.bad(reason));
        }
        self.row = row;
        Ok(true)
    }
}

impl GloveSource for Replay {
    fn channels(&self) -> &[String] {
        &self.channels
    }

    fn next_event(&mut self, frame: &mut Frame) -> Result<Event> {
        if !self.pending {
            if !self.advance()? {
                return Ok(Event::End);
            }
            self.pending = true;
        }
        let t = self.values[0];
        if self.pace == Pace::Recorded {
            let (origin, t0) = *self.start.get_or_insert((Instant::now(), t));
            let due = origin + Duration::from_secs_f64((t - t0).max(0.0));
            let now = Instant::now();
            if due > now + MAX_WAIT {
                std::thread::sleep(MAX_WAIT);
                return Ok(Event::Idle);
            }
            std::thread::sleep(due.saturating_duration_since(now));
        }
        self.pending = false;
        frame.time = Duration::from_secs_f64(t);
        frame.values.clear();
        frame
            .values
            .extend_from_slice(&self.values[1..1 + self.channels.len()]);
        self.stats.frame(self.previous, frame.time, REPLAY_GAP);
        self.previous = Some(frame.time);
        Ok(Event::Frame)
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}
