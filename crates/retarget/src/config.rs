//! dex-retargeting's YAML configs, read as they are.
//!
//! A config names the robot hand (`urdf_path`), the kind of objective and
//! the links and human keypoints it pairs. Every key dex-retargeting 0.5
//! reads is read here with its default; a key it does not know is an
//! error naming it, as is a link the URDF does not have. Where phalanx
//! cannot do what a key asks (a free-floating wrist, retargeting without
//! joint limits, mimic joints moved on their own), the config is refused
//! with the reason rather than loaded with the key ignored.

use crate::error::{Error, Result};
use crate::keypoints::KEYPOINTS;
use std::path::{Path, PathBuf};

/// The largest config file read, bytes: a config is a few hundred bytes,
/// and a bound keeps a hostile file (nested aliases) from costing memory.
pub const MAX_CONFIG_BYTES: usize = 64 << 10;

/// What the robot's links are asked to match.
#[derive(Debug, Clone, PartialEq)]
pub enum Task {
    /// Vectors between robot links match `scaling` times the vectors
    /// between human keypoints (`human` holds origin and task keypoint per
    /// vector).
    Vector {
        /// The link each vector starts at.
        origins: Vec<String>,
        /// The link each vector ends at.
        tasks: Vec<String>,
        /// The human keypoints of each vector: (origin, task).
        human: Vec<(usize, usize)>,
    },
    /// Robot link positions match human keypoint positions (unscaled).
    Position {
        /// The links.
        links: Vec<String>,
        /// The keypoint each link follows.
        human: Vec<usize>,
    },
    /// DexPilot: every fingertip pair and the wrist to each tip, with
    /// pinch pairs pulled together below `project_dist` and let go above
    /// `escape_dist`.
    DexPilot {
        /// The robot link of the human wrist.
        wrist: String,
        /// The fingertip links, thumb first (2 to 5).
        tips: Vec<String>,
        /// Pairs closer than this (m) on the human hand become pinches.
        project_dist: f64,
        /// Pinches farther apart than this (m) are released.
        escape_dist: f64,
    },
}

/// A retargeting config, checked and with its URDF path resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct RetargetConfig {
    /// The objective and the links and keypoints it pairs.
    pub task: Task,
    /// The robot hand's URDF.
    pub urdf_path: PathBuf,
    /// Robot hand size over human hand size, for vectors.
    pub scaling: f64,
    /// Weight of the pull toward the last answer (`normal_delta`).
    pub norm_delta: f64,
    /// Width of the Huber loss's quadratic zone, metres (`huber_delta`).
    pub huber_delta: f64,
    /// The output low-pass of dex-retargeting, `y += α (x − y)`; `None`
    /// when the config's `low_pass_alpha` is outside [0, 1] (its "off").
    pub low_pass_alpha: Option<f64>,
    /// The joints to solve for; the rest are held at zero (clamped into
    /// their limits). `None`: every joint.
    pub target_joints: Option<Vec<String>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    retargeting: Raw,
}

/// The keys of dex-retargeting 0.5's `RetargetingConfig`.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    #[serde(rename = "type")]
    kind: String,
    urdf_path: String,
    #[serde(default)]
    add_dummy_free_joint: bool,
    target_link_human_indices: Option<serde_yaml_ng::Value>,
    wrist_link_name: Option<String>,
    target_link_names: Option<Vec<String>>,
    target_joint_names: Option<Vec<String>>,
    target_origin_link_names: Option<Vec<String>>,
    target_task_link_names: Option<Vec<String>>,
    finger_tip_link_names: Option<Vec<String>>,
    scaling_factor: Option<f64>,
    normal_delta: Option<f64>,
    huber_delta: Option<f64>,
    project_dist: Option<f64>,
    escape_dist: Option<f64>,
    #[serde(default = "yes")]
    has_joint_limits: bool,
    #[serde(default)]
    ignore_mimic_joint: bool,
    low_pass_alpha: Option<f64>,
}

fn yes() -> bool {
    true
}

fn config(message: impl Into<String>) -> Error {
    Error::Config(message.into())
}

/// `value` of key `key` if it is finite and positive.
fn positive(key: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(config(format!(
            "{key} = {value} must be positive and finite"
        )))
    }
}

