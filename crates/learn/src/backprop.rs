//! Gradient-descent backpropagation, the learning rule of the InMoov
//! knowledge base (Eq. (2.9)-(2.14) of 002_e7a614811c84d710.txt).

use crate::data::{Dataset, Split};
use crate::error::{Error, Result};
use crate::mlp::Mlp;
use crate::regressor::Regressor;
use crate::train::{EarlyStopping, EpochRecord, Outcome, Performance, Problem, StopReason, TrainingRecord};
use crate::train::{finish, non_negative, positive};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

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
/// with momentum 0). The record and the goal use the performance function
/// in target units, like [`crate::LevenbergMarquardt`], so the two trainers
/// compare directly.
///
/// | setting | default | range | meaning |
/// | --- | --- | --- | --- |
/// | `rate` | 0.5 | > 0 | learning factor `z` (0.5 "in the general case", 002 §2.4.4) |
/// | `momentum` | 0 | [0, 1) | share of the previous step kept |
/// | `update` | batch | batch, online | when weights change |
/// | `epochs` | 1000 | ≥ 0 | epoch budget (1000 iterations in Fig. 4.10 of 002) |
/// | `goal` | 0 | ≥ 0, target units² | stop at or below this performance |
/// | `min_grad` | 1e-7 | ≥ 0 | stop below this norm of `∂E/∂θ` |
/// | `max_fail` | 6 | ≥ 1 | validation epochs without improvement before stopping |
/// | `performance` | MSE | MSE, SSE | what the record and the goal measure |
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Backprop {
    rate: f64,
    momentum: f64,
    update: Update,
    epochs: usize,
    goal: f64,
    min_grad: f64,
    max_fail: usize,
    performance: Performance,
}

