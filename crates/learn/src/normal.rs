//! The Gauss–Newton system of one Levenberg–Marquardt epoch: the residual
//! sum of squares, the gradient `g = Jᵀe` and the damped solves
//! `δ = (JᵀJ + μI)⁻¹ g`, in two ways.
//!
//! [`Dense`] forms the residual Jacobian `J` and its Gram matrix with faer;
//! it takes any network. [`TwoLayer`] is for one hidden layer under a
//! purelin output layer, the networks of both papers (2-5-6 in
//! 000_fb375101f8a70ec3.txt, 3-24-5 in 002_e7a614811c84d710.txt) and
//! MATLAB's `fitnet` default. There `JᵀJ` has a structure the dense path
//! throws away: an output weight only moves its own output, so the
//! output-by-output part of `JᵀJ` is block diagonal, one copy of
//! `Σ ĥ ĥᵀ` per output (ĥ = hidden activations and a 1), and every
//! hidden-layer entry factors into a per-sample outer product times one
//! entry of `W₂ᵀ diag(u²) W₂`. It builds `JᵀJ` from those pieces without
//! forming `J`, and solves the damped system by eliminating the output
//! blocks (a Schur complement of the hidden-layer size). With fewer
//! residuals than weights (the 3-24-5 net on 28 rows) it builds the dual
//! system `JJᵀ` from the same pieces instead ([`Dual`]). All give the same
//! step up to round-off (tested); on the 2-5-6 net an epoch costs about a
//! third of the dense one.

use crate::mlp::{Activation, JacobianScratch, Mlp};
use crate::train::Problem;
use crate::vector::{Rows, axpy, dot, gram, packed_index};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::cholesky::llt::solve::solve_in_place_with_conj as llt_solve;
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::solvers::Solve;
use faer::{Accum, Conj, Mat, MatRef, Par, Side};
use phalanx_math::na::{DMatrix, SymmetricEigen};
use pulp::Simd;

/// The system of one epoch, built the way that suits the network.
pub(crate) enum Normal {
    Dense(Box<Dense>),
    TwoLayer(Box<TwoLayer>),
}

impl Normal {
    /// The structured system when `net` has the shape for it, else the
    /// dense one; `rows` training samples.
    pub(crate) fn new(net: &Mlp, rows: usize) -> Self {
        match TwoLayer::new(net, rows) {
            Some(t) => Self::TwoLayer(Box::new(t)),
            None => Self::Dense(Box::new(Dense::new(net, rows))),
        }
    }

    /// Linearises the residuals of `net` on the training rows, weighted by
    /// the problem's output units; returns their sum of squares.
    pub(crate) fn linearise(&mut self, net: &Mlp, problem: &Problem<'_>, rows: &[usize]) -> f64 {
        match self {
            Self::Dense(d) => d.linearise(net, problem, rows),
            Self::TwoLayer(system) => pulp::Arch::new().dispatch(Linearise {
                system,
                net,
                problem,
                rows,
            }),
        }
    }

    /// `Jᵀe` of the last linearisation, in [`Mlp::parameters`] order.
    pub(crate) fn gradient(&self) -> &[f64] {
        match self {
            Self::Dense(d) => &d.grad,
            Self::TwoLayer(t) => &t.grad,
        }
    }

    /// Sum of squared residuals of `net` (a trial step) on the rows of the
    /// last linearisation.
    pub(crate) fn sse(&mut self, net: &Mlp, problem: &mut Problem<'_>, rows: &[usize]) -> f64 {
        match self {
            Self::Dense(_) => problem.sse(net, rows),
            Self::TwoLayer(system) => pulp::Arch::new().dispatch(Score { system, net }),
        }
    }

    /// `step = (JᵀJ + μI)⁻¹ Jᵀe`, in [`Mlp::parameters`] order.
    pub(crate) fn solve(&mut self, mu: f64, step: &mut [f64]) {
        match self {
            Self::Dense(d) => d.solve(mu, step),
            Self::TwoLayer(system) => pulp::Arch::new().dispatch(Step { system, mu, step }),
        }
    }
}

// The structured system's loops are plain loops, which the compiler
// vectorises for the instruction set pulp dispatches to; everything they
// call is `#[inline(always)]`, since a call out of line runs baseline code.
// Rust does not contract multiplies and adds; the Gram products
// (`vector::gram`) and `tanh` fuse them where the instruction set can
// (every vector set pulp dispatches to), and each sum runs in an order
// that does not depend on the vector width, so the vector sets round
// alike and the scalar fallback differs from them only by round-off.

/// [`TwoLayer::linearise`] through pulp.
struct Linearise<'a, 'p> {
    system: &'a mut TwoLayer,
    net: &'a Mlp,
    problem: &'a Problem<'p>,
    rows: &'a [usize],
}

impl pulp::WithSimd for Linearise<'_, '_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> f64 {
        self.system
            .linearise(simd, self.net, self.problem, self.rows)
    }
}

/// [`TwoLayer::sse`] through pulp.
struct Score<'a> {
    system: &'a mut TwoLayer,
    net: &'a Mlp,
}

impl pulp::WithSimd for Score<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> f64 {
        self.system.sse::<S>(self.net)
    }
}

/// [`TwoLayer::solve`] through pulp.
struct Step<'a> {
    system: &'a mut TwoLayer,
    mu: f64,
    step: &'a mut [f64],
}

impl pulp::WithSimd for Step<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        self.system.solve(simd, self.mu, self.step);
    }
}

/// `J` (row-major, residuals × parameters) and the lower triangle of its
/// Gram matrix: `JᵀJ`, or `JJᵀ` when there are fewer residuals than
/// weights (the step is then `Jᵀ(JJᵀ + μI)⁻¹e`, the same vector).
pub(crate) struct Dense {
    p: usize,
    dual: bool,
    jac: Vec<f64>,
    err: Vec<f64>,
    grad: Vec<f64>,
    gram: Mat<f64>,
    damped: Damped,
    rhs: Mat<f64>,
    step: Mat<f64>,
    scratch: JacobianScratch,
}

impl Dense {
    fn new(net: &Mlp, rows: usize) -> Self {
        let (p, m) = (net.parameter_count(), net.outputs());
        let r = rows * m;
        let dual = r < p;
        let n = if dual { r } else { p };
        Self {
            p,
            dual,
            jac: vec![0.0; r * p],
            err: vec![0.0; r],
            grad: vec![0.0; p],
            gram: Mat::zeros(n, n),
            damped: Damped::new(n),
            rhs: Mat::zeros(n, 1),
            step: Mat::zeros(p, 1),
            scratch: net.jacobian_scratch(),
        }
    }

