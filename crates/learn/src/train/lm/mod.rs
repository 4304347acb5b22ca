//! Levenberg–Marquardt training with the settings and stopping rules of
//! MATLAB's `trainlm`, the trainer of the extra-fingers paper (Table 2).

use crate::data::{Dataset, Split};
use crate::error::{Error, Result};
mod normal;

use crate::regressor::Regressor;
use crate::train::{
    EarlyStopping, EpochRecord, Observer, Outcome, Performance, Problem, StopReason, Trainer,
    TrainingRecord,
};
use crate::train::{StopRules, finish};
use normal::Normal;
use phalanx_math::check;
use std::time::Instant;

/// Damped steps tried in one epoch before it ends unimproved; the next
/// epoch tries again from the damping reached.
const MAX_MU_RAISES: usize = 1000;

/// Most values of a Levenberg–Marquardt system (its Jacobian, or its normal
/// matrix): 2^28, 2 GiB. Larger problems are refused before allocating;
/// train them with [`crate::Backprop`], whose memory grows with the
/// parameters alone.
pub const MAX_TRAINING_VALUES: usize = 1 << 28;

/// Levenberg–Marquardt trainer.
///
/// Each epoch forms the residual Jacobian `J` (by backpropagation, one
/// sample at a time) and tries steps `δ = −(JᵀJ + μI)⁻¹ Jᵀe`, raising `μ`
/// by `mu_inc` until a step lowers the training error, then lowering it by
/// `mu_dec`. Residuals are in target units, as MATLAB computes them
/// through the output `mapminmax`. With fewer residuals than weights (the
/// 3-24-5 net of the InMoov thesis: 140 against 221) the same step
/// is taken in the smaller dual form `δ = −Jᵀ(JJᵀ + μI)⁻¹e`. The damped
/// system is factored by Cholesky (faer); if round-off makes it indefinite,
/// a pivoted LBLᵀ factorisation solves it instead. For one hidden layer
/// under a purelin output layer (both papers' networks) `JᵀJ` is built from
/// per-sample pieces without forming `J`, and the output-layer blocks,
/// which do not couple across outputs, are eliminated before the
/// factorisation; in the dual form `JJᵀ` is built from the same pieces.
/// Either way, the same step for a fraction of the work.
///
/// | setting | default | range | meaning |
/// | --- | --- | --- | --- |
/// | `mu` | 0.001 | > 0 | initial damping (MATLAB `trainlm` default) |
/// | `mu_dec` | 0.1 | (0, 1) | factor after a successful step |
/// | `mu_inc` | 10 | > 1 | factor after a failed step |
/// | `mu_max` | 1e10 | > `mu` | stop when `μ` passes it |
/// | `epochs` | 1000 | ≥ 0 | epoch budget (Table 2 of the extra-fingers paper) |
/// | `goal` | 0 | ≥ 0, target units² | stop at or below this performance |
/// | `min_grad` | 1e-7 | ≥ 0 | stop below this gradient norm of the performance function |
/// | `max_fail` | 6 | ≥ 1 | validation epochs without improvement before stopping |
/// | `performance` | MSE | MSE, SSE | performance function (the extra-fingers paper trains both) |
///
/// `epochs` to `performance` are the shared [`crate::StopRules`].
///
/// The step is the same for MSE and SSE; the performance function decides
/// what the goal, the gradient and the record measure. When a validation
/// set exists, the weights of its best epoch are the ones kept.
///
/// ```
/// use phalanx_learn::{LevenbergMarquardt, Performance, Trainer};
/// let lm = LevenbergMarquardt::default().with_goal(0.001)?.with_performance(Performance::Sse);
/// assert!(LevenbergMarquardt::default().with_mu(0.0).is_err());
/// # Ok::<(), phalanx_learn::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "LmData"))]
pub struct LevenbergMarquardt {
    mu: f64,
    mu_dec: f64,
    mu_inc: f64,
    mu_max: f64,
    stop: StopRules,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    LevenbergMarquardt as LmData {
        mu: f64,
        mu_dec: f64,
        mu_inc: f64,
        mu_max: f64,
        stop: StopRules,
    }
    load(d) => {
        let lm = Self {
            mu_max: check::positive("mu_max", d.mu_max)?,
            ..Self::default()
        };
        Ok(lm
            .with_mu(d.mu)?
            .with_mu_dec(d.mu_dec)?
            .with_mu_inc(d.mu_inc)?
            .with_stop_rules(d.stop))
    };
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        Self {
            mu: 1e-3,
            mu_dec: 0.1,
            mu_inc: 10.0,
            mu_max: 1e10,
            stop: StopRules::default(),
        }
    }
}

