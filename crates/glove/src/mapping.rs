//! The whole path from a glove frame to actuator commands: calibration →
//! bend model or learned mapper → coupling → offset → electrical limits →
//! servo pulse, for every output of a hand, without allocating.

use crate::bend::{ArcsinBend, LinearBend};
use crate::error::{Error, Result};
use crate::servo::ServoPwm;
use crate::thumb_roll::ThumbRoll;
use phalanx_learn::{Regressor, Scratch};
use phalanx_math::check;
use phalanx_math::{Angle, AngleUnit, Clamp, Coupling, Deg, Finger, Hand, Limits, Rad};
use phalanx_sensors::{GloveCalibration, RateDivider};

/// How a channel value becomes an output value.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BendModel {
    /// The channel value as it is.
    Identity,
    /// Eq. (3.5) of the InMoov thesis (volts → servo degrees).
    Linear(LinearBend),
    /// Eq. (4) of the TELESAR V paper (normalised bend → joint angle).
    Arcsin(ArcsinBend),
}

/// Where an output's value comes from. Every value is in the unit of the
/// output it feeds (see [`OutputSpec`]).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum OutputSource {
    /// A frame channel (calibrated first, when the mapping has a
    /// calibration) through a bend model.
    Channel {
        /// Channel index in the frame.
        channel: usize,
        /// The model.
        model: BendModel,
    },
    /// `ratio · master + offset` of an earlier output's final (clamped)
    /// command, read in this output's unit: the 0.7 coupling of section
    /// 3.1 of the TELESAR V paper.
    Coupled(Coupling),
    /// Output `index` of the mapping's learned mapper.
    Learned {
        /// Index into the regressor's outputs.
        index: usize,
    },
    /// A constant, for joints held still (J6 and J9 of Table 1 of the TELESAR V paper).
    Fixed(f64),
    /// The thumb roll of four calibrated channels (section 2.1 of the TELESAR V paper).
    ThumbRoll(ThumbRoll),
}

/// A servo behind an output: the pulse it reads, and how it is mounted.
/// Built by [`ServoSpec::new`]; the trim is checked once, there and on
/// deserialisation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "ServoData"))]
pub struct ServoSpec {
    pwm: ServoPwm,
    reversed: bool,
    trim: Deg,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    ServoSpec as ServoData {
        pwm: ServoPwm,
        reversed: bool,
        trim: Deg,
    }
    load(d) => {
        let spec = Self::new(d.pwm).with_trim(d.trim)?;
        Ok(if d.reversed { spec.reversed() } else { spec })
    };
}

impl ServoSpec {
    /// A servo mounted straight, without trim.
    pub fn new(pwm: ServoPwm) -> Self {
        Self {
            pwm,
            reversed: false,
            trim: Deg(0.0),
        }
    }

    /// The same servo mounted the other way round: servo angle = range −
    /// command.
    pub fn reversed(mut self) -> Self {
        self.reversed = !self.reversed;
        self
    }

    /// The same servo with `trim` added to its angle after the direction.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite trim.
    pub fn with_trim(mut self, trim: Deg) -> Result<Self> {
        self.trim = Deg(check::finite("servo trim", trim.0)?);
        Ok(self)
    }

    /// The pulse law.
    pub fn pwm(&self) -> &ServoPwm {
        &self.pwm
    }

    /// Pulse width, µs, for a command (always inside the pulse range):
    /// the unit of commands, pipelines and servo boards; the pulse law
    /// itself is in the ms of Eq. (3.4) of the InMoov thesis.
    #[inline]
    pub fn pulse_us(&self, command: Deg) -> f64 {
        let a = if self.reversed {
            self.pwm.range().0 - command.0
        } else {
            command.0
        };
        1000.0 * self.pwm.pulse_ms(Deg(a + self.trim.0))
    }
}

