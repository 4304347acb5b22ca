//! The front panel of the InMoov thesis as a state: three control
//! modes, a hand-over that blends one into the other, an emergency stop, the
//! calibration flow and the profiles, all deciding one set of commands
//! that never leaves the hand's limits.

use crate::calibration::{CalibrationFlow, Step};
use crate::error::{Error, Result, refused};
use crate::message::Request;
use crate::store::ProfileStore;
use phalanx_glove::{Command, FrameReport, HandMapping, OutputSource};
use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase};
use phalanx_io::LivePipeline;
use serde::{Deserialize, Serialize};

/// Who decides the hand's commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// A slider per output, set from the page.
    Manual,
    /// The calibrated glove mapping.
    Glove,
    /// The knowledge base's grasp for a chosen object (the InMoov thesis's trained
    /// grasp knowledge).
    Network,
}

/// Whether glove frames arrive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GloveLink {
    /// No frame yet.
    Waiting,
    /// Frames arrive.
    Streaming,
    /// The port went away; the glove-mode commands hold.
    Disconnected,
}

/// Shortest and longest hand-over, seconds.
pub const HANDOVER_RANGE_S: (f64, f64) = (0.05, 60.0);

/// The most a tick advances the hand-over, seconds: a stalled caller
/// does not turn into a jump.
pub const MAX_TICK_S: f64 = 0.1;

/// The most neighbours of the grasp prediction.
pub const MAX_NEIGHBOURS: usize = 64;

/// How the console hands over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Seconds a hand-over takes: after a mode switch, a new slider value
    /// or object, a new calibration or the emergency stop's release, the
    /// commands move from where they were to the new targets over this
    /// time (a linear blend), so no output moves faster than its whole
    /// range in this time plus the new source's own motion.
    pub handover_s: f64,
    /// Neighbours of the knowledge base's grasp prediction.
    pub neighbours: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            handover_s: 1.0,
            neighbours: 3,
        }
    }
}

/// What a request did, for the page.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Reply {
    /// Done.
    Ok {
        /// What was done.
        what: String,
    },
    /// A profile was written.
    Saved {
        /// Its name.
        name: String,
        /// Its file in the server's profile folder (the folder itself is
        /// not told to pages).
        file: String,
    },
}

/// The live console: a [`LivePipeline`] for the glove, and the state that
/// decides what the hand is commanded.
///
/// Every command comes out of [`HandMapping::command_outputs`] or the
/// glove mapping itself, so it lies inside its output's electrical
/// limits whatever the page or the glove sent.
#[derive(Debug)]
pub struct Console {
    pipeline: LivePipeline,
    settings: Settings,
    channels: Vec<String>,
    mode: Mode,
    estop: bool,
    /// The hand-over's progress, 0 to 1, while one runs.
    handover: Option<f64>,
    /// The commanded values when the hand-over began.
    from: Vec<f64>,
    manual: Vec<f64>,
    network: Vec<f64>,
    object: Option<String>,
    /// The commanded value per output, in its unit, and its command.
    values: Vec<f64>,
    commands: Vec<Command>,
    targets: Vec<f64>,
    free: Vec<bool>,
    servos: Vec<usize>,
    pulses_us: Vec<f64>,
    kb: Option<(KnowledgeBase, KnnGrasp)>,
    flow: CalibrationFlow,
    store: Option<ProfileStore>,
    glove: GloveLink,
    raw: Vec<f64>,
    glove_report: FrameReport,
    frames: u64,
    generation: u64,
}