    fn linearise(&mut self, net: &Mlp, problem: &Problem<'_>, rows: &[usize]) -> f64 {
        let (p, m) = (self.p, net.outputs());
        self.grad.fill(0.0);
        for (s, &i) in rows.iter().enumerate() {
            let block = &mut self.jac[s * m * p..(s + 1) * m * p];
            net.sample_jacobian(problem.input(i), &mut self.scratch, block);
            let (target, output) = (problem.target(i), self.scratch.output());
            for (o, row) in block.chunks_exact_mut(p).enumerate() {
                let unit = problem.units[o];
                let e = (output[o] - target[o]) * unit;
                self.err[s * m + o] = e;
                for (g, d) in self.grad.iter_mut().zip(row.iter_mut()) {
                    *d *= unit;
                    *g += *d * e;
                }
            }
        }
        // Lower triangle only; the factorisations read no more.
        let j = MatRef::from_row_major_slice(&self.jac, self.err.len(), p);
        let (lhs, rhs) = if self.dual {
            (j, j.transpose())
        } else {
            (j.transpose(), j)
        };
        let full = BlockStructure::Rectangular;
        triangular::matmul(
            self.gram.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            lhs,
            full,
            rhs,
            full,
            1.0,
            Par::Seq,
        );
        self.err.iter().map(|e| e * e).sum()
    }

    fn solve(&mut self, mu: f64, step: &mut [f64]) {
        let b = if self.dual { &self.err } else { &self.grad };
        for (k, &v) in b.iter().enumerate() {
            self.rhs[(k, 0)] = v;
        }
        self.damped.solve(&self.gram, mu, self.rhs.as_mut());
        if self.dual {
            let j = MatRef::from_row_major_slice(&self.jac, self.err.len(), self.p);
            matmul(
                self.step.as_mut(),
                Accum::Replace,
                j.transpose(),
                self.rhs.as_ref(),
                1.0,
                Par::Seq,
            );
            for (k, s) in step.iter_mut().enumerate() {
                *s = self.step[(k, 0)];
            }
        } else {
            for (k, s) in step.iter_mut().enumerate() {
                *s = self.rhs[(k, 0)];
            }
        }
    }
}

/// Solves `(A + μI) x = b` for a symmetric `A` given by its lower
/// triangle: Cholesky (faer) in a buffer kept between solves, or pivoted
/// LBLᵀ when round-off makes the damped matrix indefinite.
struct Damped {
    matrix: Mat<f64>,
    scratch: MemBuffer,
}

impl Damped {
    fn new(n: usize) -> Self {
        Self {
            matrix: Mat::zeros(n, n),
            scratch: MemBuffer::new(cholesky_in_place_scratch::<f64>(
                n,
                Par::Seq,
                Default::default(),
            )),
        }
    }

    /// `b ← (A + μI)⁻¹ b`.
    fn solve(&mut self, lower: &Mat<f64>, mu: f64, b: faer::MatMut<'_, f64>) {
        self.matrix.copy_from(lower);
        for k in 0..self.matrix.nrows() {
            self.matrix[(k, k)] += mu;
        }
        let stack = MemStack::new(&mut self.scratch);
        let factored = cholesky_in_place(
            self.matrix.as_mut(),
            Default::default(),
            Par::Seq,
            stack,
            Default::default(),
        );
        if factored.is_ok() {
            llt_solve(self.matrix.as_ref(), Conj::No, b, Par::Seq, stack);
        } else {
            lblt_solve(lower, mu, b);
        }
    }
}

/// `(A + μI) x = b` by pivoted LBLᵀ, `A` given by its lower triangle.
fn lblt_solve(lower: &Mat<f64>, mu: f64, b: faer::MatMut<'_, f64>) {
    let n = lower.nrows();
    let damped = Mat::from_fn(n, n, |i, j| {
        let v = if i >= j { lower[(i, j)] } else { lower[(j, i)] };
        if i == j { v + mu } else { v }
    });
    damped.lblt(Side::Lower).solve_in_place(b);
}

/// `JᵀJ` of a one-hidden-layer network with a purelin output layer, from
/// per-sample pieces.
///
/// With `x̂ = [x; 1]`, `ĥ = [h; 1]`, `d = f'(z)`, `v = d ⊗ x̂` (entry
/// `(j, i)` is `d_j x̂_i`) and output units `u`, the residual `e_o` has
/// derivatives `u_o ĥ_k` for the output weights of row `o` and
/// `u_o W₂[o, j] v_ji` for hidden weight `(j, i)`. Summed over samples:
///
/// - output block `o`: `u_o² G`, `G = Σ ĥ ĥᵀ`, zero between outputs;
/// - hidden × hidden: `M[j, l] · V[(j, i), (l, m)]`, `V = Σ v vᵀ`,
///   `M = W₂ᵀ diag(u²) W₂`;
/// - hidden × output `o`: `u_o² W₂[o, j] · R[(j, i), k]`, `R = Σ v ĥᵀ`.
///
/// Once per epoch `G = QΛQᵀ` (size `H + 1`), so every output block
/// `u_o² G + μI = Q(u_o²Λ + μ)Qᵀ` is inverted for any `μ` by a diagonal.
/// Each damped solve then forms the Schur complement of the hidden block
/// (size `H(I + 1)`), factors it by Cholesky and substitutes back.
///
/// The sums over samples are Gram products of sample-major rows (the
/// `[v; ĥ]` of each sample, and the rows of `Yᵀ` below), built a whole
/// vector at a time with no sum across the lanes of a vector; the hidden
/// block, the Schur complement and its factor are upper triangles in rows
/// padded to whole vectors. `G` is a lower triangle, row-major.
#[derive(Debug)]
pub(crate) struct TwoLayer {
    inputs: usize,
    hidden: usize,
    outputs: usize,
    activation: Activation,
    /// Output-layer weights `W₂` (row-major) and units of the last linearisation.
    w2: Vec<f64>,
    units: Vec<f64>,
    /// Sample-major rows `[v; ĥ]` of `width` entries (a multiple of eight,
    /// whole vectors for every lane count), their Gram matrix `sums`
    /// ([`gram`]), and from it the sums `G` (lower) and `Rᵀ`.
    width: usize,
    pieces: Vec<f64>,
    sums: Vec<f64>,
    g: Vec<f64>,
    rt: Vec<f64>,
    /// `Jᵀe` in blocked order: hidden `(j, i)`, then output `(o, k)`.
    g_hidden: Vec<f64>,
    g_output: Vec<f64>,
    /// `Jᵀe` in parameter order, and where each blocked entry sits in it.
    grad: Vec<f64>,
    order: Vec<usize>,
    // The training batch feature-major: row f holds feature f of every
    // sample, so each step below is a vector loop over the samples.
    rows: usize,
    x_hat: Vec<f64>,
    targets: Vec<f64>,
    h_hat: Vec<f64>,
    d: Vec<f64>,
    /// The residuals `e_o = u_o (y_o − t_o)`, and `u_o e_o`.
    e: Vec<f64>,
    ue: Vec<f64>,
    /// `Σ_o u_o e_o W₂[o, j]`, the error reaching hidden neuron `j`.
    back: Vec<f64>,
    v_rows: Vec<f64>,
    /// One output row of a trial forward pass.
    y_row: Vec<f64>,
    // Per epoch, from the sums: M = W₂ᵀ diag(u²) W₂ and the hidden block
    // of JᵀJ (on and above the diagonal, rows `y_width` apart); the
    // eigenvectors Q (columns, row-major) and eigenvalues of G; Pᵀ = Qᵀ Rᵀ;
    // Qᵀ g_o per output; cᵀ[o, a] = u_o² W₂[o, j(a)]. The hidden × output
    // block of JᵀJ is c[a, o] · R[a, k].
    m: Vec<f64>,
    hidden_block: Vec<f64>,
    q: Vec<f64>,
    lambda: Vec<f64>,
    /// `false` when the eigen-solver gave up; solves then take the fallback.
    eigen_ok: bool,
    pt: Vec<f64>,
    g_rot: Vec<f64>,
    ct: Vec<f64>,
    // Per epoch, the rows cp[(o, k), a] = cᵀ[o, a] Pᵀ[k, a], `y_width` apart,
    // and their transpose `cpt` (rows `t_width` apart).
    // Per solve: w_ok = (u_o² λ_k + μ)^(−½) and Y[a, (o, k)] = cp[(o, k), a] w_ok,
    // kept as the rows of Yᵀ, so that C (D + μI)⁻¹ Cᵀ = Y Yᵀ (in `yy`).
    y_width: usize,
    t_width: usize,
    cp: Vec<f64>,
    cpt: Vec<f64>,
    w: Vec<f64>,
    yt: Vec<f64>,
    yy: Vec<f64>,
    /// The Schur complement on and above the diagonal, rows `y_width`
    /// apart, then its factor ([`cholesky`]) and the factor's reciprocal
    /// diagonal.
    schur: Vec<f64>,
    inverse_diagonal: Vec<f64>,
    /// Right-hand side, then step, of the hidden block.
    rhs: Vec<f64>,
    /// `(cpᵀ)ᵀ δ_hidden`: `Yᵀ δ_hidden` before the weights `w`.
    back_out: Vec<f64>,
    /// The output block in the eigenbasis, then in weights.
    z_out: Vec<f64>,
    y_out: Vec<f64>,
    /// The dual system, which replaces everything from `G` on when there
    /// are fewer residuals than weights and the Schur complement is large.
    dual: Option<Box<Dual>>,
}