/// One output of a hand mapping: a servo angle or a joint angle, in the
/// [`AngleUnit`] its constructor's types fixed.
///
/// The source value, the offset, the limits and the safe value are all in
/// that unit, and each [`Command`] carries it; a servo behind the output
/// always receives degrees. Built by [`OutputSpec::new`] and the `with_*`
/// methods, which check what they take.
///
/// ```
/// use phalanx_glove::{OutputSpec, OutputSource};
/// use phalanx_math::{Deg, Limits, Rad};
/// // A TELESAR joint: radians in, radians out.
/// let j7 = OutputSpec::new("J7", OutputSource::Fixed(0.0), Limits::same(Rad(0.0), Rad(1.95))?, Rad(0.0))?;
/// // An offset given in degrees lands in the joint's radians.
/// let j7 = j7.with_offset(Deg(10.0))?;
/// assert!((j7.offset() - 10f64.to_radians()).abs() < 1e-15);
/// // A safe value outside the limits is refused.
/// assert!(OutputSpec::new("J1", OutputSource::Fixed(0.0), Limits::same(Deg(0.0), Deg(90.0))?, Deg(-1.0)).is_err());
/// # Ok::<(), phalanx_glove::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "OutputData"))]
pub struct OutputSpec {
    name: String,
    source: OutputSource,
    unit: AngleUnit,
    offset: f64,
    limits: Limits,
    safe: f64,
    servo: Option<ServoSpec>,
    finger: Option<Finger>,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    OutputSpec as OutputData {
        name: String,
        source: OutputSource,
        unit: AngleUnit,
        offset: f64,
        limits: Limits,
        safe: f64,
        servo: Option<ServoSpec>,
        finger: Option<Finger>,
    }
    load(d) => {
        let spec = Self {
            name: d.name,
            source: d.source,
            unit: d.unit,
            offset: d.offset,
            limits: d.limits,
            safe: d.safe,
            servo: d.servo,
            finger: d.finger,
        };
        spec.check()?;
        Ok(spec)
    };
}

impl OutputSpec {
    /// An output of `A`'s unit from a source, with its limits and safe
    /// value, no offset, no servo and no finger.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidMapping`] when the safe value is not finite or lies
    /// outside the electrical limits, or a fixed or coupled source is not
    /// finite.
    pub fn new<A: Angle>(
        name: impl Into<String>,
        source: OutputSource,
        limits: Limits<A>,
        safe: A,
    ) -> Result<Self> {
        let spec = Self {
            name: name.into(),
            source,
            unit: A::UNIT,
            offset: 0.0,
            limits: limits.to_values(),
            safe: safe.value(),
            servo: None,
            finger: None,
        };
        spec.check()?;
        Ok(spec)
    }

    /// The same output with `offset` added to the source value before the
    /// limits (the offset block of the extra-fingers paper that moves
    /// network outputs into 0..180°), converted into the output's unit.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidMapping`] for a non-finite offset.
    pub fn with_offset<A: Angle>(mut self, offset: A) -> Result<Self> {
        self.offset = offset.value_in(self.unit);
        self.check()?;
        Ok(self)
    }

    /// The same output driving `servo`, which receives the command in
    /// degrees.
    pub fn with_servo(mut self, servo: ServoSpec) -> Self {
        self.servo = Some(servo);
        self
    }

    /// The same output marked as the one that moves `finger`, so that
    /// per-finger targets reach it ([`HandMapping::command_fingers`]).
    pub fn for_finger(mut self, finger: Finger) -> Self {
        self.finger = Some(finger);
        self
    }

    fn check(&self) -> Result<()> {
        let bad = |reason| {
            Err(Error::InvalidMapping {
                output: self.name.clone(),
                reason,
            })
        };
        if !(self.safe.is_finite() && self.offset.is_finite()) {
            return bad("safe value and offset must be finite");
        }
        if !self.limits.contains(self.safe) {
            return bad("the safe value lies outside the electrical limits");
        }
        match &self.source {
            OutputSource::Fixed(v) if !v.is_finite() => bad("fixed value must be finite"),
            _ => Ok(()),
        }
    }

    /// Name, unique in the mapping.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Where the value comes from.
    pub fn source(&self) -> &OutputSource {
        &self.source
    }

    /// The unit of the source value, offset, limits, safe value and
    /// commands.
    pub fn unit(&self) -> AngleUnit {
        self.unit
    }

    /// Offset, in [`OutputSpec::unit`].
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// Limits, in [`OutputSpec::unit`]; commands are clamped to the
    /// electrical range.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The command when the input is missing, not finite or rejected by
    /// its model, in [`OutputSpec::unit`]; inside the electrical limits.
    pub fn safe(&self) -> f64 {
        self.safe
    }

    /// The servo that receives the command, if any.
    pub fn servo(&self) -> Option<&ServoSpec> {
        self.servo.as_ref()
    }

    /// The finger this output moves, if it is marked with one.
    pub fn finger(&self) -> Option<Finger> {
        self.finger
    }
}