impl Console {
    /// A console on `pipeline`, starting in glove mode at every output's
    /// safe value (until the first frame), with `ok_angles`
    /// `(output, degrees)` for the calibration's OK-sign fit (none skips
    /// it).
    ///
    /// # Errors
    ///
    /// Settings outside [`HANDOVER_RANGE_S`], or neighbours outside 1 to
    /// [`MAX_NEIGHBOURS`].
    pub fn new(
        mut pipeline: LivePipeline,
        ok_angles: Vec<(usize, f64)>,
        settings: Settings,
    ) -> Result<Self> {
        let (lo, hi) = HANDOVER_RANGE_S;
        if !(lo..=hi).contains(&settings.handover_s) {
            return Err(Error::OutOfRange {
                what: "handover_s".into(),
                value: settings.handover_s,
                allowed: format!("seconds in [{lo}, {hi}]"),
            });
        }
        if !(1..=MAX_NEIGHBOURS).contains(&settings.neighbours) {
            return Err(Error::OutOfRange {
                what: "neighbours".into(),
                value: settings.neighbours as f64,
                allowed: format!("1 to {MAX_NEIGHBOURS}"),
            });
        }
        let channels = pipeline.format().channels().to_vec();
        let raw = vec![f64::NAN; channels.len()];
        // No frame yet: every glove command is its safe value, with a fault.
        pipeline.map_values(&raw)?;
        let mapping = pipeline.mapping();
        let n = mapping.outputs().len();
        let safe: Vec<f64> = mapping.outputs().iter().map(|o| o.safe()).collect();
        let mut commands = vec![Command::default(); n];
        mapping.command_outputs(&safe, &mut commands)?;
        let free = mapping
            .outputs()
            .iter()
            .map(|o| {
                !matches!(
                    o.source(),
                    OutputSource::Coupled(_) | OutputSource::Fixed(_)
                )
            })
            .collect();
        let servos: Vec<usize> = (0..n)
            .filter(|&k| mapping.outputs()[k].servo().is_some())
            .collect();
        let mut console = Self {
            flow: CalibrationFlow::new(channels.clone(), ok_angles),
            pulses_us: vec![f64::NAN; servos.len()],
            servos,
            values: safe.clone(),
            manual: safe.clone(),
            network: safe,
            targets: vec![0.0; n],
            commands,
            free,
            channels,
            pipeline,
            settings,
            mode: Mode::Glove,
            estop: false,
            handover: None,
            from: vec![0.0; n],
            object: None,
            kb: None,
            store: None,
            glove: GloveLink::Waiting,
            raw,
            glove_report: FrameReport::default(),
            frames: 0,
            generation: 0,
        };
        console.sync_values();
        Ok(console)
    }

    /// Adds the knowledge base the network mode grasps from.
    ///
    /// # Errors
    ///
    /// A base the predictor cannot be fitted to (empty, fewer records than
    /// neighbours).
    pub fn with_knowledge_base(mut self, kb: KnowledgeBase) -> Result<Self> {
        let knn = KnnGrasp::new(&kb, self.settings.neighbours)?;
        self.kb = Some((kb, knn));
        Ok(self)
    }

    /// Adds the folder profiles are saved to and loaded from.
    pub fn with_store(mut self, store: ProfileStore) -> Self {
        self.store = Some(store);
        self
    }

    /// The pipeline (the glove's mapping and its last frame).
    #[inline]
    pub fn pipeline(&self) -> &LivePipeline {
        &self.pipeline
    }

    /// Counts the mappings the console has had: it changes when a
    /// calibration or a profile replaces the mapping.
    #[inline]
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The glove channels' names.
    pub fn channels(&self) -> &[String] {
        &self.channels
    }

    /// The mode.
    #[inline]
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the emergency stop holds the commands.
    #[inline]
    pub fn estop(&self) -> bool {
        self.estop
    }

    /// Whether a hand-over is under way.
    #[inline]
    pub fn handing_over(&self) -> bool {
        self.handover.is_some()
    }

    /// The knowledge base's objects, by label.
    pub fn objects(&self) -> Vec<&str> {
        self.kb.as_ref().map_or_else(Vec::new, |(kb, _)| {
            kb.records().iter().map(|r| r.label.as_str()).collect()
        })
    }

    /// The object the network mode grasps.
    #[inline]
    pub fn object(&self) -> Option<&str> {
        self.object.as_deref()
    }

    /// The glove link.
    #[inline]
    pub fn glove(&self) -> GloveLink {
        self.glove
    }

    /// Frames the glove gave.
    #[inline]
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The last glove frame's channel values.
    #[inline]
    pub fn raw(&self) -> &[f64] {
        &self.raw
    }

    /// The last glove frame's report (faults and clamps of the glove
    /// mapping).
    pub fn glove_report(&self) -> FrameReport {
        self.glove_report
    }

    /// The calibration flow.
    #[inline]
    pub fn calibration(&self) -> &CalibrationFlow {
        &self.flow
    }

    /// The profile store, if any.
    pub fn store(&self) -> Option<&ProfileStore> {
        self.store.as_ref()
    }

    /// The commands of the last tick, one per output.
    #[inline]
    pub fn commands(&self) -> &[Command] {
        if self.follows_glove() {
            self.pipeline.commands()
        } else {
            &self.commands
        }
    }

    /// The last tick's pulses, µs, one per servo output (the
    /// [`LivePipeline::servo_names`] order); NaN for none.
    #[inline]
    pub fn pulses_us(&self) -> &[f64] {
        if self.follows_glove() {
            self.pipeline.pulses_us()
        } else {
            &self.pulses_us
        }
    }

