//! The whole path from a glove frame to actuator commands: calibration →
//! bend model or learned mapper → coupling → offset → electrical limits →
//! servo pulse, for every output of a hand, without allocating.

use crate::bend::{ArcsinBend, LinearBend};
use crate::error::{Error, Result};
use crate::servo::ServoPwm;
use phalanx_kinematics::{JointLimits, Mimic};
use phalanx_learn::{Regressor, Workspace};
use phalanx_sensors::{GloveCalibration, RateDivider};

/// How a channel value becomes an output value.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BendModel {
    /// The channel value as it is.
    Identity,
    /// Eq. (3.5) of 002_e7a614811c84d710.txt (volts → servo degrees).
    Linear(LinearBend),
    /// Eq. (4) of 001_7bacaab08d08830a.txt (normalised bend → joint angle).
    Arcsin(ArcsinBend),
}

/// Where an output's value comes from.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Source {
    /// A frame channel (calibrated first, when the mapping has a
    /// calibration) through a bend model.
    Channel {
        /// Channel index in the frame.
        channel: usize,
        /// The model.
        model: BendModel,
    },
    /// `ratio · master + offset` of an earlier output's final (clamped)
    /// command: the 0.7 coupling of section 3.1 of 001, in the type that
    /// phalanx-kinematics uses for coupled joints.
    Coupled(Mimic),
    /// Output `index` of the mapping's learned mapper.
    Learned {
        /// Index into the regressor's outputs.
        index: usize,
    },
    /// A constant, for joints held still (J6 and J9 of Table 1 of 001).
    Fixed(f64),
}

/// A servo behind an output: the pulse it reads, and how it is mounted.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ServoSpec {
    /// Pulse law.
    pub pwm: ServoPwm,
    /// Mounted the other way round: servo angle = range − command.
    pub reversed: bool,
    /// Added to the servo angle after the direction, degrees.
    pub trim_deg: f64,
}

impl ServoSpec {
    /// A servo mounted straight, without trim.
    pub fn new(pwm: ServoPwm) -> Self {
        Self {
            pwm,
            reversed: false,
            trim_deg: 0.0,
        }
    }

    /// Pulse width for a command in degrees (always inside the pulse range).
    #[inline]
    pub fn pulse_ms(&self, command_deg: f64) -> f64 {
        let a = if self.reversed {
            self.pwm.range_deg() - command_deg
        } else {
            command_deg
        };
        self.pwm.pulse_ms(a + self.trim_deg)
    }
}

/// One output of a hand mapping: a servo angle (degrees) or a joint angle
/// (radians), as its preset says.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct OutputSpec {
    /// Name, unique in the mapping.
    pub name: String,
    /// Where the value comes from.
    pub source: Source,
    /// Added to the source value before the limits: the offset block of
    /// 000_fb375101f8a70ec3.txt that moves network outputs into 0..180°.
    pub offset: f64,
    /// Commands are clamped to `limits.electrical`.
    pub limits: JointLimits,
    /// The command when the input is missing, not finite or rejected by its
    /// model; inside the electrical limits.
    pub safe: f64,
    /// The servo that receives the command, if any (degrees).
    pub servo: Option<ServoSpec>,
}

impl OutputSpec {
    /// An output from a source, with its limits and safe value, no offset
    /// and no servo.
    pub fn new(name: impl Into<String>, source: Source, limits: JointLimits, safe: f64) -> Self {
        Self {
            name: name.into(),
            source,
            offset: 0.0,
            limits,
            safe,
            servo: None,
        }
    }

    /// The same output driving `servo`.
    pub fn with_servo(mut self, servo: ServoSpec) -> Self {
        self.servo = Some(servo);
        self
    }
}

/// Which limit a command was clamped to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Clamp {
    /// Inside the electrical range.
    #[default]
    None,
    /// Raised to the lower limit.
    Lower,
    /// Lowered to the upper limit.
    Upper,
}

/// Why an output fell back to its safe value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// The channel is not in the frame.
    Missing,
    /// The reading was NaN or infinite.
    NonFinite,
    /// The bend model or calibration refused the reading (an out-of-range
    /// policy of `Error`), or the learned mapper had no valid input.
    Rejected,
}

/// One actuator command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// The command, inside the output's electrical limits.
    pub value: f64,
    /// Whether the limits changed it.
    pub clamp: Clamp,
    /// Set when `value` is the safe value because of a bad input.
    pub fault: Option<Fault>,
    /// The servo pulse for `value`, when the output drives a servo.
    pub pulse_ms: Option<f64>,
}