impl TwoLayer {
    /// `None` unless `net` has one hidden layer under a purelin output
    /// layer. The Schur complement is used when it is at most half the size
    /// of the smaller dense system, else the dual system when there are
    /// fewer residuals than weights (the 3-24-5 net on 28 rows: 140
    /// residuals, a Schur complement of 96); otherwise `None`.
    fn new(net: &Mlp, rows: usize) -> Option<Self> {
        let layers = net.layers();
        if layers.len() != 2 || layers[1].activation() != Activation::Purelin {
            return None;
        }
        let (i, h, o) = (net.inputs(), layers[0].outputs(), net.outputs());
        let nh = h * (i + 1);
        let (p, residuals) = (net.parameter_count(), rows * o);
        let dual = if 2 * nh <= p.min(residuals) {
            None
        } else if residuals < p {
            Some(Box::new(Dual::new(i, h, rows, o)))
        } else {
            return None;
        };
        // Buffers of the Schur-complement path only.
        let schur = |len: usize| {
            if dual.is_some() {
                Vec::new()
            } else {
                vec![0.0; len]
            }
        };
        let hh = h + 1;
        let (width, y_width) = ((nh + hh).next_multiple_of(8), nh.next_multiple_of(8));
        let t_width = (o * hh).next_multiple_of(8);
        let mut system = Self {
            inputs: i,
            hidden: h,
            outputs: o,
            activation: layers[0].activation(),
            w2: vec![0.0; o * h],
            units: vec![0.0; o],
            width,
            pieces: schur(rows * width),
            sums: schur((nh + hh) * width),
            g: schur(hh * hh),
            rt: schur(hh * nh),
            g_hidden: vec![0.0; nh],
            g_output: vec![0.0; o * hh],
            grad: vec![0.0; net.parameter_count()],
            order: Vec::new(),
            rows,
            x_hat: vec![1.0; (i + 1) * rows],
            targets: vec![0.0; o * rows],
            h_hat: vec![1.0; hh * rows],
            d: vec![0.0; h * rows],
            e: vec![0.0; o * rows],
            ue: vec![0.0; o * rows],
            back: vec![0.0; h * rows],
            v_rows: vec![0.0; nh * rows],
            y_row: vec![0.0; rows],
            m: schur(h * y_width),
            hidden_block: schur(nh * y_width),
            q: schur(hh * hh),
            lambda: schur(hh),
            eigen_ok: false,
            pt: schur(hh * nh),
            g_rot: schur(o * hh),
            ct: schur(o * nh),
            y_width,
            t_width,
            cp: schur(o * hh * y_width),
            cpt: schur(nh * t_width),
            w: schur(o * hh),
            yt: schur(o * hh * y_width),
            yy: schur(nh * y_width),
            schur: schur(nh * y_width),
            inverse_diagonal: schur(nh),
            rhs: schur(nh),
            back_out: schur(t_width),
            z_out: schur(o * hh),
            y_out: schur(o * hh),
            dual,
        };
        let order = (0..nh)
            .map(|a| system.hidden_index(a / (i + 1), a % (i + 1)))
            .chain((0..o * hh).map(|b| system.output_index(b / hh, b % hh)))
            .collect();
        system.order = order;
        Some(system)
    }

    fn nh(&self) -> usize {
        self.hidden * (self.inputs + 1)
    }

