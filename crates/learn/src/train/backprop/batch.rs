//! The batch kernel of backprop: one epoch's gradient over sample-major
//! rows of whole vectors, through pulp's dispatch.

use super::*;

/// One layer in the batch layout.
#[derive(Debug, Clone, Copy)]
pub(super) struct Shape {
    pub(super) inputs: usize,
    pub(super) outputs: usize,
    /// `outputs` padded to whole vectors: the row length of the layer's
    /// activations, errors and bias.
    pub(super) width: usize,
    /// Start of the layer in the packed parameter vector.
    pub(super) offset: usize,
}

impl Shape {
    /// `Wᵀ` and the bias row of this layer in a packed parameter vector.
    #[inline(always)]
    pub(super) fn split<'t>(&self, packed: &'t [f64]) -> (&'t [f64], &'t [f64]) {
        let w = self.inputs * self.width;
        packed[self.offset..][..w + self.width].split_at(w)
    }

    #[inline(always)]
    pub(super) fn split_mut<'t>(&self, packed: &'t mut [f64]) -> (&'t mut [f64], &'t mut [f64]) {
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
pub(super) struct Batch {
    /// f64 per vector of the instruction set the batch is laid out for.
    pub(super) packing: Packing,
    pub(super) shapes: Vec<Shape>,
    pub(super) activations: Vec<Activation>,
    /// Inputs, a row of `inputs` scalars per sample.
    pub(super) x: Vec<f64>,
    /// Targets, a row of the output width per sample (zero padding).
    pub(super) targets: Vec<f64>,
    /// Per layer, its activations.
    pub(super) a: Vec<Vec<f64>>,
    /// Per layer, the error backpropagated through its activation.
    pub(super) delta: Vec<Vec<f64>>,
    /// Per layer `l ≥ 1`, `W` (a row per unit) as column vectors over the
    /// units of layer `l − 1`; layer 0 keeps an empty buffer.
    pub(super) unit_rows: Vec<Vec<f64>>,
    /// Output row: 1 on the outputs, 0 in the padding.
    pub(super) keep: Vec<f64>,
    /// Output row: the square of each output's unit (scaled to target
    /// units), 0 in the padding.
    pub(super) units2: Vec<f64>,
    /// Samples loaded by [`Batch::load`].
    pub(super) rows: usize,
}

impl Batch {
    /// Buffers for up to `rows` samples, laid out for vectors of `lanes`.
    pub(super) fn new(net: &Mlp, problem: &Problem<'_>, rows: usize, packing: Packing) -> Self {
        let layers = net.layers();
        let shapes: Vec<Shape> = layers
            .iter()
            .scan(0, |offset, l| {
                let width = packing.padded(l.outputs());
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
            packing,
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
    pub(super) fn packed_len(&self) -> usize {
        self.shapes.iter().map(|s| (s.inputs + 1) * s.width).sum()
    }

    /// `theta` ([`Mlp::parameters`] order) in the packed layout.
    pub(super) fn pack(&self, theta: &[f64]) -> Vec<f64> {
        let mut packed = vec![0.0; self.packed_len()];
        let mut k = 0;
        for s in &self.shapes {
            let (wt, b) = s.split_mut(&mut packed);
            for j in 0..s.outputs {
                for i in 0..s.inputs {
                    wt[self.packing.index(s.inputs, i, j)] = theta[k + j * s.inputs + i];
                }
            }
            k += s.inputs * s.outputs;
            b[..s.outputs].copy_from_slice(&theta[k..k + s.outputs]);
            k += s.outputs;
        }
        packed
    }

    /// The inverse of [`Batch::pack`], into `theta`.
    pub(super) fn unpack(&self, packed: &[f64], theta: &mut [f64]) {
        let mut k = 0;
        for s in &self.shapes {
            let (wt, b) = s.split(packed);
            for j in 0..s.outputs {
                for i in 0..s.inputs {
                    theta[k + j * s.inputs + i] = wt[self.packing.index(s.inputs, i, j)];
                }
            }
            k += s.inputs * s.outputs;
            theta[k..k + s.outputs].copy_from_slice(&b[..s.outputs]);
            k += s.outputs;
        }
    }

    /// Copies the inputs and targets of `rows` into the batch.
    pub(super) fn load(&mut self, problem: &Problem<'_>, rows: &[usize]) {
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
    pub(super) fn gradient<S: Simd>(&mut self, simd: S, theta: &[f64], grad: &mut [f64]) -> f64 {
        debug_assert_eq!(self.packing, Packing::of::<S>());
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
                let packing = Packing::of::<S>();
                let vector = s.inputs * packing.lanes();
                for (u, column) in wt.chunks_exact(vector).enumerate() {
                    for (i, row) in column.chunks_exact(packing.lanes()).enumerate() {
                        let units = packing.held(u, s.outputs);
                        for (k, &value) in row[..units].iter().enumerate() {
                            w[packing.index(s.outputs, packing.column(u, k), i)] = value;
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
pub(super) fn affine<S: Simd>(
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
    for block in out.chunks_mut(BLOCK * width) {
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
pub(super) fn affine_rows<S: Simd, const N: usize>(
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
pub(super) fn output_error<S: Simd>(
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
pub(super) struct BatchGradient<'a, 'p> {
    pub(super) batch: &'a mut Batch,
    /// Packed parameters.
    pub(super) theta: &'a [f64],
    pub(super) problem: &'a Problem<'p>,
    /// Rows to copy into the batch first; `None` keeps the loaded ones.
    pub(super) load: Option<&'a [usize]>,
    /// Packed gradient.
    pub(super) grad: &'a mut [f64],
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

/// The packing of the instruction set pulp picks.
pub(super) struct Lanes;

impl pulp::WithSimd for Lanes {
    type Output = Packing;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> Packing {
        Packing::of::<S>()
    }
}