/// A summary of one mapped frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameReport {
    /// Outputs the limits changed.
    pub clamped: usize,
    /// Outputs at their safe value because of a fault.
    pub faults: usize,
}

/// A learned mapping (000: two flex readings → six servo angles) run at its
/// own rate: on frames the rate divider skips, the last prediction holds.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "LearnedData"))]
pub struct LearnedMapper {
    regressor: Regressor,
    channels: Vec<usize>,
    rate: RateDivider,
    #[cfg_attr(feature = "serde", serde(skip))]
    state: LearnedState,
}

#[derive(Debug, Clone, Default)]
struct LearnedState {
    input: Vec<f64>,
    output: Vec<f64>,
    work: Option<Workspace>,
    valid: bool,
}

#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
struct LearnedData {
    regressor: Regressor,
    channels: Vec<usize>,
    rate: RateDivider,
}

#[cfg(feature = "serde")]
impl TryFrom<LearnedData> for LearnedMapper {
    type Error = Error;
    fn try_from(d: LearnedData) -> Result<Self> {
        Self::new(d.regressor, d.channels, d.rate)
    }
}

impl PartialEq for LearnedMapper {
    fn eq(&self, other: &Self) -> bool {
        self.regressor == other.regressor
            && self.channels == other.channels
            && self.rate == other.rate
    }
}

impl LearnedMapper {
    /// A mapper feeding frame channels `channels` (in order) to
    /// `regressor`, evaluated when `rate` ticks (e.g. 50 → 20 Hz in 000).
    ///
    /// # Errors
    ///
    /// [`Error::ShapeMismatch`] when the channel count is not the
    /// regressor's input count.
    pub fn new(regressor: Regressor, channels: Vec<usize>, rate: RateDivider) -> Result<Self> {
        if channels.len() != regressor.inputs() {
            return Err(Error::ShapeMismatch {
                what: "learned mapper channels",
                expected: regressor.inputs(),
                got: channels.len(),
            });
        }
        let state = LearnedState {
            input: vec![0.0; channels.len()],
            output: vec![0.0; regressor.outputs()],
            work: Some(regressor.workspace()),
            valid: false,
        };
        Ok(Self {
            regressor,
            channels,
            rate,
            state,
        })
    }

    /// The regressor.
    pub fn regressor(&self) -> &Regressor {
        &self.regressor
    }

    /// Called once per frame with the channel values (calibrated when the
    /// mapping calibrates); `None` marks a missing or non-finite channel.
    fn update(&mut self, value: impl Fn(usize) -> Option<f64>) {
        if !self.rate.tick() {
            return;
        }
        let s = &mut self.state;
        let mut ok = true;
        for (slot, &c) in s.input.iter_mut().zip(&self.channels) {
            match value(c) {
                Some(v) => *slot = v,
                None => ok = false,
            }
        }
        s.valid = ok
            && match s.work.as_mut() {
                Some(work) => self
                    .regressor
                    .predict_into(&s.input, &mut s.output, work)
                    .is_ok(),
                None => false,
            };
    }

    fn output(&self, index: usize) -> Option<f64> {
        if self.state.valid {
            self.state
                .output
                .get(index)
                .copied()
                .filter(|v| v.is_finite())
        } else {
            None
        }
    }
}

/// Calibration, an optional learned mapper, and the outputs of a hand.
///
/// ```
/// use phalanx_glove::presets;
/// use phalanx_glove::{Command, Fault};
/// // The InMoov glove of 002: five divider voltages, thumb to pinky.
/// let mut hand = presets::inmoov::mapping();
/// let mut commands = [Command::default(); 5];
/// hand.apply(&[0.49, 0.44, f64::NAN, 0.62, 0.30], &mut commands)?;
/// assert!((commands[0].value - 45.0).abs() < 1e-9); // thumb: half way, Table 3.3 bounds
/// assert_eq!(commands[1].value, 130.0); // index fully bent
/// assert_eq!(commands[2].fault, Some(Fault::NonFinite)); // middle: safe value
/// assert_eq!(commands[2].value, 0.0);
/// # Ok::<(), phalanx_glove::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "MappingData"))]
pub struct HandMapping {
    calibration: Option<GloveCalibration>,
    learned: Option<LearnedMapper>,
    outputs: Vec<OutputSpec>,
    /// For each output, the index of its coupling master (resolved names).
    #[cfg_attr(feature = "serde", serde(skip))]
    masters: Vec<Option<usize>>,
}