    /// Glove mode, steady and not stopped: the glove mapping's commands
    /// are the hand's, with nothing copied.
    #[inline]
    fn follows_glove(&self) -> bool {
        self.mode == Mode::Glove && self.handover.is_none() && !self.estop
    }

    /// Makes the console's own commands the hand's current ones, before a
    /// change of state stops it following the glove.
    fn take_over(&mut self) {
        if self.follows_glove() {
            self.commands.copy_from_slice(self.pipeline.commands());
            self.sync_values();
        }
    }

    /// The values and pulses of the console's own commands.
    fn sync_values(&mut self) {
        let outputs = self.pipeline.mapping().outputs();
        for ((v, c), o) in self.values.iter_mut().zip(&self.commands).zip(outputs) {
            *v = c.value_in(o.unit());
        }
        for (p, &k) in self.pulses_us.iter_mut().zip(&self.servos) {
            *p = self.commands[k].pulse_us.unwrap_or(f64::NAN);
        }
    }

    /// A glove frame: mapped by the glove mapping (shown in every mode,
    /// commanding in glove mode) and fed to the calibration flow.
    ///
    /// # Errors
    ///
    /// A frame with another number of values than the glove's channels;
    /// nothing changes then.
    #[inline]
    pub fn glove_frame(&mut self, values: &[f64]) -> Result<FrameReport> {
        let report = self.pipeline.map_values(values)?;
        self.raw.copy_from_slice(values);
        self.glove_report = report;
        self.glove = GloveLink::Streaming;
        self.frames += 1;
        self.flow.record(values);
        Ok(report)
    }

    /// Marks the glove as gone (or back, at its next frame).
    pub fn glove_lost(&mut self) {
        self.glove = GloveLink::Disconnected;
    }

    /// Decides the commands after `dt_s` seconds: the mode's targets,
    /// blended in over [`Settings::handover_s`] after a change, or held
    /// under the emergency stop. A NaN or negative `dt_s` counts as 0, and at most
    /// [`MAX_TICK_S`] is taken.
    #[inline]
    pub fn tick(&mut self, dt_s: f64) -> &[Command] {
        if self.follows_glove() || self.estop {
            return self.commands();
        }
        let dt = if dt_s > 0.0 {
            dt_s.min(MAX_TICK_S)
        } else {
            0.0
        };
        let mapping = self.pipeline.mapping();
        let glove = self.pipeline.commands();
        match self.mode {
            Mode::Glove => {
                for ((t, c), o) in self.targets.iter_mut().zip(glove).zip(mapping.outputs()) {
                    *t = c.value_in(o.unit());
                }
            }
            Mode::Manual => self.targets.copy_from_slice(&self.manual),
            Mode::Network => self.targets.copy_from_slice(&self.network),
        }
        if let Some(progress) = self.handover {
            let progress = (progress + dt / self.settings.handover_s).min(1.0);
            let blend = self
                .values
                .iter_mut()
                .zip(self.from.iter().zip(&self.targets));
            for (v, (&from, &target)) in blend {
                *v = from + progress * (target - from);
            }
            self.handover = (progress < 1.0).then_some(progress);
        } else {
            self.values.copy_from_slice(&self.targets);
        }
        // One slot per output on both sides: cannot fail.
        let _ = mapping.command_outputs(&self.values, &mut self.commands);
        self.sync_values();
        self.commands()
    }

    /// Starts (or restarts) a hand-over from the commands of now.
    fn start_handover(&mut self) {
        self.from.copy_from_slice(&self.values);
        self.handover = Some(0.0);
    }

