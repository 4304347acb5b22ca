//! Feed-forward networks (multi-layer perceptrons) with MATLAB's transfer
//! functions, allocation-free inference and per-sample residual Jacobians.

use crate::error::{Error, Result};
use phalanx_math::check;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Transfer function of a layer, with MATLAB's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Activation {
    /// `purelin`: `f(z) = z`. The "linear transfer function" of Table 2 of
    /// the extra-fingers paper: a network of purelin layers only is one
    /// affine map, whatever its size.
    Purelin,
    /// `tansig`: `f(z) = 2 / (1 + e^{−2z}) − 1 = tanh z`.
    Tansig,
    /// `logsig`: `f(z) = 1 / (1 + e^{−z})`, the sigmoid of Eq. (2.3) of
    /// the InMoov thesis.
    Logsig,
    /// `poslin`: `f(z) = max(0, z)`.
    Relu,
}

impl Activation {
    /// `f(z)`.
    #[inline]
    pub fn apply(self, z: f64) -> f64 {
        match self {
            Self::Purelin => z,
            Self::Tansig => crate::kernel::tanh::tanh(z),
            Self::Logsig => 1.0 / (1.0 + (-z).exp()),
            Self::Relu => z.max(0.0),
        }
    }

    /// `f` on every element; one dispatch for the whole slice, so the
    /// loop can vectorise. Plain loops rather than `for_each`, which the
    /// compiler may leave out of line, outside a vectorised caller.
    #[inline(always)]
    pub(crate) fn apply_slice(self, z: &mut [f64]) {
        self.apply_slice_with::<false>(z);
    }

    /// [`Self::apply_slice`] with fused multiply-adds in `tanh`, for
    /// callers compiled with FMA (see [`crate::kernel::tanh`]).
    #[inline(always)]
    pub(crate) fn apply_slice_fma(self, z: &mut [f64]) {
        self.apply_slice_with::<true>(z);
    }

    #[inline(always)]
    fn apply_slice_with<const FUSED: bool>(self, z: &mut [f64]) {
        use crate::kernel::tanh::{tanh, tanh_fma};
        match self {
            Self::Purelin => {}
            Self::Tansig => {
                for v in z {
                    *v = if FUSED { tanh_fma(*v) } else { tanh(*v) };
                }
            }
            Self::Logsig => {
                for v in z {
                    *v = 1.0 / (1.0 + (-*v).exp());
                }
            }
            Self::Relu => {
                for v in z {
                    *v = v.max(0.0);
                }
            }
        }
    }

    /// `t ← t ∘ f'(z)` from the activations `a = f(z)` alone (relu:
    /// `z > 0 ⇔ a > 0`); one dispatch for the whole slice.
    #[inline(always)]
    pub(crate) fn scale_by_derivative(self, a: &[f64], t: &mut [f64]) {
        match self {
            Self::Purelin => {}
            Self::Tansig => {
                for (t, a) in t.iter_mut().zip(a) {
                    *t *= 1.0 - a * a;
                }
            }
            Self::Logsig => {
                for (t, a) in t.iter_mut().zip(a) {
                    *t *= a * (1.0 - a);
                }
            }
            Self::Relu => {
                for (t, &a) in t.iter_mut().zip(a) {
                    *t = if a > 0.0 { *t } else { 0.0 };
                }
            }
        }
    }