/// Why an output fell back to its safe value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// The channel is not in the frame (or, for per-finger targets, the
    /// output has no finger and no coupling or fixed value).
    Missing,
    /// The reading was NaN or infinite.
    NonFinite,
    /// The bend model or calibration refused the reading (an out-of-range
    /// policy of `Error`), or the learned mapper had no valid input.
    Rejected,
    /// The reading lay more than two calibrated spans outside its range:
    /// a glove sending other units (ADC counts to a profile in volts) or
    /// a broken sensor. (A 10-bit board on a 12-bit profile reads low,
    /// not far: `phalanx_io::SetupCheck` tells that one.)
    FarOutOfRange,
}

/// One actuator command: an angle that carries its unit, inside its
/// output's electrical limits.
///
/// Read it as [`Command::deg`] or [`Command::rad`]; either converts from
/// the output's unit, so degrees cannot be mistaken for radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    value: f64,
    unit: AngleUnit,
    /// Whether the limits changed it.
    pub clamp: Clamp,
    /// Set when the input was bad: the command is then the last good one
    /// ([`Command::held`]) or the safe value.
    pub fault: Option<Fault>,
    /// The input was bad and the command is the last good one, held for
    /// up to [`HandMapping::fault_hold_frames`] frames before the safe
    /// value: one bad frame does not twitch a servo.
    pub held: bool,
    /// The reading lay past its calibrated range or its bend model's
    /// bounds (within two spans of them) and the command is at the end
    /// of its range.
    pub saturated: bool,
    /// The servo pulse, µs, when the output drives a servo.
    pub pulse_us: Option<f64>,
}

impl Command {
    /// The command in degrees.
    pub fn deg(&self) -> Deg {
        Deg(self.unit.convert(self.value, AngleUnit::Deg))
    }

    /// The command in radians.
    pub fn rad(&self) -> Rad {
        Rad(self.unit.convert(self.value, AngleUnit::Rad))
    }

    /// The unit of the output that made it.
    pub fn unit(&self) -> AngleUnit {
        self.unit
    }

    /// The command as a number in `unit`.
    pub fn value_in(&self, unit: AngleUnit) -> f64 {
        self.unit.convert(self.value, unit)
    }
}

/// A summary of one mapped frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameReport {
    /// Outputs the limits changed or whose reading lay past its range
    /// ([`Command::saturated`]).
    pub clamped: usize,
    /// Outputs whose input was bad: held ([`FrameReport::held`]) or at
    /// their safe value.
    pub faults: usize,
    /// Of the faults, outputs holding their last good command.
    pub held: usize,
}

/// How many frames an output holds its last good command through a bad
/// input, by default: a glitch of a frame or two passes unseen, a sensor
/// that stays bad sends its output safe on the fourth frame (80 ms at
/// 50 Hz).
pub const DEFAULT_FAULT_HOLD_FRAMES: u32 = 3;

/// The most frames a mapping may hold a command through bad input.
pub const MAX_FAULT_HOLD_FRAMES: u32 = 1000;

/// Each output's last good command and the bad frames held since: state
/// of a running mapping, not part of its value (mappings compare equal
/// whatever they held).
#[derive(Debug, Clone, Default)]
struct HoldState(Vec<Held>);

#[derive(Debug, Clone, Copy, Default)]
struct Held {
    last: Option<f64>,
    frames: u32,
}

impl PartialEq for HoldState {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// How many calibrated spans past its range a reading may lie before it
/// is a fault ([`Fault::FarOutOfRange`]) rather than a saturated reading:
/// far enough for a glove worn past its calibration, near enough to
/// catch other units (ADC counts on volts lie hundreds of spans away).
const FAR_SPANS: f64 = 2.0;

/// A reading through its calibration or bend model, and whether it lay
/// past the range it was clamped to.
#[derive(Debug, Clone, Copy)]
struct Reading {
    value: f64,
    saturated: bool,
}

impl Reading {
    fn plain(value: f64) -> Self {
        Self {
            value,
            saturated: false,
        }
    }

