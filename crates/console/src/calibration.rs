//! Calibrating a glove for a hand, as the TELESAR V paper does it:
//! the min/max session of Eq. (1) (open hand and fist, then confirm or
//! redo), then the OK-sign fit of the arcsin model (section 3.3).
//!
//! [`RangeRecorder`], [`apply_ranges`], [`PoseRecorder`] and
//! [`ok_sign_fit`] are the steps, shared by `phalanx calibrate` and the
//! console; [`CalibrationFlow`] strings them together as the console's
//! state machine, driven by the page's buttons.

use crate::error::{Result, refused};
use phalanx_glove::{ArcsinBend, BendModel, HandMapping, OutputSource};
use phalanx_math::AngleUnit;
use serde::Serialize;

/// A channel's range in a calibration round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Range {
    /// The channel's name.
    pub channel: String,
    /// The lowest reading seen.
    pub min: f64,
    /// The highest reading seen.
    pub max: f64,
}

/// The lowest and highest finite reading of each channel, frame by frame,
/// in constant memory.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeRecorder {
    min: Vec<f64>,
    max: Vec<f64>,
    frames: usize,
}

impl RangeRecorder {
    /// A recorder for `channels` channels.
    pub fn new(channels: usize) -> Self {
        Self {
            min: vec![f64::INFINITY; channels],
            max: vec![f64::NEG_INFINITY; channels],
            frames: 0,
        }
    }

    /// Records a frame; NaN and infinite readings (a value the line
    /// lacked) are not ranges and are skipped, as are extra values.
    pub fn record(&mut self, frame: &[f64]) {
        for ((lo, hi), &v) in self.min.iter_mut().zip(&mut self.max).zip(frame) {
            if v.is_finite() {
                *lo = lo.min(v);
                *hi = hi.max(v);
            }
        }
        self.frames += 1;
    }

    /// Frames recorded.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Channel `k`'s range, `None` before a finite reading of it.
    pub fn range(&self, k: usize) -> Option<(f64, f64)> {
        let (lo, hi) = (*self.min.get(k)?, *self.max.get(k)?);
        (lo <= hi).then_some((lo, hi))
    }
}

/// Applies the recorded ranges to `mapping`: as its calibration (TELESAR's
/// Eq. (1)), or as the flat and bent bounds of its linear models (the
/// InMoov's Eq. (3.5)); returns the ranges applied.
///
/// # Errors
///
/// A channel that never read or moved less than its calibration's minimum
/// range (or, for a linear model, less than a twentieth of its preset span);
/// a mapping with no calibrated channels. `mapping` is unchanged then.
pub fn apply_ranges(
    mapping: &mut HandMapping,
    recorded: &RangeRecorder,
    names: &[String],
) -> Result<Vec<Range>> {
    let name = |c: usize| {
        names
            .get(c)
            .cloned()
            .unwrap_or_else(|| format!("channel {c}"))
    };
    if let Some(cal) = mapping.calibration() {
        let mut session = cal.recalibrate();
        let n = cal.channels().len();
        let mut lows = Vec::with_capacity(n);
        let mut highs = Vec::with_capacity(n);
        for c in 0..n {
            let (lo, hi) = recorded
                .range(c)
                .ok_or_else(|| refused(format!("channel {:?} never read a value", name(c))))?;
            lows.push(lo);
            highs.push(hi);
        }
        // The session keeps each channel's extremes: the two frames of
        // lows and highs give it the same ranges as every frame would.
        session.record(&lows)?;
        session.record(&highs)?;
        let cal = session.confirm()?;
        let ranges = cal
            .channels()
            .iter()
            .map(|c| Range {
                channel: c.channel().to_string(),
                min: c.raw_range().0,
                max: c.raw_range().1,
            })
            .collect();
        mapping.set_calibration(Some(cal))?;
        return Ok(ranges);
    }
    let mut ranges = Vec::new();
    let mut updates = Vec::new();
    for (k, o) in mapping.outputs().iter().enumerate() {
        let OutputSource::Channel {
            channel,
            model: BendModel::Linear(l),
        } = o.source()
        else {
            continue;
        };
        let (flat, bent) = l.bounds();
        let span = (bent - flat).abs();
        let (lo, hi) = recorded
            .range(*channel)
            .ok_or_else(|| refused(format!("channel {:?} never read a value", name(*channel))))?;
        // The sensor must sweep a twentieth of the preset's span at least.
        let moved = hi - lo;
        if moved.is_nan() || moved < 0.05 * span {
            return Err(refused(format!(
                "channel {:?} moved over {moved:?} only, less than a twentieth of its expected span {span:?}",
                name(*channel)
            )));
        }
        updates.push((k, if flat < bent { (lo, hi) } else { (hi, lo) }));
        ranges.push(Range {
            channel: name(*channel),
            min: lo,
            max: hi,
        });
    }
    if updates.is_empty() {
        return Err(refused(
            "this hand has no calibrated channels (a learned mapping reads raw readings: retrain it instead)",
        ));
    }
    let mut updated = mapping.clone();
    for (k, (flat, bent)) in updates {
        if let Some(BendModel::Linear(l)) = updated.model_mut(k) {
            l.set_bounds(flat, bent)?;
        }
    }
    *mapping = updated;
    Ok(ranges)
}