    /// `f'(z)` from `a = f(z)` (and `z` for relu).
    #[inline]
    pub fn derivative(self, z: f64, a: f64) -> f64 {
        match self {
            Self::Purelin => 1.0,
            Self::Tansig => 1.0 - a * a,
            Self::Logsig => a * (1.0 - a),
            Self::Relu => {
                if z > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// Most weights and biases a network may have: 2^24 (128 MiB), far beyond
/// the networks of the papers (51 for the 2-5-6 net of the extra-fingers paper) and small
/// enough that a file asking for more is refused before it is allocated.
pub const MAX_PARAMETERS: usize = 1 << 24;

/// Total weights and biases of a network of these layer sizes, if it is
/// at most [`MAX_PARAMETERS`].
fn checked_parameter_count(sizes: impl Iterator<Item = (usize, usize)>) -> Result<usize> {
    let mut total = 0usize;
    for (inputs, outputs) in sizes {
        let layer = check::size(
            "network parameters",
            &[inputs.saturating_add(1), outputs],
            MAX_PARAMETERS,
        )?;
        total = check::size(
            "network parameters",
            &[total.saturating_add(layer)],
            MAX_PARAMETERS,
        )?;
    }
    Ok(total)
}

/// One fully connected layer: `a = f(W x + b)`, `W` stored row-major
/// (`outputs × inputs`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Layer {
    inputs: usize,
    outputs: usize,
    weights: Vec<f64>,
    bias: Vec<f64>,
    activation: Activation,
}

impl Layer {
    /// Inputs of the layer.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Outputs (neurons) of the layer.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Row-major weights, `outputs × inputs`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Biases, one per output.
    pub fn bias(&self) -> &[f64] {
        &self.bias
    }

    /// Transfer function.
    pub fn activation(&self) -> Activation {
        self.activation
    }
}

/// How to draw initial weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Init {
    /// Nguyen–Widrow for every layer but the last (MATLAB's `initnw`, the
    /// default of `feedforwardnet`), small uniform weights for the last.
    NguyenWidrow {
        /// Seed of the generator.
        seed: u64,
    },
    /// Uniform in `[−scale, scale]` for every weight and bias.
    Uniform {
        /// Half-width of the range.
        scale: f64,
        /// Seed of the generator.
        seed: u64,
    },
}

/// A feed-forward network of any number of layers.
///
/// Inputs are expected in the network's own (scaled) units; see
/// [`crate::Regressor`] for a network wrapped in its scalers.
///
/// ```
/// use phalanx_learn::{Activation, Init, Mlp};
/// // The 2-5-6 network of the extra-fingers paper, tansig hidden layer.
/// let net = Mlp::new(&[2, 5, 6], &[Activation::Tansig, Activation::Purelin], Init::NguyenWidrow { seed: 1 })?;
/// assert_eq!(net.parameter_count(), 2 * 5 + 5 + 5 * 6 + 6);
/// let mut work = net.scratch();
/// let mut y = [0.0; 6];
/// net.predict_into(&[0.2, -0.4], &mut y, &mut work)?;
/// # Ok::<(), phalanx_learn::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "MlpData"))]
pub struct Mlp {
    layers: Vec<Layer>,
}

// Unchecked layers as they come from a file.
#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    Mlp as MlpData {
        layers: Vec<Layer>,
    }
    load(data) => Self::from_layers(data.layers);
}

/// Scratch buffers for allocation-free inference ([`Mlp::scratch`]).
#[derive(Debug, Clone)]
pub struct Scratch {
    a: Vec<f64>,
    b: Vec<f64>,
}

impl Scratch {
    /// The first `n` slots, where a forward pass reads its input.
    #[inline]
    pub(crate) fn input_mut(&mut self, n: usize) -> &mut [f64] {
        &mut self.a[..n]
    }

    /// The first `n` slots, where a forward pass leaves its output.
    #[inline]
    pub(crate) fn output(&self, n: usize) -> &[f64] {
        &self.a[..n]
    }
}