    #[inline(always)]
    fn linearise<S: Simd>(
        &mut self,
        simd: S,
        net: &Mlp,
        problem: &Problem<'_>,
        rows: &[usize],
    ) -> f64 {
        let (ni, h, hh, n) = (self.inputs, self.hidden, self.hidden + 1, self.rows);
        let nh = self.nh();
        self.w2.copy_from_slice(net.layers()[1].weights());
        self.units.copy_from_slice(&problem.units);
        for (s, &row) in rows.iter().enumerate() {
            for (i, &x) in problem.input(row).iter().enumerate() {
                self.x_hat[i * n + s] = x;
            }
            for (o, &t) in problem.target(row).iter().enumerate() {
                self.targets[o * n + s] = t;
            }
        }
        let sse = self.forward::<S>(net);
        // f'(z) from h, then back_j = Σ_o u_o e_o W₂[o, j].
        for j in 0..h {
            let (hj, dj) = (
                &self.h_hat[j * n..(j + 1) * n],
                &mut self.d[j * n..(j + 1) * n],
            );
            dj.fill(1.0);
            self.activation.scale_by_derivative(hj, dj);
            let back = &mut self.back[j * n..(j + 1) * n];
            back.fill(0.0);
            for (o, ue) in self.ue.chunks_exact(n).enumerate() {
                axpy(self.w2[o * h + j], ue, back);
            }
        }
        // v_(j, i) = d_j x̂_i, one row per hidden parameter.
        for (a, v) in self.v_rows.chunks_exact_mut(n).enumerate() {
            let (dj, xi) = (
                &self.d[(a / (ni + 1)) * n..],
                &self.x_hat[(a % (ni + 1)) * n..],
            );
            v.iter_mut()
                .zip(dj)
                .zip(xi)
                .for_each(|((v, d), x)| *v = d * x);
        }
        // Jᵀe: hidden parameter (j, i) gets v_(j, i) · back_j, output
        // parameter (o, k) gets (u_o e_o) · ĥ_k.
        for (a, va) in self.v_rows.chunks_exact(n).enumerate() {
            let j = a / (ni + 1);
            self.g_hidden[a] = dot(va, &self.back[j * n..(j + 1) * n]);
        }
        for (o, ue) in self.ue.chunks_exact(n).enumerate() {
            for (k, hk) in self.h_hat.chunks_exact(n).enumerate() {
                self.g_output[o * hh + k] = dot(ue, hk);
            }
        }
        let mut grad = core::mem::take(&mut self.grad);
        self.scatter(&self.g_hidden, &self.g_output, &mut grad);
        self.grad = grad;
        if let Some(mut dual) = self.dual.take() {
            dual.build(self);
            self.dual = Some(dual);
            return sse;
        }
        // The sums over samples G = Σ ĥĥᵀ, V = Σ vvᵀ and R = Σ vĥᵀ are
        // blocks of the Gram matrix of the rows [v; ĥ], one per sample.
        let (features, width) = (nh + hh, self.width);
        for (p, row) in self.pieces.chunks_exact_mut(width).enumerate() {
            for (a, x) in row[..nh].iter_mut().enumerate() {
                *x = self.v_rows[a * n + p];
            }
            for (k, x) in row[nh..features].iter_mut().enumerate() {
                *x = self.h_hat[k * n + p];
            }
        }
        gram(
            simd,
            Rows::new(&self.pieces, width, n),
            features,
            &mut self.sums,
        );
        let sums = &self.sums;
        // Entry (r, c) for r ≥ c, the part `gram` writes.
        let sum = |r: usize, c: usize| sums[packed_index(features, S::F64_LANES, c, r)];
        for k in 0..hh {
            for m in 0..=k {
                self.g[k * hh + m] = sum(nh + k, nh + m);
            }
        }
        for a in 0..nh {
            for k in 0..hh {
                self.rt[k * nh + a] = sum(nh + k, a);
            }
        }
        // M = W₂ᵀ diag(u²) W₂, row j spread over the hidden parameters
        // (entry b is M[j, l] for b = (l, i)), then the hidden block
        // M[j, l] · V[(j, i), (l, m)] a whole vector at a time from the
        // Gram matrix's vectors (see `gram`): right on and above the
        // diagonal, finite below it, zero in the padding.
        let (h, w, yw) = (self.hidden, ni + 1, self.y_width);
        for (j, row) in self.m.chunks_exact_mut(yw).enumerate() {
            for (l, columns) in row[..nh].chunks_exact_mut(w).enumerate() {
                let m: f64 = (0..self.outputs)
                    .map(|o| {
                        let u = self.units[o];
                        u * u * self.w2[o * h + j] * self.w2[o * h + l]
                    })
                    .sum();
                columns.fill(m);
            }
        }
        {
            let v = yw / S::F64_LANES;
            let (sums, _) = S::as_simd_f64s(&self.sums);
            let (m, _) = S::as_simd_f64s(&self.m);
            let (block, _) = S::as_mut_simd_f64s(&mut self.hidden_block);
            for (a, row) in block.chunks_exact_mut(v).enumerate() {
                let m_row = &m[(a / w) * v..][..v];
                for (u, (x, m)) in row.iter_mut().zip(m_row).enumerate() {
                    *x = simd.mul_f64s(*m, sums[u * features + a]);
                }
            }
        }
        for (o, ct) in self.ct.chunks_exact_mut(nh).enumerate() {
            let u2 = self.units[o] * self.units[o];
            for (neuron, c) in ct.chunks_exact_mut(w).enumerate() {
                c.fill(u2 * self.w2[o * h + neuron]);
            }
        }
        // G = Q Λ Qᵀ: every output block u_o² G + μI shares Q.
        let g = DMatrix::from_fn(hh, hh, |r, c| self.g[r.max(c) * hh + r.min(c)]);
        self.eigen_ok = match SymmetricEigen::try_new(g, f64::EPSILON, 10_000) {
            Some(e) => {
                for k in 0..hh {
                    // G is a Gram matrix: a negative eigenvalue is round-off.
                    self.lambda[k] = e.eigenvalues[k].max(0.0);
                    for r in 0..hh {
                        self.q[r * hh + k] = e.eigenvectors[(r, k)];
                    }
                }
                true
            }
            None => false,
        };
        for (k, pk) in self.pt.chunks_exact_mut(nh).enumerate() {
            pk.fill(0.0);
            for (rm, qm) in self.rt.chunks_exact(nh).zip(self.q.chunks_exact(hh)) {
                axpy(qm[k], rm, pk);
            }
        }
        for (gr, go) in self
            .g_rot
            .chunks_exact_mut(hh)
            .zip(self.g_output.chunks_exact(hh))
        {
            gr.fill(0.0);
            for (&gm, qm) in go.iter().zip(self.q.chunks_exact(hh)) {
                axpy(gm, qm, gr);
            }
        }
        let mut rows = self.cp.chunks_exact_mut(self.y_width);
        for ct in self.ct.chunks_exact(nh) {
            for (pk, row) in self.pt.chunks_exact(nh).zip(&mut rows) {
                row[..nh]
                    .iter_mut()
                    .zip(ct)
                    .zip(pk)
                    .for_each(|((x, c), p)| *x = c * p);
            }
        }
        let (tw, yw) = (self.t_width, self.y_width);
        for (ok, row) in self.cp.chunks_exact(yw).enumerate() {
            for (a, &x) in row[..nh].iter().enumerate() {
                self.cpt[a * tw + ok] = x;
            }
        }
        sse
    }

