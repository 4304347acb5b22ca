//! A glove on a serial port: line framing, the reset that opening an
//! Arduino's port causes, reconnection after an unplug, and a monotonic
//! timestamp on every frame.

use crate::error::{Error, Result};
use crate::format::GloveFormat;
use crate::framing::{Framed, LineFramer};
use crate::source::{Event, Frame, GloveSource, Malformed, Session, Stats};
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// Fastest baud rate accepted (the fastest USB serial adapters).
pub const MAX_BAUD: u32 = 4_000_000;

/// Longest wait for a board to restart after its port opens.
pub const MAX_RESET_WAIT: Duration = Duration::from_secs(60);

/// How to open and read a glove's port; [`SerialSettings::check`] says
/// what each setting may be.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialSettings {
    /// The port: `/dev/ttyACM0`, `/dev/ttyUSB0`, `COM3`, or a symlink
    /// such as `/dev/serial/by-id/…`, which keeps its name across
    /// unplugs.
    pub path: String,
    /// Baud rate (115 200 for the gloves of the extra-fingers paper and LucidGloves).
    pub baud: u32,
    /// The longest line accepted, bytes.
    pub max_line: usize,
    /// Time to wait after opening before reading: an Arduino restarts
    /// when its port opens (DTR) and its boot loader runs about 1.5 s.
    pub reset_wait: Duration,
    /// Longest wait for bytes in one call.
    pub read_timeout: Duration,
    /// Interval between attempts to reopen a port that went away.
    pub reconnect_every: Duration,
    /// An interval between frames longer than this counts as a gap.
    pub gap: Duration,
}

impl SerialSettings {
    /// Settings for `path` at `baud`: lines up to 512 bytes, 2 s reset
    /// wait, 50 ms read timeout, reopen every 500 ms, gaps over 100 ms.
    pub fn new(path: impl Into<String>, baud: u32) -> Self {
        Self {
            path: path.into(),
            baud,
            max_line: 512,
            reset_wait: Duration::from_secs(2),
            read_timeout: Duration::from_millis(50),
            reconnect_every: Duration::from_millis(500),
            gap: Duration::from_millis(100),
        }
    }

    /// Whether every setting lies inside what hardware uses, so that none
    /// stalls a session or sizes a buffer past reason:
    ///
    /// | setting | range |
    /// | --- | --- |
    /// | `baud` | 1 to [`MAX_BAUD`] |
    /// | `max_line` | 16 to [`crate::MAX_LINE_CAP`] bytes |
    /// | `reset_wait` | up to [`MAX_RESET_WAIT`] |
    /// | `read_timeout` | 1 ms to 10 s |
    /// | `reconnect_every` | 10 ms to 60 s |
    /// | `gap` | 1 ms to 1 h |
    ///
    /// [`SerialSettings::open`] and [`SerialGlove::open`] check them.
    ///
    /// ```
    /// use phalanx_io::SerialSettings;
    /// assert!(SerialSettings::new("/dev/ttyACM0", 115_200).check().is_ok());
    /// assert!(SerialSettings::new("/dev/ttyACM0", 0).check().is_err());
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] naming the first setting outside its
    /// range.
    pub fn check(&self) -> Result<()> {
        let ms = |d: Duration| d.as_secs_f64() * 1e3;
        let checks = [
            (
                "baud",
                f64::from(self.baud),
                (1.0, f64::from(MAX_BAUD)),
                "must lie in 1..=4000000",
            ),
            (
                "max_line",
                self.max_line as f64,
                (16.0, crate::MAX_LINE_CAP as f64),
                "must lie in 16..=65536 bytes",
            ),
            (
                "reset_wait",
                ms(self.reset_wait),
                (0.0, ms(MAX_RESET_WAIT)),
                "must be at most 60 s (ms)",
            ),
            (
                "read_timeout",
                ms(self.read_timeout),
                (1.0, 10_000.0),
                "must lie in 1 ms..=10 s (ms)",
            ),
            (
                "reconnect_every",
                ms(self.reconnect_every),
                (10.0, 60_000.0),
                "must lie in 10 ms..=60 s (ms)",
            ),
            (
                "gap",
                ms(self.gap),
                (1.0, 3_600_000.0),
                "must lie in 1 ms..=1 h (ms)",
            ),
        ];
        for (name, value, range, reason) in checks {
            phalanx_math::check::in_range(name, value, range, reason)?;
        }
        Ok(())
    }

    /// Opens the port with these settings.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for settings [`SerialSettings::check`]
    /// refuses, [`Error::Serial`] naming the port.
    pub fn open(&self) -> Result<Box<dyn serialport::SerialPort>> {
        self.check()?;
        serialport::new(&self.path, self.baud)
            .timeout(self.read_timeout)
            .dtr_on_open(true)
            .open()
            .map_err(|error| Error::Serial {
                port: self.path.clone(),
                error,
            })
    }

    /// Opens the port, waits out `reset_wait` (an Arduino restarts when
    /// its port opens) and drops what the device sent meanwhile: boot
    /// messages and half lines. Gloves and servo boards open this way.
    ///
    /// # Errors
    ///
    /// As [`SerialSettings::open`].
    pub fn open_settled(&self) -> Result<Box<dyn serialport::SerialPort>> {
        let port = self.open()?;
        std::thread::sleep(self.reset_wait);
        let _ = port.clear(serialport::ClearBuffer::Input);
        Ok(port)
    }
}

