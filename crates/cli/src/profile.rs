//! Hand profiles: which glove, in which line format, drives which hand
//! mapping, over which ports. TOML (JSON is read too), versioned; the
//! papers' set-ups ship built in and under `profiles/`.

use anyhow::{Context, Result, anyhow, bail};
use phalanx::glove::{BendModel, HandMapping};
use phalanx::io::wire::{AnalogMax, Delimited};
use phalanx::io::{GloveFormat, SerialSettings};
use phalanx::learn::Regressor;
use phalanx::math::{Deg, Persist};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The `format` key every profile carries.
pub(crate) const FORMAT: &str = "phalanx-profile";
/// The profile layout this build reads.
pub(crate) const VERSION: u32 = 1;

/// The profiles built into the binary, by name (the files of `profiles/`).
pub(crate) const BUILT_IN: [(&str, &str); 4] = [
    ("inmoov", include_str!("../../../profiles/inmoov.toml")),
    ("telesar", include_str!("../../../profiles/telesar.toml")),
    (
        "extra-fingers",
        include_str!("../../../profiles/extra-fingers.toml"),
    ),
    (
        "lucidgloves",
        include_str!("../../../profiles/lucidgloves.toml"),
    ),
];

/// A profile as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Profile {
    format: String,
    version: u32,
    /// A one-line title.
    #[serde(default)]
    pub(crate) name: String,
    pub(crate) glove: GloveSection,
    pub(crate) hand: HandSection,
    #[serde(default)]
    pub(crate) bridge: BridgeSection,
    #[serde(default)]
    pub(crate) calibration: CalibrationSection,
    /// The folder relative paths are read from.
    #[serde(skip)]
    base: PathBuf,
}

/// How the glove speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Encoding {
    /// OpenGloves alpha (`A<curl>B…`).
    Opengloves,
    /// OpenGloves legacy (`&`-separated).
    Legacy,
    /// Delimited text, one reading per channel (`csv` on the command line too).
    #[value(alias = "csv")]
    Delimited,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GloveSection {
    pub(crate) encoding: Encoding,
    /// Channel names in frame order (OpenGloves value names for the
    /// OpenGloves encodings).
    pub(crate) channels: Vec<String>,
    /// Largest analog count: 1023 (AVR) or 4095 (ESP32); OpenGloves only.
    pub(crate) analog_max: Option<u32>,
    /// `","`, `";"`, `" "` or `"tab"`; delimited only (default `","`).
    pub(crate) delimiter: Option<String>,
    #[serde(default = "default_baud")]
    pub(crate) baud: u32,
    #[serde(default = "default_max_line")]
    pub(crate) max_line: usize,
    #[serde(default = "default_reset_wait_ms")]
    pub(crate) reset_wait_ms: u64,
}

impl GloveSection {
    /// A glove section from its parts, the other settings at their
    /// defaults (for `phalanx record` without a profile).
    pub(crate) fn new(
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
        check_range("--baud", u64::from(baud), (1, 4_000_000))?;
        glove.format()?;
        Ok(glove)
    }

    /// The glove's line format with its channels.
    pub(crate) fn format(&self) -> Result<GloveFormat> {
        let channels: Vec<&str> = self.channels.iter().map(String::as_str).collect();
        let max = || -> Result<AnalogMax> {
            let max = self
                .analog_max
                .ok_or_else(|| anyhow!("glove.analog_max is required for the {:?} encoding (1023 on an AVR, 4095 on an ESP32)", self.encoding))?;
            AnalogMax::new(max).map_err(|e| anyhow!("glove.analog_max = {max}: {e}"))
        };
        let format = match self.encoding {
            Encoding::Opengloves => GloveFormat::opengloves(max()?, &channels)?,
            Encoding::Legacy => GloveFormat::legacy(max()?, &channels)?,
            Encoding::Delimited => {
                let d = match self.delimiter.as_deref().unwrap_or(",") {
                    "tab" | "\t" => Delimited::TAB,
                    s if s.len() == 1 => Delimited::new(s.as_bytes()[0])
                        .map_err(|e| anyhow!("glove.delimiter = {s:?}: {e}"))?,
                    s => bail!("glove.delimiter = {s:?}: one character, or \"tab\""),
                };
                GloveFormat::delimited(d, &channels)?
            }
        };
        Ok(format)
    }

