//! What every trainer shares: the performance function, the training record
//! and the scaled view of a data set.

pub(crate) mod backprop;
pub(crate) mod lm;

use crate::data::{Dataset, Split};
use crate::error::{Error, Result};
use crate::mlp::{Mlp, Scratch};
use crate::regressor::{Regressor, Scores};
use phalanx_math::check;
use std::time::{Duration, Instant};

/// The performance function a trainer reports and compares with its goal;
/// both are in target units, over every output of every sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Performance {
    /// Mean squared error, Eq. (8) of the extra-fingers paper (MATLAB `mse`).
    #[default]
    Mse,
    /// Sum of squared errors, Eq. (9) of the extra-fingers paper (MATLAB `sse`).
    Sse,
}

impl Performance {
    /// The performance of `sse` over `count` target values.
    pub(crate) fn of(self, sse: f64, count: usize) -> f64 {
        match self {
            Self::Mse => sse / count as f64,
            Self::Sse => sse,
        }
    }
}

/// Why training stopped, with MATLAB's meanings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum StopReason {
    /// Training performance at or below the goal.
    Goal,
    /// Gradient norm below `min_grad`.
    MinGradient,
    /// Validation performance failed to improve on its best `max_fail`
    /// epochs in a row.
    ValidationStop,
    /// The epoch budget is spent.
    MaxEpochs,
    /// Levenberg–Marquardt only: no step lowered the error before `mu`
    /// passed `mu_max`.
    MuMax,
    /// The wall-clock limit `time` passed (MATLAB's "Maximum time
    /// elapsed").
    MaxTime,
    /// Training performance changed by less than `min_delta` since the
    /// epoch before (LabVIEW's "min delta MSE", the InMoov thesis).
    MinDelta,
    /// The last epoch moved the weights by less than `min_step`
    /// (Euclidean norm; LabVIEW's "min step length", the InMoov thesis).
    MinStep,
    /// The observer asked to stop.
    Stopped,
}

/// The stopping rules both trainers share, with MATLAB's defaults.
///
/// | setting | default | range | meaning |
/// | --- | --- | --- | --- |
/// | `epochs` | 1000 | 0 ..= [`MAX_EPOCHS`] | epoch budget (one record is kept per epoch) |
/// | `goal` | 0 | ≥ 0, units of the performance function | stop at or below this performance |
/// | `min_grad` | 1e-7 | ≥ 0 | stop below this gradient norm |
/// | `max_fail` | 6 | ≥ 1 | validation epochs without improvement before stopping |
/// | `time` | none (MATLAB: `inf`) | s | wall-clock limit of a run |
/// | `min_delta` | 0 (off) | ≥ 0 | stop when the performance changes less than this in an epoch |
/// | `min_step` | 0 (off) | ≥ 0 | stop when an epoch moves the weights less than this (norm) |
/// | `performance` | MSE | MSE, SSE | what the goal and the record measure |
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "StopData"))]
pub struct StopRules {
    epochs: usize,
    goal: f64,
    min_grad: f64,
    max_fail: usize,
    time: Option<Duration>,
    performance: Performance,
    min_delta: f64,
    min_step: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    StopRules as StopData {
        epochs: usize,
        goal: f64,
        min_grad: f64,
        max_fail: usize,
        #[serde(default)]
        time: Option<Duration>,
        performance: Performance,
        #[serde(default)]
        min_delta: f64,
        #[serde(default)]
        min_step: f64,
    }
    load(d) => {
        let rules = Self::default()
            .with_epochs(d.epochs)?
            .with_goal(d.goal)?
            .with_min_grad(d.min_grad)?
            .with_max_fail(d.max_fail)?
            .with_min_delta(d.min_delta)?
            .with_min_step(d.min_step)?
            .with_performance(d.performance);
        Ok(match d.time {
            Some(t) => rules.with_time(t),
            None => rules,
        })
    };
}

/// Largest epoch budget: a run keeps one [`EpochRecord`] per epoch, so a
/// million epochs hold about 64 MiB of records. MATLAB's default is 1000.
pub const MAX_EPOCHS: usize = 1_000_000;

impl StopRules {
    /// Whether the run's time budget is spent; the trainers ask inside
    /// their inner loops, so one epoch cannot overrun it by much.
    pub(crate) fn out_of_time(&self, began: Instant) -> bool {
        self.time.is_some_and(|t| began.elapsed() > t)
    }
}

impl Default for StopRules {
    fn default() -> Self {
        Self {
            epochs: 1000,
            goal: 0.0,
            min_grad: 1e-7,
            max_fail: 6,
            time: None,
            performance: Performance::Mse,
            min_delta: 0.0,
            min_step: 0.0,
        }
    }
}

