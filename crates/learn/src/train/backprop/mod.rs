//! Gradient-descent backpropagation, the learning rule of the InMoov
//! knowledge base (Eq. (2.9)-(2.14) of the InMoov thesis).

use crate::data::{Dataset, Split};
use crate::error::{Error, Result};
use crate::kernel::{BLOCK, Packing, Rows, dot, outer};
use crate::mlp::{Activation, Mlp};
use crate::regressor::Regressor;
use crate::train::{EarlyStopping, EpochRecord, Outcome, Problem, TrainingRecord};
use crate::train::{Observer, StopReason, StopRules, Trainer, finish};
use phalanx_math::check;
use pulp::Simd;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

mod batch;

use batch::*;

/// When the weights change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Update {
    /// Once per epoch with the gradient over all training samples.
    #[default]
    Batch,
    /// After every sample, in an order reshuffled each epoch from `seed`.
    Online {
        /// Seed of the sample order.
        seed: u64,
    },
}

/// Gradient-descent trainer with momentum.
///
/// It descends `E = ½ · (1/N) Σ_p Σ_j (t_pj − y_pj)²` in network (scaled)
/// units, Eq. (2.9) with the customary ½, by
/// `Δθ ← momentum · Δθ − rate · ∂E/∂θ`, `θ ← θ + Δθ` (Eq. (2.11)-(2.12)
/// with momentum 0). Eq. (2.11) as printed adds `z · G` with
/// `G = ∂E/∂W` (Eq. (2.13)), which would climb the error; the text calls
/// it steepest descent, so the step here subtracts the gradient. The
/// record and the goal use the performance function
/// in target units, like [`crate::LevenbergMarquardt`], so the two trainers
/// compare directly.
///
/// | setting | default | range | meaning |
/// | --- | --- | --- | --- |
/// | `rate` | 0.5 | > 0 | learning factor `z` (0.5 "in the general case", the InMoov thesis §2.4.4) |
/// | `momentum` | 0 | [0, 1) | share of the previous step kept |
/// | `update` | batch | batch, online | when weights change |
/// | `epochs` | 1000 | ≥ 0 | epoch budget (1000 iterations in Fig. 4.10 of the InMoov thesis) |
/// | `goal` | 0 | ≥ 0, target units² | stop at or below this performance |
/// | `min_grad` | 1e-7 | ≥ 0 | stop below this norm of `∂E/∂θ` |
/// | `max_fail` | 6 | ≥ 1 | validation epochs without improvement before stopping |
/// | `performance` | MSE | MSE, SSE | what the record and the goal measure |
///
/// `epochs` to `performance` are the shared [`crate::StopRules`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "BackpropData"))]
pub struct Backprop {
    rate: f64,
    momentum: f64,
    update: Update,
    stop: StopRules,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    Backprop as BackpropData {
        rate: f64,
        momentum: f64,
        update: Update,
        stop: StopRules,
    }
    load(d) => {
        Ok(Self::default()
            .with_rate(d.rate)?
            .with_momentum(d.momentum)?
            .with_update(d.update)
            .with_stop_rules(d.stop))
    };
}

impl Default for Backprop {
    fn default() -> Self {
        Self {
            rate: 0.5,
            momentum: 0.0,
            update: Update::Batch,
            stop: StopRules::default(),
        }
    }
}

impl Backprop {
    /// Learning rate.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless positive and finite.
    pub fn with_rate(mut self, rate: f64) -> Result<Self> {
        self.rate = check::positive("rate", rate)?;
        Ok(self)
    }

    /// Momentum.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 ≤ momentum < 1`.
    pub fn with_momentum(mut self, momentum: f64) -> Result<Self> {
        if check::non_negative("momentum", momentum)? >= 1.0 {
            return Err(Error::InvalidParameter {
                name: "momentum",
                value: momentum,
                reason: "must be below 1",
            });
        }
        self.momentum = momentum;
        Ok(self)
    }

    /// Batch or online updates.
    pub fn with_update(mut self, update: Update) -> Self {
        self.update = update;
        self
    }

    /// Learning rate.
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

/// [`Error::NonFinite`] also when the weights diverge (too high a rate).
impl Trainer for Backprop {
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
        // The batch loops use pulp's vector types: pulp compiles them for
        // AVX-512, AVX2 with FMA and plain scalars, and picks at run time.
        let arch = pulp::Arch::new();
        let mut batch = Batch::new(&net, &problem, split.train.len(), arch.dispatch(Lanes));
        let train: Vec<usize> = split.train.clone();
        let count = train.len() * net.outputs();
        // The weights as the net orders them, for the record and the
        // held-out sets, and packed for the batch loops.
        let mut theta = net.parameters();
        let mut packed = batch.pack(&theta);
        let mut velocity = vec![0.0; packed.len()];
        let mut grad = vec![0.0; packed.len()];
        let mut rng = ChaCha8Rng::seed_from_u64(match self.update {
            Update::Online { seed } => seed,
            Update::Batch => 0,
        });
        let mut order = train.clone();