    /// The reading at `fraction` of its range (0 and 1 its ends): past an
    /// end by up to two spans saturates, farther is a fault.
    fn at(value: f64, fraction: f64) -> core::result::Result<Self, Fault> {
        if (-FAR_SPANS..=1.0 + FAR_SPANS).contains(&fraction) {
            Ok(Self {
                value,
                saturated: !(0.0..=1.0).contains(&fraction),
            })
        } else {
            Err(Fault::FarOutOfRange)
        }
    }
}

/// A learned mapping (the extra-fingers paper: two flex readings → six servo angles) run at its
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
    work: Option<Scratch>,
    valid: bool,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    LearnedMapper as LearnedData {
        regressor: Regressor,
        channels: Vec<usize>,
        rate: RateDivider,
    }
    load(d) => Self::new(d.regressor, d.channels, d.rate);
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
    /// `regressor`, evaluated when `rate` ticks (e.g. 50 → 20 Hz in the extra-fingers paper).
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when the channel count is not the
    /// regressor's input count.
    pub fn new(regressor: Regressor, channels: Vec<usize>, rate: RateDivider) -> Result<Self> {
        check::same_len(
            "learned mapper channels",
            regressor.inputs(),
            channels.len(),
        )?;
        let state = LearnedState {
            input: vec![0.0; channels.len()],
            output: vec![0.0; regressor.outputs()],
            work: Some(regressor.scratch()),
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
/// use phalanx_math::Deg;
/// // The InMoov glove: five divider voltages, thumb to little.
/// let mut hand = presets::inmoov::mapping();
/// let mut commands = [Command::default(); 5];
/// hand.apply(&[0.49, 0.44, f64::NAN, 0.62, 0.30], &mut commands)?;
/// assert!((commands[0].deg().0 - 45.0).abs() < 1e-9); // thumb: half way, Table 3.3 bounds
/// assert_eq!(commands[1].deg(), Deg(130.0)); // index fully bent
/// assert_eq!(commands[2].fault, Some(Fault::NonFinite)); // middle: safe value
/// assert_eq!(commands[2].deg(), Deg(0.0));
/// # Ok::<(), phalanx_glove::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "MappingData"))]
pub struct HandMapping {
    calibration: Option<GloveCalibration>,
    learned: Option<LearnedMapper>,
    outputs: Vec<OutputSpec>,
    fault_hold_frames: u32,
    /// For each output, the index of its coupling master (resolved names).
    #[cfg_attr(feature = "serde", serde(skip))]
    masters: Vec<Option<usize>>,
    #[cfg_attr(feature = "serde", serde(skip))]
    hold: HoldState,
}

#[cfg(feature = "serde")]
fn default_fault_hold_frames() -> u32 {
    DEFAULT_FAULT_HOLD_FRAMES
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    HandMapping as MappingData {
        calibration: Option<GloveCalibration>,
        learned: Option<LearnedMapper>,
        outputs: Vec<OutputSpec>,
        /// Files written before the hold existed hold the default.
        #[serde(default = "default_fault_hold_frames")]
        fault_hold_frames: u32,
    }
    load(d) => Self::new(d.calibration, d.learned, d.outputs)?.with_fault_hold(d.fault_hold_frames);
}

#[cfg(feature = "serde")]
impl phalanx_math::JsonFormat for HandMapping {
    const FORMAT: &'static str = "phalanx-glove/HandMapping";
    const VERSION: u32 = 1;
}

impl HandMapping {
    /// A mapping, checked: unique output names, at most one output per
    /// finger, couplings to an earlier, existing output, learned indices
    /// the mapper has. Each output checked its own limits and safe value
    /// when it was built.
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
            let earlier = &outputs[..k];
            if earlier.iter().any(|p| p.name == o.name) {
                return bad(o, "duplicate output name");
            }
            if o.finger.is_some() && earlier.iter().any(|p| p.finger == o.finger) {
                return bad(o, "a second output for the same finger");
            }
            let master = match &o.source {
                OutputSource::Coupled(c) => match earlier.iter().position(|p| p.name == c.master())
                {
                    Some(i) => Some(i),
                    None => return bad(o, "couples to an output that is not defined before it"),
                },
                OutputSource::Learned { index } => {
                    if learned
                        .as_ref()
                        .is_none_or(|l| *index >= l.regressor.outputs())
                    {
                        return bad(o, "learned index without a mapper output");
                    }
                    None
                }
                _ => None,
            };
            masters.push(master);
        }
        Ok(Self {
            calibration,
            learned,
            hold: HoldState(vec![Held::default(); outputs.len()]),
            outputs,
            fault_hold_frames: DEFAULT_FAULT_HOLD_FRAMES,
            masters,
        })
    }

    /// The same mapping holding each output's last good command through
    /// up to `frames` frames of bad input (missing, NaN, refused or far
    /// out of range) before its safe value; 0 goes safe at once.
    ///
    /// ```
    /// use phalanx_glove::{presets, Command, Fault};
    /// let mut hand = presets::inmoov::mapping().with_fault_hold(2)?;
    /// let mut c = [Command::default(); 5];
    /// hand.apply(&[0.49; 5], &mut c)?;
    /// let thumb = c[0].deg();
    /// hand.apply(&[f64::NAN, 0.49, 0.49, 0.49, 0.49], &mut c)?; // one bad frame
    /// assert_eq!((c[0].deg(), c[0].held, c[0].fault), (thumb, true, Some(Fault::NonFinite)));
    /// hand.apply(&[f64::NAN, 0.49, 0.49, 0.49, 0.49], &mut c)?;
    /// let report = hand.apply(&[f64::NAN, 0.49, 0.49, 0.49, 0.49], &mut c)?; // the third
    /// assert_eq!((c[0].deg().0, c[0].held, report.held), (0.0, false, 0)); // safe
    /// # Ok::<(), phalanx_glove::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] beyond [`MAX_FAULT_HOLD_FRAMES`].
    pub fn with_fault_hold(mut self, frames: u32) -> Result<Self> {
        check::in_range(
            "fault_hold_frames",
            f64::from(frames),
            (0.0, f64::from(MAX_FAULT_HOLD_FRAMES)),
            "must be at most MAX_FAULT_HOLD_FRAMES (1000)",
        )?;
        self.fault_hold_frames = frames;
        Ok(self)
    }

    /// How many frames of bad input an output holds its last good
    /// command for ([`HandMapping::with_fault_hold`]).
    pub fn fault_hold_frames(&self) -> u32 {
        self.fault_hold_frames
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
            OutputSource::Channel { model, .. } => Some(model),
            _ => None,
        }
    }