impl StopRules {
    /// Epoch budget.
    ///
    /// # Errors
    ///
    /// [`Error::TooLarge`] above [`MAX_EPOCHS`].
    pub fn with_epochs(mut self, epochs: usize) -> Result<Self> {
        self.epochs = check::size("epochs", &[epochs], MAX_EPOCHS)?;
        Ok(self)
    }

    /// Performance goal, in the units of the performance function.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for negative or non-finite values.
    pub fn with_goal(mut self, goal: f64) -> Result<Self> {
        self.goal = check::non_negative("goal", goal)?;
        Ok(self)
    }

    /// Smallest gradient norm worth another epoch.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for negative or non-finite values.
    pub fn with_min_grad(mut self, min_grad: f64) -> Result<Self> {
        self.min_grad = check::non_negative("min_grad", min_grad)?;
        Ok(self)
    }

    /// Validation epochs without improvement before stopping.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for 0.
    pub fn with_max_fail(mut self, max_fail: usize) -> Result<Self> {
        if max_fail == 0 {
            return Err(Error::InvalidParameter {
                name: "max_fail",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        self.max_fail = max_fail;
        Ok(self)
    }

    /// Smallest change of the training performance between epochs worth
    /// another epoch (0: off).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for negative or non-finite values.
    pub fn with_min_delta(mut self, min_delta: f64) -> Result<Self> {
        self.min_delta = check::non_negative("min_delta", min_delta)?;
        Ok(self)
    }

    /// Smallest weight step (Euclidean norm over all weights) worth
    /// another epoch (0: off).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for negative or non-finite values.
    pub fn with_min_step(mut self, min_step: f64) -> Result<Self> {
        self.min_step = check::non_negative("min_step", min_step)?;
        Ok(self)
    }

    /// The stopping criteria of the thesis's LabVIEW back-propagation
    /// panel (BP Learn, Appendix A of the InMoov thesis): MSE goal
    /// 1e-5, minimum change of MSE 1e-8, minimum step length 1e-8, at most
    /// 1000 iterations. Validation stops and the gradient rule are kept
    /// as by default.
    // The constants pass the setters' checks.
    #[allow(clippy::expect_used)]
    pub fn labview() -> Self {
        Self::default()
            .with_epochs(1000)
            .and_then(|s| s.with_goal(1e-5))
            .and_then(|s| s.with_min_delta(1e-8))
            .and_then(|s| s.with_min_step(1e-8))
            .expect("LabVIEW's criteria are valid")
    }

    /// Smallest change of performance between epochs (0: off).
    pub fn min_delta(&self) -> f64 {
        self.min_delta
    }

    /// Smallest weight step (0: off).
    pub fn min_step(&self) -> f64 {
        self.min_step
    }

    /// Wall-clock limit of a run (MATLAB's `time`).
    pub fn with_time(mut self, time: Duration) -> Self {
        self.time = Some(time);
        self
    }

    /// Performance function of the goal and the record.
    pub fn with_performance(mut self, performance: Performance) -> Self {
        self.performance = performance;
        self
    }

    /// Epoch budget.
    pub fn epochs(&self) -> usize {
        self.epochs
    }

    /// Performance goal.
    pub fn goal(&self) -> f64 {
        self.goal
    }

    /// Smallest gradient norm worth another epoch.
    pub fn min_grad(&self) -> f64 {
        self.min_grad
    }

    /// Validation epochs without improvement before stopping.
    pub fn max_fail(&self) -> usize {
        self.max_fail
    }

    /// Performance function.
    pub fn performance(&self) -> Performance {
        self.performance
    }

    /// Wall-clock limit of a run, if any.
    pub fn time(&self) -> Option<Duration> {
        self.time
    }

    /// MATLAB's order of checks at the start of an epoch: goal, then a
    /// trainer-specific reason (`mu` past `mu_max` for LM), minimum
    /// gradient, then LabVIEW's minimum change and step (after the first
    /// epoch), epoch budget, time, validation failures.
    pub(crate) fn check(
        &self,
        progress: &Progress<'_>,
        extra: Option<StopReason>,
        previous: Option<&EpochRecord>,
    ) -> Option<StopReason> {
        let r = progress.record;
        let changed = previous.map(|p| (p.train - r.train).abs());
        if r.train <= self.goal {
            Some(StopReason::Goal)
        } else if extra.is_some() {
            extra
        } else if r.gradient < self.min_grad {
            Some(StopReason::MinGradient)
        } else if changed.is_some_and(|d| d < self.min_delta) {
            Some(StopReason::MinDelta)
        } else if progress.step.is_some_and(|s| s < self.min_step) {
            Some(StopReason::MinStep)
        } else if r.epoch == self.epochs {
            Some(StopReason::MaxEpochs)
        } else if self.time.is_some_and(|t| progress.elapsed > t) {
            Some(StopReason::MaxTime)
        } else if progress.validation_fails >= self.max_fail {
            Some(StopReason::ValidationStop)
        } else {
            None
        }
    }

    /// Ends an epoch: shows its `record` to the observer, keeps it in
    /// `epochs`, and returns why training stops here, if it does. The
    /// rules' verdict comes first (`extra` is a trainer's own reason): a
    /// run the rules end is not the observer's to continue. `step` is the
    /// norm of the weight change of the epoch before (`None` at epoch 0).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn end_epoch(
        &self,
        record: EpochRecord,
        epochs: &mut Vec<EpochRecord>,
        validation_fails: usize,
        began: Instant,
        extra: Option<StopReason>,
        step: Option<f64>,
        observer: &mut dyn Observer,
    ) -> Option<StopReason> {
        let progress = Progress {
            record: &record,
            validation_fails,
            elapsed: began.elapsed(),
            step,
        };
        let verdict = self.check(&progress, extra, epochs.last());
        let asked = observer.observe(&progress);
        epochs.push(record);
        verdict.or((asked == Control::Stop).then_some(StopReason::Stopped))
    }
}

/// What an observer sees after each epoch.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// The epoch's record: number, performance, gradient, `mu`, held-out
    /// performance.
    pub record: &'a EpochRecord,
    /// Validation epochs in a row without improvement (MATLAB's
    /// validation checks).
    pub validation_fails: usize,
    /// Time since the run began.
    pub elapsed: Duration,
    /// How far the epoch before moved the weights (Euclidean norm);
    /// `None` at epoch 0.
    pub step: Option<f64>,
}

/// An observer's answer: go on, or stop with [`StopReason::Stopped`] (the
/// kept weights are chosen as for any other stop).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Control {
    /// Train on.
    Continue,
    /// Stop after this epoch.
    Stop,
}

