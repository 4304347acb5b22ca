//! The live path of one frame: a glove line in, the hand's commands and
//! servo pulses out.

use crate::error::Result;
use crate::format::{GloveFormat, LineKind};
use phalanx_glove::{Command, FrameReport, HandMapping};
use phalanx_math::{AngleUnit, Deg};
use phalanx_wire::WireError;
use phalanx_wire::servo::{MAX_CHANNELS, PulseFrame};

/// A glove format and a hand mapping joined: decode a line, map it, and
/// give the servo pulses of the outputs that drive servos. Allocates
/// nothing per frame.
#[derive(Debug, Clone)]
pub struct LivePipeline {
    format: GloveFormat,
    mapping: HandMapping,
    values: Vec<f64>,
    commands: Vec<Command>,
    /// Outputs with a servo, in output order, with their pulse limits and
    /// safe pulses.
    servos: Vec<usize>,
    limits_us: Vec<(u16, u16)>,
    safe_us: Vec<u16>,
    pulses_us: Vec<f64>,
}

impl LivePipeline {
    /// Joins `format` and `mapping`.
    ///
    /// A channel the mapping reads and the format lacks is not an error
    /// here: it gives its output's safe value with a fault, frame by frame.
    ///
    /// # Errors
    ///
    /// [`crate::Error::TooLarge`] for more than 16 servo outputs.
    pub fn new(format: GloveFormat, mapping: HandMapping) -> Result<Self> {
        let servos: Vec<usize> = mapping
            .outputs()
            .iter()
            .enumerate()
            .filter(|(_, o)| o.servo().is_some())
            .map(|(k, _)| k)
            .collect();
        phalanx_math::check::size("servo outputs", &[servos.len()], MAX_CHANNELS)?;
        let (limits_us, safe_us) = servos
            .iter()
            .filter_map(|&k| servo_range(&mapping.outputs()[k]))
            .unzip();
        Ok(Self {
            limits_us,
            safe_us,
            values: vec![f64::NAN; format.channels().len()],
            commands: vec![Command::default(); mapping.outputs().len()],
            pulses_us: vec![f64::NAN; servos.len()],
            servos,
            format,
            mapping,
        })
    }

    /// The glove format.
    pub fn format(&self) -> &GloveFormat {
        &self.format
    }

    /// The hand mapping.
    pub fn mapping(&self) -> &HandMapping {
        &self.mapping
    }

    /// The mapping, to change its calibration or models at run time.
    pub fn mapping_mut(&mut self) -> &mut HandMapping {
        &mut self.mapping
    }

    /// Maps a frame of channel values (from any source).
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] for another number of values than the
    /// format's channels.
    pub fn map_values(&mut self, values: &[f64]) -> Result<FrameReport> {
        phalanx_math::check::same_len("frame values", self.values.len(), values.len())?;
        self.values.copy_from_slice(values);
        self.map_held()
    }

    /// Decodes a glove line and maps it; `Ok(None)` for a line that is not
    /// a frame (an info packet or a header).
    ///
    /// # Errors
    ///
    /// [`crate::Error::Wire`] for a malformed line; the commands keep the
    /// last frame's values then.
    pub fn map_line(&mut self, line: &[u8]) -> Result<Option<FrameReport>> {
        match self.format.decode(line, &mut self.values)? {
            LineKind::Frame => self.map_held().map(Some),
            _ => Ok(None),
        }
    }

    /// Maps the values held in `self.values` (one per channel).
    fn map_held(&mut self) -> Result<FrameReport> {
        let report = self.mapping.apply(&self.values, &mut self.commands)?;
        for (p, &k) in self.pulses_us.iter_mut().zip(&self.servos) {
            *p = self.commands[k].pulse_us.unwrap_or(f64::NAN);
        }
        Ok(report)
    }

    /// The commands of the last frame, one per output.
    pub fn commands(&self) -> &[Command] {
        &self.commands
    }

    /// The last frame's pulse widths, µs, one per servo output.
    pub fn pulses_us(&self) -> &[f64] {
        &self.pulses_us
    }

    /// The servo outputs' pulse limits, µs: each output's electrical
    /// limits as pulses of its servo.
    pub fn pulse_limits_us(&self) -> &[(u16, u16)] {
        &self.limits_us
    }

    /// The servo outputs' pulses at their safe values, µs.
    pub fn safe_pulses_us(&self) -> &[u16] {
        &self.safe_us
    }

    /// The names of the servo outputs, in pulse order.
    pub fn servo_names(&self) -> Vec<&str> {
        self.servos
            .iter()
            .map(|&k| self.mapping.outputs()[k].name())
            .collect()
    }

    /// Encodes the last frame's pulses as a servo-bridge line (the pulses
    /// rounded and clamped to the servos' limits; a NaN pulse, before the
    /// first frame, is the safe pulse); returns the bytes written.
    ///
    /// # Errors
    ///
    /// A [`WireError`] when there are no servo outputs or `out` is too
    /// short.
    pub fn encode_servo_line(&self, seq: u16, out: &mut [u8]) -> Result<usize, WireError> {
        let mut pulses = [0u16; MAX_CHANNELS];
        let servos = self
            .pulses_us
            .iter()
            .zip(self.limits_us.iter().zip(&self.safe_us));
        for ((&p, (&(lo, hi), &safe)), slot) in servos.zip(pulses.iter_mut()) {
            *slot = if p.is_finite() {
                p.round().clamp(f64::from(lo), f64::from(hi)) as u16
            } else {
                safe
            };
        }
        PulseFrame::new(seq, &pulses[..self.pulses_us.len()])?.encode(out)
    }
}

/// An output's pulse range in whole µs: its electrical limits through its
/// servo's pulse law (reversal and trim included), so that the bridge
/// clamps to what the mapping allows; and its pulse at the safe value.
fn servo_range(o: &phalanx_glove::OutputSpec) -> Option<((u16, u16), u16)> {
    let servo = o.servo()?;
    // Pulse laws are checked finite and positive; µs of a servo fit u16.
    let us = |us: f64| us.round().clamp(0.0, f64::from(u16::MAX)) as u16;
    let pulse = |v: f64| us(servo.pulse_us(Deg(o.unit().convert(v, AngleUnit::Deg))));
    let (lo, hi) = o.limits().electrical();
    let (a, b) = (pulse(lo), pulse(hi));
    let (lo, hi) = (a.min(b), a.max(b));
    Some(((lo, hi), pulse(o.safe()).clamp(lo, hi)))
}
