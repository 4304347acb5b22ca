//! Gradient-descent backpropagation, the learning rule of the InMoov
//! knowledge base (Eq. (2.9)-(2.14) of 002_e7a614811c84d710.txt).

use crate::data::{Dataset, Split};
use crate::error::{Error, Result};
use crate::mlp::{Activation, Mlp};
use crate::regressor::Regressor;
use crate::train::{EarlyStopping, EpochRecord, Outcome, Problem, TrainingRecord};
use crate::train::{Observer, Progress, StopRules, Trainer, finish};
use crate::vector::{Rows, dot, outer, packed_index};
use phalanx_math::check;
use pulp::Simd;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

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
        let stop = loop {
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
            let progress = Progress {
                record: &record,
                validation_fails: early.fails,
                elapsed: began.elapsed(),
            };
            let verdict = self.stop.decide(&progress, None, observer);
            epochs.push(record);
            if let Some(reason) = verdict {
                break reason;
            }

            match self.update {
                Update::Batch => arch.dispatch(self.step(&mut packed, &mut velocity, &grad)),
                Update::Online { .. } => {
                    order.shuffle(&mut rng);
                    for &i in &order {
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

/// One layer in the batch layout.
#[derive(Debug, Clone, Copy)]
struct Shape {
    inputs: usize,
    outputs: usize,
    /// `outputs` padded to whole vectors: the row length of the layer's
    /// activations, errors and bias.
    width: usize,
    /// Start of the layer in the packed parameter vector.
    offset: usize,
}

impl Shape {
    /// `Wᵀ` and the bias row of this layer in a packed parameter vector.
    #[inline(always)]
    fn split<'t>(&self, packed: &'t [f64]) -> (&'t [f64], &'t [f64]) {
        let w = self.inputs * self.width;
        packed[self.offset..][..w + self.width].split_at(w)
    }

    #[inline(always)]
    fn split_mut<'t>(&self, packed: &'t mut [f64]) -> (&'t mut [f64], &'t mut [f64]) {
        let w = self.inputs * self.width;
        packed[self.offset..][..w + self.width].split_at_mut(w)
    }
}

/// Buffers for a batch of samples, sample-major: one row per sample that
/// holds a layer's units as whole vectors. Each step of the forward and
/// backward pass then multiplies a broadcast scalar into a vector of units,
/// and no sum runs across the lanes of a vector. Padding units have zero
/// weights, so their errors and gradients are zero.
///
/// The trainer keeps its parameters, velocity and gradient in the matching
/// packed layout ([`Batch::pack`]): per layer `Wᵀ` as column vectors (see
/// [`packed_index`]), then the bias row. The layout depends on the vector
/// width of the instruction set, so a batch serves one of them.
#[derive(Debug)]
struct Batch {
    /// f64 per vector of the instruction set the batch is laid out for.
    lanes: usize,
    shapes: Vec<Shape>,
    activations: Vec<Activation>,
    /// Inputs, a row of `inputs` scalars per sample.
    x: Vec<f64>,
    /// Targets, a row of the output width per sample (zero padding).
    targets: Vec<f64>,
    /// Per layer, its activations.
    a: Vec<Vec<f64>>,
    /// Per layer, the error backpropagated through its activation.
    delta: Vec<Vec<f64>>,
    /// Per layer `l ≥ 1`, `W` (a row per unit) as column vectors over the
    /// units of layer `l − 1`; layer 0 keeps an empty buffer.
    unit_rows: Vec<Vec<f64>>,
    /// Output row: 1 on the outputs, 0 in the padding.
    keep: Vec<f64>,
    /// Output row: the square of each output's unit (scaled to target
    /// units), 0 in the padding.
    units2: Vec<f64>,
    /// Samples loaded by [`Batch::load`].
    rows: usize,
}

impl Batch {
    /// Buffers for up to `rows` samples, laid out for vectors of `lanes`.
    fn new(net: &Mlp, problem: &Problem<'_>, rows: usize, lanes: usize) -> Self {
        let layers = net.layers();
        let shapes: Vec<Shape> = layers
            .iter()
            .scan(0, |offset, l| {
                let width = l.outputs().next_multiple_of(lanes);
                let shape = Shape {
                    inputs: l.inputs(),
                    outputs: l.outputs(),
                    width,
                    offset: *offset,
                };
                *offset += (l.inputs() + 1) * width;
                Some(shape)
            })
            .collect();
        let top = shapes[shapes.len() - 1];
        let mut keep = vec![0.0; top.width];
        keep[..top.outputs].fill(1.0);
        let mut units2 = vec![0.0; top.width];
        for (u, &unit) in units2.iter_mut().zip(&problem.units) {
            *u = unit * unit;
        }
        let unit_rows = (0..shapes.len())
            .map(|l| match l {
                0 => Vec::new(),
                _ => vec![0.0; shapes[l].outputs * shapes[l - 1].width],
            })
            .collect();
        Self {
            lanes,
            activations: layers.iter().map(|l| l.activation()).collect(),
            x: vec![0.0; rows * net.inputs()],
            targets: vec![0.0; rows * top.width],
            a: shapes.iter().map(|s| vec![0.0; rows * s.width]).collect(),
            delta: shapes.iter().map(|s| vec![0.0; rows * s.width]).collect(),
            unit_rows,
            keep,
            units2,
            rows: 0,
            shapes,
        }
    }

    /// Length of the packed parameter vector.
    fn packed_len(&self) -> usize {
        self.shapes.iter().map(|s| (s.inputs + 1) * s.width).sum()
    }

    /// `theta` ([`Mlp::parameters`] order) in the packed layout.
    fn pack(&self, theta: &[f64]) -> Vec<f64> {
        let mut packed = vec![0.0; self.packed_len()];
        let mut k = 0;
        for s in &self.shapes {
            let (wt, b) = s.split_mut(&mut packed);
            for j in 0..s.outputs {
                for i in 0..s.inputs {
                    wt[packed_index(s.inputs, self.lanes, i, j)] = theta[k + j * s.inputs + i];
                }
            }
            k += s.inputs * s.outputs;
            b[..s.outputs].copy_from_slice(&theta[k..k + s.outputs]);
            k += s.outputs;
        }
        packed
    }

    /// The inverse of [`Batch::pack`], into `theta`.
    fn unpack(&self, packed: &[f64], theta: &mut [f64]) {
        let mut k = 0;
        for s in &self.shapes {
            let (wt, b) = s.split(packed);
            for j in 0..s.outputs {
                for i in 0..s.inputs {
                    theta[k + j * s.inputs + i] = wt[packed_index(s.inputs, self.lanes, i, j)];
                }
            }
            k += s.inputs * s.outputs;
            theta[k..k + s.outputs].copy_from_slice(&b[..s.outputs]);
            k += s.outputs;
        }
    }

    /// Copies the inputs and targets of `rows` into the batch.
    fn load(&mut self, problem: &Problem<'_>, rows: &[usize]) {
        let (d, w) = (
            problem.input(0).len(),
            self.shapes[self.shapes.len() - 1].width,
        );
        for (k, &i) in rows.iter().enumerate() {
            self.x[k * d..][..d].copy_from_slice(problem.input(i));
            let t = problem.target(i);
            self.targets[k * w..][..t.len()].copy_from_slice(t);
        }
        self.rows = rows.len();
    }

    /// `∂E/∂θ` over the loaded rows into `grad`, both packed; returns the
    /// sum of squared errors in target units.
    #[inline(always)]
    fn gradient<S: Simd>(&mut self, simd: S, theta: &[f64], grad: &mut [f64]) -> f64 {
        debug_assert_eq!(self.lanes, S::F64_LANES);
        let n = self.rows;
        let last = self.shapes.len() - 1;
        // Forward: row p of layer l is f(b + Σ_i x_pi · (row i of Wᵀ)).
        for (l, s) in self.shapes.iter().enumerate() {
            let (wt, b) = s.split(theta);
            let (below, above) = self.a.split_at_mut(l);
            let input = match l {
                0 => Rows::new(&self.x, s.inputs, n),
                _ => Rows::new(&below[l - 1], self.shapes[l - 1].width, n),
            };
            let out = &mut above[0][..n * s.width];
            affine(
                simd,
                input,
                s.inputs,
                wt,
                Some(b),
                Some(self.activations[l]),
                out,
            );
        }
        // Output error δ = (y − t) ∘ f'(y), zero in the padding, and the
        // error in target units.
        let top = self.shapes[last];
        let span = ..n * top.width;
        let y = &self.a[last][span];
        let d = &mut self.delta[last][span];
        let sse = output_error(simd, y, &self.targets[span], &self.keep, &self.units2, d);
        self.activations[last].scale_by_derivative(y, d);
        // Backward: each layer's gradient, then δ of the layer below.
        let scale = 1.0 / n as f64;
        for l in (0..=last).rev() {
            let s = self.shapes[l];
            let (gwt, gb) = s.split_mut(grad);
            let d = &self.delta[l][..n * s.width];
            let input = match l {
                0 => Rows::new(&self.x, s.inputs, n),
                _ => Rows::new(&self.a[l - 1], self.shapes[l - 1].width, n),
            };
            outer(simd, scale, input, s.inputs, d, gwt, Some(gb));
            if l > 0 {
                let below = self.shapes[l - 1];
                let w = &mut self.unit_rows[l];
                let (wt, _) = s.split(theta);
                // W from Wᵀ, reading Wᵀ in its memory order: vector `u`
                // of units, input `i`, lane `k`.
                let lanes = S::F64_LANES;
                for (u, column) in wt.chunks_exact(s.inputs * lanes).enumerate() {
                    for (i, row) in column.chunks_exact(lanes).enumerate() {
                        let units = s.outputs.saturating_sub(u * lanes).min(lanes);
                        for (k, &value) in row[..units].iter().enumerate() {
                            w[packed_index(s.outputs, lanes, u * lanes + k, i)] = value;
                        }
                    }
                }
                let (lower, upper) = self.delta.split_at_mut(l);
                let down = &mut lower[l - 1][..n * below.width];
                let errors = Rows::new(&upper[0], s.width, n);
                affine(simd, errors, s.outputs, w, None, None, down);
                self.activations[l - 1]
                    .scale_by_derivative(&self.a[l - 1][..n * below.width], down);
            }
        }
        sse
    }
}

/// `out_p = f(bias + Σ_{i < count} x_pi · row i of W)` for every sample
/// `p`, where `weights` holds the `count` rows of `W` as column vectors
/// ([`packed_index`]), `out` a row per sample of the same (padded) width,
/// and `f` is the activation if any.
#[inline(always)]
fn affine<S: Simd>(
    simd: S,
    x: Rows<'_>,
    count: usize,
    weights: &[f64],
    bias: Option<&[f64]>,
    activation: Option<Activation>,
    out: &mut [f64],
) {
    let width = weights.len() / count;
    let (weights, _) = S::as_simd_f64s(weights);
    let bias = bias.map(|b| S::as_simd_f64s(b).0);
    // Up to eight samples at a time, each in its own register: independent
    // sums hide the latency of the multiply-adds and share each weight
    // vector. The activation follows on each block while it is in cache,
    // and its divisions overlap the next block's multiply-adds. (A match
    // rather than a closure: a closure may be left out of line, outside
    // the vector instruction set.)
    let mut p = 0;
    for block in out.chunks_mut(8 * width) {
        let len = block.len() / width;
        {
            let (block, _) = S::as_mut_simd_f64s(block);
            macro_rules! rows {
                ($n:literal) => {
                    affine_rows::<S, $n>(simd, x, p, count, weights, bias, block)
                };
            }
            match len {
                1 => rows!(1),
                2 => rows!(2),
                3 => rows!(3),
                4 => rows!(4),
                5 => rows!(5),
                6 => rows!(6),
                7 => rows!(7),
                _ => rows!(8),
            }
        }
        // Every vector instruction set pulp dispatches to here has FMA.
        match activation {
            Some(f) if S::IS_SCALAR => f.apply_slice(block),
            Some(f) => f.apply_slice_fma(block),
            None => {}
        }
        p += len;
    }
}

/// Samples `p..p + N` of [`affine`] into `out` (their rows), one vector
/// of units at a time in registers.
#[inline(always)]
fn affine_rows<S: Simd, const N: usize>(
    simd: S,
    x: Rows<'_>,
    p: usize,
    count: usize,
    weights: &[S::f64s],
    bias: Option<&[S::f64s]>,
    out: &mut [S::f64s],
) {
    // A loop the compiler unrolls, rather than `array::from_fn`, so that it
    // sees every row's length and drops the bounds checks below.
    let mut rows: [&[f64]; N] = [&[]; N];
    for (k, row) in rows.iter_mut().enumerate() {
        *row = x.get(p + k, count);
    }
    let v = out.len() / N;
    for (u, column) in weights.chunks_exact(count).enumerate() {
        let mut acc = [bias.map_or(simd.splat_f64s(0.0), |b| b[u]); N];
        for (i, &w) in column.iter().enumerate() {
            for k in 0..N {
                acc[k] = simd.mul_add_e_f64s(simd.splat_f64s(rows[k][i]), w, acc[k]);
            }
        }
        let mut at = u;
        for acc in acc {
            out[at] = acc;
            at += v;
        }
    }
}

/// `d = (y − t) ∘ keep` row by row; returns `Σ d² · units2`.
#[inline(always)]
fn output_error<S: Simd>(
    simd: S,
    y: &[f64],
    t: &[f64],
    keep: &[f64],
    units2: &[f64],
    d: &mut [f64],
) -> f64 {
    let (y, _) = S::as_simd_f64s(y);
    let (t, _) = S::as_simd_f64s(t);
    let (keep, _) = S::as_simd_f64s(keep);
    let (units2, _) = S::as_simd_f64s(units2);
    let (d, _) = S::as_mut_simd_f64s(d);
    let v = keep.len();
    let mut acc = simd.splat_f64s(0.0);
    for ((d, y), t) in d
        .chunks_exact_mut(v)
        .zip(y.chunks_exact(v))
        .zip(t.chunks_exact(v))
    {
        for u in 0..v {
            d[u] = simd.mul_f64s(simd.sub_f64s(y[u], t[u]), keep[u]);
            acc = simd.mul_add_e_f64s(simd.mul_f64s(d[u], d[u]), units2[u], acc);
        }
    }
    simd.reduce_sum_f64s(acc)
}

/// [`Batch::gradient`] as a pulp operation, so that it is compiled into
/// each instruction set pulp dispatches to (a closure would not be inlined
/// there).
struct BatchGradient<'a, 'p> {
    batch: &'a mut Batch,
    /// Packed parameters.
    theta: &'a [f64],
    problem: &'a Problem<'p>,
    /// Rows to copy into the batch first; `None` keeps the loaded ones.
    load: Option<&'a [usize]>,
    /// Packed gradient.
    grad: &'a mut [f64],
}

impl pulp::WithSimd for BatchGradient<'_, '_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> f64 {
        if let Some(rows) = self.load {
            self.batch.load(self.problem, rows);
        }
        self.batch.gradient(simd, self.theta, self.grad)
    }
}

/// The number of f64 per vector of the instruction set pulp picks.
struct Lanes;

impl pulp::WithSimd for Lanes {
    type Output = usize;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> usize {
        S::F64_LANES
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
                    let lanes = if dispatch { arch.dispatch(Lanes) } else { 1 };
                    let mut batch = Batch::new(model.net(), &problem, n, lanes);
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
    fn an_observer_stops_backprop_as_an_epoch_budget_would() {
        use crate::{Control, Progress};
        let d = data();
        let all = Split::all(d.len()).unwrap();
        let fresh = || {
            Regressor::new(
                &d,
                &[3],
                &[Activation::Tansig, Activation::Purelin],
                Init::NguyenWidrow { seed: 5 },
            )
            .unwrap()
        };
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
