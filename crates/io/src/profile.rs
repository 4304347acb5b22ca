//! Hand profiles: which glove, in which line format, drives which hand
//! mapping, over which ports. TOML (JSON is read too), versioned; the
//! papers' set-ups ship built in (the files of `profiles/`).
//!
//! ```
//! use phalanx_io::Profile;
//! let inmoov = Profile::load("inmoov")?;
//! assert_eq!(inmoov.glove.channels.len(), 5);
//! assert_eq!(inmoov.mapping(None)?.outputs().len(), 5);
//! // Settings that no hardware uses are refused when the profile is read.
//! let text = phalanx_io::profile::BUILT_IN[0].1.replacen("baud = 115200", "baud = 0", 1);
//! assert!(Profile::parse(&text, false, ".".as_ref()).is_err());
//! # Ok::<(), phalanx_io::Error>(())
//! ```

use crate::bridge::ServoBridge;
use crate::error::{Error, Result};
use crate::format::GloveFormat;
use crate::joint_servos::{JointServo, JointServos};
use crate::pipeline::LivePipeline;
use crate::serial::{MAX_BAUD, MAX_RESET_WAIT, SerialSettings};
use phalanx_glove::{BendModel, HandMapping};
use phalanx_math::{Deg, Persist};
use phalanx_wire::{AnalogMax, Delimited};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The `format` key every profile carries.
pub const FORMAT: &str = "phalanx-profile";
/// The profile layout this build reads.
pub const VERSION: u32 = 1;

/// The built-in profiles, by name (the files of `profiles/`).
pub const BUILT_IN: [(&str, &str); 4] = [
    ("inmoov", include_str!("../profiles/inmoov.toml")),
    ("telesar", include_str!("../profiles/telesar.toml")),
    (
        "extra-fingers",
        include_str!("../profiles/extra-fingers.toml"),
    ),
    ("lucidgloves", include_str!("../profiles/lucidgloves.toml")),
];

/// The hand presets a profile names in `hand.preset`.
pub const PRESETS: [&str; 4] = ["inmoov", "inmoov-actual-bounds", "telesar", "extra-fingers"];

/// The longest profile file read, bytes.
pub const MAX_PROFILE_BYTES: u64 = 1 << 20;

/// The longest a servo board may take to acknowledge a frame, ms.
pub const MAX_ACK_TIMEOUT_MS: u64 = 10_000;

/// A profile as written, checked when it is read ([`Profile::parse`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    format: String,
    /// The layout version, under the key every phalanx file uses;
    /// `version`, the key of earlier profiles, is read too until the next
    /// release.
    #[serde(alias = "version")]
    format_version: u32,
    /// A one-line title.
    #[serde(default)]
    pub name: String,
    /// The glove.
    pub glove: GloveSection,
    /// The hand it drives.
    pub hand: HandSection,
    /// The servo board.
    #[serde(default)]
    pub bridge: BridgeSection,
    /// Calibration poses.
    #[serde(default)]
    pub calibration: CalibrationSection,
    /// A robot hand this glove drives by retargeting (`phalanx retarget
    /// --profile`): a dex-retargeting config and the folder of its URDFs.
    #[serde(default)]
    pub retarget: Option<RetargetSection>,
    /// The folder relative paths are read from.
    #[serde(skip)]
    base: PathBuf,
}

/// How a glove speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// OpenGloves alpha (`A<curl>B…`).
    Opengloves,
    /// OpenGloves legacy (`&`-separated).
    Legacy,
    /// Delimited text, one reading per channel.
    Delimited,
}

impl Encoding {
    /// The names [`Encoding::from_str`](core::str::FromStr) reads, as a
    /// profile writes them (`csv` is read as `delimited` too).
    pub const NAMES: [&str; 4] = ["opengloves", "legacy", "delimited", "csv"];
}

impl core::str::FromStr for Encoding {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "opengloves" => Ok(Self::Opengloves),
            "legacy" => Ok(Self::Legacy),
            "delimited" | "csv" => Ok(Self::Delimited),
            other => Err(Error::Setting {
                key: "encoding".into(),
                reason: format!("{other:?} is not one of {}", Self::NAMES.join(", ")),
            }),
        }
    }
}

