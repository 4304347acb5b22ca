//! The structured dual system `JJᵀ`, for fewer residuals than weights.

use super::*;

/// The dual system of [`TwoLayer`], for fewer residuals than weights:
/// `K = JJᵀ` from the per-sample pieces and `step = Jᵀ(K + μI)⁻¹e`, the
/// same vector as the primal step. Residual `(o, p)` (output `o`, sample
/// `p`) has the Jacobian row `u_o W₂[o, j] f'_pj x̂_p` on the weights of
/// hidden neuron `j` and `u_o ĥ_p` on those of output `o`, so
/// `K[(o, p), (o', q)] = (B Bᵀ)[(o, p), (o', q)] · x̂_p·x̂_q + [o = o'] u_o² ĥ_p·ĥ_q`
/// with `B[(o, p), j] = u_o W₂[o, j] f'_pj`: one product of the hidden
/// size instead of one of the parameter count, and `J` is never formed.
pub(super) struct Dual {
    /// `B`, row-major, residuals ordered `(o, p)`.
    pub(super) b: Vec<f64>,
    /// `x̂_p·x̂_q` and `ĥ_p·ĥ_q`, both triangles, row-major.
    pub(super) xx: Vec<f64>,
    pub(super) hh: Vec<f64>,
    /// `K` (lower), its damped solver, and the right-hand side, then `z`.
    pub(super) kernel: Mat<f64>,
    pub(super) damped: Damped,
    pub(super) rhs: Mat<f64>,
    /// `e` and `ĥ` of the linearisation: trial forward passes overwrite
    /// the batch's copies.
    pub(super) e: Vec<f64>,
    pub(super) h_hat: Vec<f64>,
    /// `z`, then `β_j = Σ_o u_o W₂[o, j] z_o` per sample.
    pub(super) z: Vec<f64>,
    pub(super) beta: Vec<f64>,
    /// The step in blocked order.
    pub(super) hidden: Vec<f64>,
    pub(super) output: Vec<f64>,
}

impl core::fmt::Debug for Dual {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Dual")
            .field("residuals", &self.e.len())
            .finish_non_exhaustive()
    }
}

impl Dual {
    pub(super) fn new(inputs: usize, hidden: usize, rows: usize, outputs: usize) -> Self {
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
    pub(super) fn build(&mut self, two: &TwoLayer) {
        let (h, n, m) = (two.dims.hidden, two.batch.rows, two.dims.outputs);
        self.e.copy_from_slice(&two.batch.e);
        self.h_hat.copy_from_slice(&two.batch.h_hat);
        for (a, row) in self.b.chunks_exact_mut(h).enumerate() {
            let (o, p) = (a / n, a % n);
            let u = two.output_layer.units[o];
            for (j, b) in row.iter_mut().enumerate() {
                *b = u * two.output_layer.w2[o * h + j] * two.batch.d[j * n + p];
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
        sample_gram(&two.batch.x_hat, &mut self.xx);
        sample_gram(&self.h_hat, &mut self.hh);
        for o in 0..m {
            let u2 = two.output_layer.units[o] * two.output_layer.units[o];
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
    pub(super) fn solve(&mut self, two: &TwoLayer, mu: f64, step: &mut [f64]) {
        let (h, n, hh) = (two.dims.hidden, two.batch.rows, two.dims.hidden + 1);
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
                axpy(
                    two.output_layer.units[o] * two.output_layer.w2[o * h + j],
                    z,
                    beta,
                );
            }
        }
        let w = two.dims.inputs + 1;
        for (a, (out, v)) in self
            .hidden
            .iter_mut()
            .zip(two.batch.v_rows.chunks_exact(n))
            .enumerate()
        {
            let j = a / w;
            *out = dot(v, &self.beta[j * n..(j + 1) * n]);
        }
        for (o, z) in self.z.chunks_exact(n).enumerate() {
            for (k, hk) in self.h_hat.chunks_exact(n).enumerate() {
                self.output[o * hh + k] = two.output_layer.units[o] * dot(hk, z);
            }
        }
        two.scatter(&self.hidden, &self.output, step);
    }
}
