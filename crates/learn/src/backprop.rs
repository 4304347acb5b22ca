//! Gradient-descent backpropagation, the learning rule of the InMoov
//! knowledge base (Eq. (2.9)-(2.14) of 002_e7a614811c84d710.txt).

use crate::data::{Dataset, Split};
use crate::error::{Error, Result};
use crate::mlp::{Layer, Mlp};
use crate::regressor::Regressor;
use crate::train::{EarlyStopping, EpochRecord, Outcome, Problem, TrainingRecord};
use crate::train::{StopRules, finish, non_negative, positive, stop_rule_methods};
use crate::vector::dot;
use pulp::Simd;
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
///
/// `epochs` to `performance` are the shared [`crate::StopRules`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Backprop {
    rate: f64,
    momentum: f64,
    update: Update,
    stop: StopRules,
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
        self.rate = positive("rate", rate)?;
        Ok(self)
    }

    /// Momentum.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 ≤ momentum < 1`.
    pub fn with_momentum(mut self, momentum: f64) -> Result<Self> {
        if non_negative("momentum", momentum)? >= 1.0 {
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

    stop_rule_methods!();

    /// Learning rate.
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// Trains `model` on the `split` of `data`, keeping the weights of the
    /// best validation epoch when `split` has a validation set.
    ///
    /// # Errors
    ///
    /// As [`crate::LevenbergMarquardt::train`]; [`Error::NonFinite`] also
    /// when the weights diverge (too high a rate).
    pub fn train(
        &self,
        model: &mut Regressor,
        data: &Dataset,
        split: &Split,
    ) -> Result<TrainingRecord> {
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
        // The batch loops use pulp's vector types: pulp compiles them for
        // AVX-512, AVX2 with FMA and plain scalars, and picks at run time.
        let arch = pulp::Arch::new();

        let (mut validation, mut test) = problem.held_out(&net, self.stop.performance());
        let mut early = EarlyStopping::new(validation, &theta);
        let mut epochs = Vec::with_capacity(self.stop.epochs().min(1 << 20) + 1);
        let mut epoch = 0;
        let stop = loop {
            // Gradient over the whole training set at the current weights:
            // it gives the recorded performance and, for batch updates, the
            // step. Batch updates load the training set once; online
            // updates overwrite it with single samples.
            let reload = epoch == 0 || matches!(self.update, Update::Online { .. });
            let sse = arch.dispatch(BatchGradient {
                batch: &mut batch,
                net: &net,
                theta: &theta,
                problem: &problem,
                load: reload.then_some(train.as_slice()),
                grad: &mut grad,
            });
            if !sse.is_finite() {
                return Err(Error::NonFinite {
                    what: "training error (rate too high?)",
                    index: epoch,
                });
            }
            let perf = self.stop.performance().of(sse, count);
            // Four partial sums: one running sum is a chain of 221 additions
            // on net B, a few per cent of an epoch.
            let gradient = dot(&grad, &grad).sqrt();
            epochs.push(EpochRecord {
                epoch,
                train: perf,
                validation,
                test,
                gradient,
                mu: None,
            });
            if let Some(reason) = self.stop.check(perf, None, gradient, epoch, early.fails) {
                break reason;
            }

            match self.update {
                Update::Batch => arch.dispatch(self.step(&mut theta, &mut velocity, &grad)),
                Update::Online { .. } => {
                    order.shuffle(&mut rng);
                    for &i in &order {
                        arch.dispatch(BatchGradient {
                            batch: &mut batch,
                            net: &net,
                            theta: &theta,
                            problem: &problem,
                            load: Some(&[i]),
                            grad: &mut grad,
                        });
                        arch.dispatch(self.step(&mut theta, &mut velocity, &grad));
                    }
                }
            }
            epoch += 1;
            if !split.validation.is_empty() || !split.test.is_empty() {
                net.set_parameters_unchecked(&theta);
                (validation, test) = problem.held_out(&net, self.stop.performance());
            }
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

/// Layer-by-layer buffers for a batch of samples, feature-major: row `j`
/// of a buffer holds feature `j` for every sample, so each step of the
/// forward and backward pass is a vector operation over the batch. Rows
/// are padded to whole vectors with samples of zero error, which add
/// nothing to the gradient.
#[derive(Debug)]
struct Batch {
    /// `a[0]` inputs, `a[l + 1]` activations of layer `l`.
    a: Vec<Vec<f64>>,
    /// Per layer, the error backpropagated through its activation.
    delta: Vec<Vec<f64>>,
    targets: Vec<f64>,
    /// Per layer, `Wᵀ` row-major: row `i` weighs input `i` into each unit.
    transposed: Vec<Vec<f64>>,
    /// Start of each layer in the parameter vector.
    offsets: Vec<usize>,
    /// Samples loaded by [`Batch::load`].
    rows: usize,
}

/// Rows are allocated for vectors of up to this many f64 (AVX-512).
const MAX_LANES: usize = 8;

impl Batch {
    fn new(net: &Mlp, rows: usize) -> Self {
        let width = rows.next_multiple_of(MAX_LANES);
        let layers = net.layers();
        let mut a = vec![vec![0.0; width * net.inputs()]];
        a.extend(layers.iter().map(|l| vec![0.0; width * l.outputs()]));
        let offsets = layers
            .iter()
            .scan(0, |k, l| {
                let start = *k;
                *k += l.weights().len() + l.bias().len();
                Some(start)
            })
            .collect();
        Self {
            a,
            delta: layers
                .iter()
                .map(|l| vec![0.0; width * l.outputs()])
                .collect(),
            targets: vec![0.0; width * net.outputs()],
            transposed: layers
                .iter()
                .map(|l| vec![0.0; l.weights().len()])
                .collect(),
            offsets,
            rows: 0,
        }
    }

    /// Copies the inputs and targets of `rows` into the batch, laid out for
    /// vectors of `lanes` f64.
    fn load(&mut self, problem: &Problem<'_>, rows: &[usize], lanes: usize) {
        let width = rows.len().next_multiple_of(lanes);
        for (k, &i) in rows.iter().enumerate() {
            for (j, &x) in problem.input(i).iter().enumerate() {
                self.a[0][j * width + k] = x;
            }
            for (o, &t) in problem.target(i).iter().enumerate() {
                self.targets[o * width + k] = t;
            }
        }
        self.rows = rows.len();
    }

    /// `∂E/∂θ` over the loaded rows into `grad` (parameters order); returns
    /// the sum of squared errors in target units.
    #[inline(always)]
    fn gradient<S: Simd>(
        &mut self,
        simd: S,
        net: &Mlp,
        theta: &[f64],
        problem: &Problem<'_>,
        grad: &mut [f64],
    ) -> f64 {
        let n = self.rows;
        let width = n.next_multiple_of(S::F64_LANES);
        let layers = net.layers();
        let m = net.outputs();
        // Forward: z_j = b_j + Σ_i W_ji x_i over the whole batch.
        for (l, layer) in layers.iter().enumerate() {
            let (weights, bias) = self.parameters(theta, l, layer);
            let (below, above) = self.a.split_at_mut(l + 1);
            let x = &below[l][..layer.inputs() * width];
            let out = &mut above[0][..layer.outputs() * width];
            for ((z, w), &b) in out
                .chunks_exact_mut(width)
                .zip(weights.chunks_exact(layer.inputs()))
                .zip(bias)
            {
                combine(simd, b, w, x, z);
            }
            // Every vector instruction set pulp dispatches to here has FMA.
            if S::IS_SCALAR {
                layer.activation().apply_slice(out);
            } else {
                layer.activation().apply_slice_fma(out);
            }
        }
        // Output error, δ_L = (y − t) ∘ f'_L (zero in the padding), and the
        // error in target units.
        let last = layers.len() - 1;
        let top = layers[last].activation();
        let mut sse = 0.0;
        for o in 0..m {
            let span = o * width..(o + 1) * width;
            let (y, t) = (&self.a[last + 1][span.clone()], &self.targets[span.clone()]);
            let d = &mut self.delta[last][span];
            for ((d, &y), &t) in d[..n].iter_mut().zip(y).zip(t) {
                *d = y - t;
            }
            d[n..].fill(0.0);
            sse += simd_dot(simd, d, d) * (problem.units[o] * problem.units[o]);
            top.scale_by_derivative(y, d);
        }
        // Backward: each layer's gradient, then δ of the layer below.
        let scale = 1.0 / n as f64;
        for l in (0..=last).rev() {
            let layer = &layers[l];
            let (ni, no) = (layer.inputs(), layer.outputs());
            let block = &mut grad[self.offsets[l]..self.offsets[l] + ni * no + no];
            let (gw, gb) = block.split_at_mut(ni * no);
            let d = &self.delta[l][..no * width];
            let x = &self.a[l][..ni * width];
            for ((g_row, b), dj) in gw
                .chunks_exact_mut(ni)
                .zip(gb.iter_mut())
                .zip(d.chunks_exact(width))
            {
                dots(simd, scale, dj, x, g_row);
                *b = scale * simd_sum(simd, dj);
            }
            if l > 0 {
                let (weights, _) = self.parameters(theta, l, layer);
                let t = &mut self.transposed[l];
                for (j, w) in weights.chunks_exact(ni).enumerate() {
                    for (i, &w) in w.iter().enumerate() {
                        t[i * no + j] = w;
                    }
                }
                let (lower, upper) = self.delta.split_at_mut(l);
                let (down, up) = (&mut lower[l - 1][..ni * width], &upper[0][..no * width]);
                for (t, w) in down.chunks_exact_mut(width).zip(t.chunks_exact(no)) {
                    combine(simd, 0.0, w, up, t);
                }
                layers[l - 1]
                    .activation()
                    .scale_by_derivative(&self.a[l][..ni * width], down);
            }
        }
        sse
    }

    /// Weights (row-major, one row per unit) and biases of layer `l` in
    /// the parameter vector `theta`.
    #[inline(always)]
    fn parameters<'t>(&self, theta: &'t [f64], l: usize, layer: &Layer) -> (&'t [f64], &'t [f64]) {
        let weights = layer.inputs() * layer.outputs();
        theta[self.offsets[l]..][..weights + layer.outputs()].split_at(weights)
    }
}

/// `out = bias + Σ_j weights[j] · rows[j]`, where `rows` holds
/// `weights.len()` rows of `out.len()` samples, whole vectors each.
#[inline(always)]
fn combine<S: Simd>(simd: S, bias: f64, weights: &[f64], rows: &[f64], out: &mut [f64]) {
    let (out, _) = S::as_mut_simd_f64s(out);
    let (rows, _) = S::as_simd_f64s(rows);
    let stride = out.len();
    // Up to eight vectors at a time, each in its own register: independent
    // sums hide the latency of the multiply-adds and share each broadcast
    // weight. (A match rather than a closure: a closure may be left out of
    // line, outside the vector instruction set.)
    let mut start = 0;
    while start < stride {
        let len = (stride - start).min(8);
        let out = &mut out[start..start + len];
        macro_rules! block {
            ($n:literal) => {
                out.copy_from_slice(&combine_block::<S, $n>(
                    simd, bias, weights, rows, stride, start,
                ))
            };
        }
        match len {
            1 => block!(1),
            2 => block!(2),
            3 => block!(3),
            4 => block!(4),
            5 => block!(5),
            6 => block!(6),
            7 => block!(7),
            _ => block!(8),
        }
        start += len;
    }
}

/// Vectors `start..start + N` of [`combine`], in registers.
#[inline(always)]
fn combine_block<S: Simd, const N: usize>(
    simd: S,
    bias: f64,
    weights: &[f64],
    rows: &[S::f64s],
    stride: usize,
    start: usize,
) -> [S::f64s; N] {
    let mut acc = [simd.splat_f64s(bias); N];
    // Rows by index: `chunks_exact(stride)` would divide by the stride on
    // every call, which costs as much as a few multiply-adds.
    for (j, &w) in weights.iter().enumerate() {
        let w = simd.splat_f64s(w);
        let x = &rows[j * stride + start..][..N];
        for k in 0..N {
            acc[k] = simd.mul_add_e_f64s(w, x[k], acc[k]);
        }
    }
    acc
}

/// `out[i] = scale · (x · rows[i])`, where `rows` holds `out.len()` rows
/// of `x.len()` samples, whole vectors each; one partial sum per lane.
#[inline(always)]
fn dots<S: Simd>(simd: S, scale: f64, x: &[f64], rows: &[f64], out: &mut [f64]) {
    let (x, _) = S::as_simd_f64s(x);
    let (rows, _) = S::as_simd_f64s(rows);
    // Four, two, then one row at a time, sharing the loads of `x`.
    let n = out.len();
    let mut start = 0;
    while n - start >= 4 {
        let sums = dots_block::<S, 4>(simd, x, rows, start);
        out[start..start + 4].copy_from_slice(&sums);
        start += 4;
    }
    if n - start >= 2 {
        let sums = dots_block::<S, 2>(simd, x, rows, start);
        out[start..start + 2].copy_from_slice(&sums);
        start += 2;
    }
    if start < n {
        out[start] = dots_block::<S, 1>(simd, x, rows, start)[0];
    }
    for g in out {
        *g *= scale;
    }
}

/// Rows `start..start + N` of [`dots`], in registers.
#[inline(always)]
fn dots_block<S: Simd, const N: usize>(
    simd: S,
    x: &[S::f64s],
    rows: &[S::f64s],
    start: usize,
) -> [f64; N] {
    let stride = x.len();
    let mut row = [x; N];
    for (k, row) in row.iter_mut().enumerate() {
        *row = &rows[(start + k) * stride..(start + k + 1) * stride];
    }
    let mut acc = [simd.splat_f64s(0.0); N];
    for (b, &x) in x.iter().enumerate() {
        for k in 0..N {
            acc[k] = simd.mul_add_e_f64s(x, row[k][b], acc[k]);
        }
    }
    let mut sums = [0.0; N];
    for k in 0..N {
        sums[k] = simd.reduce_sum_f64s(acc[k]);
    }
    sums
}

/// `x · y` over rows of whole vectors, one partial sum per lane.
#[inline(always)]
fn simd_dot<S: Simd>(simd: S, x: &[f64], y: &[f64]) -> f64 {
    let (x, _) = S::as_simd_f64s(x);
    let (y, _) = S::as_simd_f64s(y);
    let acc = x.iter().zip(y).fold(simd.splat_f64s(0.0), |acc, (&x, &y)| {
        simd.mul_add_e_f64s(x, y, acc)
    });
    simd.reduce_sum_f64s(acc)
}

/// `Σ x` over a row of whole vectors, one partial sum per lane.
#[inline(always)]
fn simd_sum<S: Simd>(simd: S, x: &[f64]) -> f64 {
    let (x, _) = S::as_simd_f64s(x);
    let acc = x
        .iter()
        .fold(simd.splat_f64s(0.0), |acc, &x| simd.add_f64s(acc, x));
    simd.reduce_sum_f64s(acc)
}

/// [`Batch::gradient`] as a pulp operation, so that it is compiled into
/// each instruction set pulp dispatches to (a closure would not be inlined
/// there).
struct BatchGradient<'a, 'p> {
    batch: &'a mut Batch,
    /// Shapes and activations; the weights are `theta`.
    net: &'a Mlp,
    theta: &'a [f64],
    problem: &'a Problem<'p>,
    /// Rows to copy into the batch first; `None` keeps the loaded ones.
    load: Option<&'a [usize]>,
    grad: &'a mut [f64],
}

impl pulp::WithSimd for BatchGradient<'_, '_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> f64 {
        if let Some(rows) = self.load {
            self.batch.load(self.problem, rows, S::F64_LANES);
        }
        self.batch
            .gradient(simd, self.net, self.theta, self.problem, self.grad)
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
            let mut batch = Batch::new(model.net(), d.len());
            let theta = model.net().parameters();
            let mut grad = vec![0.0; model.net().parameter_count()];
            let sse = pulp::Arch::new().dispatch(BatchGradient {
                batch: &mut batch,
                net: model.net(),
                theta: &theta,
                problem: &problem,
                load: Some(&split.train),
                grad: &mut grad,
            });
            // E = ½ mean_p Σ_j e² in scaled units, by finite differences.
            let loss = |theta: &[f64], out: &mut [f64]| {
                let mut net = model.net().clone();
                net.set_parameters(theta).unwrap();
                let mut work = net.workspace();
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
            let sse_again = pulp::Arch::new().dispatch(BatchGradient {
                batch: &mut batch,
                net: model.net(),
                theta: &theta,
                problem: &problem,
                load: None,
                grad: &mut again,
            });
            assert_eq!((sse_again, &again), (sse, &grad));
            let numeric = central_difference_jacobian(loss, &model.net().parameters(), 1).unwrap();
            for (k, g) in grad.iter().enumerate() {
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
        // The vector copy pads rows to whole vectors and works in blocks of
        // up to eight vectors (four rows for the dot products); the scalar
        // copy has neither. Batches of 1 to 72 samples (rows repeat) reach
        // every block size with vectors of up to eight lanes (AVX-512).
        // They agree to round-off: fused multiply-adds and per-lane sums
        // change the last bits.
        use pulp::WithSimd;
        let d = data();
        for (hidden, acts) in [
            (vec![7], vec![Activation::Tansig, Activation::Purelin]),
            (
                vec![5, 3],
                vec![Activation::Logsig, Activation::Relu, Activation::Tansig],
            ),
        ] {
            let model = Regressor::new(&d, &hidden, &acts, Init::NguyenWidrow { seed: 4 }).unwrap();
            let split = Split::all(d.len()).unwrap();
            let problem = Problem::new(&model, &d, &split).unwrap();
            let theta = model.net().parameters();
            for n in 1..=72 {
                let rows: Vec<usize> = (0..n).map(|k| (k * 7) % d.len()).collect();
                let run = |dispatch: bool| {
                    let mut batch = Batch::new(model.net(), n);
                    let mut grad = vec![0.0; model.net().parameter_count()];
                    let op = BatchGradient {
                        batch: &mut batch,
                        net: model.net(),
                        theta: &theta,
                        problem: &problem,
                        load: Some(&rows),
                        grad: &mut grad,
                    };
                    let sse = if dispatch {
                        pulp::Arch::new().dispatch(op)
                    } else {
                        op.with_simd(pulp::Scalar)
                    };
                    (sse, grad)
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
        let model = Regressor::new(
            &d,
            &[6],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 3 },
        )
        .unwrap();
        let split = Split::all(d.len()).unwrap();
        let plain = Backprop::default().with_epochs(300);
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
        let model = Regressor::new(
            &d,
            &[6],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 3 },
        )
        .unwrap();
        let split = Split::all(d.len()).unwrap();
        let online = Backprop::default()
            .with_rate(0.1)
            .unwrap()
            .with_update(Update::Online { seed: 4 })
            .with_epochs(200);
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