/// The glove of a profile.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GloveSection {
    /// The line format.
    pub encoding: Encoding,
    /// Channel names in frame order (OpenGloves value names for the
    /// OpenGloves encodings).
    pub channels: Vec<String>,
    /// Largest analog count: 1023 (AVR) or 4095 (ESP32); OpenGloves only.
    pub analog_max: Option<u32>,
    /// `","`, `";"`, `" "` or `"tab"`; delimited only (default `","`).
    pub delimiter: Option<String>,
    /// Baud rate.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// The longest line accepted, bytes.
    #[serde(default = "default_max_line")]
    pub max_line: usize,
    /// The wait after opening the port for the board to restart, ms.
    #[serde(default = "default_reset_wait_ms")]
    pub reset_wait_ms: u64,
}

impl GloveSection {
    /// A glove section from its parts, the other settings at their
    /// defaults (a glove recorded without a profile).
    ///
    /// # Errors
    ///
    /// As [`GloveSection::format`], and [`Error::Setting`] for a baud
    /// rate outside 1 to [`MAX_BAUD`].
    pub fn new(
        encoding: Encoding,
        channels: Vec<String>,
        analog_max: Option<u32>,
        delimiter: Option<String>,
        baud: u32,
    ) -> Result<Self> {
        let glove = Self {
            encoding,
            channels,
            analog_max,
            delimiter,
            baud,
            max_line: default_max_line(),
            reset_wait_ms: default_reset_wait_ms(),
        };
        glove.check("glove")?;
        Ok(glove)
    }

    fn check(&self, section: &str) -> Result<()> {
        let key = |name: &str| format!("{section}.{name}");
        check_range(&key("baud"), u64::from(self.baud), (1, u64::from(MAX_BAUD)))?;
        check_range(
            &key("max_line"),
            self.max_line as u64,
            (16, crate::MAX_LINE_CAP as u64),
        )?;
        check_range(
            &key("reset_wait_ms"),
            self.reset_wait_ms,
            (0, max_reset_wait_ms()),
        )?;
        self.format()?;
        Ok(())
    }

    /// The glove's line format with its channels.
    ///
    /// # Errors
    ///
    /// [`Error::Setting`] for a missing or impossible analog maximum or
    /// delimiter; the errors of the [`GloveFormat`] constructors for
    /// channels the format does not have.
    pub fn format(&self) -> Result<GloveFormat> {
        let channels: Vec<&str> = self.channels.iter().map(String::as_str).collect();
        let max = || -> Result<AnalogMax> {
            let max = self.analog_max.ok_or_else(|| Error::Setting {
                key: "glove.analog_max".into(),
                reason: format!(
                    "required for the {:?} encoding (1023 on an AVR, 4095 on an ESP32)",
                    self.encoding
                ),
            })?;
            AnalogMax::new(max).map_err(|_| Error::Setting {
                key: "glove.analog_max".into(),
                reason: format!(
                    "{max}: the largest count must be at least 1 (1023 on an AVR, 4095 on an ESP32)"
                ),
            })
        };
        match self.encoding {
            Encoding::Opengloves => GloveFormat::opengloves(max()?, &channels),
            Encoding::Legacy => GloveFormat::legacy(max()?, &channels),
            Encoding::Delimited => {
                let bad = |s: &str, reason: String| Error::Setting {
                    key: "glove.delimiter".into(),
                    reason: format!("{s:?}: {reason}"),
                };
                let d = match self.delimiter.as_deref().unwrap_or(",") {
                    "tab" | "\t" => Delimited::TAB,
                    s if s.len() == 1 => {
                        Delimited::new(s.as_bytes()[0]).map_err(|e| bad(s, e.to_string()))?
                    }
                    s => return Err(bad(s, "one character, or \"tab\"".into())),
                };
                GloveFormat::delimited(d, &channels)
            }
        }
    }

    /// Serial settings of the glove on `port`, with the reset wait given
    /// (or the profile's).
    pub fn serial(&self, port: &str, reset_wait_ms: Option<u64>) -> SerialSettings {
        let mut s = SerialSettings::new(port, self.baud);
        s.max_line = self.max_line;
        s.reset_wait = Duration::from_millis(reset_wait_ms.unwrap_or(self.reset_wait_ms));
        s
    }
}

/// The hand of a profile: a preset or a saved mapping, with changes.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSection {
    /// A built-in mapping, one of [`PRESETS`].
    pub preset: Option<String>,
    /// A mapping saved as JSON (by `phalanx calibrate`), instead of a preset.
    pub mapping: Option<PathBuf>,
    /// The trained regressor of the `extra-fingers` preset (JSON).
    pub regressor: Option<PathBuf>,
    /// Added to every output of the `extra-fingers` network, degrees.
    #[serde(default)]
    pub offset_deg: f64,
    /// Reading when flat and when fully bent, by output name, for linear
    /// outputs: the glove's own units replace the preset's.
    #[serde(default)]
    pub linear_bounds: BTreeMap<String, [f64; 2]>,
}