impl LevenbergMarquardt {
    /// Initial damping `μ`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 < mu < mu_max`.
    pub fn with_mu(mut self, mu: f64) -> Result<Self> {
        self.mu = check::positive("mu", mu)?;
        if mu >= self.mu_max {
            return Err(Error::InvalidParameter {
                name: "mu",
                value: mu,
                reason: "must be below mu_max",
            });
        }
        Ok(self)
    }

    /// Factor applied to `μ` after a step that lowered the error.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 < mu_dec < 1`.
    pub fn with_mu_dec(mut self, mu_dec: f64) -> Result<Self> {
        if check::positive("mu_dec", mu_dec)? >= 1.0 {
            return Err(Error::InvalidParameter {
                name: "mu_dec",
                value: mu_dec,
                reason: "must be below 1",
            });
        }
        self.mu_dec = mu_dec;
        Ok(self)
    }

    /// Factor applied to `μ` after a step that did not.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `mu_inc > 1` and finite.
    pub fn with_mu_inc(mut self, mu_inc: f64) -> Result<Self> {
        if check::positive("mu_inc", mu_inc)? <= 1.0 {
            return Err(Error::InvalidParameter {
                name: "mu_inc",
                value: mu_inc,
                reason: "must be above 1",
            });
        }
        self.mu_inc = mu_inc;
        Ok(self)
    }

    /// Damping at which training gives up.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless finite and above `mu`.
    pub fn with_mu_max(mut self, mu_max: f64) -> Result<Self> {
        if check::positive("mu_max", mu_max)? <= self.mu {
            return Err(Error::InvalidParameter {
                name: "mu_max",
                value: mu_max,
                reason: "must be above mu",
            });
        }
        self.mu_max = mu_max;
        Ok(self)
    }

    /// Initial damping.
    pub fn mu(&self) -> f64 {
        self.mu
    }
}

impl Trainer for LevenbergMarquardt {
    fn stop_rules(&self) -> &StopRules {
        &self.stop
    }

    fn with_stop_rules(mut self, stop: StopRules) -> Self {
        self.stop = stop;
        self
    }