impl Default for Backprop {
    fn default() -> Self {
        Self {
            rate: 0.5,
            momentum: 0.0,
            update: Update::Batch,
            epochs: 1000,
            goal: 0.0,
            min_grad: 1e-7,
            max_fail: 6,
            performance: Performance::Mse,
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
        self.rate = positive("rate", rate)?;
        Ok(self)
    }

    /// Momentum.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 ≤ momentum < 1`.
    pub fn with_momentum(mut self, momentum: f64) -> Result<Self> {
        if !(non_negative("momentum", momentum)? < 1.0) {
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

    /// Epoch budget.
    pub fn with_epochs(mut self, epochs: usize) -> Self {
        self.epochs = epochs;
        self
    }

    /// Performance goal, in the units of the performance function.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for negative or non-finite values.
    pub fn with_goal(mut self, goal: f64) -> Result<Self> {
        self.goal = non_negative("goal", goal)?;
        Ok(self)
    }

    /// Smallest gradient norm worth another epoch.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for negative or non-finite values.
    pub fn with_min_grad(mut self, min_grad: f64) -> Result<Self> {
        self.min_grad = non_negative("min_grad", min_grad)?;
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

    /// Performance function of the record and the goal.
    pub fn with_performance(mut self, performance: Performance) -> Self {
        self.performance = performance;
        self
    }

    /// Learning rate.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Epoch budget.
    pub fn epochs(&self) -> usize {
        self.epochs
    }

    /// Trains `model` on the `split` of `data`, keeping the weights of the
    /// best validation epoch when `split` has a validation set.
    ///
    /// # Errors
    ///
    /// As [`crate::LevenbergMarquardt::train`]; [`Error::NonFinite`] also
    /// when the weights diverge (too high a rate).
    pub fn train(&self, model: &mut Regressor, data: &Dataset, split: &Split) -> Result<TrainingRecord> {
        let mut problem = Problem::new(model, data, split)?;
        let mut net = model.net().clone();
        let mut batch = Batch::new(&net, split.train.len());
        let train: Vec<usize> = split.train.clone();
        let count = train.len() * net.outputs();
        let mut theta = net.parameters();
        let mut velocity = vec![0.0; theta.len()];
        let mut grad = vec![0.0; theta.len()];
        let mut rng = ChaCha8Rng::seed_from_u64(match self.update {
            Update::Online { seed } => seed,
            Update::Batch => 0,
        });
        let mut order = train.clone();

        let (mut validation, mut test) = problem.held_out(&net, self.performance);
        let mut early = EarlyStopping::new(validation, &theta);
        let mut epochs = Vec::with_capacity(self.epochs.min(1 << 20) + 1);
        let mut epoch = 0;
        let stop = loop {
            // Gradient over the whole training set at the current weights:
            // it gives the recorded performance and, for batch updates, the step.
            let sse = batch.gradient(&net, &problem, &train, &mut grad);
            if !sse.is_finite() {
                return Err(Error::NonFinite {
                    what: "training error (rate too high?)",
                    index: epoch,
                });
            }
            let perf = self.performance.of(sse, count);
            let gradient = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
            epochs.push(EpochRecord {
                epoch,
                train: perf,
                validation,
                test,
                gradient,
                mu: None,
            });
            if perf <= self.goal {
                break StopReason::Goal;
            } else if gradient < self.min_grad {
                break StopReason::MinGradient;
            } else if epoch == self.epochs {
                break StopReason::MaxEpochs;
            } else if early.fails >= self.max_fail {
                break StopReason::ValidationStop;
            }

            match self.update {
                Update::Batch => self.step(&mut theta, &mut velocity, &grad),
                Update::Online { .. } => {
                    order.shuffle(&mut rng);
                    for &i in &order {
                        batch.gradient(&net, &problem, &[i], &mut grad);
                        self.step(&mut theta, &mut velocity, &grad);
                        net.set_parameters_unchecked(&theta);
                    }
                }
            }
            net.set_parameters_unchecked(&theta);
            epoch += 1;
            if !split.validation.is_empty() || !split.test.is_empty() {
                (validation, test) = problem.held_out(&net, self.performance);
            }
            early.update(epoch, validation, &theta);
        };

        let (parameters, best_epoch) = if split.validation.is_empty() {
            (theta, epoch)
        } else {
            (early.best_parameters, early.best_epoch)
        };
        finish(model, data, split, self.performance, Outcome { parameters, epochs, stop, best_epoch })
    }

    fn step(&self, theta: &mut [f64], velocity: &mut [f64], grad: &[f64]) {
        for ((t, v), g) in theta.iter_mut().zip(velocity.iter_mut()).zip(grad) {
            *v = self.momentum * *v - self.rate * g;
            *t += *v;
        }
    }
}

/// Layer-by-layer buffers for a batch of samples (row-major, one row per
/// sample).
#[derive(Debug)]
struct Batch {
    /// `a[0]` inputs, `a[l + 1]` activations of layer `l`.
    a: Vec<Vec<f64>>,
    /// Derivative of layer `l`'s activation times the backpropagated error.
    delta: Vec<Vec<f64>>,
}

impl Batch {
    fn new(net: &Mlp, rows: usize) -> Self {
        let mut a = vec![vec![0.0; rows * net.inputs()]];
        a.extend(net.layers().iter().map(|l| vec![0.0; rows * l.outputs()]));
        let delta = net.layers().iter().map(|l| vec![0.0; rows * l.outputs()]).collect();
        Self { a, delta }
    }

    /// `∂E/∂θ` over `rows` into `grad` (parameters order); returns the sum
    /// of squared errors in target units.
    fn gradient(&mut self, net: &Mlp, problem: &Problem<'_>, rows: &[usize], grad: &mut [f64]) -> f64 {
        let n = rows.len();
        let layers = net.layers();
        let inputs = net.inputs();
        for (k, &i) in rows.iter().enumerate() {
            self.a[0][k * inputs..(k + 1) * inputs].copy_from_slice(problem.input(i));
        }
        // Forward.
        for (l, layer) in layers.iter().enumerate() {
            let (below, above) = self.a.split_at_mut(l + 1);
            let (x, out) = (&below[l], &mut above[0]);
            let (ni, no) = (layer.inputs(), layer.outputs());
            for k in 0..n {
                let xr = &x[k * ni..(k + 1) * ni];
                let zr = &mut out[k * no..(k + 1) * no];
                for ((z, w), &b) in zr.iter_mut().zip(layer.weights().chunks_exact(ni)).zip(layer.bias()) {
                    *z = layer.activation().apply(w.iter().zip(xr).fold(b, |s, (w, x)| s + w * x));
                }
            }
        }
        // Output error, δ_L = (y − t) ∘ f'_L, and the error in target units.
        let last = layers.len() - 1;
        let m = net.outputs();
        let mut sse = 0.0;
        let top = &layers[last];
        for (k, &i) in rows.iter().enumerate() {
            let target = problem.target(i);
            for o in 0..m {
                let y = self.a[last + 1][k * m + o];
                let e = y - target[o];
                sse += (e * problem.units[o]).powi(2);
                // Derivatives from the activation alone (relu's z > 0 ⇔ a > 0).
                self.delta[last][k * m + o] = e * top.activation().derivative(y, y);
            }
        }
        // Backward: gradients of each layer, then δ of the layer below.
        let scale = 1.0 / n as f64;
        let mut offset = 0;
        let offsets: Vec<usize> = layers
            .iter()
            .map(|l| {
                let o = offset;
                offset += l.weights().len() + l.bias().len();
                o
            })
            .collect();
        for l in (0..=last).rev() {
            let layer = &layers[l];
            let (ni, no) = (layer.inputs(), layer.outputs());
            let block = &mut grad[offsets[l]..offsets[l] + ni * no + no];
            block.fill(0.0);
            let (gw, gb) = block.split_at_mut(ni * no);
            let d = &self.delta[l];
            let x = &self.a[l];
            for k in 0..n {
                let dr = &d[k * no..(k + 1) * no];
                let xr = &x[k * ni..(k + 1) * ni];
                for ((g_row, b), &dj) in gw.chunks_exact_mut(ni).zip(gb.iter_mut()).zip(dr) {
                    g_row.iter_mut().zip(xr).for_each(|(g, x)| *g += dj * x);
                    *b += dj;
                }
            }
            gw.iter_mut().chain(gb.iter_mut()).for_each(|g| *g *= scale);
            if l > 0 {
                let below = &layers[l - 1];
                let (lower, upper) = self.delta.split_at_mut(l);
                let (down, up) = (&mut lower[l - 1], &upper[0]);
                for k in 0..n {
                    let dr = &up[k * no..(k + 1) * no];
                    let target = &mut down[k * ni..(k + 1) * ni];
                    target.fill(0.0);
                    for (w_row, &dj) in layer.weights().chunks_exact(ni).zip(dr) {
                        target.iter_mut().zip(w_row).for_each(|(t, w)| *t += dj * w);
                    }
                    let act = &self.a[l][k * ni..(k + 1) * ni];
                    for (t, &a) in target.iter_mut().zip(act) {
                        *t *= below.activation().derivative(a, a);
                    }
                }
            }
        }
        sse
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Activation, Init};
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
            let model = Regressor::new(&d, &[4], &acts, Init::Uniform { scale: 0.7, seed: 11 }).unwrap();
            let split = Split::all(d.len()).unwrap();
            let problem = Problem::new(&model, &d, &split).unwrap();
            let mut batch = Batch::new(model.net(), d.len());
            let mut grad = vec![0.0; model.net().parameter_count()];
            let sse = batch.gradient(model.net(), &problem, &split.train, &mut grad);
            // E = ½ mean_p Σ_j e² in scaled units, by finite differences.
            let loss = |theta: &[f64], out: &mut [f64]| {
                let mut net = model.net().clone();
                net.set_parameters(theta).unwrap();
                let mut work = net.workspace();
                let mut y = [0.0; 2];
                out[0] = (0..d.len())
                    .map(|i| {
                        net.predict_into(problem.input(i), &mut y, &mut work).unwrap();
                        y.iter().zip(problem.target(i)).map(|(a, b)| (a - b).powi(2)).sum::<f64>()
                    })
                    .sum::<f64>()
                    / (2.0 * d.len() as f64);
            };
            let numeric = central_difference_jacobian(loss, &model.net().parameters(), 1).unwrap();
            for (k, g) in grad.iter().enumerate() {
                assert_relative_eq!(*g, numeric[(0, k)], epsilon = 1e-8);
            }
            assert_relative_eq!(sse, model.scores(&d, &split.train).unwrap().sse, max_relative = 1e-12);
        }
    }

    #[test]
    fn batch_descent_lowers_the_error_and_momentum_speeds_it() {
        let d = data();
        let model = Regressor::new(&d, &[6], &[Activation::Tansig, Activation::Purelin], Init::NguyenWidrow { seed: 3 }).unwrap();
        let split = Split::all(d.len()).unwrap();
        let plain = Backprop::default().with_epochs(300);
        let (mut a, mut b) = (model.clone(), model);
        let ra = plain.clone().train(&mut a, &d, &split).unwrap();
        let rb = plain.with_momentum(0.5).unwrap().train(&mut b, &d, &split).unwrap();
        assert_eq!(ra.stop, StopReason::MaxEpochs);
        assert!(ra.epochs.windows(2).all(|w| w[1].train <= w[0].train * (1.0 + 1e-12)));
        assert!(rb.best().train < ra.best().train);
    }

    #[test]
    fn online_updates_are_reproducible_and_learn() {
        let d = data();
        let model = Regressor::new(&d, &[6], &[Activation::Tansig, Activation::Purelin], Init::NguyenWidrow { seed: 3 }).unwrap();
        let split = Split::all(d.len()).unwrap();
        let online = Backprop::default().with_rate(0.1).unwrap().with_update(Update::Online { seed: 4 }).with_epochs(200);
        let (mut a, mut b) = (model.clone(), model);
        let ra = online.train(&mut a, &d, &split).unwrap();
        let rb = online.train(&mut b, &d, &split).unwrap();
        assert_eq!(a, b);
        assert!(ra.best().train < 0.5 * ra.epochs[0].train);
        assert_eq!(ra.epochs.len(), rb.epochs.len());
    }

    #[test]
    fn divergence_and_bad_settings_are_errors() {
        assert!(Backprop::default().with_rate(0.0).is_err());
        assert!(Backprop::default().with_momentum(1.0).is_err());
        assert!(Backprop::default().with_goal(f64::NAN).is_err());
        let d = data();
        let mut model = Regressor::new(&d, &[6], &[Activation::Relu, Activation::Purelin], Init::NguyenWidrow { seed: 3 }).unwrap();
        let wild = Backprop::default().with_rate(1e6).unwrap();
        assert!(matches!(wild.train(&mut model, &d, &Split::all(d.len()).unwrap()), Err(Error::NonFinite { .. })));
    }
}