/// The servo board of a profile.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeSection {
    /// Baud rate.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// How long a frame may wait for its acknowledgement, ms.
    #[serde(default = "default_ack_timeout_ms")]
    pub ack_timeout_ms: u64,
    /// The wait after opening the port for the board to restart, ms.
    #[serde(default = "default_reset_wait_ms")]
    pub reset_wait_ms: u64,
}

impl BridgeSection {
    /// Serial settings of the servo board on `port`, with the reset wait
    /// given (or the profile's): reads time out after 2 ms, so that
    /// waiting for acknowledgements never stalls a frame.
    pub fn serial(&self, port: &str, reset_wait_ms: Option<u64>) -> SerialSettings {
        let mut s = SerialSettings::new(port, self.baud);
        s.read_timeout = Duration::from_millis(2);
        s.reset_wait = Duration::from_millis(reset_wait_ms.unwrap_or(self.reset_wait_ms));
        s
    }

    /// Opens the servo board on `port` for `pipeline`'s servos (their
    /// limits and safe pulses), waits out its reset, and answers within
    /// the profile's acknowledgement timeout.
    ///
    /// # Errors
    ///
    /// [`Error::Setting`] when the mapping drives no servos;
    /// [`Error::Serial`] when the port does not open.
    pub fn open(
        &self,
        pipeline: &LivePipeline,
        port: &str,
        reset_wait_ms: Option<u64>,
    ) -> Result<ServoBridge<Box<dyn serialport::SerialPort>>> {
        if pipeline.pulse_limits_us().is_empty() {
            return Err(Error::Setting {
                key: "hand".into(),
                reason: "the hand mapping has no servo outputs to drive".into(),
            });
        }
        self.open_channels(
            pipeline.pulse_limits_us(),
            pipeline.safe_pulses_us(),
            port,
            reset_wait_ms,
        )
    }

    /// Opens the servo board on `port` for a URDF hand's `servos`, as
    /// [`BridgeSection::open`] does for a mapping's.
    ///
    /// # Errors
    ///
    /// [`Error::Serial`] when the port does not open.
    pub fn open_joint_servos(
        &self,
        servos: &JointServos,
        port: &str,
        reset_wait_ms: Option<u64>,
    ) -> Result<ServoBridge<Box<dyn serialport::SerialPort>>> {
        self.open_channels(servos.limits_us(), servos.safe_us(), port, reset_wait_ms)
    }

    fn open_channels(
        &self,
        limits_us: &[(u16, u16)],
        safe_us: &[u16],
        port: &str,
        reset_wait_ms: Option<u64>,
    ) -> Result<ServoBridge<Box<dyn serialport::SerialPort>>> {
        let p = self.serial(port, reset_wait_ms).open_settled()?;
        ServoBridge::new(
            p,
            limits_us.to_vec(),
            safe_us.to_vec(),
            Duration::from_millis(self.ack_timeout_ms),
        )
    }
}

impl Default for BridgeSection {
    fn default() -> Self {
        Self {
            baud: default_baud(),
            ack_timeout_ms: default_ack_timeout_ms(),
            reset_wait_ms: default_reset_wait_ms(),
        }
    }
}

impl BridgeSection {
    fn check(&self) -> Result<()> {
        check_range(
            "bridge.baud",
            u64::from(self.baud),
            (1, u64::from(MAX_BAUD)),
        )?;
        check_range(
            "bridge.reset_wait_ms",
            self.reset_wait_ms,
            (0, max_reset_wait_ms()),
        )?;
        check_range(
            "bridge.ack_timeout_ms",
            self.ack_timeout_ms,
            (1, MAX_ACK_TIMEOUT_MS),
        )
    }
}

/// The robot hand a profile's glove drives through `phalanx retarget`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RetargetSection {
    /// A dex-retargeting YAML config, relative to the profile's folder.
    pub config: PathBuf,
    /// The folder the config's `urdf_path` is relative to, itself
    /// relative to the profile's folder.
    pub urdf_dir: PathBuf,
    /// The servo board's channels, in order (`[[retarget.servos]]`): which
    /// joint each servo moves, and how.
    #[serde(default)]
    pub servos: Vec<JointServo>,
}