/// A list of keypoint indices, each below 21.
fn indices(value: &serde_yaml_ng::Value) -> Result<Vec<usize>> {
    let list = value
        .as_sequence()
        .ok_or_else(|| config("target_link_human_indices must be a list"))?;
    list.iter()
        .map(|v| {
            v.as_u64()
                .and_then(|k| usize::try_from(k).ok())
                .filter(|&k| k < KEYPOINTS)
                .ok_or_else(|| {
                    config(format!(
                        "target_link_human_indices: {v:?} is not a keypoint index (0 to 20)"
                    ))
                })
        })
        .collect()
}

impl RetargetConfig {
    /// Reads a config from YAML text; a relative `urdf_path` is taken
    /// from `urdf_dir`.
    ///
    /// ```
    /// use phalanx_retarget::{RetargetConfig, Task};
    /// let yaml = "retargeting:\n  type: vector\n  urdf_path: hand.urdf\n  \
    ///     target_origin_link_names: [palm]\n  target_task_link_names: [tip]\n  \
    ///     target_link_human_indices: [[0], [8]]\n  scaling_factor: 1.6\n";
    /// let c = RetargetConfig::from_yaml_str(yaml, "hands".as_ref())?;
    /// assert_eq!(c.urdf_path, std::path::Path::new("hands/hand.urdf"));
    /// assert!(matches!(&c.task, Task::Vector { human, .. } if human == &[(0, 8)]));
    /// assert_eq!(c.scaling, 1.6);
    /// let typo = yaml.replace("scaling_factor", "scale_factor");
    /// assert!(RetargetConfig::from_yaml_str(&typo, "hands".as_ref())
    ///     .unwrap_err().to_string().contains("scale_factor"));
    /// # Ok::<(), phalanx_retarget::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::Config`] for text that is not YAML or is longer than
    /// [`MAX_CONFIG_BYTES`], an unknown key (named), a missing key the
    /// type needs, lists of different lengths, keypoint indices outside 0
    /// to 20, non-positive or non-finite numbers, and the keys phalanx
    /// refuses (`add_dummy_free_joint: true`, `has_joint_limits: false`,
    /// `ignore_mimic_joint: true`).
    pub fn from_yaml_str(text: &str, urdf_dir: &Path) -> Result<Self> {
        if text.len() > MAX_CONFIG_BYTES {
            return Err(config(format!(
                "{} bytes, more than the {MAX_CONFIG_BYTES} a config may hold",
                text.len()
            )));
        }
        let file: File = serde_yaml_ng::from_str(text).map_err(|e| config(e.to_string()))?;
        Self::from_raw(file.retargeting, urdf_dir)
    }

    /// [`RetargetConfig::from_yaml_str`] from a file.
    ///
    /// # Errors
    ///
    /// As [`RetargetConfig::from_yaml_str`], and [`Error::Config`] naming
    /// the path when it cannot be read.
    pub fn from_file(path: impl AsRef<Path>, urdf_dir: &Path) -> Result<Self> {
        let path = path.as_ref();
        let text = phalanx_math::persist::read_limited(
            std::fs::File::open(path).map_err(|e| config(format!("{}: {e}", path.display())))?,
        )
        .map_err(|e| config(format!("{}: {e}", path.display())))?;
        Self::from_yaml_str(&text, urdf_dir)
    }