    fn train_observed(
        &self,
        model: &mut Regressor,
        data: &Dataset,
        split: &Split,
        observer: &mut dyn Observer,
    ) -> Result<TrainingRecord> {
        let began = Instant::now();
        let mut problem = Problem::new(model, data, split)?;
        let mut net = model.net().clone();
        let train = &split.train;
        let r = train.len().saturating_mul(net.outputs());
        // The Jacobian (r × p) and the normal matrix (p × p) are the largest
        // buffers of any of the systems.
        let p = net.parameter_count();
        check::size("LM Jacobian", &[r, p], MAX_TRAINING_VALUES)?;
        check::size("LM normal matrix", &[p, p], MAX_TRAINING_VALUES)?;
        let mut system = Normal::new(&net, train.len());
        let mut step = vec![0.0; net.parameter_count()];

        let mut theta = net.parameters();
        let mut candidate = theta.clone();
        let mut mu = self.mu;
        let (mut validation, mut test) = problem.held_out(&net, self.stop.performance());
        let mut early = EarlyStopping::new(validation, &theta);
        let mut epochs = Vec::with_capacity(self.stop.epochs().min(4096) + 1);
        let grad_scale = match self.stop.performance() {
            Performance::Mse => 2.0 / r as f64,
            Performance::Sse => 2.0,
        };
        let mut epoch = 0;
        let mut moved = None;
        let stop = loop {
            // Residuals e = (ŷ − y)·unit, g = Jᵀe and what the solves need.
            let sse = system.linearise(&net, &problem, train);
            if !sse.is_finite() {
                return Err(Error::NonFinite {
                    what: "training error at epoch",
                    index: epoch,
                    value: sse,
                });
            }
            let perf = self.stop.performance().of(sse, r);
            let g = system.gradient();
            let gradient = grad_scale * g.iter().map(|g| g * g).sum::<f64>().sqrt();
            let record = EpochRecord {
                epoch,
                train: perf,
                validation,
                test,
                gradient,
                mu: Some(mu),
            };
            let mu_spent = (mu > self.mu_max).then_some(StopReason::MuMax);
            let fails = early.fails;
            let end =
                self.stop
                    .end_epoch(record, &mut epochs, fails, began, mu_spent, moved, observer);
            if let Some(reason) = end {
                break reason;
            }

            // Raise mu until a step lowers the error; the count bounds the
            // loop whatever mu_inc is (the defaults need at most 13).
            let mut out_of_time = false;
            moved = Some(0.0);
            for _ in 0..MAX_MU_RAISES {
                if mu > self.mu_max {
                    break;
                }
                if self.stop.out_of_time(began) {
                    out_of_time = true;
                    break;
                }
                system.solve(mu, &mut step);
                for ((c, t), s) in candidate.iter_mut().zip(&theta).zip(&step) {
                    *c = t - s;
                }
                let lowered = net.set_parameters(&candidate).is_ok()
                    && system.sse(&net, &mut problem, train) < sse;
                if lowered {
                    moved = Some(step.iter().map(|s| s * s).sum::<f64>().sqrt());
                    core::mem::swap(&mut theta, &mut candidate);
                    mu = (mu * self.mu_dec).max(1e-20);
                    break;
                }
                mu *= self.mu_inc;
            }
            net.set_parameters(&theta)?;
            if out_of_time {
                break StopReason::MaxTime;
            }
            epoch += 1;
            (validation, test) = problem.held_out(&net, self.stop.performance());
            early.update(epoch, validation, &theta);
        };

        let (parameters, best_epoch) = if split.validation.is_empty() {
            (theta, epoch)
        } else {
            (early.best_parameters, early.best_epoch)
        };
        finish(
            model,
            data,
            split,
            self.stop.performance(),
            Outcome {
                parameters,
                epochs,
                stop,
                best_epoch,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Activation, Init, Ratios};
    use approx::assert_relative_eq;
    use phalanx_math::na::{DMatrix, DVector};

    /// A smooth 2 → 3 map on a grid.
    fn smooth(n: usize) -> Dataset {
        let mut rows = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (u, v) = (i as f64 / (n - 1) as f64, j as f64 / (n - 1) as f64);
                rows.push([
                    u,
                    v,
                    (2.0 * u).sin() + v,
                    u * v * 10.0,
                    5.0 * (u - v).tanh(),
                ]);
            }
        }
        Dataset::from_rows(2, 3, &rows).unwrap()
    }

    /// A fresh 2-4-3 model of `smooth(5)`.
    fn model(data: &Dataset) -> Regressor {
        Regressor::fitnet(data, 4, 3).unwrap()
    }