/// Calibration poses of a profile.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSection {
    /// Joint angles of the OK sign, degrees, by output name: the second
    /// pose of the arcsin fit (section 3.3 of the TELESAR V paper).
    #[serde(default)]
    pub ok_sign_deg: BTreeMap<String, f64>,
}

fn default_baud() -> u32 {
    115_200
}
fn default_max_line() -> usize {
    512
}
fn default_reset_wait_ms() -> u64 {
    2000
}
fn default_ack_timeout_ms() -> u64 {
    100
}

/// [`MAX_RESET_WAIT`] in ms.
pub fn max_reset_wait_ms() -> u64 {
    MAX_RESET_WAIT.as_millis() as u64
}

fn check_range(key: &str, v: u64, (lo, hi): (u64, u64)) -> Result<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::Setting {
            key: key.into(),
            reason: format!("{v}: must lie in {lo}..={hi}"),
        })
    }
}

impl Profile {
    /// A built-in profile by name, or a file by path (`.json` is read as
    /// JSON, anything else as TOML).
    ///
    /// ```
    /// use phalanx_io::Profile;
    /// let telesar = Profile::load("telesar")?;
    /// assert_eq!(telesar.glove.channels.len(), 14); // the 5DT-14's sensors
    /// let e = Profile::load("no-such-profile").unwrap_err().to_string();
    /// assert!(e.contains("inmoov"), "{e}"); // names the built-in profiles
    /// # Ok::<(), phalanx_io::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::Profile`] naming the profile around the reason: a file
    /// that cannot be read or is larger than [`MAX_PROFILE_BYTES`], or
    /// the errors of [`Profile::parse`].
    pub fn load(name_or_path: &str) -> Result<Self> {
        let within = |error| Error::Profile {
            profile: name_or_path.to_string(),
            error: Box::new(error),
        };
        if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::parse(text, false, Path::new(".")).map_err(within);
        }
        let path = Path::new(name_or_path);
        let file = std::fs::File::open(path).map_err(|e| {
            let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
            within(Error::Io {
                context: format!("not a file, nor a built-in profile ({})", names.join(", ")),
                error: e,
            })
        })?;
        let mut text = String::new();
        let read = std::io::Read::read_to_string(
            &mut std::io::Read::take(file, MAX_PROFILE_BYTES + 1),
            &mut text,
        );
        read.map_err(|e| {
            within(Error::Io {
                context: "reading it".into(),
                error: e,
            })
        })?;
        if text.len() as u64 > MAX_PROFILE_BYTES {
            return Err(within(Error::TooLarge {
                what: "profile bytes",
                requested: text.len() as u128,
                cap: MAX_PROFILE_BYTES as usize,
            }));
        }
        let json = path.extension().is_some_and(|e| e == "json");
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::parse(&text, json, &base).map_err(within)
    }

    /// A profile from its text (JSON when `json`, TOML otherwise), with
    /// relative paths read from `base`; every setting checked.
    ///
    /// # Errors
    ///
    /// [`Error::Parse`] for text that does not parse or holds unknown
    /// keys; [`Error::Setting`] for another format or version, or a
    /// setting outside its range (baud rates, line length, waits and
    /// timeouts, the glove's format).
    pub fn parse(text: &str, json: bool, base: &Path) -> Result<Self> {
        let parsed: core::result::Result<Profile, String> = if json {
            serde_json::from_str(text).map_err(|e| e.to_string())
        } else {
            toml::from_str(text).map_err(|e| e.to_string())
        };
        let mut profile = parsed.map_err(Error::Parse)?;
        if profile.format != FORMAT {
            return Err(Error::Setting {
                key: "format".into(),
                reason: format!("{:?}, expected {FORMAT:?}", profile.format),
            });
        }
        if profile.format_version != VERSION {
            return Err(Error::Setting {
                key: "format_version".into(),
                reason: format!(
                    "{} is not read by this build (it reads version {VERSION})",
                    profile.format_version
                ),
            });
        }
        profile.base = base.to_path_buf();
        profile.glove.check("glove")?;
        profile.bridge.check()?;
        if let Some(r) = &profile.retarget
            && !r.servos.is_empty()
        {
            crate::joint_servos::check(&r.servos)?;
        }
        Ok(profile)
    }

    fn resolve(&self, path: &Path) -> PathBuf {
        if path.is_absolute() {
            path.to_path_buf()
        } else {
            self.base.join(path)
        }
    }

    /// The retarget config and URDF folder the profile names, resolved
    /// against its folder; `None` when it names none.
    pub fn retarget_paths(&self) -> Option<(PathBuf, PathBuf)> {
        self.retarget
            .as_ref()
            .map(|r| (self.resolve(&r.config), self.resolve(&r.urdf_dir)))
    }

    /// The hand mapping: `mapping` (a saved mapping) if given, else the
    /// profile's preset or mapping file, with its linear bounds.
    ///
    /// # Errors
    ///
    /// [`Error::Setting`] for a hand with both or neither of a preset and
    /// a mapping file, an unknown preset, an `extra-fingers` hand without
    /// a regressor, or linear bounds of an output that has none; the
    /// loaders' errors for files that cannot be read.
    pub fn mapping(&self, mapping: Option<&Path>) -> Result<HandMapping> {
        let h = &self.hand;
        if let Some(path) = mapping {
            return load_mapping(path);
        }
        let hand = |reason: &str| Error::Setting {
            key: "hand".into(),
            reason: reason.into(),
        };
        let mut mapping = match (&h.preset, &h.mapping) {
            (Some(_), Some(_)) => return Err(hand("give a preset or a mapping file, not both")),
            (None, None) => return Err(hand("give a preset or a mapping file")),
            (None, Some(path)) => load_mapping(&self.resolve(path))?,
            (Some(p), None) => self.preset(p)?,
        };
        for (name, &[flat, bent]) in &h.linear_bounds {
            set_linear_bounds(&mut mapping, name, flat, bent).map_err(|e| Error::Setting {
                key: format!("hand.linear_bounds.{name:?}"),
                reason: e.to_string(),
            })?;
        }
        Ok(mapping)
    }

    fn preset(&self, name: &str) -> Result<HandMapping> {
        use phalanx_glove::presets;
        Ok(match name {
            "inmoov" => presets::inmoov::mapping(),
            "inmoov-actual-bounds" => presets::inmoov::mapping_actual_bounds(),
            "telesar" => presets::telesar::mapping(),
            "extra-fingers" => {
                let path = self.hand.regressor.as_ref().ok_or_else(|| Error::Setting {
                    key: "hand.regressor".into(),
                    reason: "the extra-fingers hand needs a trained network: \
                             a file written by `phalanx train`"
                        .into(),
                })?;
                let regressor = read_saved("regressor", &self.resolve(path))?;
                presets::extra_fingers::mapping(regressor, Deg(self.hand.offset_deg))?
            }
            other => {
                return Err(Error::Setting {
                    key: "hand.preset".into(),
                    reason: format!("{other:?}: known presets are {}", PRESETS.join(", ")),
                });
            }
        })
    }
}

