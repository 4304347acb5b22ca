//! Vector kernels over a batch of samples. The plain ones are written so
//! that the compiler vectorises them over one row per feature; the pulp
//! ones work on sample-major rows of whole vectors.

pub(crate) mod tanh;

use pulp::Simd;

/// `y += alpha · x`.
#[inline(always)]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.iter_mut().zip(x).for_each(|(y, x)| *y += alpha * x);
}

/// `x · y` with four partial sums, so the compiler can use vector lanes.
#[inline(always)]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let tail: f64 = xc
        .remainder()
        .iter()
        .zip(yc.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (a, b) in xc.zip(yc) {
        for k in 0..4 {
            acc[k] += a[k] * b[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The widest vector pulp picks (AVX-512: eight f64). Rows padded to it
/// are whole vectors on every instruction set.
pub(crate) const MAX_LANES: usize = 8;

/// Samples (or entries) a kernel keeps in registers at once: enough
/// independent sums to hide the latency of the multiply-adds.
pub(crate) const BLOCK: usize = 8;

// The kernels match on the block size with one arm for each of 1..=8.
const _: () = assert!(BLOCK == 8);

/// How values are laid out in vectors of `lanes` f64: rows padded to
/// whole vectors, and matrices stored as column vectors (vector `u` holds
/// columns `u·lanes..(u + 1)·lanes` of every row in turn). Algorithm code
/// asks it for lengths and positions instead of computing lane offsets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Packing {
    lanes: usize,
}

impl Packing {
    /// Vectors of `lanes` f64 (1 for plain scalars).
    #[inline(always)]
    pub(crate) const fn new(lanes: usize) -> Self {
        Self { lanes }
    }

    /// The vectors of the instruction set `S`.
    #[inline(always)]
    pub(crate) const fn of<S: Simd>() -> Self {
        Self::new(S::F64_LANES)
    }

    /// The widest vectors, [`MAX_LANES`].
    #[inline(always)]
    pub(crate) const fn widest() -> Self {
        Self::new(MAX_LANES)
    }

    /// F64 per vector.
    #[inline(always)]
    pub(crate) const fn lanes(self) -> usize {
        self.lanes
    }

    /// `n` values padded to whole vectors.
    #[inline(always)]
    pub(crate) const fn padded(self, n: usize) -> usize {
        n.next_multiple_of(self.lanes)
    }

    /// Vectors that hold `n` values.
    #[inline(always)]
    pub(crate) const fn vectors(self, n: usize) -> usize {
        n.div_ceil(self.lanes)
    }

    /// Column `lane` of vector `vector`.
    #[inline(always)]
    pub(crate) const fn column(self, vector: usize, lane: usize) -> usize {
        vector * self.lanes + lane
    }

    /// How many of the first `n` columns vector `vector` holds.
    #[inline(always)]
    pub(crate) const fn held(self, vector: usize, n: usize) -> usize {
        let start = vector * self.lanes;
        if n > start {
            let left = n - start;
            if left < self.lanes { left } else { self.lanes }
        } else {
            0
        }
    }

    /// The end, within the first `n` columns, of vector `vector`.
    #[inline(always)]
    pub(crate) const fn end_of(self, vector: usize, n: usize) -> usize {
        let end = (vector + 1) * self.lanes;
        if end < n { end } else { n }
    }

    /// Where `(row, column)` of a matrix of `rows` rows stored as column
    /// vectors sits.
    #[inline(always)]
    pub(crate) const fn index(self, rows: usize, row: usize, column: usize) -> usize {
        ((column / self.lanes) * rows + row) * self.lanes + column % self.lanes
    }
}

/// Rows of scalars, one per sample, `stride` apart.
#[derive(Clone, Copy)]
pub(crate) struct Rows<'a> {
    values: &'a [f64],
    stride: usize,
}

impl<'a> Rows<'a> {
    #[inline(always)]
    pub(crate) fn new(values: &'a [f64], stride: usize, rows: usize) -> Self {
        Self {
            values: &values[..rows * stride],
            stride,
        }
    }

    /// The first `len` entries of row `p`.
    #[inline(always)]
    pub(crate) fn get(&self, p: usize, len: usize) -> &'a [f64] {
        &self.values[p * self.stride..][..len]
    }
}

/// `row i of out = scale · Σ_p x_pi · d_p` for `i < count` and, if asked,
/// `bias = scale · Σ_p d_p`, where `d` has a row of whole vectors per
/// sample: the gradients of `Wᵀ` (as column vectors, [`Packing`]) and
/// of the bias from the inputs `x` and the errors `d`.
#[inline(always)]
pub(crate) fn outer<S: Simd>(
    simd: S,
    scale: f64,
    x: Rows<'_>,
    count: usize,
    d: &[f64],
    out: &mut [f64],
    bias: Option<&mut [f64]>,
) {
    products(simd, scale, x, count, d, out, bias, false);
}

/// The Gram matrix `Σ_p x_p x_pᵀ` of the first `count` entries of rows of
/// whole vectors, laid out as in [`outer`]: entry `(i, r)` at
/// `Packing::index(count, i, r)`. Only `i ≤ r` is written (and the
/// rest of the vector that holds it).
#[inline(always)]
pub(crate) fn gram<S: Simd>(simd: S, x: Rows<'_>, count: usize, out: &mut [f64]) {
    products(simd, 1.0, x, count, x.values, out, None, true);
}

/// [`outer`], or with `triangle` only the columns up to each vector's end.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn products<S: Simd>(
    simd: S,
    scale: f64,
    x: Rows<'_>,
    count: usize,
    d: &[f64],
    out: &mut [f64],
    bias: Option<&mut [f64]>,
    triangle: bool,
) {
    let (d, _) = S::as_simd_f64s(d);
    let (out, _) = S::as_mut_simd_f64s(out);
    let mut bias = bias.map(|b| S::as_mut_simd_f64s(b).0);
    let v = out.len() / count;
    let scale = simd.splat_f64s(scale);
    for (u, column) in out.chunks_exact_mut(count).enumerate() {
        let end = if triangle {
            Packing::of::<S>().end_of(u, count)
        } else {
            count
        };
        let mut i = 0;
        while i < end {
            let len = (end - i).min(BLOCK);
            macro_rules! block {
                ($n:literal) => {{
                    let (acc, sum) = outer_block::<S, $n>(simd, x, i, d, v, u);
                    for (out, acc) in column[i..i + $n].iter_mut().zip(acc) {
                        *out = simd.mul_f64s(acc, scale);
                    }
                    // Every block sums the errors alike; the first one
                    // gives the bias.
                    if let Some(bias) = bias.as_mut().filter(|_| i == 0) {
                        bias[u] = simd.mul_f64s(sum, scale);
                    }
                }};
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
            i += len;
        }
    }
}

/// Inputs `i..i + N` of vector `u` of [`outer`], and the sum of the
/// errors, in registers; the sums run over the samples in order.
#[inline(always)]
fn outer_block<S: Simd, const N: usize>(
    simd: S,
    x: Rows<'_>,
    i: usize,
    d: &[S::f64s],
    v: usize,
    u: usize,
) -> ([S::f64s; N], S::f64s) {
    let mut acc = [simd.splat_f64s(0.0); N];
    let mut sum = simd.splat_f64s(0.0);
    for (x, d) in x.values.chunks_exact(x.stride).zip(d.chunks_exact(v)) {
        let (x, d) = (&x[i..i + N], d[u]);
        for k in 0..N {
            acc[k] = simd.mul_add_e_f64s(simd.splat_f64s(x[k]), d, acc[k]);
        }
        sum = simd.add_f64s(sum, d);
    }
    (acc, sum)
}
