//! What the page is sent: a hello describing the hand once, then a
//! snapshot per screen update. Numbers that are not finite are sent as
//! `null` (JSON has no NaN).

use crate::calibration::FlowView;
use crate::console::{Console, GloveLink, Mode};
use crate::robot::RobotView;
use crate::skeleton;
use phalanx_glove::{BendModel, Command, Fault, HandMapping, OutputSource};
use phalanx_math::{AngleUnit, Clamp};
use serde::Serialize;
use std::sync::Arc;

/// One output as the page draws it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputView {
    /// Its name.
    pub name: String,
    /// `deg` or `rad`.
    pub unit: &'static str,
    /// Electrical limits, in its unit.
    pub lo: f64,
    /// Electrical limits, in its unit.
    pub hi: f64,
    /// Its safe value.
    pub safe: f64,
    /// Whether it has a slider (it follows no other output).
    pub free: bool,
    /// Its finger, if it drives one.
    pub finger: Option<&'static str>,
    /// Its servo's pulse limits, µs.
    pub pulse_us: Option<(u16, u16)>,
}

/// The first message to a page: the hand, its modes and its profiles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hello {
    /// Always `hello`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// The profile's title.
    pub title: String,
    /// The glove's channels.
    pub channels: Vec<String>,
    /// The outputs, in command order.
    pub outputs: Vec<OutputView>,
    /// The knowledge base's objects.
    pub objects: Vec<String>,
    /// The saved profiles.
    pub profiles: Vec<String>,
    /// Points per finger in the snapshots' skeleton.
    pub skeleton_points: usize,
    /// The URDF robot hand the snapshots' `robot` positions are of, when
    /// one is driven.
    pub robot: Option<RobotView>,
}

impl Hello {
    /// The hello of `console`, titled `title`.
    pub fn new(console: &Console, title: &str) -> Self {
        let pipeline = console.pipeline();
        let mut limits = pipeline.pulse_limits_us().iter();
        let outputs = pipeline
            .mapping()
            .outputs()
            .iter()
            .map(|o| {
                let (lo, hi) = o.limits().electrical();
                OutputView {
                    name: o.name().to_string(),
                    unit: unit_name(o.unit()),
                    lo,
                    hi,
                    safe: o.safe(),
                    free: !matches!(
                        o.source(),
                        OutputSource::Coupled(_) | OutputSource::Fixed(_)
                    ),
                    finger: o.finger().map(|f| f.name()),
                    pulse_us: o.servo().and_then(|_| limits.next().copied()),
                }
            })
            .collect();
        Self {
            kind: "hello",
            title: title.to_string(),
            channels: console.channels().to_vec(),
            outputs,
            objects: console.objects().into_iter().map(String::from).collect(),
            profiles: console.store().map(|s| s.list()).unwrap_or_default(),
            skeleton_points: skeleton::POINTS_PER_FINGER,
            robot: None,
        }
    }
}

/// The console's state for one screen update.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Snapshot {
    /// Always `frame`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// Counts up by one per snapshot.
    pub seq: u64,
    /// Glove frames so far.
    pub frames: u64,
    /// The glove's link.
    pub glove: GloveLink,
    /// The mode.
    pub mode: Mode,
    /// Whether the emergency stop holds the hand.
    pub estop: bool,
    /// Whether a hand-over is under way.
    pub handover: bool,
    /// The network mode's object.
    pub object: Option<String>,
    /// The mapping the values came from (for [`Snapshot::derive`]),
    /// shared, replaced when the console's mapping changes.
    #[serde(skip)]
    mapping: Option<Arc<HandMapping>>,
    #[serde(skip)]
    generation: Option<u64>,
    /// The hand's and the glove mapping's commands, copied as they are.
    #[serde(skip)]
    commands: Vec<Command>,
    #[serde(skip)]
    glove_commands: Vec<Command>,
    /// The last frame's channel values.
    pub raw: Vec<f64>,
    /// Each channel from 0 (open) to 1 (bent): through the calibration, or
    /// the bounds of the linear model that reads it; `null` for a refused
    /// reading or a channel neither reads.
    pub calibrated: Vec<f64>,
    /// The glove mapping's fault per output (`missing`, `non_finite`,
    /// `rejected`, `far_out_of_range`), shown in every mode.
    pub glove_faults: Vec<Option<&'static str>>,
    /// The commanded value per output, in its unit.
    pub values: Vec<f64>,
    /// Whether the limits changed each command.
    pub clamped: Vec<bool>,
    /// Pulses per servo output, µs.
    pub pulse_us: Vec<f64>,
    /// Finger joints, metres in the hand frame, [`skeleton::POINTS_PER_FINGER`]
    /// per finger, thumb first.
    pub skeleton: Vec<[f64; 3]>,
    /// The URDF robot hand's link positions (m, its root's frame), in the
    /// order of the hello's `robot.links`; empty without a robot.
    pub robot: Vec<[f64; 3]>,
    /// The calibration flow, while it runs.
    pub calibration: Option<FlowView>,
    /// Glove frames per second, as the server measured them.
    pub rate_hz: f64,
    /// The pipeline's cost per frame, µs (median of the last second).
    pub cost_us: f64,
}