    /// Applies a request from the page.
    ///
    /// # Errors
    ///
    /// A value outside its output's limits, an unknown output, object or
    /// profile, a request the state refuses (anything but releasing it
    /// while the emergency stop holds, the network mode before an object
    /// is chosen, sliders outside manual mode): nothing changes then.
    pub fn handle(&mut self, request: &Request) -> Result<Reply> {
        self.take_over();
        if self.estop && !matches!(request, Request::Estop { .. }) {
            return Err(refused(
                "the emergency stop holds the hand: release it first",
            ));
        }
        let ok = |what: String| Ok(Reply::Ok { what });
        match request {
            Request::Estop { engaged } => {
                if self.estop && !engaged {
                    // Resume from the held commands, blended over the hand-over time.
                    self.start_handover();
                }
                self.estop = *engaged;
                ok(format!(
                    "emergency stop {}",
                    if *engaged { "engaged" } else { "released" }
                ))
            }
            Request::Mode { mode } => {
                if *mode == Mode::Network && self.object.is_none() {
                    return Err(refused("choose an object for the network mode first"));
                }
                if *mode != self.mode {
                    if *mode == Mode::Manual {
                        self.manual.copy_from_slice(&self.values);
                    }
                    self.mode = *mode;
                    self.start_handover();
                }
                ok(format!("{mode:?} mode"))
            }
            Request::Manual { output, value } => {
                self.check_manual(*output, *value)?;
                self.manual[*output] = *value;
                self.start_handover();
                ok(format!("output {output} = {value:?}"))
            }
            Request::Object { label } => {
                self.choose_object(label)?;
                ok(format!("object {label}"))
            }
            Request::Calibrate { action } => {
                self.flow.act(*action, self.pipeline.mapping())?;
                if self.flow.step() == Step::Done
                    && let Some(mapping) = self.flow.take()
                {
                    self.replace_mapping(mapping)?;
                }
                ok(format!("calibration {action:?}"))
            }
            Request::Save { name } => {
                let store = self
                    .store
                    .as_ref()
                    .ok_or_else(|| refused("no profile folder"))?;
                store.save(name, self.pipeline.mapping())?;
                Ok(Reply::Saved {
                    name: name.clone(),
                    file: format!("{name}.json"),
                })
            }
            Request::Load { name } => {
                let store = self
                    .store
                    .as_ref()
                    .ok_or_else(|| refused("no profile folder"))?;
                let mapping = store.load(name)?;
                self.replace_mapping(mapping)?;
                ok(format!("profile {name} loaded"))
            }
        }
    }

    fn check_manual(&self, output: usize, value: f64) -> Result<()> {
        if self.mode != Mode::Manual {
            return Err(refused("the sliders command the hand in manual mode only"));
        }
        let outputs = self.pipeline.mapping().outputs();
        let o = outputs.get(output).ok_or_else(|| Error::OutOfRange {
            what: "output".into(),
            value: output as f64,
            allowed: format!("an output number below {}", outputs.len()),
        })?;
        if !self.free[output] {
            return Err(refused(format!(
                "{} follows another output and has no slider",
                o.name()
            )));
        }
        let (lo, hi) = o.limits().electrical();
        if !(lo..=hi).contains(&value) {
            return Err(Error::OutOfRange {
                what: o.name().into(),
                value,
                allowed: format!("{:?} in [{lo}, {hi}]", o.unit()),
            });
        }
        Ok(())
    }

    fn choose_object(&mut self, label: &str) -> Result<()> {
        let (kb, knn) = self
            .kb
            .as_ref()
            .ok_or_else(|| refused("no knowledge base for the network mode"))?;
        let record = kb
            .records()
            .iter()
            .find(|r| r.label.eq_ignore_ascii_case(label))
            .ok_or_else(|| refused(format!("no object {label:?} in the knowledge base")))?;
        let prediction = knn.predict(&record.object)?;
        let mapping = self.pipeline.mapping();
        let mut commands = self.commands.clone();
        mapping.command_fingers(&prediction.angles, &mut commands)?;
        for ((t, c), o) in self
            .network
            .iter_mut()
            .zip(&commands)
            .zip(mapping.outputs())
        {
            *t = c.value_in(o.unit());
        }
        self.object = Some(record.label.clone());
        if self.mode == Mode::Network {
            self.start_handover();
        }
        Ok(())
    }

    /// Puts `mapping` in the pipeline if it drives the same outputs, and
    /// hands over to it.
    fn replace_mapping(&mut self, mapping: HandMapping) -> Result<()> {
        let same = |a: &HandMapping, b: &HandMapping| {
            a.outputs().len() == b.outputs().len()
                && a.outputs().iter().zip(b.outputs()).all(|(x, y)| {
                    x.name() == y.name()
                        && x.limits() == y.limits()
                        && x.servo().is_some() == y.servo().is_some()
                })
        };
        if !same(&mapping, self.pipeline.mapping()) {
            return Err(refused(
                "the profile drives other outputs (names or limits) than this hand",
            ));
        }
        let mut pipeline = LivePipeline::new(self.pipeline.format().clone(), mapping)?;
        // The glove mode's targets under the new mapping, from the last frame.
        pipeline.map_values(&self.raw)?;
        self.pipeline = pipeline;
        self.generation += 1;
        self.start_handover();
        Ok(())
    }
}