    /// The value of channel `c` after calibration; `Err` is the fault.
    #[inline]
    fn channel(
        calibration: Option<&GloveCalibration>,
        frame: &[f64],
        c: usize,
    ) -> core::result::Result<Reading, Fault> {
        let raw = *frame.get(c).ok_or(Fault::Missing)?;
        if !raw.is_finite() {
            return Err(Fault::NonFinite);
        }
        match calibration.and_then(|cal| cal.channels().get(c)) {
            Some(ch) => {
                let n = ch.normalise(raw).map_err(|_| Fault::Rejected)?;
                let (lo, hi) = ch.raw_range();
                Reading::at(n.value, (raw - lo) / (hi - lo))
            }
            None => Ok(Reading::plain(raw)),
        }
    }

    /// Maps one frame into `commands`, one per output. Every command is
    /// inside its electrical limits whatever the frame holds; bad channels
    /// give the safe value and a [`Fault`].
    ///
    /// ```
    /// use phalanx_glove::{Command, presets::inmoov};
    /// let mut hand = inmoov::mapping();
    /// let mut commands = [Command::default(); 5];
    /// // Flex voltages thumb to little: a flat hand, then a NaN thumb.
    /// hand.apply(&[0.62, 0.62, 0.58, 0.62, 0.52], &mut commands)?;
    /// assert!(commands.iter().all(|c| c.deg().0 == 0.0 && c.pulse_us == Some(500.0)));
    /// let report = hand.apply(&[f64::NAN, 0.62, 0.58, 0.62, 0.52], &mut commands)?;
    /// assert_eq!(report.faults, 1);
    /// assert!(commands[0].held && commands[0].deg().0 == 0.0); // the last good value
    /// # Ok::<(), phalanx_glove::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when `commands` does not have one slot per
    /// output (nothing is written then).
    pub fn apply(&mut self, frame: &[f64], commands: &mut [Command]) -> Result<FrameReport> {
        self.check_slots(commands)?;
        let calibration = self.calibration.as_ref();
        if let Some(l) = self.learned.as_mut() {
            l.update(|c| Self::channel(calibration, frame, c).ok().map(|r| r.value));
        }
        let mut hold = core::mem::take(&mut self.hold);
        let learned = self.learned.as_ref();
        let value = |o: &OutputSpec| {
            let reading = match &o.source {
                OutputSource::Channel { channel, model } => {
                    Self::channel(calibration, frame, *channel).and_then(|r| Self::bend(model, r))
                }
                OutputSource::Learned { index } => learned
                    .and_then(|l| l.output(*index))
                    .map(Reading::plain)
                    .ok_or(Fault::Rejected),
                OutputSource::ThumbRoll(r) => {
                    let [o, k, m, s] = r.channels().map(|c| Self::channel(calibration, frame, c));
                    o.and_then(|o| {
                        let (k, m, s) = (k?, m?, s?);
                        Ok(Reading {
                            value: r.roll(o.value, k.value, m.value, s.value),
                            saturated: o.saturated || k.saturated || m.saturated || s.saturated,
                        })
                    })
                }
                OutputSource::Coupled(_) | OutputSource::Fixed(_) => return None,
            };
            Some(reading.map(|r| Reading {
                value: r.value + o.offset,
                ..r
            }))
        };
        let report = self.run(commands, value, Some(&mut hold));
        self.hold = hold;
        Ok(report)
    }