/// The serial ports the system knows, with what it says of each.
///
/// # Errors
///
/// [`Error::Serial`] when the system cannot be asked.
pub fn ports() -> Result<Vec<serialport::SerialPortInfo>> {
    serialport::available_ports().map_err(|error| Error::Serial {
        port: "(enumeration)".into(),
        error,
    })
}

/// Reads to decode per call before returning, so that a stream of bytes
/// without line ends still yields control.
const READS_PER_CALL: usize = 64;

/// A glove streaming lines on a serial port.
#[derive(Debug)]
pub struct SerialGlove {
    settings: SerialSettings,
    format: GloveFormat,
    port: Option<Box<dyn serialport::SerialPort>>,
    framer: LineFramer,
    buf: Box<[u8; 1024]>,
    /// Unread bytes of `buf`.
    pending: (usize, usize),
    session: Session,
    next_attempt: Instant,
}

impl SerialGlove {
    /// Opens the glove's port, waits out its reset, and drops what it
    /// sent while booting.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for settings [`SerialSettings::check`]
    /// refuses, [`Error::Serial`] when the port cannot be opened (a
    /// session only starts on a port that exists).
    pub fn open(settings: SerialSettings, format: GloveFormat) -> Result<Self> {
        settings.check()?;
        let framer = LineFramer::new(settings.max_line)?;
        let port = settings.open_settled()?;
        let mut glove = Self {
            port: None,
            framer,
            buf: Box::new([0; 1024]),
            pending: (0, 0),
            session: Session::new(settings.gap),
            next_attempt: Instant::now(),
            settings,
            format,
        };
        glove.attach(port);
        Ok(glove)
    }

    /// The settings.
    pub fn settings(&self) -> &SerialSettings {
        &self.settings
    }

    /// Whether the port is open now.
    pub fn is_connected(&self) -> bool {
        self.port.is_some()
    }

    /// Takes a port opened by [`SerialSettings::open_settled`].
    fn attach(&mut self, port: Box<dyn serialport::SerialPort>) {
        self.framer.reset();
        self.pending = (0, 0);
        self.port = Some(port);
    }

    /// The next line in the bytes already read, if one is complete.
    fn next_pending(&mut self, frame: &mut Frame) -> Option<Event> {
        let (start, end) = self.pending;
        let mut input = &self.buf[start..end];
        let framed = self.framer.push(&mut input);
        self.pending = (end - input.len(), end);
        Some(match framed? {
            Framed::TooLong { bytes } => self.session.malformed(Malformed::TooLong { bytes }),
            Framed::Line(line) => self.session.decode(&self.format, line, frame),
        })
    }

    fn reconnect(&mut self) -> Event {
        let now = Instant::now();
        if now < self.next_attempt {
            std::thread::sleep((self.next_attempt - now).min(self.settings.read_timeout));
            return Event::Idle;
        }
        self.next_attempt = now + self.settings.reconnect_every;
        match self.settings.open_settled() {
            Ok(port) => {
                self.attach(port);
                self.session.stats.reconnects += 1;
                Event::Reconnected
            }
            Err(_) => Event::Idle,
        }
    }

    fn disconnect(&mut self) -> Event {
        self.port = None;
        self.session.stats.disconnects += 1;
        self.next_attempt = Instant::now() + self.settings.reconnect_every;
        Event::Disconnected
    }
}

impl GloveSource for SerialGlove {
    fn channels(&self) -> &[String] {
        self.format.channels()
    }

    fn next_event(&mut self, frame: &mut Frame) -> Result<Event> {
        for _ in 0..READS_PER_CALL {
            if let Some(event) = self.next_pending(frame) {
                return Ok(event);
            }
            let Some(port) = self.port.as_mut() else {
                return Ok(self.reconnect());
            };
            match port.read(&mut self.buf[..]) {
                // A tty whose other end closed reads as end of file.
                Ok(0) => return Ok(self.disconnect()),
                Ok(n) => {
                    self.pending = (0, n);
                    self.session.stats.bytes += n as u64;
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    return Ok(Event::Idle);
                }
                Err(_) => return Ok(self.disconnect()),
            }
        }
        Ok(Event::Idle)
    }

    fn stats(&self) -> Stats {
        self.session.stats
    }

    fn send(&mut self, line: &[u8]) -> Result<()> {
        match self.port.as_mut() {
            Some(port) => port
                .write_all(line)
                .map_err(Error::io(format!("writing to {}", self.settings.path))),
            None => Ok(()),
        }
    }
}