impl Mlp {
    /// A network with layer sizes `sizes` (inputs first, outputs last) and
    /// one activation per layer after the input.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless there are `sizes.len() − 1`
    /// activations, [`Error::InvalidParameter`] for fewer than two sizes or
    /// a zero size, or a non-positive uniform scale, [`Error::TooLarge`]
    /// for more than [`MAX_PARAMETERS`] weights and biases.
    pub fn new(sizes: &[usize], activations: &[Activation], init: Init) -> Result<Self> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(Error::InvalidParameter {
                name: "sizes",
                value: sizes.len() as f64,
                reason: "need at least an input and an output size, none zero",
            });
        }
        check::same_len("activations", sizes.len() - 1, activations.len())?;
        checked_parameter_count(sizes.windows(2).map(|w| (w[0], w[1])))?;
        let (seed, uniform) = match init {
            Init::NguyenWidrow { seed } => (seed, None),
            Init::Uniform { scale, seed } => {
                check::positive("scale", scale)?;
                (seed, Some(scale))
            }
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let last = sizes.len() - 2;
        let layers = sizes
            .windows(2)
            .zip(activations)
            .enumerate()
            .map(|(l, (w, &activation))| {
                let (inputs, outputs) = (w[0], w[1]);
                let (weights, bias) = match uniform {
                    Some(s) => (
                        (0..inputs * outputs)
                            .map(|_| rng.random_range(-s..s))
                            .collect(),
                        (0..outputs).map(|_| rng.random_range(-s..s)).collect(),
                    ),
                    None if l < last => nguyen_widrow(inputs, outputs, &mut rng),
                    None => (
                        (0..inputs * outputs)
                            .map(|_| rng.random_range(-0.5..0.5))
                            .collect(),
                        (0..outputs).map(|_| rng.random_range(-0.5..0.5)).collect(),
                    ),
                };
                Layer {
                    inputs,
                    outputs,
                    weights,
                    bias,
                    activation,
                }
            })
            .collect();
        Ok(Self { layers })
    }

    /// A network from its layers, checked: sizes that chain, weight and
    /// bias counts that fit them, finite values.
    ///
    /// # Errors
    ///
    /// [`Error::Empty`] without layers, [`Error::LengthMismatch`] for sizes
    /// that do not fit, [`Error::NonFinite`] for NaN or infinite values,
    /// [`Error::TooLarge`] for sizes whose parameters would exceed
    /// [`MAX_PARAMETERS`] (checked before any product is formed).
    pub fn from_layers(layers: Vec<Layer>) -> Result<Self> {
        if layers.is_empty() {
            return Err(Error::Empty { what: "network" });
        }
        checked_parameter_count(layers.iter().map(|l| (l.inputs, l.outputs)))?;
        for (k, l) in layers.iter().enumerate() {
            let checks = [
                ("layer size", 1, usize::from(l.inputs > 0 && l.outputs > 0)),
                ("layer weights", l.inputs * l.outputs, l.weights.len()),
                ("layer biases", l.outputs, l.bias.len()),
                (
                    "layer inputs (outputs of the layer below)",
                    if k == 0 {
                        l.inputs
                    } else {
                        layers[k - 1].outputs
                    },
                    l.inputs,
                ),
            ];
            for (what, expected, got) in checks {
                check::same_len(what, expected, got)?;
            }
            check::all_finite("layer weights", l.weights.iter().chain(&l.bias).copied())?;
        }
        Ok(Self { layers })
    }

    /// A layer from its parts (see [`Mlp::from_layers`] for the checks).
    pub fn layer(
        inputs: usize,
        outputs: usize,
        weights: Vec<f64>,
        bias: Vec<f64>,
        activation: Activation,
    ) -> Layer {
        Layer {
            inputs,
            outputs,
            weights,
            bias,
            activation,
        }
    }

    /// The layers.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Inputs of the network.
    pub fn inputs(&self) -> usize {
        self.layers[0].inputs
    }

    /// Outputs of the network.
    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs
    }

    /// Number of weights and biases.
    pub fn parameter_count(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.weights.len() + l.bias.len())
            .sum()
    }

    /// All parameters in one vector: for each layer, its weights
    /// row-major, then its biases (the order of the peer scripts'
    /// initial-weight files).
    pub fn parameters(&self) -> Vec<f64> {
        self.layers
            .iter()
            .flat_map(|l| l.weights.iter().chain(&l.bias).copied())
            .collect()
    }

    /// Sets every parameter from a vector in [`Mlp::parameters`] order.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for the wrong length, [`Error::NonFinite`]
    /// for NaN or infinite values.
    pub fn set_parameters(&mut self, parameters: &[f64]) -> Result<()> {
        check::same_len("parameters", self.parameter_count(), parameters.len())?;
        check::all_finite("parameters", parameters.iter().copied())?;
        self.set_parameters_unchecked(parameters);
        Ok(())
    }

    /// [`Mlp::set_parameters`] for a vector known to fit.
    pub(crate) fn set_parameters_unchecked(&mut self, parameters: &[f64]) {
        let mut k = 0;
        for l in &mut self.layers {
            let nw = l.weights.len();
            l.weights.copy_from_slice(&parameters[k..k + nw]);
            k += nw;
            let nb = l.bias.len();
            l.bias.copy_from_slice(&parameters[k..k + nb]);
            k += nb;
        }
    }

    /// Buffers sized for this network.
    pub fn scratch(&self) -> Scratch {
        let width = self.width();
        Scratch {
            a: vec![0.0; width],
            b: vec![0.0; width],
        }
    }

    /// One forward pass into `output`, allocation-free.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for wrong input or output lengths or a
    /// scratch buffers of another network, [`Error::NonFinite`] for NaN inputs.
    #[inline]
    pub fn predict_into(
        &self,
        input: &[f64],
        output: &mut [f64],
        work: &mut Scratch,
    ) -> Result<()> {
        self.check_call(input, output, work)?;
        work.input_mut(input.len()).copy_from_slice(input);
        self.forward_in_place(work);
        output.copy_from_slice(work.output(output.len()));
        Ok(())
    }

    /// Checks the lengths of a call, the scratch buffers and the input values.
    #[inline]
    pub(crate) fn check_call(&self, input: &[f64], output: &[f64], work: &Scratch) -> Result<()> {
        for (what, expected, got) in [
            ("input", self.inputs(), input.len()),
            ("output", self.outputs(), output.len()),
        ] {
            check::same_len(what, expected, got)?;
        }
        let room = work.a.len().min(work.b.len());
        if room < self.width() {
            return Err(Error::LengthMismatch {
                what: "scratch buffers (of another network?)",
                expected: self.width(),
                got: room,
            });
        }
        Ok(check::all_finite("input", input.iter().copied())?)
    }

    /// Widest layer, the size of the scratch buffers.
    #[inline]
    fn width(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.outputs.max(l.inputs))
            .max()
            .unwrap_or(0)
    }

    /// Runs the network on the input held in `work` (see
    /// [`Scratch::input_mut`]); the result is in [`Scratch::output`].
    #[inline]
    pub(crate) fn forward_in_place(&self, work: &mut Scratch) {
        for l in &self.layers {
            let (src, dst) = (&work.a[..l.inputs], &mut work.b[..l.outputs]);
            for ((d, row), &b) in dst
                .iter_mut()
                .zip(l.weights.chunks_exact(l.inputs))
                .zip(&l.bias)
            {
                *d = row.iter().zip(src).fold(b, |s, (w, x)| s + w * x);
            }
            l.activation.apply_slice(dst);
            core::mem::swap(&mut work.a, &mut work.b);
        }
    }

    /// Parameter offset of each layer in [`Mlp::parameters`] order.
    fn offsets(&self) -> Vec<usize> {
        self.layers
            .iter()
            .scan(0, |k, l| {
                let start = *k;
                *k += l.weights.len() + l.bias.len();
                Some(start)
            })
            .collect()
    }

    /// Scratch for [`Mlp::sample_jacobian`].
    pub(crate) fn jacobian_scratch(&self) -> JacobianScratch {
        let mut a = vec![vec![0.0; self.inputs()]];
        a.extend(self.layers.iter().map(|l| vec![0.0; l.outputs]));
        JacobianScratch {
            z: self.layers.iter().map(|l| vec![0.0; l.outputs]).collect(),
            a,
            sensitivity: self
                .layers
                .iter()
                .map(|l| vec![0.0; self.outputs() * l.outputs])
                .collect(),
            offsets: self.offsets(),
        }
    }

    /// Forward pass keeping every layer's pre-activation `z` and activation
    /// `a`; `a[0]` is the input, the output is [`JacobianScratch::output`].
    pub(crate) fn forward_trace(&self, input: &[f64], s: &mut JacobianScratch) {
        s.a[0].copy_from_slice(input);
        for (l, layer) in self.layers.iter().enumerate() {
            let (below, above) = s.a.split_at_mut(l + 1);
            let (x, out) = (&below[l], &mut above[0]);
            for (o, row) in layer.weights.chunks_exact(layer.inputs).enumerate() {
                let z = row
                    .iter()
                    .zip(x)
                    .fold(layer.bias[o], |acc, (w, x)| acc + w * x);
                s.z[l][o] = z;
                out[o] = layer.activation.apply(z);
            }
        }
    }

    /// `∂y/∂θ` of one sample: `rows` (row-major, `outputs × parameters`,
    /// parameters in [`Mlp::parameters`] order) after a forward pass.
    ///
    /// Marquardt sensitivities: `S_L = diag f'_L(z_L)`, and going down,
    /// `S_{l−1} = (S_l W_l) ∘ f'_{l−1}(z_{l−1})`; row `o` of the block of
    /// layer `l` is then `S_l[o, j] · a_{l−1}[i]` for the weights and
    /// `S_l[o, j]` for the biases.
    pub(crate) fn sample_jacobian(&self, input: &[f64], s: &mut JacobianScratch, rows: &mut [f64]) {
        self.forward_trace(input, s);
        let m = self.outputs();
        let last = self.layers.len() - 1;
        let top = &self.layers[last];
        s.sensitivity[last].fill(0.0);
        for o in 0..m {
            s.sensitivity[last][o * m + o] =
                top.activation.derivative(s.z[last][o], s.a[last + 1][o]);
        }
        for l in (1..=last).rev() {
            let (layer, below) = (&self.layers[l], &self.layers[l - 1]);
            let (lower, upper) = s.sensitivity.split_at_mut(l);
            let (down, up) = (&mut lower[l - 1], &upper[0]);
            down.fill(0.0);
            for o in 0..m {
                let target = &mut down[o * layer.inputs..(o + 1) * layer.inputs];
                for (j, w_row) in layer.weights.chunks_exact(layer.inputs).enumerate() {
                    let sj = up[o * layer.outputs + j];
                    if sj != 0.0 {
                        target.iter_mut().zip(w_row).for_each(|(t, w)| *t += sj * w);
                    }
                }
                for (i, t) in target.iter_mut().enumerate() {
                    *t *= below.activation.derivative(s.z[l - 1][i], s.a[l][i]);
                }
            }
        }
        let p = self.parameter_count();
        for (o, row) in rows.chunks_exact_mut(p).take(m).enumerate() {
            for (l, layer) in self.layers.iter().enumerate() {
                let block =
                    &mut row[s.offsets[l]..s.offsets[l] + layer.weights.len() + layer.outputs];
                let (weights, bias) = block.split_at_mut(layer.weights.len());
                let sens = &s.sensitivity[l][o * layer.outputs..(o + 1) * layer.outputs];
                for ((w_row, b), &sj) in weights
                    .chunks_exact_mut(layer.inputs)
                    .zip(bias.iter_mut())
                    .zip(sens)
                {
                    w_row.iter_mut().zip(&s.a[l]).for_each(|(w, x)| *w = sj * x);
                    *b = sj;
                }
            }
        }
    }
}