/// Watches a run epoch by epoch, and can stop it: a progress bar, a log, a
/// stop button. Any `FnMut(&Progress) -> Control` is one.
pub trait Observer {
    /// Called once per epoch, from epoch 0, before the epoch's step.
    fn observe(&mut self, progress: &Progress<'_>) -> Control;
}

impl<F: FnMut(&Progress<'_>) -> Control> Observer for F {
    fn observe(&mut self, progress: &Progress<'_>) -> Control {
        self(progress)
    }
}

/// A trainer of regressors: its settings and stopping rules inside, one
/// [`Trainer::train`] call, and [`Trainer::train_observed`] to watch or stop
/// a run. The stopping-rule setters are the same for every trainer.
///
/// ```
/// use phalanx_learn::{Control, Dataset, LevenbergMarquardt, Regressor, Split, StopReason, Trainer};
/// let rows: Vec<[f64; 2]> = (0..20).map(|k| { let x = k as f64 / 19.0; [x, (3.0 * x).sin()] }).collect();
/// let data = Dataset::from_rows(1, 1, &rows)?;
/// let mut model = Regressor::fitnet(&data, 4, 2)?;
/// // Stop from outside after three epochs, as a stop button would.
/// let record = LevenbergMarquardt::default().train_observed(&mut model, &data, &Split::all(data.len())?, &mut |p: &phalanx_learn::Progress| {
///     if p.record.epoch == 3 { Control::Stop } else { Control::Continue }
/// })?;
/// assert_eq!((record.stop, record.epochs.len()), (StopReason::Stopped, 4));
/// # Ok::<(), phalanx_learn::Error>(())
/// ```
pub trait Trainer: Sized {
    /// The stopping rules.
    fn stop_rules(&self) -> &StopRules;

    /// Replaces every stopping rule at once.
    fn with_stop_rules(self, stop: StopRules) -> Self;

    /// Trains `model` on the `split` of `data`, calling `observer` after
    /// each epoch; keeps the weights of the best validation epoch when
    /// `split` has a validation set.
    ///
    /// # Errors
    ///
    /// Shape errors when `data` does not match `model` or `split` indexes
    /// past `data`, [`Error::Empty`] for an empty training set, and
    /// [`Error::NonFinite`] when the error becomes non-finite.
    fn train_observed(
        &self,
        model: &mut Regressor,
        data: &Dataset,
        split: &Split,
        observer: &mut dyn Observer,
    ) -> Result<TrainingRecord>;