    #[test]
    fn an_observer_stops_training_from_outside() {
        use crate::{Control, Progress};
        let data = smooth(5);
        let all = Split::all(data.len()).unwrap();
        let (mut stopped, mut budget) = (model(&data), model(&data));
        let mut seen = Vec::new();
        let record = LevenbergMarquardt::default()
            .train_observed(&mut stopped, &data, &all, &mut |p: &Progress<'_>| {
                seen.push((p.record.epoch, p.record.mu, p.validation_fails));
                if p.record.epoch == 4 {
                    Control::Stop
                } else {
                    Control::Continue
                }
            })
            .unwrap();
        assert_eq!(record.stop, StopReason::Stopped);
        assert_eq!(record.epochs.len(), 5);
        assert_eq!(seen.len(), 5);
        assert!(
            seen.iter()
                .enumerate()
                .all(|(k, s)| s.0 == k && s.1.is_some())
        );
        // The same weights and history as a run with a budget of 4 epochs.
        let other = LevenbergMarquardt::default()
            .with_epochs(4)
            .unwrap()
            .train(&mut budget, &data, &all)
            .unwrap();
        assert_eq!(other.stop, StopReason::MaxEpochs);
        assert_eq!(other.epochs, record.epochs);
        assert_eq!(stopped, budget);
        // The rules win over an observer that asks to go on: the goal ends it.
        let goal = LevenbergMarquardt::default()
            .with_goal(1e9)
            .unwrap()
            .train_observed(&mut model(&data), &data, &all, &mut |_: &Progress<'_>| {
                Control::Continue
            })
            .unwrap();
        assert_eq!((goal.stop, goal.epochs.len()), (StopReason::Goal, 1));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loaded_trainers_pass_the_setters_checks() {
        let lm = LevenbergMarquardt::default()
            .with_mu(0.5)
            .unwrap()
            .with_goal(1e-3)
            .unwrap();
        let json = serde_json::to_string(&lm).unwrap();
        assert_eq!(
            serde_json::from_str::<LevenbergMarquardt>(&json).unwrap(),
            lm
        );
        let bad = json.replace("\"mu\":0.5", "\"mu\":-1.0");
        assert!(serde_json::from_str::<LevenbergMarquardt>(&bad).is_err());
        let above = json.replace("\"mu\":0.5", "\"mu\":1e11");
        assert!(serde_json::from_str::<LevenbergMarquardt>(&above).is_err());
        let goal = json.replace("\"goal\":0.001", "\"goal\":-1.0");
        assert!(serde_json::from_str::<LevenbergMarquardt>(&goal).is_err());
        let bp = crate::Backprop::default();
        let json = serde_json::to_string(&bp).unwrap();
        assert_eq!(serde_json::from_str::<crate::Backprop>(&json).unwrap(), bp);
        let wild = json.replace("\"momentum\":0.0", "\"momentum\":1.5");
        assert!(
            serde_json::from_str::<crate::Backprop>(&wild).is_err(),
            "{json}"
        );
    }

    #[test]
    fn a_damping_factor_near_one_still_ends_each_epoch() {
        // A linear net at its least-squares optimum: no step lowers the
        // error, so every epoch raises mu, by 1 + 1e-15 at a time.
        let data = Dataset::new(1, 1, vec![0.0, 1.0, 2.0, 3.0], vec![1.0, 2.9, 5.2, 6.8]).unwrap();
        let all = Split::all(data.len()).unwrap();
        let mut linear = Regressor::new(
            &data,
            &[],
            &[Activation::Purelin],
            Init::NguyenWidrow { seed: 0 },
        )
        .unwrap();
        LevenbergMarquardt::default()
            .train(&mut linear, &data, &all)
            .unwrap();
        let slow = LevenbergMarquardt::default()
            .with_mu_inc(1.0 + 1e-15)
            .unwrap()
            .with_min_grad(0.0)
            .unwrap()
            .with_epochs(3)
            .unwrap();
        let record = slow.train(&mut linear, &data, &all).unwrap();
        assert!(record.epochs.len() <= 4, "{}", record.epochs.len());
    }

    #[test]
    fn the_time_rule_stops_a_run() {
        let data = smooth(5);
        let all = Split::all(data.len()).unwrap();
        let lm = LevenbergMarquardt::default().with_time(std::time::Duration::ZERO);
        assert_eq!(lm.stop_rules().time(), Some(std::time::Duration::ZERO));
        let record = lm.train(&mut model(&data), &data, &all).unwrap();
        assert_eq!((record.stop, record.epochs.len()), (StopReason::MaxTime, 1));
    }

    #[test]
    fn linear_network_reaches_the_least_squares_solution() {
        // y = A x + b + noise, fitted by a purelin 3-2 network: LM must land
        // on the normal-equation solution of the affine fit.
        let rows: Vec<[f64; 5]> = (0..12)
            .map(|k| {
                let k = k as f64;
                let (x0, x1, x2) = ((k * 0.7).sin(), (k * 1.3).cos(), k / 11.0);
                let noise = 0.05 * (k * 2.1).sin();
                [
                    x0,
                    x1,
                    x2,
                    2.0 * x0 - x1 + 0.5 * x2 + 1.0 + noise,
                    -x0 + 3.0 * x2 - noise,
                ]
            })
            .collect();
        let data = Dataset::from_rows(3, 2, &rows).unwrap();
        let mut model = Regressor::new(
            &data,
            &[],
            &[Activation::Purelin],
            Init::Uniform {
                scale: 0.5,
                seed: 1,
            },
        )
        .unwrap();
        let record = LevenbergMarquardt::default()
            .train(&mut model, &data, &Split::all(12).unwrap())
            .unwrap();
        // Reference by the normal equations in original units.
        let design = DMatrix::from_fn(12, 4, |i, j| if j < 3 { rows[i][j] } else { 1.0 });
        for out in 0..2 {
            let y = DVector::from_fn(12, |i, _| rows[i][3 + out]);
            let coef = (design.transpose() * &design)
                .cholesky()
                .unwrap()
                .solve(&(design.transpose() * &y));
            for row in &rows {
                let want = (0..3).map(|j| coef[j] * row[j]).sum::<f64>() + coef[3];
                let got = model.predict(&row[..3]).unwrap()[out];
                assert_relative_eq!(got, want, epsilon = 1e-9);
            }
        }
        assert!(matches!(
            record.stop,
            StopReason::MinGradient | StopReason::MuMax
        ));
    }

    #[test]
    fn tansig_network_fits_a_smooth_map_and_reports_per_epoch() {
        let data = smooth(6);
        let mut model = Regressor::fitnet(&data, 8, 2).unwrap();
        let lm = LevenbergMarquardt::default()
            .with_goal(1e-6)
            .unwrap()
            .with_epochs(500)
            .unwrap();
        let record = lm
            .train(&mut model, &data, &Split::all(data.len()).unwrap())
            .unwrap();
        assert_eq!(record.stop, StopReason::Goal);
        assert!(record.best().train <= 1e-6);
        assert_eq!(record.epochs[0].epoch, 0);
        assert!(record.epochs.windows(2).all(|w| w[1].train <= w[0].train));
        assert_relative_eq!(
            record.scores.all.mse,
            record.best().train,
            max_relative = 1e-9
        );
        assert!(record.scores.all.pearson_r.unwrap() > 0.9999);
    }

    #[test]
    fn early_stopping_keeps_the_best_validation_weights() {
        // Noisy samples and a big net: validation error must rise.
        let rows: Vec<[f64; 2]> = (0..60)
            .map(|k| {
                let x = k as f64 / 59.0;
                [x, (3.0 * x).sin() + 0.3 * ((k * 7919) % 13) as f64 / 13.0]
            })
            .collect();
        let data = Dataset::from_rows(1, 1, &rows).unwrap();
        let split = Split::random(60, Ratios::default(), 3).unwrap();
        let mut model = Regressor::fitnet(&data, 20, 5).unwrap();
        let lm = LevenbergMarquardt::default().with_min_grad(0.0).unwrap();
        let record = lm.train(&mut model, &data, &split).unwrap();
        assert_eq!(record.stop, StopReason::ValidationStop);
        let best = record.best();
        let min_val = record
            .epochs
            .iter()
            .filter_map(|e| e.validation)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(best.validation, Some(min_val));
        // Six failures after the best epoch.
        assert_eq!(record.epochs.len() - 1, record.best_epoch + 6);
        // The model holds the best-validation weights, not the last ones.
        let validation = record.scores.validation.unwrap();
        assert_relative_eq!(validation.mse, min_val, max_relative = 1e-9);
    }

    #[test]
    fn sse_and_mse_take_the_same_steps() {
        let data = smooth(4);
        let base = Regressor::fitnet(&data, 3, 8).unwrap();
        let split = Split::all(data.len()).unwrap();
        let (mut a, mut b) = (base.clone(), base);
        let lm = LevenbergMarquardt::default().with_epochs(20).unwrap();
        let ra = lm.clone().train(&mut a, &data, &split).unwrap();
        let rb = lm
            .with_performance(Performance::Sse)
            .train(&mut b, &data, &split)
            .unwrap();
        let count = (data.len() * 3) as f64;
        for (x, y) in ra.epochs.iter().zip(&rb.epochs) {
            assert_relative_eq!(x.train * count, y.train, max_relative = 1e-12);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn a_time_budget_stops_the_largest_epoch_budget() {
        // A watchdog: the largest epoch budget with no other stop, on both
        // trainers, must end by the time budget with MaxTime.
        use crate::{Backprop, Update};
        let data = smooth(6);
        let split = Split::all(data.len()).unwrap();
        let budget = std::time::Duration::from_millis(100);
        let model = || Regressor::fitnet(&data, 4, 3).unwrap();
        let lm = LevenbergMarquardt::default()
            .with_epochs(crate::MAX_EPOCHS)
            .unwrap()
            .with_min_grad(0.0)
            .unwrap()
            .with_time(budget);
        let bp = Backprop::default()
            .with_update(Update::Online { seed: 1 })
            .with_epochs(crate::MAX_EPOCHS)
            .unwrap()
            .with_min_grad(0.0)
            .unwrap()
            .with_time(budget);
        let runs: [(&str, &dyn Fn() -> Result<TrainingRecord>); 2] = [
            ("LM", &|| lm.train(&mut model(), &data, &split)),
            ("backprop", &|| bp.train(&mut model(), &data, &split)),
        ];
        for (name, run) in runs {
            let began = Instant::now();
            let record = run().unwrap();
            // Ends soon after the budget (the slack covers a slow machine),
            // by the clock or, for LM, at a minimum it cannot leave.
            assert!(
                began.elapsed() < std::time::Duration::from_secs(5),
                "{name}"
            );
            assert!(
                matches!(record.stop, StopReason::MaxTime | StopReason::MuMax),
                "{name}: {:?}",
                record.stop
            );
        }
    }

    #[test]
    fn budgets_bound_every_run() {
        assert!(matches!(
            LevenbergMarquardt::default().with_epochs(crate::MAX_EPOCHS + 1),
            Err(Error::TooLarge { .. })
        ));
        // A network too large for an LM system is refused before the
        // Jacobian is allocated.
        let data = smooth(3);
        let mut wide = Regressor::fitnet(&data, 20_000, 0).unwrap();
        let split = Split::all(data.len()).unwrap();
        let r = LevenbergMarquardt::default().train(&mut wide, &data, &split);
        assert!(matches!(
            r,
            Err(Error::TooLarge {
                what: "LM normal matrix",
                ..
            })
        ));
    }

    #[test]
    fn bad_settings_and_data_are_errors() {
        let lm = LevenbergMarquardt::default();
        assert!(lm.clone().with_mu(-1.0).is_err());
        assert!(lm.clone().with_mu(f64::NAN).is_err());
        assert!(lm.clone().with_mu_dec(1.5).is_err());
        assert!(lm.clone().with_mu_inc(0.5).is_err());
        assert!(lm.clone().with_mu_max(1e-4).is_err());
        assert!(lm.clone().with_goal(-1.0).is_err());
        assert!(lm.clone().with_max_fail(0).is_err());
        let data = smooth(3);
        let mut model = Regressor::fitnet(&data, 2, 0).unwrap();
        let empty = Split {
            train: vec![],
            validation: vec![0],
            test: vec![],
        };
        assert!(matches!(
            lm.train(&mut model, &data, &empty),
            Err(Error::Empty { .. })
        ));
        let past = Split {
            train: vec![0, 99],
            validation: vec![],
            test: vec![],
        };
        assert!(matches!(
            lm.train(&mut model, &data, &past),
            Err(Error::LengthMismatch { .. })
        ));
        let other = Dataset::from_rows(1, 1, &[[0.0, 1.0], [1.0, 0.0]]).unwrap();
        assert!(matches!(
            lm.train(&mut model, &other, &Split::all(2).unwrap()),
            Err(Error::LengthMismatch { .. })
        ));
    }
}