#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
struct MappingData {
    calibration: Option<GloveCalibration>,
    learned: Option<LearnedMapper>,
    outputs: Vec<OutputSpec>,
}

#[cfg(feature = "serde")]
impl TryFrom<MappingData> for HandMapping {
    type Error = Error;
    fn try_from(d: MappingData) -> Result<Self> {
        Self::new(d.calibration, d.learned, d.outputs)
    }
}

#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    format_version: u32,
    mapping: HandMapping,
}

impl HandMapping {
    /// Version of the JSON layout of [`HandMapping::to_json`].
    pub const FORMAT_VERSION: u32 = 1;

    /// A mapping, checked: unique output names, limits that nest, safe
    /// values and fixed values inside the electrical limits, couplings to
    /// an earlier, existing output, learned indices the mapper has.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidMapping`] naming the output at fault.
    pub fn new(
        calibration: Option<GloveCalibration>,
        learned: Option<LearnedMapper>,
        outputs: Vec<OutputSpec>,
    ) -> Result<Self> {
        let bad = |o: &OutputSpec, reason| {
            Err(Error::InvalidMapping {
                output: o.name.clone(),
                reason,
            })
        };
        let mut masters = Vec::with_capacity(outputs.len());
        for (k, o) in outputs.iter().enumerate() {
            let ((ml, mu), (el, eu)) = (o.limits.mechanical, o.limits.electrical);
            if ![ml, mu, el, eu, o.safe, o.offset]
                .iter()
                .all(|v| v.is_finite())
            {
                return bad(o, "limits, safe value and offset must be finite");
            }
            if !(ml <= el && el <= eu && eu <= mu) {
                return bad(
                    o,
                    "need mechanical lower <= electrical lower <= electrical upper <= mechanical upper",
                );
            }
            if !(el..=eu).contains(&o.safe) {
                return bad(o, "the safe value lies outside the electrical limits");
            }
            if outputs[..k].iter().any(|p| p.name == o.name) {
                return bad(o, "duplicate output name");
            }
            if o.servo.is_some_and(|s| !s.trim_deg.is_finite()) {
                return bad(o, "servo trim must be finite");
            }
            let master = match &o.source {
                Source::Coupled(m) => {
                    if !(m.ratio.is_finite() && m.offset.is_finite()) {
                        return bad(o, "coupling ratio and offset must be finite");
                    }
                    match outputs[..k].iter().position(|p| p.name == m.master) {
                        Some(i) => Some(i),
                        None => {
                            return bad(o, "couples to an output that is not defined before it");
                        }
                    }
                }
                Source::Learned { index } => {
                    if learned
                        .as_ref()
                        .is_none_or(|l| *index >= l.regressor.outputs())
                    {
                        return bad(o, "learned index without a mapper output");
                    }
                    None
                }
                Source::Fixed(v) if !v.is_finite() => return bad(o, "fixed value must be finite"),
                _ => None,
            };
            masters.push(master);
        }
        Ok(Self {
            calibration,
            learned,
            outputs,
            masters,
        })
    }

    /// The outputs.
    pub fn outputs(&self) -> &[OutputSpec] {
        &self.outputs
    }

    /// The calibration applied to frames, if any.
    pub fn calibration(&self) -> Option<&GloveCalibration> {
        self.calibration.as_ref()
    }

    /// Replaces the calibration (after a new calibration session).
    ///
    /// # Errors
    ///
    /// None today; the signature leaves room for checks against the
    /// outputs.
    pub fn set_calibration(&mut self, calibration: Option<GloveCalibration>) -> Result<()> {
        self.calibration = calibration;
        Ok(())
    }

    /// Output `k`'s bend model, to move its bounds at run time.
    pub fn model_mut(&mut self, k: usize) -> Option<&mut BendModel> {
        match &mut self.outputs.get_mut(k)?.source {
            Source::Channel { model, .. } => Some(model),
            _ => None,
        }
    }

    /// The value of channel `c` after calibration; `Err` is the fault.
    #[inline]
    fn channel(
        calibration: Option<&GloveCalibration>,
        frame: &[f64],
        c: usize,
    ) -> core::result::Result<f64, Fault> {
        let raw = *frame.get(c).ok_or(Fault::Missing)?;
        if !raw.is_finite() {
            return Err(Fault::NonFinite);
        }
        match calibration.and_then(|cal| cal.channels().get(c)) {
            Some(ch) => ch
                .normalise(raw)
                .map(|n| n.value)
                .map_err(|_| Fault::Rejected),
            None => Ok(raw),
        }
    }