    /// Forward pass of `net` over the batch: `ĥ`, `e_o` and `u_o e_o`
    /// kept, the sum of squared residuals `Σ e_o²` returned.
    #[inline(always)]
    fn forward<S: Simd>(&mut self, net: &Mlp) -> f64 {
        let (ni, h, n) = (self.inputs, self.hidden, self.rows);
        let (l1, l2) = (&net.layers()[0], &net.layers()[1]);
        for (j, (w, &b)) in l1.weights().chunks_exact(ni).zip(l1.bias()).enumerate() {
            let z = &mut self.h_hat[j * n..(j + 1) * n];
            z.fill(b);
            for (&wi, xi) in w.iter().zip(self.x_hat.chunks_exact(n)) {
                axpy(wi, xi, z);
            }
            if S::IS_SCALAR {
                self.activation.apply_slice(z);
            } else {
                self.activation.apply_slice_fma(z);
            }
        }
        let mut sse = 0.0;
        for (o, (w, &b)) in l2.weights().chunks_exact(h).zip(l2.bias()).enumerate() {
            let y = &mut self.y_row;
            y.fill(b);
            for (&wj, hj) in w.iter().zip(self.h_hat.chunks_exact(n)) {
                axpy(wj, hj, y);
            }
            let (u, t) = (self.units[o], &self.targets[o * n..(o + 1) * n]);
            let span = o * n..(o + 1) * n;
            let (ue, es) = (&mut self.ue[span.clone()], &mut self.e[span]);
            for (((ue, es), y), t) in ue.iter_mut().zip(es.iter_mut()).zip(y.iter()).zip(t) {
                let e = (y - t) * u;
                *es = e;
                *ue = u * e;
            }
            // Partial sums, so that the loop above vectorises.
            sse += dot(es, es);
        }
        sse
    }

    /// Sum of squared residuals of `net` on the batch of the last
    /// linearisation.
    #[inline(always)]
    fn sse<S: Simd>(&mut self, net: &Mlp) -> f64 {
        self.forward::<S>(net)
    }

    /// Position in [`Mlp::parameters`] of hidden weight `(j, i)`; `i = I`
    /// is the bias of neuron `j`.
    #[inline(always)]
    fn hidden_index(&self, j: usize, i: usize) -> usize {
        let (ni, h) = (self.inputs, self.hidden);
        if i < ni { j * ni + i } else { h * ni + j }
    }

    /// Position in [`Mlp::parameters`] of output weight `(o, k)`; `k = H`
    /// is the bias of output `o`.
    #[inline(always)]
    fn output_index(&self, o: usize, k: usize) -> usize {
        let (h, base) = (self.hidden, self.hidden * (self.inputs + 1));
        if k < h {
            base + o * h + k
        } else {
            base + self.outputs * h + o
        }
    }

    /// Blocked vectors (hidden `(j, i)`, then output `(o, k)`) → parameter order.
    #[inline(always)]
    fn scatter(&self, hidden: &[f64], output: &[f64], to: &mut [f64]) {
        for (v, &at) in hidden.iter().chain(output).zip(&self.order) {
            to[at] = *v;
        }
    }

    #[inline(always)]
    fn solve<S: Simd>(&mut self, simd: S, mu: f64, step: &mut [f64]) {
        if let Some(mut dual) = self.dual.take() {
            dual.solve(self, mu, step);
            self.dual = Some(dual);
            return;
        }
        if !self.solve_by_blocks(simd, mu, step) {
            // Round-off or the eigen-solver spoilt a block: solve the
            // assembled system instead.
            let gram = self.assemble();
            let mut rhs = Mat::from_fn(self.grad.len(), 1, |k, _| self.grad[k]);
            lblt_solve(&gram, mu, rhs.as_mut());
            for (k, s) in step.iter_mut().enumerate() {
                *s = rhs[(k, 0)];
            }
        }
    }

    /// The Schur-complement solve; `false` when it cannot be trusted.
    #[inline(always)]
    fn solve_by_blocks<S: Simd>(&mut self, simd: S, mu: f64, step: &mut [f64]) -> bool {
        if !self.eigen_ok {
            return false;
        }
        let (nh, hh, no) = (self.nh(), self.hidden + 1, self.outputs);
        let oh = no * hh;
        // One test after the loop, so that the loop vectorises.
        let mut finite = true;
        for (w, u) in self.w.chunks_exact_mut(hh).zip(&self.units) {
            let u2 = u * u;
            for (w, lambda) in w.iter_mut().zip(&self.lambda) {
                let d = u2 * lambda + mu;
                finite &= d > 0.0 && d.is_finite();
                *w = 1.0 / d.sqrt();
            }
        }
        if !finite {
            return false;
        }
        // Yᵀ and z = W Qᵀ g_output.
        let yw = self.y_width;
        for ((yt, cp), &w) in self
            .yt
            .chunks_exact_mut(yw)
            .zip(self.cp.chunks_exact(yw))
            .zip(&self.w)
        {
            yt.iter_mut().zip(cp).for_each(|(y, c)| *y = c * w);
        }
        for ((z, g), w) in self.z_out.iter_mut().zip(&self.g_rot).zip(&self.w) {
            *z = g * w;
        }
        // S = A + μI − Y Yᵀ on and above the diagonal, a whole vector at a
        // time: `yy` holds vector u of row a at u·H(I + 1) + a.
        gram(simd, Rows::new(&self.yt, yw, oh), nh, &mut self.yy);
        {
            let v = yw / S::F64_LANES;
            let (yy, _) = S::as_simd_f64s(&self.yy);
            let (block, _) = S::as_simd_f64s(&self.hidden_block);
            let (schur, _) = S::as_mut_simd_f64s(&mut self.schur);
            let rows = schur.chunks_exact_mut(v).zip(block.chunks_exact(v));
            for (a, (row, block)) in rows.enumerate() {
                for (u, (s, b)) in row.iter_mut().zip(block).enumerate() {
                    *s = simd.sub_f64s(*b, yy[u * nh + a]);
                }
            }
        }
        for (a, row) in self.schur.chunks_exact_mut(yw).enumerate() {
            row[a] += mu;
        }
        // rhs = g_hidden − Y z.
        self.rhs.copy_from_slice(&self.g_hidden);
        for (yt, &z) in self.yt.chunks_exact(yw).zip(&self.z_out) {
            axpy(-z, &yt[..nh], &mut self.rhs);
        }
        let (factor, inverse) = (&mut self.schur, &mut self.inverse_diagonal);
        if !cholesky(factor, nh, yw, inverse) {
            return false;
        }
        forward_substitute(factor, nh, yw, inverse, &mut self.rhs);
        backward_substitute(factor, nh, yw, inverse, &mut self.rhs);
        // δ_o = Q W_o (z_o − (Yᵀ δ_hidden)_o), with Yᵀ δ = w ∘ (cpᵀ)ᵀ δ.
        let tw = self.t_width;
        self.back_out.fill(0.0);
        for (row, &d) in self.cpt.chunks_exact(tw).zip(&self.rhs) {
            axpy(d, row, &mut self.back_out);
        }
        for ((z, b), w) in self.z_out.iter_mut().zip(&self.back_out).zip(&self.w) {
            *z -= w * b;
        }
        for (t, w) in self.z_out.iter_mut().zip(&self.w) {
            *t *= w;
        }
        for o in 0..no {
            let t = &self.z_out[o * hh..(o + 1) * hh];
            let out = &mut self.y_out[o * hh..(o + 1) * hh];
            for (r, v) in out.iter_mut().enumerate() {
                *v = dot(&self.q[r * hh..(r + 1) * hh], t);
            }
        }
        self.scatter(&self.rhs, &self.y_out, step);
        true
    }