    fn from_raw(raw: Raw, urdf_dir: &Path) -> Result<Self> {
        if raw.add_dummy_free_joint {
            return Err(config(
                "add_dummy_free_joint: true (a free-floating wrist) is not supported: phalanx \
                 retargets the hand on a fixed wrist",
            ));
        }
        if !raw.has_joint_limits {
            return Err(config(
                "has_joint_limits: false is refused: phalanx keeps every answer inside the \
                 URDF's joint limits",
            ));
        }
        if raw.ignore_mimic_joint {
            return Err(config(
                "ignore_mimic_joint: true is not supported: mimic joints always follow their \
                 masters",
            ));
        }
        let kind = raw.kind.to_lowercase();
        let human = raw.target_link_human_indices.as_ref();
        let task = match kind.as_str() {
            "vector" => {
                let (Some(origins), Some(tasks)) =
                    (raw.target_origin_link_names, raw.target_task_link_names)
                else {
                    return Err(config(
                        "vector retargeting needs target_origin_link_names and \
                         target_task_link_names",
                    ));
                };
                let human = human
                    .ok_or_else(|| config("vector retargeting needs target_link_human_indices"))?;
                let rows = human
                    .as_sequence()
                    .filter(|r| r.len() == 2)
                    .ok_or_else(|| config("target_link_human_indices must be two lists"))?;
                let (from, to) = (indices(&rows[0])?, indices(&rows[1])?);
                if origins.len() != tasks.len()
                    || from.len() != origins.len()
                    || to.len() != origins.len()
                {
                    return Err(config(format!(
                        "vector retargeting: {} origin links, {} task links and {} × {} \
                         keypoint indices must all agree",
                        origins.len(),
                        tasks.len(),
                        from.len(),
                        to.len()
                    )));
                }
                if origins.is_empty() {
                    return Err(config("vector retargeting needs at least one vector"));
                }
                Task::Vector {
                    origins,
                    tasks,
                    human: from.into_iter().zip(to).collect(),
                }
            }
            "position" => {
                let links = raw
                    .target_link_names
                    .ok_or_else(|| config("position retargeting needs target_link_names"))?;
                let human = human.ok_or_else(|| {
                    config("position retargeting needs target_link_human_indices")
                })?;
                // dex-retargeting squeezes [[...]] to [...].
                let flat = match human.as_sequence() {
                    Some(rows) if rows.len() == 1 && rows[0].is_sequence() => indices(&rows[0])?,
                    _ => indices(human)?,
                };
                if flat.len() != links.len() || links.is_empty() {
                    return Err(config(format!(
                        "position retargeting: {} links and {} keypoint indices must agree \
                         (and not be empty)",
                        links.len(),
                        flat.len()
                    )));
                }
                Task::Position { links, human: flat }
            }
            "dexpilot" => {
                let (Some(tips), Some(wrist)) = (raw.finger_tip_link_names, raw.wrist_link_name)
                else {
                    return Err(config(
                        "DexPilot retargeting needs finger_tip_link_names and wrist_link_name",
                    ));
                };
                if !(2..=5).contains(&tips.len()) {
                    return Err(config(format!(
                        "DexPilot needs 2 to 5 fingertips, not {}",
                        tips.len()
                    )));
                }
                if human.is_some() {
                    return Err(config(
                        "target_link_human_indices with DexPilot is not supported: its pairs \
                         follow from the fingertips (thumb first)",
                    ));
                }
                let project_dist = positive("project_dist", raw.project_dist.unwrap_or(0.03))?;
                let escape_dist = positive("escape_dist", raw.escape_dist.unwrap_or(0.05))?;
                if escape_dist < project_dist {
                    return Err(config(format!(
                        "escape_dist = {escape_dist} must not be below project_dist = \
                         {project_dist}"
                    )));
                }
                Task::DexPilot {
                    wrist,
                    tips,
                    project_dist,
                    escape_dist,
                }
            }
            other => {
                return Err(config(format!(
                    "type {other:?} is none of vector, position, dexpilot"
                )));
            }
        };
        // DexPilot's own default Huber width is 3 cm (dex-retargeting
        // passes neither key to it; here a key that is given is used).
        let huber_default = if kind == "dexpilot" { 0.03 } else { 0.02 };
        let norm_delta = raw.normal_delta.unwrap_or(4e-3);
        if !(norm_delta.is_finite() && norm_delta >= 0.0) {
            return Err(config(format!(
                "normal_delta = {norm_delta} must be finite and not negative"
            )));
        }
        let alpha = raw.low_pass_alpha.unwrap_or(0.1);
        if alpha.is_nan() {
            return Err(config("low_pass_alpha is NaN"));
        }
        Ok(Self {
            task,
            urdf_path: urdf_dir.join(&raw.urdf_path),
            scaling: positive("scaling_factor", raw.scaling_factor.unwrap_or(1.0))?,
            norm_delta,
            huber_delta: positive("huber_delta", raw.huber_delta.unwrap_or(huber_default))?,
            low_pass_alpha: (0.0..=1.0).contains(&alpha).then_some(alpha),
            target_joints: raw.target_joint_names,
        })
    }

    /// Every link the config names, for checking against a URDF.
    pub fn links(&self) -> Vec<&str> {
        let mut links: Vec<&str> = match &self.task {
            Task::Vector { origins, tasks, .. } => {
                origins.iter().chain(tasks).map(String::as_str).collect()
            }
            Task::Position { links, .. } => links.iter().map(String::as_str).collect(),
            Task::DexPilot { wrist, tips, .. } => std::iter::once(wrist.as_str())
                .chain(tips.iter().map(String::as_str))
                .collect(),
        };
        links.sort_unstable();
        links.dedup();
        links
    }
}