    /// A calibrated reading through a bend model.
    #[inline]
    fn bend(model: &BendModel, r: Reading) -> core::result::Result<Reading, Fault> {
        let past = |out: core::result::Result<Reading, Fault>| {
            out.map(|o| Reading {
                saturated: o.saturated || r.saturated,
                ..o
            })
        };
        match model {
            BendModel::Identity => Ok(r),
            BendModel::Linear(m) => {
                let angle = m.angle_deg(r.value).map_err(|_| Fault::Rejected)?;
                past(Reading::at(angle, m.fraction(r.value)))
            }
            BendModel::Arcsin(m) => {
                let bend = m.bend(r.value).map_err(|_| Fault::Rejected)?;
                past(Reading::at(bend, r.value))
            }
        }
    }

    /// Commands per-finger targets (a grasp pattern, a slider of a front
    /// panel) instead of a glove frame. The output marked with each finger
    /// ([`OutputSpec::for_finger`]) takes that finger's target, converted
    /// into its unit, through the same limits and servo as a frame (the
    /// offset, which moves source values, does not apply); coupled and
    /// fixed outputs follow as they do for a frame; any other output
    /// takes its safe value with [`Fault::Missing`]. A non-finite target
    /// gives its output's safe value with [`Fault::NonFinite`].
    ///
    /// ```
    /// use phalanx_glove::{presets, Command};
    /// use phalanx_math::{Deg, Finger, Hand, Order};
    /// let hand = presets::inmoov::mapping();
    /// // C1's pattern, listed index first as Appendix C of the InMoov thesis lists it.
    /// let c1 = Hand::from_order(Order::AppendixC, [53.0, 105.0, 85.0, 30.0, 70.0]).map(Deg);
    /// let mut commands = [Command::default(); 5];
    /// hand.command_fingers(&c1, &mut commands)?;
    /// let thumb = hand.finger_output(Finger::Thumb).unwrap();
    /// assert_eq!(hand.outputs()[thumb].name(), "thumb servo");
    /// assert_eq!(commands[thumb].deg(), Deg(70.0));
    /// # Ok::<(), phalanx_glove::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when `commands` does not have one slot per
    /// output (nothing is written then).
    pub fn command_fingers<A: Angle>(
        &self,
        targets: &Hand<A>,
        commands: &mut [Command],
    ) -> Result<FrameReport> {
        self.check_slots(commands)?;
        let value = |o: &OutputSpec| match (o.finger, &o.source) {
            (Some(f), _) => Some(Ok(Reading::plain(targets[f].value_in(o.unit)))),
            (None, OutputSource::Coupled(_) | OutputSource::Fixed(_)) => None,
            (None, _) => Some(Err(Fault::Missing)),
        };
        Ok(self.run(commands, value, None))
    }

    /// Commands each output directly: `targets[k]` is output `k`'s value
    /// in its own unit (a front panel's slider per servo), through the same
    /// limits and servo as a frame (the offset, which moves source values,
    /// does not apply). Coupled and fixed outputs follow as they do for a
    /// frame, whatever their target; a non-finite target gives its
    /// output's safe value with [`Fault::NonFinite`].
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when `targets` or `commands` does not have
    /// one slot per output (nothing is written then).
    pub fn command_outputs(
        &self,
        targets: &[f64],
        commands: &mut [Command],
    ) -> Result<FrameReport> {
        self.check_slots(commands)?;
        check::same_len("output targets", self.outputs.len(), targets.len())?;
        let mut k = 0;
        let value = |o: &OutputSpec| {
            let target = targets.get(k).copied().unwrap_or(f64::NAN);
            k += 1;
            match o.source {
                OutputSource::Coupled(_) | OutputSource::Fixed(_) => None,
                _ => Some(Ok(Reading::plain(target))),
            }
        };
        Ok(self.run(commands, value, None))
    }