    /// Lower triangle of the whole `JᵀJ` in parameter order.
    fn assemble(&self) -> Mat<f64> {
        let (nh, hh) = (self.nh(), self.hidden + 1);
        let mut gram = Mat::zeros(self.grad.len(), self.grad.len());
        let mut put = |r: usize, c: usize, v: f64| gram[(r.max(c), r.min(c))] = v;
        let w = self.inputs + 1;
        let hidden = |a: usize| self.hidden_index(a / w, a % w);
        for a in 0..nh {
            for b in 0..=a {
                put(
                    hidden(a),
                    hidden(b),
                    self.hidden_block[b * self.y_width + a],
                );
            }
            for o in 0..self.outputs {
                for k in 0..hh {
                    let v = self.ct[o * nh + a] * self.rt[k * nh + a];
                    put(hidden(a), self.output_index(o, k), v);
                }
            }
        }
        for o in 0..self.outputs {
            let u2 = self.units[o] * self.units[o];
            for k in 0..hh {
                for m in 0..=k {
                    let v = u2 * self.g[k * hh + m];
                    put(self.output_index(o, k), self.output_index(o, m), v);
                }
            }
        }
        gram
    }
}

/// The dual system of [`TwoLayer`], for fewer residuals than weights:
/// `K = JJᵀ` from the per-sample pieces and `step = Jᵀ(K + μI)⁻¹e`, the
/// same vector as the primal step. Residual `(o, p)` (output `o`, sample
/// `p`) has the Jacobian row `u_o W₂[o, j] f'_pj x̂_p` on the weights of
/// hidden neuron `j` and `u_o ĥ_p` on those of output `o`, so
/// `K[(o, p), (o', q)] = (B Bᵀ)[(o, p), (o', q)] · x̂_p·x̂_q + [o = o'] u_o² ĥ_p·ĥ_q`
/// with `B[(o, p), j] = u_o W₂[o, j] f'_pj`: one product of the hidden
/// size instead of one of the parameter count, and `J` is never formed.
struct Dual {
    /// `B`, row-major, residuals ordered `(o, p)`.
    b: Vec<f64>,
    /// `x̂_p·x̂_q` and `ĥ_p·ĥ_q`, both triangles, row-major.
    xx: Vec<f64>,
    hh: Vec<f64>,
    /// `K` (lower), its damped solver, and the right-hand side, then `z`.
    kernel: Mat<f64>,
    damped: Damped,
    rhs: Mat<f64>,
    /// `e` and `ĥ` of the linearisation: trial forward passes overwrite
    /// the batch's copies.
    e: Vec<f64>,
    h_hat: Vec<f64>,
    /// `z`, then `β_j = Σ_o u_o W₂[o, j] z_o` per sample.
    z: Vec<f64>,
    beta: Vec<f64>,
    /// The step in blocked order.
    hidden: Vec<f64>,
    output: Vec<f64>,
}

impl core::fmt::Debug for Dual {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Dual")
            .field("residuals", &self.e.len())
            .finish_non_exhaustive()
    }
}

impl Dual {
    fn new(inputs: usize, hidden: usize, rows: usize, outputs: usize) -> Self {
        let (r, hh) = (rows * outputs, hidden + 1);
        Self {
            b: vec![0.0; r * hidden],
            xx: vec![0.0; rows * rows],
            hh: vec![0.0; rows * rows],
            kernel: Mat::zeros(r, r),
            damped: Damped::new(r),
            rhs: Mat::zeros(r, 1),
            e: vec![0.0; r],
            h_hat: vec![0.0; hh * rows],
            z: vec![0.0; r],
            beta: vec![0.0; hidden * rows],
            hidden: vec![0.0; hidden * (inputs + 1)],
            output: vec![0.0; outputs * hh],
        }
    }

    /// `K` from the pieces of `two`'s linearisation.
    #[inline(always)]
    fn build(&mut self, two: &TwoLayer) {
        let (h, n, m) = (two.hidden, two.rows, two.outputs);
        self.e.copy_from_slice(&two.e);
        self.h_hat.copy_from_slice(&two.h_hat);
        for (a, row) in self.b.chunks_exact_mut(h).enumerate() {
            let (o, p) = (a / n, a % n);
            let u = two.units[o];
            for (j, b) in row.iter_mut().enumerate() {
                *b = u * two.w2[o * h + j] * two.d[j * n + p];
            }
        }
        let b = MatRef::from_row_major_slice(&self.b, m * n, h);
        let full = BlockStructure::Rectangular;
        triangular::matmul(
            self.kernel.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Replace,
            b,
            full,
            b.transpose(),
            full,
            1.0,
            Par::Seq,
        );
        let sample_gram = |features: &[f64], out: &mut [f64]| {
            out.fill(0.0);
            for f in features.chunks_exact(n) {
                for (p, row) in out.chunks_exact_mut(n).enumerate() {
                    axpy(f[p], f, row);
                }
            }
        };
        sample_gram(&two.x_hat, &mut self.xx);
        sample_gram(&self.h_hat, &mut self.hh);
        for o in 0..m {
            let u2 = two.units[o] * two.units[o];
            for p in 0..n {
                let a = o * n + p;
                for o2 in 0..=o {
                    let last = if o2 == o { p } else { n - 1 };
                    for q in 0..=last {
                        let at = p * n + q;
                        let mut k = self.kernel[(a, o2 * n + q)] * self.xx[at];
                        if o2 == o {
                            k += u2 * self.hh[at];
                        }
                        self.kernel[(a, o2 * n + q)] = k;
                    }
                }
            }
        }
    }

    /// `step = Jᵀ(K + μI)⁻¹e` in [`Mlp::parameters`] order.
    #[inline(always)]
    fn solve(&mut self, two: &TwoLayer, mu: f64, step: &mut [f64]) {
        let (h, n, hh) = (two.hidden, two.rows, two.hidden + 1);
        for (k, &e) in self.e.iter().enumerate() {
            self.rhs[(k, 0)] = e;
        }
        self.damped.solve(&self.kernel, mu, self.rhs.as_mut());
        for (k, z) in self.z.iter_mut().enumerate() {
            *z = self.rhs[(k, 0)];
        }
        // Jᵀz: hidden (j, i) gets v_(j, i) · β_j, output (o, k) gets
        // u_o ĥ_k · z_o.
        for (j, beta) in self.beta.chunks_exact_mut(n).enumerate() {
            beta.fill(0.0);
            for (o, z) in self.z.chunks_exact(n).enumerate() {
                axpy(two.units[o] * two.w2[o * h + j], z, beta);
            }
        }
        let w = two.inputs + 1;
        for (a, (out, v)) in self
            .hidden
            .iter_mut()
            .zip(two.v_rows.chunks_exact(n))
            .enumerate()
        {
            let j = a / w;
            *out = dot(v, &self.beta[j * n..(j + 1) * n]);
        }
        for (o, z) in self.z.chunks_exact(n).enumerate() {
            for (k, hk) in self.h_hat.chunks_exact(n).enumerate() {
                self.output[o * hh + k] = two.units[o] * dot(hk, z);
            }
        }
        two.scatter(&self.hidden, &self.output, step);
    }
}

