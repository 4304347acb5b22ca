//! The subcommands, and what several of them share: where frames come
//! from and when a run ends.

pub(crate) mod calibrate;
pub(crate) mod haptics;
pub(crate) mod kb;
pub(crate) mod kinematics;
pub(crate) mod map;
pub(crate) mod ports;
pub(crate) mod record;
pub(crate) mod retarget;
#[cfg(feature = "console")]
pub(crate) mod serve;
#[cfg(feature = "teleop")]
pub(crate) mod teleop;
pub(crate) mod train;

use anyhow::{Context, Result, bail};
use phalanx::io::profile::{Encoding, GloveSection};
use phalanx::io::{GloveSource, Pace, Replay, SerialGlove};
use std::time::{Duration, Instant};

/// Where glove frames come from: a port or a recorded session.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct SourceArgs {
    /// The glove's serial port (`/dev/ttyACM0`, `COM3`, a
    /// `/dev/serial/by-id/…` link, or a pseudo-terminal of
    /// `phalanx simulate-glove`).
    #[arg(long, conflicts_with = "replay")]
    pub(crate) port: Option<String>,
    /// A session file of `phalanx record` to play instead of a port.
    #[arg(long)]
    pub(crate) replay: Option<std::path::PathBuf>,
    /// Replay as fast as possible rather than at the recorded pace.
    #[arg(long, requires = "replay")]
    pub(crate) fast: bool,
    /// Wait after opening the port, ms (the profile's `reset_wait_ms` by
    /// default: an Arduino restarts when its port opens).
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=phalanx::io::MAX_RESET_WAIT.as_millis() as u64))]
    pub(crate) reset_wait_ms: Option<u64>,
}

impl SourceArgs {
    /// Opens the source for `glove`.
    pub(crate) fn open(&self, glove: &GloveSection) -> Result<Box<dyn GloveSource + Send>> {
        let format = glove.format()?;
        match (&self.port, &self.replay) {
            (Some(port), None) => {
                let settings = glove.serial(port, self.reset_wait_ms);
                let glove = SerialGlove::open(settings, format)
                    .with_context(|| format!("opening the glove on {port}"))?;
                Ok(Box::new(glove))
            }
            (None, Some(path)) => {
                let pace = if self.fast {
                    Pace::Fast
                } else {
                    Pace::Recorded
                };
                // The error names the file already.
                let replay = Replay::open(path, pace)?;
                if replay.channels() != format.channels() {
                    bail!(
                        "session {} has the channels [{}], the profile's glove [{}]",
                        path.display(),
                        replay.channels().join(", "),
                        format.channels().join(", ")
                    );
                }
                Ok(Box::new(replay))
            }
            _ => bail!("give the glove's --port, or --replay a session file"),
        }
    }
}

/// The glove's line format given on the command line, instead of a
/// profile's (or, for a command that needs the profile's hand, over it).
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct GloveArgs {
    /// The glove's encoding: opengloves, legacy or delimited (csv).
    #[arg(long, value_parser = encoding)]
    pub(crate) format: Option<Encoding>,
    /// Channel names, comma-separated (by default the profile's, or
    /// thumb..little for OpenGloves; delimited text without a profile:
    /// required).
    #[arg(long, value_delimiter = ',', requires = "format")]
    channels: Vec<String>,
    /// The glove's analog maximum (OpenGloves): 1023 on an AVR, 4095 on an ESP32.
    #[arg(long, requires = "format")]
    analog_max: Option<u32>,
    /// The delimiter of delimited text: one character or "tab".
    #[arg(long, requires = "format")]
    delimiter: Option<String>,
    /// Baud rate (by default the profile's, or 115 200).
    #[arg(long, requires = "format",
          value_parser = clap::value_parser!(u32).range(1..=i64::from(phalanx::io::MAX_BAUD)))]
    baud: Option<u32>,
}

impl GloveArgs {
    /// The glove these flags describe, over `profile`'s when given;
    /// `profile`'s own without `--format`.
    pub(crate) fn section(&self, profile: Option<&GloveSection>) -> Result<GloveSection> {
        let Some(encoding) = self.format else {
            return profile
                .cloned()
                .ok_or_else(|| anyhow::anyhow!("give a --profile or a --format"));
        };
        let mut channels = self.channels.clone();
        if channels.is_empty() {
            channels = match (profile, encoding) {
                (Some(p), _) => p.channels.clone(),
                (None, Encoding::Delimited) => {
                    bail!("--format delimited needs --channels, one name per value of a line")
                }
                (None, _) => ["thumb", "index", "middle", "ring", "little"]
                    .map(String::from)
                    .into(),
            };
        }
        let baud = self.baud.or(profile.map(|p| p.baud)).unwrap_or(115_200);
        Ok(GloveSection::new(
            encoding,
            channels,
            self.analog_max,
            self.delimiter.clone(),
            baud,
        )?)
    }
}

/// `--format`, read as a profile reads `glove.encoding`.
fn encoding(s: &str) -> Result<Encoding, String> {
    s.parse().map_err(|e: phalanx::io::Error| e.to_string())
}

/// When a streaming run ends (besides the end of a replay and Ctrl-C).
#[derive(Debug, Clone, Copy, clap::Args)]
pub(crate) struct RunLimit {
    /// Stop after this many frames.
    #[arg(long)]
    pub(crate) frames: Option<u64>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub(crate) seconds: Option<f64>,
}

impl RunLimit {
    /// The deadline from now, checked.
    pub(crate) fn deadline(&self) -> Result<Option<Instant>> {
        match self.seconds {
            None => Ok(None),
            Some(s) if s.is_finite() && s > 0.0 && s < 1e9 => {
                Ok(Some(Instant::now() + Duration::from_secs_f64(s)))
            }
            Some(s) => bail!("--seconds {s}: a positive number of seconds below 1e9"),
        }
    }

    /// Whether a run that made `frames` frames, with `deadline`, is over.
    pub(crate) fn reached(&self, frames: u64, deadline: Option<Instant>) -> bool {
        self.frames.is_some_and(|n| frames >= n)
            || deadline.is_some_and(|d| Instant::now() >= d)
            || crate::stop::requested()
    }
}

/// A JSON string literal.
pub(crate) fn json_str(s: &str) -> String {
    serde_json::Value::from(s).to_string()
}

/// A JSON number, or `null` for NaN and infinities (JSON has none).
pub(crate) fn json_num(v: f64) -> String {
    if v.is_finite() {
        serde_json::Value::from(v).to_string()
    } else {
        "null".into()
    }
}

/// Numbers separated by commas (`0.2,0.6,0.9`), each finite.
pub(crate) fn parse_list(what: &str, text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|s| {
            let v: f64 = s
                .trim()
                .parse()
                .with_context(|| format!("{what}: {s:?} is not a number"))?;
            if !v.is_finite() {
                bail!("{what}: {s:?} is not finite");
            }
            Ok(v)
        })
        .collect()
}