/// A mapping saved by `phalanx calibrate` (versioned JSON).
///
/// # Errors
///
/// [`Error::Io`] naming the file when it cannot be read,
/// [`Error::Parse`] naming it when it is not a valid mapping.
pub fn load_mapping(path: &Path) -> Result<HandMapping> {
    read_saved("mapping", path)
}

/// A value saved by [`Persist::save`], `what` naming it in errors with
/// its path, once.
fn read_saved<T: Persist>(what: &str, path: &Path) -> Result<T>
where
    T::Error: core::fmt::Display,
{
    let name = || format!("{what} {}", path.display());
    let file = std::fs::File::open(path).map_err(Error::io(format!("reading {}", name())))?;
    T::from_reader(std::io::BufReader::new(file))
        .map_err(|e| Error::Parse(format!("{}: {e}", name())))
}

/// The index of the output called `name`.
///
/// # Errors
///
/// [`Error::Setting`] listing the outputs there are.
pub fn output_index(mapping: &HandMapping, name: &str) -> Result<usize> {
    mapping
        .outputs()
        .iter()
        .position(|o| o.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = mapping.outputs().iter().map(|o| o.name()).collect();
            Error::Setting {
                key: "output".into(),
                reason: format!("no output {name:?}; the outputs are {}", names.join(", ")),
            }
        })
}

/// Sets the flat and bent readings of a linear output.
///
/// # Errors
///
/// As [`output_index`]; [`Error::Setting`] for an output without a linear
/// model; [`Error::Glove`] for bounds the model refuses.
pub fn set_linear_bounds(
    mapping: &mut HandMapping,
    name: &str,
    flat: f64,
    bent: f64,
) -> Result<()> {
    let k = output_index(mapping, name)?;
    match mapping.model_mut(k) {
        Some(BendModel::Linear(model)) => Ok(model.set_bounds(flat, bent)?),
        _ => Err(Error::Setting {
            key: "output".into(),
            reason: format!("{name:?} has no linear bend model"),
        }),
    }
}