/// `A = Uᵀ U` in place, for `a` holding `A` on and above the diagonal in
/// `n` rows `width` apart (zero in the padding): on return `U` on and
/// above the diagonal, zeros below it, and `inverse[k] = 1 / U_kk`. Each
/// step subtracts whole padded rows, so the loops vectorise; what that
/// writes below the diagonal is cleared when its row becomes the pivot.
/// `false` unless `A` is numerically positive definite.
#[inline(always)]
fn cholesky(a: &mut [f64], n: usize, width: usize, inverse: &mut [f64]) -> bool {
    for k in 0..n {
        let (done, rest) = a.split_at_mut((k + 1) * width);
        let pivot = &mut done[k * width..];
        pivot[..k].fill(0.0);
        let d = pivot[k];
        let inv = 1.0 / d.sqrt();
        if !(d > 0.0 && inv.is_finite()) {
            return false;
        }
        inverse[k] = inv;
        pivot.iter_mut().for_each(|x| *x *= inv);
        for (row, &f) in rest.chunks_exact_mut(width).zip(&pivot[k + 1..n]) {
            row.iter_mut()
                .zip(pivot.iter())
                .for_each(|(y, x)| *y -= f * x);
        }
    }
    true
}

/// `b ← U⁻ᵀ b` for `U` from [`cholesky`].
#[inline(always)]
fn forward_substitute(u: &[f64], n: usize, width: usize, inverse: &[f64], b: &mut [f64]) {
    for k in 0..n {
        b[k] *= inverse[k];
        let (done, rest) = b.split_at_mut(k + 1);
        axpy(
            -done[k],
            &u[k * width + k + 1..k * width + n],
            &mut rest[..n - k - 1],
        );
    }
}

