//! The dense system: `J` formed, its Gram matrix by faer, any network.

use super::*;

/// `J` (row-major, residuals × parameters) and the lower triangle of its
/// Gram matrix: `JᵀJ`, or `JJᵀ` when there are fewer residuals than
/// weights (the step is then `Jᵀ(JJᵀ + μI)⁻¹e`, the same vector).
pub(crate) struct Dense {
    pub(super) p: usize,
    pub(super) dual: bool,
    pub(super) jac: Vec<f64>,
    pub(super) err: Vec<f64>,
    pub(super) grad: Vec<f64>,
    pub(super) gram: Mat<f64>,
    pub(super) damped: Damped,
    pub(super) rhs: Mat<f64>,
    pub(super) step: Mat<f64>,
    pub(super) scratch: JacobianScratch,
}

impl Dense {
    pub(super) fn new(net: &Mlp, rows: usize) -> Self {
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

    pub(super) fn linearise(&mut self, net: &Mlp, problem: &Problem<'_>, rows: &[usize]) -> f64 {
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

    pub(super) fn solve(&mut self, mu: f64, step: &mut [f64]) {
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
pub(super) struct Damped {
    pub(super) matrix: Mat<f64>,
    pub(super) scratch: MemBuffer,
}

impl Damped {
    pub(super) fn new(n: usize) -> Self {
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
    pub(super) fn solve(&mut self, lower: &Mat<f64>, mu: f64, b: faer::MatMut<'_, f64>) {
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
pub(super) fn lblt_solve(lower: &Mat<f64>, mu: f64, b: faer::MatMut<'_, f64>) {
    let n = lower.nrows();
    let damped = Mat::from_fn(n, n, |i, j| {
        let v = if i >= j { lower[(i, j)] } else { lower[(j, i)] };
        if i == j { v + mu } else { v }
    });
    damped.lblt(Side::Lower).solve_in_place(b);
}