/// The mean normalised reading of each channel over a held pose, through
/// a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseRecorder {
    sums: Vec<f64>,
    counts: Vec<usize>,
}

impl PoseRecorder {
    /// A recorder for `channels` channels.
    pub fn new(channels: usize) -> Self {
        Self {
            sums: vec![0.0; channels],
            counts: vec![0; channels],
        }
    }

    /// Records a frame through `mapping`'s calibration: readings it
    /// refuses (NaN, out of range under an `Error` policy) are skipped.
    pub fn record(&mut self, mapping: &HandMapping, frame: &[f64]) {
        let Some(cal) = mapping.calibration() else {
            return;
        };
        let slots = self.sums.iter_mut().zip(&mut self.counts);
        for ((c, &v), (sum, count)) in cal.channels().iter().zip(frame).zip(slots) {
            if let Ok(n) = c.normalise(v) {
                *sum += n.value;
                *count += 1;
            }
        }
    }

    /// Channel `c`'s mean normalised reading, `None` without a valid one.
    pub fn mean(&self, c: usize) -> Option<f64> {
        let n = *self.counts.get(c)?;
        (n > 0).then(|| self.sums[c] / n as f64)
    }
}

/// Fits A and B of Eq. (4) of the TELESAR V paper for each `(output, degrees)` of the OK
/// sign, from the open pose (0°) and the OK sign; sets the arcsin models
/// (keeping their out-of-range policies) and returns `(output, A, B)`.
///
/// # Errors
///
/// A mapping without a min/max calibration, an output that reads no
/// calibrated channel or has no arcsin model, a pose with no valid reading
/// of a channel, a fit the two poses do not determine. `mapping` is
/// unchanged then.
pub fn ok_sign_fit(
    mapping: &mut HandMapping,
    angles: &[(usize, f64)],
    open: &PoseRecorder,
    ok: &PoseRecorder,
) -> Result<Vec<(String, f64, f64)>> {
    if mapping.calibration().is_none() {
        return Err(refused("the OK-sign fit needs a min/max calibration"));
    }
    let mut updated = mapping.clone();
    let mut fits = Vec::new();
    for &(k, deg) in angles {
        let o = mapping
            .outputs()
            .get(k)
            .ok_or_else(|| refused(format!("no output {k}")))?;
        let name = o.name().to_string();
        let OutputSource::Channel {
            channel,
            model: BendModel::Arcsin(old),
        } = o.source()
        else {
            return Err(refused(format!(
                "OK-sign angle for {name:?}, which has no arcsin model"
            )));
        };
        if !deg.is_finite() {
            return Err(refused(format!(
                "OK-sign angle of {name}: {deg} is not finite"
            )));
        }
        let pose_mean = |pose: &PoseRecorder, what: &str| {
            pose.mean(*channel).ok_or_else(|| {
                refused(format!(
                    "no valid reading of {name}'s channel in the {what} pose"
                ))
            })
        };
        let (n_open, n_ok) = (pose_mean(open, "open")?, pose_mean(ok, "OK-sign")?);
        let angle = AngleUnit::Deg.convert(deg, o.unit());
        let fit = ArcsinBend::fit(&[(n_open, 0.0), (n_ok, angle)]).map_err(|e| {
            refused(format!(
                "OK-sign fit of {name} (open {n_open:.3}, OK {n_ok:.3}): {e}"
            ))
        })?;
        let policy = old.policy();
        if let Some(model) = updated.model_mut(k) {
            *model = BendModel::Arcsin(fit.with_policy(policy));
        }
        fits.push((name, fit.a(), fit.b()));
    }
    *mapping = updated;
    Ok(fits)
}