/// `b ← U⁻¹ b` for `U` from [`cholesky`].
#[inline(always)]
fn backward_substitute(u: &[f64], n: usize, width: usize, inverse: &[f64], b: &mut [f64]) {
    for k in (0..n).rev() {
        let row = &u[k * width + k + 1..k * width + n];
        b[k] = (b[k] - dot(row, &b[k + 1..n])) * inverse[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Dataset, Init, Regressor, Split};
    use approx::assert_relative_eq;

    fn problem_data() -> Dataset {
        problem_rows(14)
    }

    fn problem_rows(count: usize) -> Dataset {
        let rows: Vec<[f64; 6]> = (0..count)
            .map(|k| {
                let t = k as f64;
                let (a, b) = ((t * 0.9).sin(), (t * 0.4).cos());
                [a, b, 3.0 * a - b, 40.0 * (a * b).tanh(), 0.01 * t, a + 2.0]
            })
            .collect();
        Dataset::from_rows(2, 4, &rows).unwrap()
    }

    /// `net` moved by `θ ← θ − step`, as LM tries a step.
    /// Linearises both systems at `net`; they must agree on the sum of
    /// squares and the gradient.
    fn linearise_alike(
        a: &mut Normal,
        b: &mut Normal,
        net: &Mlp,
        problem: &Problem<'_>,
        rows: &[usize],
    ) {
        let (sse_a, sse_b) = (
            a.linearise(net, problem, rows),
            b.linearise(net, problem, rows),
        );
        assert_relative_eq!(sse_a, sse_b, max_relative = 1e-12);
        assert_relative_eq!(
            a.gradient(),
            b.gradient(),
            epsilon = 1e-10,
            max_relative = 1e-10
        );
    }

    fn stepped(net: &Mlp, step: &[f64]) -> Mlp {
        let mut trial = net.clone();
        let theta: Vec<f64> = trial
            .parameters()
            .iter()
            .zip(step)
            .map(|(t, d)| t - d)
            .collect();
        trial.set_parameters(&theta).unwrap();
        trial
    }

    /// The structured and the dense systems of the same network.
    fn both(hidden: Activation, size: usize, seed: u64) -> (Normal, Normal, Dataset, Regressor) {
        let data = problem_data();
        let model = Regressor::new(
            &data,
            &[size],
            &[hidden, Activation::Purelin],
            Init::Uniform { scale: 0.9, seed },
        )
        .unwrap();
        let net = model.net();
        let two = TwoLayer::new(net, data.len()).expect("structured shape");
        (
            Normal::TwoLayer(Box::new(two)),
            Normal::Dense(Box::new(Dense::new(net, data.len()))),
            data,
            model,
        )
    }

    #[test]
    fn structured_system_equals_the_dense_one() {
        for (act, size, seed) in [
            (Activation::Tansig, 3, 1),
            (Activation::Logsig, 2, 2),
            (Activation::Relu, 4, 3),
        ] {
            let (mut two, mut dense, data, model) = both(act, size, seed);
            let split = Split::all(data.len()).unwrap();
            let mut problem = Problem::new(&model, &data, &split).unwrap();
            linearise_alike(&mut two, &mut dense, model.net(), &problem, &split.train);
            let (Normal::TwoLayer(t), Normal::Dense(d)) = (&two, &dense) else {
                unreachable!()
            };
            let gram = t.assemble();
            let p = gram.nrows();
            for r in 0..p {
                for c in 0..=r {
                    assert_relative_eq!(
                        gram[(r, c)],
                        d.gram[(r, c)],
                        epsilon = 1e-9,
                        max_relative = 1e-10
                    );
                }
            }
            // Backward error of a solve: ‖(JᵀJ + μI)x − g‖ against (‖JᵀJ‖ + μ)‖x‖.
            let full = |r: usize, c: usize| gram[(r.max(c), r.min(c))];
            let norm: f64 = (0..p)
                .map(|r| (0..p).map(|c| full(r, c).abs()).sum::<f64>())
                .fold(0.0, f64::max);
            let g = two.gradient().to_vec();
            let backward_error = |x: &[f64], mu: f64| {
                let residual = (0..p)
                    .map(|r| {
                        let ax: f64 = (0..p).map(|c| full(r, c) * x[c]).sum::<f64>() + mu * x[r];
                        (ax - g[r]).abs()
                    })
                    .fold(0.0, f64::max);
                residual / ((norm + mu) * x.iter().fold(0.0f64, |m, v| m.max(v.abs())))
            };
            for mu in [1e-6, 1e-3, 1.0, 1e4] {
                let (mut a, mut b) = (vec![0.0; p], vec![0.0; p]);
                two.solve(mu, &mut a);
                dense.solve(mu, &mut b);
                assert!(backward_error(&a, mu) < 1e-13, "mu {mu}");
                assert!(backward_error(&b, mu) < 1e-13, "mu {mu}");
                // Well damped, the two steps agree entry by entry.
                if mu >= 1.0 {
                    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    for (x, y) in a.iter().zip(&b) {
                        assert!((x - y).abs() <= 1e-9 * scale, "mu {mu}: {x} vs {y}");
                    }
                }
                // Both paths score the trial step alike.
                let trial = stepped(model.net(), &a);
                assert_relative_eq!(
                    two.sse(&trial, &mut problem, &split.train),
                    problem.sse(&trial, &split.train),
                    max_relative = 1e-12
                );
                // So does the fallback solve of the assembled system.
                let mut rhs = Mat::from_fn(p, 1, |k, _| g[k]);
                lblt_solve(&gram, mu, rhs.as_mut());
                let fallback: Vec<f64> = (0..p).map(|k| rhs[(k, 0)]).collect();
                assert!(backward_error(&fallback, mu) < 1e-13, "mu {mu}");
            }
        }
    }

    #[test]
    fn the_dense_path_is_kept_where_the_structure_does_not_pay_or_apply() {
        let deep = Mlp::new(
            &[2, 3, 3, 1],
            &[Activation::Tansig, Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 1 },
        )
        .unwrap();
        assert!(matches!(Normal::new(&deep, 20), Normal::Dense(_)));
        let squashed = Mlp::new(
            &[2, 5, 6],
            &[Activation::Tansig, Activation::Tansig],
            Init::NguyenWidrow { seed: 1 },
        )
        .unwrap();
        assert!(matches!(Normal::new(&squashed, 30), Normal::Dense(_)));
        let paper = Mlp::new(
            &[2, 5, 6],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 1 },
        )
        .unwrap();
        let primal = |n: &Normal| matches!(n, Normal::TwoLayer(t) if t.dual.is_none());
        let dual = |n: &Normal| matches!(n, Normal::TwoLayer(t) if t.dual.is_some());
        assert!(primal(&Normal::new(&paper, 30)));
        // Four samples: the dual system (24 residuals) is smaller than twice
        // the Schur complement (15).
        assert!(dual(&Normal::new(&paper, 4)));
        let knowledge = Mlp::new(
            &[3, 24, 5],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 1 },
        )
        .unwrap();
        assert!(dual(&Normal::new(&knowledge, 28)));
        // Many inputs, one output, more residuals than weights: a Schur
        // complement of 70 against 81 weights does not pay.
        let wide = Mlp::new(
            &[6, 10, 1],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 1 },
        )
        .unwrap();
        assert!(matches!(Normal::new(&wide, 100), Normal::Dense(_)));
    }

    #[test]
    fn structured_dual_system_equals_the_dense_one() {
        // Five samples of four outputs (20 residuals) on a 2-8-4 net (60
        // weights, a Schur complement of 24): the dual path.
        let data = problem_rows(5);
        let (n, m) = (data.len(), 4);
        for (act, seed) in [(Activation::Tansig, 5), (Activation::Logsig, 6)] {
            let model = Regressor::new(
                &data,
                &[8],
                &[act, Activation::Purelin],
                Init::Uniform { scale: 0.9, seed },
            )
            .unwrap();
            let net = model.net();
            let mut two = Normal::new(net, n);
            let mut dense = Normal::Dense(Box::new(Dense::new(net, n)));
            let split = Split::all(n).unwrap();
            let mut problem = Problem::new(&model, &data, &split).unwrap();
            linearise_alike(&mut two, &mut dense, net, &problem, &split.train);
            // K against the dense JJᵀ, where residual (o, p) is row p·m + o.
            {
                let (Normal::TwoLayer(t), Normal::Dense(d)) = (&two, &dense) else {
                    panic!("expected the dual structured path")
                };
                let k = &t.dual.as_ref().expect("dual path").kernel;
                for a in 0..n * m {
                    for b in 0..=a {
                        let (r, c) = ((a % n) * m + a / n, (b % n) * m + b / n);
                        assert_relative_eq!(
                            k[(a, b)],
                            d.gram[(r.max(c), r.min(c))],
                            epsilon = 1e-10,
                            max_relative = 1e-10
                        );
                    }
                }
            }
            let p = net.parameter_count();
            for mu in [1e-3, 1.0, 1e4] {
                let (mut a, mut b) = (vec![0.0; p], vec![0.0; p]);
                two.solve(mu, &mut a);
                dense.solve(mu, &mut b);
                let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (x, y) in a.iter().zip(&b) {
                    assert!((x - y).abs() <= 1e-9 * scale, "mu {mu}: {x} vs {y}");
                }
                // Scoring a trial step overwrites the batch; the next solve
                // still uses the linearisation.
                let trial = stepped(net, &a);
                assert_relative_eq!(
                    two.sse(&trial, &mut problem, &split.train),
                    problem.sse(&trial, &split.train),
                    max_relative = 1e-12
                );
                let mut again = vec![0.0; p];
                two.solve(mu, &mut again);
                assert_eq!(again, a);
            }
        }
    }

    #[test]
    fn cholesky_solves_and_refuses_indefinite_matrices() {
        // A = [[4, 2], [2, 3]] → U = [[2, 1], [0, √2]]; rows 3 apart, with
        // a padding column and a stale entry below the diagonal.
        let mut a = vec![4.0, 2.0, 0.0, 7.0, 3.0, 0.0];
        let mut inverse = vec![0.0; 2];
        assert!(cholesky(&mut a, 2, 3, &mut inverse));
        for (x, y) in a.iter().zip([2.0, 1.0, 0.0, 0.0, 2f64.sqrt(), 0.0]) {
            assert_relative_eq!(*x, y, epsilon = 1e-15);
        }
        assert_relative_eq!(inverse[0], 0.5);
        assert_relative_eq!(inverse[1], 0.5f64.sqrt());
        let mut b = vec![2.0, 5.0];
        forward_substitute(&a, 2, 3, &inverse, &mut b);
        backward_substitute(&a, 2, 3, &inverse, &mut b);
        // A x = [2, 5] → x = [-0.5, 2].
        assert_relative_eq!(b[0], -0.5, epsilon = 1e-14);
        assert_relative_eq!(b[1], 2.0, epsilon = 1e-14);
        let mut bad = vec![1.0, 2.0, 0.0, 1.0];
        assert!(!cholesky(&mut bad, 2, 2, &mut inverse));
        let mut nan = vec![f64::NAN];
        assert!(!cholesky(&mut nan, 1, 1, &mut inverse));
    }
}