/// Buffers of one backpropagation pass ([`Mlp::jacobian_scratch`]).
#[derive(Debug, Clone)]
pub(crate) struct JacobianScratch {
    z: Vec<Vec<f64>>,
    a: Vec<Vec<f64>>,
    /// Per layer, `outputs × layer outputs`, row-major.
    sensitivity: Vec<Vec<f64>>,
    offsets: Vec<usize>,
}

impl JacobianScratch {
    /// Network output of the last traced sample.
    pub(crate) fn output(&self) -> &[f64] {
        &self.a[self.a.len() - 1]
    }
}

/// Nguyen–Widrow weights for a hidden layer whose inputs lie in [−1, 1]:
/// random directions scaled to `0.7 · H^{1/I}`, biases spread evenly across
/// that range so the neurons' active regions tile the input space.
fn nguyen_widrow(inputs: usize, outputs: usize, rng: &mut ChaCha8Rng) -> (Vec<f64>, Vec<f64>) {
    let beta = 0.7 * (outputs as f64).powf(1.0 / inputs as f64);
    let mut weights: Vec<f64> = (0..inputs * outputs)
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    for row in weights.chunks_mut(inputs) {
        let norm = row.iter().map(|w| w * w).sum::<f64>().sqrt().max(1e-12);
        row.iter_mut().for_each(|w| *w *= beta / norm);
    }
    let bias = (0..outputs)
        .map(|o| {
            let spread = if outputs > 1 {
                2.0 * o as f64 / (outputs - 1) as f64 - 1.0
            } else {
                0.0
            };
            beta * spread
                * if rng.random_range(0.0..1.0) < 0.5 {
                    -1.0
                } else {
                    1.0
                }
        })
        .collect();
    (weights, bias)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_checked_before_any_product() {
        // Before, 2^40 × 2^40 overflowed `inputs * outputs` (a panic in
        // debug builds, a wrapped count in release).
        let huge = 1usize << 40;
        let layer = Mlp::layer(huge, huge, vec![], vec![], Activation::Purelin);
        assert!(matches!(
            Mlp::from_layers(vec![layer]),
            Err(Error::TooLarge { .. })
        ));
        let init = Init::NguyenWidrow { seed: 0 };
        assert!(matches!(
            Mlp::new(&[usize::MAX, 2], &[Activation::Purelin], init),
            Err(Error::TooLarge { .. })
        ));
        assert!(matches!(
            Mlp::new(
                &[4096, 4096, 4096],
                &[Activation::Tansig, Activation::Purelin],
                init
            ),
            Err(Error::TooLarge { .. })
        ));
        #[cfg(feature = "serde")]
        {
            let json = format!(
                r#"{{"layers":[{{"inputs":{huge},"outputs":{huge},"weights":[],"bias":[],"activation":"Purelin"}}]}}"#
            );
            assert!(serde_json::from_str::<Mlp>(&json).is_err());
        }
    }
    use approx::assert_relative_eq;
    use phalanx_math::central_difference_jacobian;

    fn net() -> Mlp {
        Mlp::new(
            &[3, 4, 2],
            &[Activation::Tansig, Activation::Purelin],
            Init::Uniform {
                scale: 0.8,
                seed: 3,
            },
        )
        .unwrap()
    }

    #[test]
    fn activations_match_matlab() {
        for z in [-2.0, -0.3, 0.0, 0.7, 3.0] {
            assert_relative_eq!(
                Activation::Tansig.apply(z),
                2.0 / (1.0 + (-2.0 * z).exp()) - 1.0,
                epsilon = 1e-15
            );
            let h = 1e-6;
            for f in [Activation::Tansig, Activation::Logsig, Activation::Purelin] {
                let numeric = (f.apply(z + h) - f.apply(z - h)) / (2.0 * h);
                assert_relative_eq!(f.derivative(z, f.apply(z)), numeric, epsilon = 1e-8);
            }
        }
        assert_eq!(Activation::Relu.apply(-1.0), 0.0);
    }

    #[test]
    fn parameters_round_trip_in_peer_order() {
        let mut n = net();
        let p: Vec<f64> = (0..n.parameter_count()).map(|i| i as f64 * 0.01).collect();
        n.set_parameters(&p).unwrap();
        assert_eq!(n.parameters(), p);
        // W1 row-major first: W1[1][0] is parameter 3 (3 inputs per row).
        assert_eq!(n.layers()[0].weights()[3], 0.03);
        // Then b1 (4 values) after the 12 weights.
        assert_eq!(n.layers()[0].bias()[0], 0.12);
        assert!(matches!(
            n.set_parameters(&[0.0; 3]),
            Err(Error::LengthMismatch { .. })
        ));
    }

    #[test]
    fn sample_jacobian_matches_finite_differences() {
        // Three layers with every activation, so every path is exercised.
        let n = Mlp::new(
            &[3, 4, 3, 2],
            &[Activation::Tansig, Activation::Logsig, Activation::Tansig],
            Init::Uniform {
                scale: 0.8,
                seed: 3,
            },
        )
        .unwrap();
        for (net, x) in [(net(), [0.3, -0.6, 0.9]), (n, [-0.2, 0.5, 0.1])] {
            let mut scratch = net.jacobian_scratch();
            let p = net.parameter_count();
            let mut rows = vec![0.0; net.outputs() * p];
            net.sample_jacobian(&x, &mut scratch, &mut rows);
            let mut y = vec![0.0; net.outputs()];
            net.predict_into(&x, &mut y, &mut net.scratch()).unwrap();
            assert_relative_eq!(scratch.output(), y.as_slice(), epsilon = 1e-15);
            let numeric = central_difference_jacobian(
                |t: &[f64], out: &mut [f64]| {
                    let mut m = net.clone();
                    m.set_parameters(t).unwrap();
                    let mut w = m.scratch();
                    m.predict_into(&x, out, &mut w).unwrap();
                },
                &net.parameters(),
                net.outputs(),
            )
            .unwrap();
            for o in 0..net.outputs() {
                for k in 0..p {
                    assert_relative_eq!(rows[o * p + k], numeric[(o, k)], epsilon = 1e-8);
                }
            }
        }
    }

    #[test]
    fn predict_checks_shapes() {
        let n = net();
        let mut w = n.scratch();
        let mut y = [0.0; 2];
        assert!(matches!(
            n.predict_into(&[0.0; 2], &mut y, &mut w),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            n.predict_into(&[0.0, f64::NAN, 0.0], &mut y, &mut w),
            Err(Error::NonFinite { .. })
        ));
        assert!(Mlp::new(&[2], &[], Init::NguyenWidrow { seed: 0 }).is_err());
        assert!(Mlp::new(&[2, 3], &[], Init::NguyenWidrow { seed: 0 }).is_err());
    }

    #[test]
    fn nguyen_widrow_rows_have_the_prescribed_norm() {
        let n = Mlp::new(
            &[2, 5, 6],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 9 },
        )
        .unwrap();
        let beta = 0.7 * 5f64.powf(0.5);
        for row in n.layers()[0].weights().chunks(2) {
            assert_relative_eq!(
                row.iter().map(|w| w * w).sum::<f64>().sqrt(),
                beta,
                epsilon = 1e-12
            );
        }
        // Same seed, same network.
        let again = Mlp::new(
            &[2, 5, 6],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 9 },
        )
        .unwrap();
        assert_eq!(n, again);
    }
}