/// A step of the calibration flow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Step {
    /// Not calibrating.
    Idle,
    /// Recording the ranges: the hand opens fully and makes a fist.
    Ranges,
    /// The ranges are shown: confirm them or redo.
    Review,
    /// Recording the open hand, fingers straight (the OK-sign fit's 0°).
    OpenPose,
    /// Recording the OK sign.
    OkPose,
    /// A calibrated mapping is ready.
    Done,
}

/// What the page's buttons ask of the flow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Start (or restart) recording the ranges.
    Start,
    /// End the recording of this step.
    Stop,
    /// Keep the ranges shown.
    Confirm,
    /// Record the ranges again.
    Redo,
    /// Keep the ranges and skip the OK-sign fit.
    SkipOkSign,
    /// Abandon the flow; the hand keeps its mapping.
    Cancel,
}

/// What the page shows of the flow.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlowView {
    /// The step.
    pub step: Step,
    /// What the person at the glove should do now.
    pub prompt: &'static str,
    /// Frames recorded in this step.
    pub frames: usize,
    /// The ranges: live while recording them, then as applied.
    pub ranges: Vec<Range>,
    /// The OK-sign fits, `(output, A, B)`.
    pub fits: Vec<(String, f64, f64)>,
}

/// The calibration of the TELESAR V paper as a state machine: [`Action`]s from the page
/// move it, glove frames feed it, and at [`Step::Done`] it holds the
/// calibrated mapping. Memory is constant whatever the number of frames.
#[derive(Debug, Clone)]
pub struct CalibrationFlow {
    step: Step,
    names: Vec<String>,
    ok_angles: Vec<(usize, f64)>,
    base: Option<HandMapping>,
    candidate: Option<HandMapping>,
    recorder: RangeRecorder,
    applied: Vec<Range>,
    open: PoseRecorder,
    ok: PoseRecorder,
    pose_frames: usize,
    fits: Vec<(String, f64, f64)>,
}

impl CalibrationFlow {
    /// A flow for a glove of channels `names`, with the OK-sign angles
    /// `(output, degrees)` (none skips the fit).
    pub fn new(names: Vec<String>, ok_angles: Vec<(usize, f64)>) -> Self {
        let n = names.len();
        Self {
            step: Step::Idle,
            names,
            ok_angles,
            base: None,
            candidate: None,
            recorder: RangeRecorder::new(n),
            applied: Vec::new(),
            open: PoseRecorder::new(n),
            ok: PoseRecorder::new(n),
            pose_frames: 0,
            fits: Vec::new(),
        }
    }

    /// The step.
    pub fn step(&self) -> Step {
        self.step
    }