        let (mut validation, mut test) = problem.held_out(&net, self.stop.performance());
        let mut early = EarlyStopping::new(validation, &theta);
        let mut epochs = Vec::with_capacity(self.stop.epochs().min(1 << 20) + 1);
        let mut epoch = 0;
        // The weights before the epoch's updates, for the step the
        // observer sees and the step rule checks.
        let mut before = packed.clone();
        let mut moved = None;
        let stop = 'epochs: loop {
            // Gradient over the whole training set at the current weights:
            // it gives the recorded performance and, for batch updates, the
            // step. Batch updates load the training set once; online
            // updates overwrite it with single samples.
            let reload = epoch == 0 || matches!(self.update, Update::Online { .. });
            let sse = arch.dispatch(BatchGradient {
                batch: &mut batch,
                theta: &packed,
                problem: &problem,
                load: reload.then_some(train.as_slice()),
                grad: &mut grad,
            });
            if !sse.is_finite() {
                return Err(Error::NonFinite {
                    what: "training error (rate too high?) at epoch",
                    index: epoch,
                    value: sse,
                });
            }
            let perf = self.stop.performance().of(sse, count);
            // Four partial sums: one running sum is a chain of ~300
            // additions on net B (its packed gradient), a few per cent of an
            // epoch.
            let gradient = dot(&grad, &grad).sqrt();
            let record = EpochRecord {
                epoch,
                train: perf,
                validation,
                test,
                gradient,
                mu: None,
            };
            let fails = early.fails;
            let end = self
                .stop
                .end_epoch(record, &mut epochs, fails, began, None, moved, observer);
            if let Some(reason) = end {
                break reason;
            }
            before.copy_from_slice(&packed);

            match self.update {
                Update::Batch => arch.dispatch(self.step(&mut packed, &mut velocity, &grad)),
                Update::Online { .. } => {
                    order.shuffle(&mut rng);
                    for (k, &i) in order.iter().enumerate() {
                        // The clock is read every 256 samples: an epoch over
                        // a large set cannot overrun the time budget.
                        if k % 256 == 255 && self.stop.out_of_time(began) {
                            break 'epochs StopReason::MaxTime;
                        }
                        arch.dispatch(BatchGradient {
                            batch: &mut batch,
                            theta: &packed,
                            problem: &problem,
                            load: Some(&[i]),
                            grad: &mut grad,
                        });
                        arch.dispatch(self.step(&mut packed, &mut velocity, &grad));
                    }
                }
            }
            epoch += 1;
            let d2: f64 = packed
                .iter()
                .zip(&before)
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
            moved = Some(d2.sqrt());
            if !split.validation.is_empty() || !split.test.is_empty() {
                batch.unpack(&packed, &mut theta);
                net.set_parameters_unchecked(&theta);
                (validation, test) = problem.held_out(&net, self.stop.performance());
                early.update(epoch, validation, &theta);
            }
        };

        let (parameters, best_epoch) = if split.validation.is_empty() {
            batch.unpack(&packed, &mut theta);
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

impl Backprop {
    /// The update `Δθ ← momentum · Δθ − rate · ∂E/∂θ`, `θ ← θ + Δθ`, to
    /// run through pulp (a loop of its own would stay in SSE2).
    fn step<'a>(&self, theta: &'a mut [f64], velocity: &'a mut [f64], grad: &'a [f64]) -> Step<'a> {
        Step {
            momentum: self.momentum,
            rate: self.rate,
            theta,
            velocity,
            grad,
        }
    }
}

/// See [`Backprop::step`].
struct Step<'a> {
    momentum: f64,
    rate: f64,
    theta: &'a mut [f64],
    velocity: &'a mut [f64],
    grad: &'a [f64],
}