    /// Maps one frame into `commands`, one per output. Every command is
    /// inside its electrical limits whatever the frame holds; bad channels
    /// give the safe value and a [`Fault`].
    ///
    /// # Errors
    ///
    /// [`Error::ShapeMismatch`] when `commands` does not have one slot per
    /// output (nothing is written then).
    pub fn apply(&mut self, frame: &[f64], commands: &mut [Command]) -> Result<FrameReport> {
        if commands.len() != self.outputs.len() {
            return Err(Error::ShapeMismatch {
                what: "command slots",
                expected: self.outputs.len(),
                got: commands.len(),
            });
        }
        let calibration = self.calibration.as_ref();
        if let Some(l) = self.learned.as_mut() {
            l.update(|c| Self::channel(calibration, frame, c).ok());
        }
        let mut report = FrameReport::default();
        for k in 0..self.outputs.len() {
            let o = &self.outputs[k];
            let raw = match &o.source {
                Source::Channel { channel, model } => Self::channel(calibration, frame, *channel)
                    .and_then(|v| match model {
                        BendModel::Identity => Ok(v),
                        BendModel::Linear(m) => m.angle_deg(v).map_err(|_| Fault::Rejected),
                        BendModel::Arcsin(m) => m.bend(v).map_err(|_| Fault::Rejected),
                    }),
                Source::Coupled(m) => match self.masters[k] {
                    Some(i) => Ok(m.ratio * commands[i].value + m.offset),
                    None => Err(Fault::Rejected),
                },
                Source::Learned { index } => self
                    .learned
                    .as_ref()
                    .and_then(|l| l.output(*index))
                    .ok_or(Fault::Rejected),
                Source::Fixed(v) => Ok(*v),
            };
            let (el, eu) = o.limits.electrical;
            let command = match raw.map(|v| v + o.offset) {
                Ok(v) if v.is_finite() => {
                    let clamp = if v < el {
                        Clamp::Lower
                    } else if v > eu {
                        Clamp::Upper
                    } else {
                        Clamp::None
                    };
                    Command {
                        value: v.clamp(el, eu),
                        clamp,
                        fault: None,
                        pulse_ms: None,
                    }
                }
                Ok(_) => Command {
                    value: o.safe,
                    clamp: Clamp::None,
                    fault: Some(Fault::NonFinite),
                    pulse_ms: None,
                },
                Err(fault) => Command {
                    value: o.safe,
                    clamp: Clamp::None,
                    fault: Some(fault),
                    pulse_ms: None,
                },
            };
            report.clamped += usize::from(command.clamp != Clamp::None);
            report.faults += usize::from(command.fault.is_some());
            commands[k] = Command {
                pulse_ms: o.servo.map(|s| s.pulse_ms(command.value)),
                ..command
            };
        }
        Ok(report)
    }

    /// The mapping as JSON, tagged with [`HandMapping::FORMAT_VERSION`].
    ///
    /// # Errors
    ///
    /// [`Error::Parse`] if serialisation fails.
    #[cfg(feature = "serde")]
    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string_pretty(&Saved {
            format_version: Self::FORMAT_VERSION,
            mapping: self.clone(),
        })
        .map_err(|e| Error::Parse(e.to_string()))
    }

    /// A mapping saved by [`HandMapping::to_json`], checked as
    /// [`HandMapping::new`] checks.
    ///
    /// # Errors
    ///
    /// [`Error::FormatVersion`] for another version, [`Error::Parse`] for
    /// malformed or invalid data.
    #[cfg(feature = "serde")]
    pub fn from_json(json: &str) -> Result<Self> {
        #[derive(serde::Deserialize)]
        struct Version {
            format_version: u32,
        }
        let v: Version = serde_json::from_str(json).map_err(|e| Error::Parse(e.to_string()))?;
        if v.format_version != Self::FORMAT_VERSION {
            return Err(Error::FormatVersion {
                found: v.format_version,
                expected: Self::FORMAT_VERSION,
            });
        }
        let saved: Saved = serde_json::from_str(json).map_err(|e| Error::Parse(e.to_string()))?;
        Ok(saved.mapping)
    }
}