    /// Applies `action`, calibrating from `mapping` (the hand's mapping
    /// when the flow starts). At [`Step::Done`], [`CalibrationFlow::take`]
    /// gives the result.
    ///
    /// # Errors
    ///
    /// An action the step does not take, or a failed step: ranges that
    /// did not move (back to [`Step::Idle`]), an OK-sign fit the poses do
    /// not determine (back to [`Step::OpenPose`]).
    pub fn act(&mut self, action: Action, mapping: &HandMapping) -> Result<()> {
        use Step::{Done, Idle, OkPose, OpenPose, Ranges, Review};
        match (self.step, action) {
            (_, Action::Cancel) => *self = Self::new(self.names.clone(), self.ok_angles.clone()),
            (Idle | Review | Done, Action::Start | Action::Redo) => {
                let keep = (self.names.clone(), self.ok_angles.clone());
                *self = Self::new(keep.0, keep.1);
                self.base = Some(mapping.clone());
                self.step = Ranges;
            }
            (Ranges, Action::Stop) => {
                let mut candidate = self.base.clone().unwrap_or_else(|| mapping.clone());
                match apply_ranges(&mut candidate, &self.recorder, &self.names) {
                    Ok(ranges) => {
                        self.applied = ranges;
                        self.candidate = Some(candidate);
                        self.step = Review;
                    }
                    Err(e) => {
                        self.step = Idle;
                        return Err(e);
                    }
                }
            }
            (Review, Action::Confirm) => {
                let fit = self
                    .candidate
                    .as_ref()
                    .is_some_and(|m| m.calibration().is_some());
                self.step = if fit && !self.ok_angles.is_empty() {
                    self.start_pose(OpenPose);
                    OpenPose
                } else {
                    Done
                };
            }
            (OpenPose | OkPose, Action::SkipOkSign) => self.step = Done,
            (OpenPose, Action::Stop) => {
                self.start_pose(OkPose);
                self.step = OkPose;
            }
            (OkPose, Action::Stop) => {
                let Some(candidate) = self.candidate.as_mut() else {
                    self.step = Idle;
                    return Err(refused("no ranges to fit on; start again"));
                };
                match ok_sign_fit(candidate, &self.ok_angles, &self.open, &self.ok) {
                    Ok(fits) => {
                        self.fits = fits;
                        self.step = Done;
                    }
                    Err(e) => {
                        self.start_pose(OpenPose);
                        self.step = OpenPose;
                        return Err(e);
                    }
                }
            }
            (step, action) => {
                return Err(refused(format!(
                    "calibration: {action:?} does not apply while {step:?}"
                )));
            }
        }
        Ok(())
    }

    fn start_pose(&mut self, pose: Step) {
        let n = self.names.len();
        if pose == Step::OpenPose {
            self.open = PoseRecorder::new(n);
        }
        self.ok = PoseRecorder::new(n);
        self.pose_frames = 0;
    }

    /// Feeds a glove frame to the step recording, if any.
    pub fn record(&mut self, frame: &[f64]) {
        match self.step {
            Step::Ranges => self.recorder.record(frame),
            Step::OpenPose | Step::OkPose => {
                if let Some(m) = self.candidate.as_ref() {
                    let pose = if self.step == Step::OpenPose {
                        &mut self.open
                    } else {
                        &mut self.ok
                    };
                    pose.record(m, frame);
                    self.pose_frames += 1;
                }
            }
            _ => {}
        }
    }

    /// The calibrated mapping at [`Step::Done`], once. The flow stays at
    /// [`Step::Done`], showing the ranges and fits it applied, until it
    /// starts again or is cancelled.
    pub fn take(&mut self) -> Option<HandMapping> {
        if self.step != Step::Done {
            return None;
        }
        self.base = None;
        self.candidate.take()
    }

    /// What the page shows.
    pub fn view(&self) -> FlowView {
        let (prompt, frames) = match self.step {
            Step::Idle => ("press Calibrate to start", 0),
            Step::Ranges => (
                "open your hand fully and make a fist, a few times; then Stop",
                self.recorder.frames(),
            ),
            Step::Review => ("keep these ranges, or redo them", 0),
            Step::OpenPose => (
                "hold your hand open, fingers straight; then Stop",
                self.pose_frames,
            ),
            Step::OkPose => (
                "make the OK sign: thumb and index tips touching, the other fingers along the index; then Stop",
                self.pose_frames,
            ),
            Step::Done => (
                "calibrated: the hand uses it; Save keeps it as a profile",
                0,
            ),
        };
        let ranges = if self.step == Step::Ranges {
            (0..self.names.len())
                .filter_map(|c| {
                    self.recorder.range(c).map(|(min, max)| Range {
                        channel: self.names[c].clone(),
                        min,
                        max,
                    })
                })
                .collect()
        } else {
            self.applied.clone()
        };
        FlowView {
            step: self.step,
            prompt,
            frames,
            ranges,
            fits: self.fits.clone(),
        }
    }
}