impl pulp::WithSimd for Step<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        // Plain arithmetic, which the compiler vectorises for the
        // instruction set pulp picked; no fused multiply-adds, so every
        // instruction set steps alike.
        for ((t, v), g) in self
            .theta
            .iter_mut()
            .zip(self.velocity.iter_mut())
            .zip(self.grad)
        {
            *v = self.momentum * *v - self.rate * g;
            *t += *v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Activation, Init, StopReason};
    use approx::assert_relative_eq;
    use phalanx_math::central_difference_jacobian;

    fn data() -> Dataset {
        let rows: Vec<[f64; 4]> = (0..15)
            .map(|k| {
                let (u, v) = ((k % 5) as f64 / 4.0, (k / 5) as f64 / 2.0);
                [u, v, (u * 3.0).sin() * 10.0 + v, u * v]
            })
            .collect();
        Dataset::from_rows(2, 2, &rows).unwrap()
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let d = data();
        for acts in [
            vec![Activation::Tansig, Activation::Purelin],
            vec![Activation::Logsig, Activation::Tansig],
            vec![Activation::Relu, Activation::Logsig],
        ] {
            let model = Regressor::new(
                &d,
                &[4],
                &acts,
                Init::Uniform {
                    scale: 0.7,
                    seed: 11,
                },
            )
            .unwrap();
            let split = Split::all(d.len()).unwrap();
            let problem = Problem::new(&model, &d, &split).unwrap();
            let arch = pulp::Arch::new();
            let mut batch = Batch::new(model.net(), &problem, d.len(), arch.dispatch(Lanes));
            let theta = model.net().parameters();
            let packed = batch.pack(&theta);
            let mut back = vec![0.0; theta.len()];
            batch.unpack(&packed, &mut back);
            assert_eq!(back, theta);
            let mut grad = vec![0.0; batch.packed_len()];
            let sse = arch.dispatch(BatchGradient {
                batch: &mut batch,
                theta: &packed,
                problem: &problem,
                load: Some(&split.train),
                grad: &mut grad,
            });
            // E = ½ mean_p Σ_j e² in scaled units, by finite differences.
            let loss = |theta: &[f64], out: &mut [f64]| {
                let mut net = model.net().clone();
                net.set_parameters(theta).unwrap();
                let mut work = net.scratch();
                let mut y = [0.0; 2];
                out[0] = (0..d.len())
                    .map(|i| {
                        net.predict_into(problem.input(i), &mut y, &mut work)
                            .unwrap();
                        y.iter()
                            .zip(problem.target(i))
                            .map(|(a, b)| (a - b).powi(2))
                            .sum::<f64>()
                    })
                    .sum::<f64>()
                    / (2.0 * d.len() as f64);
            };
            // A second call reuses the loaded batch.
            let mut again = vec![0.0; grad.len()];
            let sse_again = arch.dispatch(BatchGradient {
                batch: &mut batch,
                theta: &packed,
                problem: &problem,
                load: None,
                grad: &mut again,
            });
            assert_eq!((sse_again, &again), (sse, &grad));
            // Padding units get no gradient: packing the unpacked gradient
            // gives it back exactly.
            let mut unpacked = vec![0.0; theta.len()];
            batch.unpack(&grad, &mut unpacked);
            assert_eq!(batch.pack(&unpacked), grad);
            let numeric = central_difference_jacobian(loss, &theta, 1).unwrap();
            for (k, g) in unpacked.iter().enumerate() {
                assert_relative_eq!(*g, numeric[(0, k)], epsilon = 1e-8);
            }
            assert_relative_eq!(
                sse,
                model.scores(&d, &split.train).unwrap().sse,
                max_relative = 1e-12
            );
        }
    }

    #[test]
    fn vectorised_and_plain_gradients_agree_for_every_batch_size() {
        // The vector copy works on whole vectors of units and in blocks of
        // up to eight samples (eight inputs for the gradients); the scalar
        // copy has one lane. Batches of 1 to 40 samples (rows repeat) reach
        // every sample block; 17 hidden units make three vectors of eight
        // lanes and input blocks of 8, 8 and 1. The copies agree to
        // round-off: fused multiply-adds change the last bits.
        use pulp::WithSimd;
        let d = data();
        for (hidden, acts) in [
            (vec![7], vec![Activation::Tansig, Activation::Purelin]),
            (vec![17], vec![Activation::Tansig, Activation::Logsig]),
            (
                vec![5, 3],
                vec![Activation::Logsig, Activation::Relu, Activation::Tansig],
            ),
        ] {
            let model = Regressor::new(&d, &hidden, &acts, Init::NguyenWidrow { seed: 4 }).unwrap();
            let split = Split::all(d.len()).unwrap();
            let problem = Problem::new(&model, &d, &split).unwrap();
            let theta = model.net().parameters();
            for n in 1..=40 {
                let rows: Vec<usize> = (0..n).map(|k| (k * 7) % d.len()).collect();
                let run = |dispatch: bool| {
                    let arch = pulp::Arch::new();
                    let packing = if dispatch {
                        arch.dispatch(Lanes)
                    } else {
                        Packing::new(1)
                    };
                    let mut batch = Batch::new(model.net(), &problem, n, packing);
                    let packed = batch.pack(&theta);
                    let mut grad = vec![0.0; batch.packed_len()];
                    let op = BatchGradient {
                        batch: &mut batch,
                        theta: &packed,
                        problem: &problem,
                        load: Some(&rows),
                        grad: &mut grad,
                    };
                    let sse = if dispatch {
                        arch.dispatch(op)
                    } else {
                        op.with_simd(pulp::Scalar)
                    };
                    // Each layout back in parameter order.
                    let mut unpacked = theta.clone();
                    batch.unpack(&grad, &mut unpacked);
                    (sse, unpacked)
                };
                let ((sse_v, grad_v), (sse_s, grad_s)) = (run(true), run(false));
                assert_relative_eq!(sse_v, sse_s, max_relative = 1e-13);
                let norm = grad_s.iter().map(|g| g.abs()).fold(0.0, f64::max);
                for (v, s) in grad_v.iter().zip(&grad_s) {
                    assert!((v - s).abs() <= 1e-13 * norm, "n = {n}: {v} against {s}");
                }
            }
        }
    }

    #[test]
    fn batch_descent_lowers_the_error_and_momentum_speeds_it() {
        let d = data();
        let model = Regressor::fitnet(&d, 6, 3).unwrap();
        let split = Split::all(d.len()).unwrap();
        let plain = Backprop::default().with_epochs(300).unwrap();
        let (mut a, mut b) = (model.clone(), model);
        let ra = plain.clone().train(&mut a, &d, &split).unwrap();
        let rb = plain
            .with_momentum(0.5)
            .unwrap()
            .train(&mut b, &d, &split)
            .unwrap();
        assert_eq!(ra.stop, StopReason::MaxEpochs);
        assert!(
            ra.epochs
                .windows(2)
                .all(|w| w[1].train <= w[0].train * (1.0 + 1e-12))
        );
        assert!(rb.best().train < ra.best().train);
    }

    #[test]
    fn online_updates_are_reproducible_and_learn() {
        let d = data();
        let model = Regressor::fitnet(&d, 6, 3).unwrap();
        let split = Split::all(d.len()).unwrap();
        let online = Backprop::default()
            .with_rate(0.1)
            .unwrap()
            .with_update(Update::Online { seed: 4 })
            .with_epochs(200)
            .unwrap();
        let (mut a, mut b) = (model.clone(), model);
        let ra = online.train(&mut a, &d, &split).unwrap();
        let rb = online.train(&mut b, &d, &split).unwrap();
        assert_eq!(a, b);
        assert!(ra.best().train < 0.5 * ra.epochs[0].train);
        assert_eq!(ra.epochs.len(), rb.epochs.len());
    }

    #[test]
    fn an_observer_stops_backprop_as_an_epoch_budget_would() {
        use crate::{Control, Progress};
        let d = data();
        let all = Split::all(d.len()).unwrap();
        let fresh = || Regressor::fitnet(&d, 3, 5).unwrap();
        let (mut a, mut b) = (fresh(), fresh());
        let ra = Backprop::default()
            .train_observed(&mut a, &d, &all, &mut |p: &Progress<'_>| {
                assert_eq!(p.record.mu, None);
                if p.record.epoch == 25 {
                    Control::Stop
                } else {
                    Control::Continue
                }
            })
            .unwrap();
        let rb = Backprop::default()
            .with_epochs(25)
            .unwrap()
            .train(&mut b, &d, &all)
            .unwrap();
        assert_eq!(
            (ra.stop, rb.stop),
            (StopReason::Stopped, StopReason::MaxEpochs)
        );
        assert_eq!(ra.epochs, rb.epochs);
        assert_eq!(a, b);
    }

    #[test]
    fn divergence_and_bad_settings_are_errors() {
        assert!(Backprop::default().with_rate(0.0).is_err());
        assert!(Backprop::default().with_momentum(1.0).is_err());
        assert!(Backprop::default().with_goal(f64::NAN).is_err());
        let d = data();
        let mut model = Regressor::new(
            &d,
            &[6],
            &[Activation::Relu, Activation::Purelin],
            Init::NguyenWidrow { seed: 3 },
        )
        .unwrap();
        let wild = Backprop::default().with_rate(1e6).unwrap();
        assert!(matches!(
            wild.train(&mut model, &d, &Split::all(d.len()).unwrap()),
            Err(Error::NonFinite { .. })
        ));
    }
}