    /// [`Trainer::train_observed`] without an observer.
    ///
    /// # Errors
    ///
    /// As [`Trainer::train_observed`].
    fn train(
        &self,
        model: &mut Regressor,
        data: &Dataset,
        split: &Split,
    ) -> Result<TrainingRecord> {
        self.train_observed(model, data, split, &mut |_: &Progress<'_>| {
            Control::Continue
        })
    }

    /// Epoch budget ([`StopRules::with_epochs`]).
    ///
    /// # Errors
    ///
    /// As [`StopRules::with_epochs`].
    fn with_epochs(self, epochs: usize) -> Result<Self> {
        let stop = self.stop_rules().with_epochs(epochs)?;
        Ok(self.with_stop_rules(stop))
    }

    /// Performance goal ([`StopRules::with_goal`]).
    ///
    /// # Errors
    ///
    /// As [`StopRules::with_goal`].
    fn with_goal(self, goal: f64) -> Result<Self> {
        let stop = self.stop_rules().with_goal(goal)?;
        Ok(self.with_stop_rules(stop))
    }

    /// Smallest gradient norm ([`StopRules::with_min_grad`]).
    ///
    /// # Errors
    ///
    /// As [`StopRules::with_min_grad`].
    fn with_min_grad(self, min_grad: f64) -> Result<Self> {
        let stop = self.stop_rules().with_min_grad(min_grad)?;
        Ok(self.with_stop_rules(stop))
    }

    /// Validation failures before stopping ([`StopRules::with_max_fail`]).
    ///
    /// # Errors
    ///
    /// As [`StopRules::with_max_fail`].
    fn with_max_fail(self, max_fail: usize) -> Result<Self> {
        let stop = self.stop_rules().with_max_fail(max_fail)?;
        Ok(self.with_stop_rules(stop))
    }

    /// Wall-clock limit ([`StopRules::with_time`]).
    fn with_time(self, time: Duration) -> Self {
        let stop = self.stop_rules().with_time(time);
        self.with_stop_rules(stop)
    }

    /// Performance function ([`StopRules::with_performance`]).
    fn with_performance(self, performance: Performance) -> Self {
        let stop = self.stop_rules().with_performance(performance);
        self.with_stop_rules(stop)
    }

    /// Epoch budget.
    fn epochs(&self) -> usize {
        self.stop_rules().epochs()
    }

    /// Performance goal.
    fn goal(&self) -> f64 {
        self.stop_rules().goal()
    }

    /// Performance function.
    fn performance(&self) -> Performance {
        self.stop_rules().performance()
    }
}

/// The state after one epoch (epoch 0 is the initial weights).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EpochRecord {
    /// Epoch number.
    pub epoch: usize,
    /// Training performance.
    pub train: f64,
    /// Validation performance, when there is a validation set.
    pub validation: Option<f64>,
    /// Test performance, when there is a test set.
    pub test: Option<f64>,
    /// Norm of the gradient of the function the trainer descends.
    pub gradient: f64,
    /// Levenberg–Marquardt damping at this epoch (`None` for backprop).
    pub mu: Option<f64>,
}

/// Scores of the trained regressor on each subset.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SubsetScores {
    /// On the training set.
    pub train: Scores,
    /// On the validation set, if any.
    pub validation: Option<Scores>,
    /// On the test set, if any.
    pub test: Option<Scores>,
    /// On all samples.
    pub all: Scores,
}

/// The history of a training run (MATLAB's `tr`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TrainingRecord {
    /// The performance function of [`EpochRecord::train`] and the others.
    pub performance: Performance,
    /// One entry per epoch, from epoch 0.
    pub epochs: Vec<EpochRecord>,
    /// Why training stopped.
    pub stop: StopReason,
    /// The epoch whose weights were kept: the best validation epoch when
    /// there is a validation set, else the last.
    pub best_epoch: usize,
    /// Scores of the kept weights, with R per subset (Table 3 of
    /// the extra-fingers paper).
    pub scores: SubsetScores,
}

impl TrainingRecord {
    /// The record of the kept epoch.
    pub fn best(&self) -> &EpochRecord {
        &self.epochs[self.best_epoch]
    }
}

/// A data set in network units, with the split checked against it.
#[derive(Debug)]
pub(crate) struct Problem<'a> {
    pub(crate) inputs: usize,
    pub(crate) outputs: usize,
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    /// Per output: target units per network unit.
    pub(crate) units: Vec<f64>,
    pub(crate) split: &'a Split,
    work: Scratch,
    out: Vec<f64>,
}