    /// Serial settings of the glove on `port`, with the reset wait given
    /// (or the profile's).
    pub(crate) fn serial(&self, port: &str, reset_wait_ms: Option<u64>) -> SerialSettings {
        let mut s = SerialSettings::new(port, self.baud);
        s.max_line = self.max_line;
        s.reset_wait = Duration::from_millis(reset_wait_ms.unwrap_or(self.reset_wait_ms));
        s
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct HandSection {
    /// A built-in mapping: `inmoov`, `inmoov-actual-bounds`, `telesar`,
    /// `extra-fingers`.
    pub(crate) preset: Option<String>,
    /// A mapping saved as JSON (by `phalanx calibrate`), instead of a preset.
    pub(crate) mapping: Option<PathBuf>,
    /// The trained regressor of the `extra-fingers` preset (JSON).
    pub(crate) regressor: Option<PathBuf>,
    /// Added to every output of the `extra-fingers` network, degrees.
    #[serde(default)]
    pub(crate) offset_deg: f64,
    /// Reading when flat and when fully bent, by output name, for linear
    /// outputs: the glove's own units replace the preset's.
    #[serde(default)]
    pub(crate) linear_bounds: BTreeMap<String, [f64; 2]>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BridgeSection {
    #[serde(default = "default_baud")]
    pub(crate) baud: u32,
    #[serde(default = "default_ack_timeout_ms")]
    pub(crate) ack_timeout_ms: u64,
    #[serde(default = "default_reset_wait_ms")]
    pub(crate) reset_wait_ms: u64,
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

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CalibrationSection {
    /// Joint angles of the OK sign, degrees, by output name: the second
    /// pose of the arcsin fit (section 3.3 of 001_7bacaab08d08830a.txt).
    #[serde(default)]
    pub(crate) ok_sign_deg: BTreeMap<String, f64>,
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

fn check_range(name: &str, v: u64, (lo, hi): (u64, u64)) -> Result<()> {
    if !(lo..=hi).contains(&v) {
        bail!("{name} = {v}: must lie in {lo}..={hi}");
    }
    Ok(())
}

/// The longest wait for a board to restart, ms.
pub(crate) const MAX_RESET_WAIT_MS: u64 = 60_000;

/// The longest profile file read, bytes.
const MAX_PROFILE_BYTES: u64 = 1 << 20;

impl Profile {
    /// A built-in profile by name, or a file by path (`.json` is read as
    /// JSON, anything else as TOML).
    pub(crate) fn load(name_or_path: &str) -> Result<Self> {
        if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::parse(text, false, Path::new("."))
                .with_context(|| format!("built-in profile {name_or_path}"));
        }
        let path = Path::new(name_or_path);
        let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
        let file = std::fs::File::open(path).with_context(|| {
            format!(
                "profile {name_or_path}: not a file, nor a built-in profile ({})",
                names.join(", ")
            )
        })?;
        let text =
            phalanx::math::persist::read_limited(std::io::Read::take(file, MAX_PROFILE_BYTES))
                .with_context(|| format!("reading profile {}", path.display()))?;
        let json = path.extension().is_some_and(|e| e == "json");
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::parse(&text, json, &base).with_context(|| format!("profile {}", path.display()))
    }

    fn parse(text: &str, json: bool, base: &Path) -> Result<Self> {
        let mut profile: Profile = if json {
            serde_json::from_str(text)?
        } else {
            toml::from_str(text)?
        };
        if profile.format != FORMAT {
            bail!("format = {:?}, expected {FORMAT:?}", profile.format);
        }
        if profile.version != VERSION {
            bail!(
                "version {} is not read by this build (it reads version {VERSION})",
                profile.version
            );
        }
        profile.base = base.to_path_buf();
        profile.check_settings()?;
        profile.glove.format()?;
        Ok(profile)
    }

    /// Serial settings inside what hardware uses, so that no setting
    /// stalls a session or sizes a buffer past reason.
    fn check_settings(&self) -> Result<()> {
        let (g, b) = (&self.glove, &self.bridge);
        let checks: [(&str, u64, (u64, u64)); 6] = [
            ("glove.baud", u64::from(g.baud), (1, 4_000_000)),
            ("bridge.baud", u64::from(b.baud), (1, 4_000_000)),
            (
                "glove.max_line",
                g.max_line as u64,
                (16, phalanx::io::MAX_LINE_CAP as u64),
            ),
            (
                "glove.reset_wait_ms",
                g.reset_wait_ms,
                (0, MAX_RESET_WAIT_MS),
            ),
            (
                "bridge.reset_wait_ms",
                b.reset_wait_ms,
                (0, MAX_RESET_WAIT_MS),
            ),
            ("bridge.ack_timeout_ms", b.ack_timeout_ms, (1, 10_000)),
        ];
        for (name, v, range) in checks {
            check_range(name, v, range)?;
        }
        Ok(())
    }

    fn resolve(&self, path: &Path) -> PathBuf {
        if path.is_absolute() {
            path.to_path_buf()
        } else {
            self.base.join(path)
        }
    }

    /// The hand mapping: `mapping` (a saved mapping) if given, else the
    /// profile's.
    pub(crate) fn mapping(&self, mapping: Option<&Path>) -> Result<HandMapping> {
        let h = &self.hand;
        if let Some(path) = mapping {
            return load_mapping(path);
        }
        let mut mapping = match (&h.preset, &h.mapping) {
            (Some(_), Some(_)) => bail!("hand: give a preset or a mapping file, not both"),
            (None, None) => bail!("hand: give a preset or a mapping file"),
            (None, Some(path)) => load_mapping(&self.resolve(path))?,
            (Some(p), None) => self.preset(p)?,
        };
        for (name, &[flat, bent]) in &h.linear_bounds {
            set_linear_bounds(&mut mapping, name, flat, bent)
                .with_context(|| format!("hand.linear_bounds.{name:?}"))?;
        }
        Ok(mapping)
    }

    fn preset(&self, name: &str) -> Result<HandMapping> {
        use phalanx::glove::presets;
        Ok(match name {
            "inmoov" => presets::inmoov::mapping(),
            "inmoov-actual-bounds" => presets::inmoov::mapping_actual_bounds(),
            "telesar" => presets::telesar::mapping(),
            "extra-fingers" => {
                let path = self.hand.regressor.as_ref().ok_or_else(|| {
                    anyhow!(
                        "the extra-fingers hand needs a trained network: set hand.regressor \
                         to a file written by `phalanx train`"
                    )
                })?;
                let path = self.resolve(path);
                let regressor = Regressor::load(&path)
                    .with_context(|| format!("loading regressor {}", path.display()))?;
                presets::extra_fingers::mapping(regressor, Deg(self.hand.offset_deg))?
            }
            other => bail!(
                "hand.preset = {other:?}: known presets are inmoov, inmoov-actual-bounds, telesar, extra-fingers"
            ),
        })
    }
}

/// A mapping saved by `phalanx calibrate` (versioned JSON).
pub(crate) fn load_mapping(path: &Path) -> Result<HandMapping> {
    HandMapping::load(path).with_context(|| format!("loading mapping {}", path.display()))
}

/// The index of the output called `name`.
pub(crate) fn output_index(mapping: &HandMapping, name: &str) -> Result<usize> {
    mapping
        .outputs()
        .iter()
        .position(|o| o.name() == name)
        .ok_or_else(|| {
            let names: Vec<&str> = mapping.outputs().iter().map(|o| o.name()).collect();
            anyhow!("no output {name:?}; the outputs are {}", names.join(", "))
        })
}

/// Sets the flat and bent readings of a linear output.
pub(crate) fn set_linear_bounds(
    mapping: &mut HandMapping,
    name: &str,
    flat: f64,
    bent: f64,
) -> Result<()> {
    let k = output_index(mapping, name)?;
    match mapping.model_mut(k) {
        Some(BendModel::Linear(model)) => Ok(model.set_bounds(flat, bent)?),
        _ => bail!("output {name:?} has no linear bend model"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phalanx::glove::Source;

    #[test]
    fn every_built_in_profile_loads_its_glove_and_hand() {
        for (name, _) in BUILT_IN {
            let p = Profile::load(name).unwrap();
            let format = p.glove.format().unwrap();
            assert!(!format.channels().is_empty(), "{name}");
            if name == "extra-fingers" {
                let e = p.mapping(None).unwrap_err();
                assert!(format!("{e:#}").contains("hand.regressor"), "{e:#}");
            } else {
                let m = p.mapping(None).unwrap();
                assert!(!m.outputs().is_empty(), "{name}");
            }
        }
    }

    #[test]
    fn wrong_format_version_and_keys_are_refused() {
        let good = BUILT_IN[0].1;
        let e = Profile::parse(
            &good.replace("version = 1", "version = 2"),
            false,
            Path::new("."),
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("version 2"), "{e:#}");
        let e = Profile::parse(
            &good.replace("format = \"phalanx-profile\"", "format = \"other\""),
            false,
            Path::new("."),
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("phalanx-profile"), "{e:#}");
        let e = Profile::parse(&format!("{good}\nbogus = 1\n"), false, Path::new(".")).unwrap_err();
        assert!(format!("{e:#}").contains("bogus"), "{e:#}");
        for (from, to, name) in [
            (
                "reset_wait_ms = 2000\n\n[hand]",
                "reset_wait_ms = 99999999\n\n[hand]",
                "glove.reset_wait_ms",
            ),
            (
                "ack_timeout_ms = 100",
                "ack_timeout_ms = 0",
                "bridge.ack_timeout_ms",
            ),
            ("baud = 115200\n# An", "baud = 0\n# An", "glove.baud"),
        ] {
            assert!(good.contains(from), "{from}");
            let e = Profile::parse(&good.replacen(from, to, 1), false, Path::new(".")).unwrap_err();
            assert!(format!("{e:#}").contains(name), "{e:#}");
        }
    }

    #[test]
    fn linear_bounds_replace_the_preset_ones() {
        let p = Profile::load("lucidgloves").unwrap();
        let m = p.mapping(None).unwrap();
        match &m.outputs()[1].source() {
            Source::Channel {
                model: BendModel::Linear(l),
                ..
            } => assert_eq!(l.bounds(), (0.0, 4095.0)),
            other => panic!("{other:?}"),
        }
    }
}