impl Default for Snapshot {
    fn default() -> Self {
        Self {
            kind: "frame",
            seq: 0,
            frames: 0,
            glove: GloveLink::Waiting,
            mode: Mode::Glove,
            estop: false,
            handover: false,
            object: None,
            mapping: None,
            generation: None,
            commands: Vec::new(),
            glove_commands: Vec::new(),
            raw: Vec::new(),
            calibrated: Vec::new(),
            glove_faults: Vec::new(),
            values: Vec::new(),
            clamped: Vec::new(),
            pulse_us: Vec::new(),
            skeleton: Vec::new(),
            robot: Vec::new(),
            calibration: None,
            rate_hz: 0.0,
            cost_us: 0.0,
        }
    }
}

impl Snapshot {
    /// Copies `console`'s state in, reusing this snapshot's buffers (no
    /// allocation once they have their size, but while calibrating or
    /// after a new mapping). The calibrated channels and the skeleton are
    /// left to [`Snapshot::derive`], which a server runs off the
    /// pipeline's thread.
    #[inline]
    pub fn update(&mut self, console: &Console) {
        self.seq += 1;
        self.frames = console.frames();
        self.glove = console.glove();
        self.mode = console.mode();
        self.estop = console.estop();
        self.handover = console.handing_over();
        if self.object.as_deref() != console.object() {
            self.object = console.object().map(String::from);
        }
        let pipeline = console.pipeline();
        let mapping = pipeline.mapping();
        if self.generation != Some(console.generation()) {
            self.generation = Some(console.generation());
            self.mapping = Some(Arc::new(mapping.clone()));
        }
        copy(&mut self.raw, console.raw());
        copy(&mut self.commands, console.commands());
        copy(&mut self.glove_commands, pipeline.commands());
        copy(&mut self.pulse_us, console.pulses_us());
        self.calibration = match console.calibration().step() {
            crate::calibration::Step::Idle => None,
            _ => Some(console.calibration().view()),
        };
    }

    /// Works out what [`Snapshot::update`] leaves: the commands' values,
    /// clamps and faults, each channel from open to bent, and the skeleton
    /// of the commanded hand.
    pub fn derive(&mut self) {
        let Some(mapping) = self.mapping.clone() else {
            return;
        };
        self.glove_faults.clear();
        self.glove_faults
            .extend(self.glove_commands.iter().map(|c| c.fault.map(fault_name)));
        self.values.clear();
        self.clamped.clear();
        for (c, o) in self.commands.iter().zip(mapping.outputs()) {
            self.values.push(c.value_in(o.unit()));
            self.clamped.push(c.clamp != Clamp::None);
        }
        self.calibrated.clear();
        self.calibrated.extend(
            self.raw
                .iter()
                .enumerate()
                .map(|(c, &v)| calibrated(&mapping, c, v)),
        );
        skeleton::fill(&mapping, &self.values, &mut self.skeleton);
    }
}

/// Channel `c`'s reading `v` from open (0) to bent (1): through the
/// mapping's calibration, or the bounds of the linear model reading it.
fn calibrated(mapping: &HandMapping, c: usize, v: f64) -> f64 {
    if let Some(cal) = mapping.calibration() {
        return cal
            .channels()
            .get(c)
            .and_then(|ch| ch.normalise(v).ok())
            .map_or(f64::NAN, |n| n.value);
    }
    mapping
        .outputs()
        .iter()
        .find_map(|o| match o.source() {
            OutputSource::Channel {
                channel,
                model: BendModel::Linear(l),
            } if *channel == c => {
                let (flat, bent) = l.bounds();
                Some((v - flat) / (bent - flat))
            }
            _ => None,
        })
        .filter(|x| x.is_finite())
        .unwrap_or(f64::NAN)
}

/// `to` becomes a copy of `from`, in its own buffer.
fn copy<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    to.extend_from_slice(from);
}

fn unit_name(unit: AngleUnit) -> &'static str {
    match unit {
        AngleUnit::Deg => "deg",
        AngleUnit::Rad => "rad",
    }
}

fn fault_name(fault: Fault) -> &'static str {
    match fault {
        Fault::Missing => "missing",
        Fault::NonFinite => "non_finite",
        Fault::Rejected => "rejected",
        Fault::FarOutOfRange => "far_out_of_range",
    }
}