    /// The index of the output marked with `finger`, if any.
    pub fn finger_output(&self, finger: Finger) -> Option<usize> {
        self.outputs.iter().position(|o| o.finger == Some(finger))
    }

    /// The index of the output that shows how far `finger` is curled: the
    /// one marked with it (InMoov, OpenGloves servos); in a mapping that
    /// marks no finger, the output named as that finger's flexion joint
    /// of TELESAR V ([`crate::presets::telesar::FLEXION_OF_FINGER`]),
    /// whose joints each move one phalanx rather than a finger.
    ///
    /// ```
    /// use phalanx_glove::presets;
    /// use phalanx_math::Finger;
    /// let inmoov = presets::inmoov::mapping();
    /// assert_eq!(inmoov.curl_output(Finger::Index), Some(1));
    /// let telesar = presets::telesar::mapping();
    /// let k = telesar.curl_output(Finger::Index).unwrap();
    /// assert_eq!(telesar.outputs()[k].name(), "J7");
    /// ```
    pub fn curl_output(&self, finger: Finger) -> Option<usize> {
        if self.outputs.iter().any(|o| o.finger.is_some()) {
            return self.finger_output(finger);
        }
        let name = crate::presets::telesar::FLEXION_OF_FINGER[finger as usize];
        self.outputs.iter().position(|o| o.name() == name)
    }

    fn check_slots(&self, commands: &[Command]) -> Result<()> {
        if commands.len() == self.outputs.len() {
            Ok(())
        } else {
            Err(Error::LengthMismatch {
                what: "command slots",
                expected: self.outputs.len(),
                got: commands.len(),
            })
        }
    }

    /// Writes every command: `value` gives an output's value before the
    /// limits, or `None` to evaluate its coupling or fixed value (plus the
    /// offset) here. Then the limits, the safe value (or, with `hold`, the
    /// last good command for a while) and the servo pulse apply.
    fn run(
        &self,
        commands: &mut [Command],
        mut value: impl FnMut(&OutputSpec) -> Option<core::result::Result<Reading, Fault>>,
        mut hold: Option<&mut HoldState>,
    ) -> FrameReport {
        let mut report = FrameReport::default();
        for (k, o) in self.outputs.iter().enumerate() {
            let raw = value(o).unwrap_or_else(|| match (&o.source, self.masters[k]) {
                (OutputSource::Coupled(c), Some(i)) => {
                    let master = commands.get(i).map_or(f64::NAN, |m| m.value_in(o.unit));
                    Ok(Reading::plain(c.follow(master) + o.offset))
                }
                (OutputSource::Fixed(v), _) => Ok(Reading::plain(*v + o.offset)),
                _ => Err(Fault::Rejected),
            });
            let raw = match raw {
                Ok(r) if !r.value.is_finite() => Err(Fault::NonFinite),
                other => other,
            };
            let held = hold.as_deref_mut().and_then(|h| h.0.get_mut(k));
            let mut command = Command {
                unit: o.unit,
                ..Command::default()
            };
            match raw {
                Ok(r) => {
                    let (v, clamp) = o.limits.clamp(r.value);
                    (command.value, command.clamp, command.saturated) = (v, clamp, r.saturated);
                    if let Some(h) = held {
                        *h = Held {
                            last: Some(v),
                            frames: 0,
                        };
                    }
                }
                Err(fault) => {
                    command.fault = Some(fault);
                    command.value = o.safe;
                    if let Some(h) = held {
                        h.frames = h.frames.saturating_add(1);
                        if let Some(last) = h.last.filter(|_| h.frames <= self.fault_hold_frames) {
                            (command.value, command.held) = (last, true);
                        }
                    }
                }
            }
            report.clamped += usize::from(command.clamp != Clamp::None || command.saturated);
            report.faults += usize::from(command.fault.is_some());
            report.held += usize::from(command.held);
            if let Some(slot) = commands.get_mut(k) {
                *slot = Command {
                    pulse_us: o.servo.map(|s| s.pulse_us(command.deg())),
                    ..command
                };
            }
        }
        report
    }
}