impl<'a> Problem<'a> {
    pub(crate) fn new(model: &Regressor, data: &Dataset, split: &'a Split) -> Result<Self> {
        let (x, y) = model.scale_dataset(data)?;
        if split.train.is_empty() {
            return Err(Error::Empty {
                what: "training set",
            });
        }
        let n = data.len();
        let all = split
            .train
            .iter()
            .chain(&split.validation)
            .chain(&split.test);
        if let Some(&bad) = all.clone().find(|&&i| i >= n) {
            return Err(Error::LengthMismatch {
                what: "split index (must be below the sample count)",
                expected: n,
                got: bad,
            });
        }
        Ok(Self {
            inputs: data.inputs(),
            outputs: data.outputs(),
            x,
            y,
            units: model.output_units()?,
            split,
            work: model.scratch(),
            out: vec![0.0; data.outputs()],
        })
    }

    pub(crate) fn input(&self, i: usize) -> &[f64] {
        &self.x[i * self.inputs..(i + 1) * self.inputs]
    }

    pub(crate) fn target(&self, i: usize) -> &[f64] {
        &self.y[i * self.outputs..(i + 1) * self.outputs]
    }

    /// Sum of squared errors of `net` on `rows`, in target units.
    pub(crate) fn sse(&mut self, net: &Mlp, rows: &[usize]) -> f64 {
        let mut total = 0.0;
        for &i in rows {
            let (x, t) = (
                &self.x[i * self.inputs..(i + 1) * self.inputs],
                &self.y[i * self.outputs..],
            );
            self.work.input_mut(self.inputs).copy_from_slice(x);
            net.forward_in_place(&mut self.work);
            self.out.copy_from_slice(self.work.output(self.outputs));
            total += self
                .out
                .iter()
                .zip(t)
                .zip(&self.units)
                .map(|((y, t), u)| ((y - t) * u).powi(2))
                .sum::<f64>();
        }
        total
    }

    /// Performance on the validation and test sets (`None` when empty).
    pub(crate) fn held_out(
        &mut self,
        net: &Mlp,
        performance: Performance,
    ) -> (Option<f64>, Option<f64>) {
        let split = self.split;
        let mut perf = |rows: &[usize]| {
            (!rows.is_empty())
                .then(|| performance.of(self.sse(net, rows), rows.len() * self.outputs))
        };
        let v = perf(&split.validation);
        (v, perf(&split.test))
    }
}

/// MATLAB's validation check: counts epochs whose validation performance
/// is worse than the best so far, resets on a new best, and keeps the best
/// parameters.
#[derive(Debug)]
pub(crate) struct EarlyStopping {
    best: f64,
    pub(crate) best_epoch: usize,
    pub(crate) best_parameters: Vec<f64>,
    pub(crate) fails: usize,
}

impl EarlyStopping {
    pub(crate) fn new(validation: Option<f64>, parameters: &[f64]) -> Self {
        Self {
            best: validation.unwrap_or(f64::INFINITY),
            best_epoch: 0,
            best_parameters: parameters.to_vec(),
            fails: 0,
        }
    }

    pub(crate) fn update(&mut self, epoch: usize, validation: Option<f64>, parameters: &[f64]) {
        let Some(v) = validation else { return };
        if v < self.best {
            self.best = v;
            self.best_epoch = epoch;
            self.best_parameters.copy_from_slice(parameters);
            self.fails = 0;
        } else if v > self.best {
            self.fails += 1;
        }
    }
}

/// How a run ended, before scoring.
#[derive(Debug)]
pub(crate) struct Outcome {
    pub(crate) parameters: Vec<f64>,
    pub(crate) epochs: Vec<EpochRecord>,
    pub(crate) stop: StopReason,
    pub(crate) best_epoch: usize,
}

/// Puts the kept weights into `model` and scores every subset.
pub(crate) fn finish(
    model: &mut Regressor,
    data: &Dataset,
    split: &Split,
    performance: Performance,
    outcome: Outcome,
) -> Result<TrainingRecord> {
    model.net_mut().set_parameters(&outcome.parameters)?;
    let held = |rows: &[usize]| -> Result<Option<Scores>> {
        if rows.is_empty() {
            Ok(None)
        } else {
            model.scores(data, rows).map(Some)
        }
    };
    let all: Vec<usize> = (0..data.len()).collect();
    let scores = SubsetScores {
        train: model.scores(data, &split.train)?,
        validation: held(&split.validation)?,
        test: held(&split.test)?,
        all: model.scores(data, &all)?,
    };
    Ok(TrainingRecord {
        performance,
        epochs: outcome.epochs,
        stop: outcome.stop,
        best_epoch: outcome.best_epoch,
        scores,
    })
}
