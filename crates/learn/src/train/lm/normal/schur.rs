//! The structured primal system of one hidden layer under a purelin
//! output layer, solved by eliminating the output blocks (a Schur
//! complement of the hidden-layer size).

use super::*;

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
    pub(super) dims: Dims,
    pub(super) output_layer: OutputLayer,
    pub(super) grams: Grams,
    pub(super) gradient: Gradient,
    pub(super) batch: Batch,
    pub(super) epoch: Epoch,
    pub(super) solve: Solve,
    /// The dual system, which replaces everything from `G` on when there
    /// are fewer residuals than weights and the Schur complement is large.
    pub(super) dual: Option<Box<Dual>>,
}

/// The network's sizes and hidden activation.
#[derive(Debug)]
pub(super) struct Dims {
    pub(super) inputs: usize,
    pub(super) hidden: usize,
    pub(super) outputs: usize,
    pub(super) activation: Activation,
}

/// The output layer of the last linearisation.
#[derive(Debug)]
pub(super) struct OutputLayer {
    /// Output-layer weights `W₂` (row-major) and units of the last linearisation.
    pub(super) w2: Vec<f64>,
    pub(super) units: Vec<f64>,
}

/// The Gram products of the batch's sample rows.
#[derive(Debug)]
pub(super) struct Grams {
    /// Sample-major rows `[v; ĥ]` of `width` entries (padded to
    /// [`MAX_LANES`](crate::kernel::MAX_LANES), whole vectors for every
    /// lane count), their Gram matrix `sums`
    /// ([`gram`]), and from it the sums `G` (lower) and `Rᵀ`.
    pub(super) width: usize,
    pub(super) pieces: Vec<f64>,
    pub(super) sums: Vec<f64>,
    pub(super) g: Vec<f64>,
    pub(super) rt: Vec<f64>,
}

/// The gradient `Jᵀe`.
#[derive(Debug)]
pub(super) struct Gradient {
    /// `Jᵀe` in blocked order: hidden `(j, i)`, then output `(o, k)`.
    pub(super) g_hidden: Vec<f64>,
    pub(super) g_output: Vec<f64>,
    /// `Jᵀe` in parameter order, and where each blocked entry sits in it.
    pub(super) grad: Vec<f64>,
    pub(super) order: Vec<usize>,
}

/// The training batch and its forward and backward pass.
#[derive(Debug)]
pub(super) struct Batch {
    // The training batch feature-major: row f holds feature f of every
    // sample, so each step below is a vector loop over the samples.
    pub(super) rows: usize,
    pub(super) x_hat: Vec<f64>,
    pub(super) targets: Vec<f64>,
    pub(super) h_hat: Vec<f64>,
    pub(super) d: Vec<f64>,
    /// The residuals `e_o = u_o (y_o − t_o)`, and `u_o e_o`.
    pub(super) e: Vec<f64>,
    pub(super) ue: Vec<f64>,
    /// `Σ_o u_o e_o W₂[o, j]`, the error reaching hidden neuron `j`.
    pub(super) back: Vec<f64>,
    pub(super) v_rows: Vec<f64>,
    /// One output row of a trial forward pass.
    pub(super) y_row: Vec<f64>,
}

/// What each epoch derives from the sums.
#[derive(Debug)]
pub(super) struct Epoch {
    // Per epoch, from the sums: M = W₂ᵀ diag(u²) W₂ and the hidden block
    // of JᵀJ (on and above the diagonal, rows `y_width` apart); the
    // eigenvectors Q (columns, row-major) and eigenvalues of G; Pᵀ = Qᵀ Rᵀ;
    // Qᵀ g_o per output; cᵀ[o, a] = u_o² W₂[o, j(a)]. The hidden × output
    // block of JᵀJ is c[a, o] · R[a, k].
    pub(super) m: Vec<f64>,
    pub(super) hidden_block: Vec<f64>,
    pub(super) q: Vec<f64>,
    pub(super) lambda: Vec<f64>,
    /// `false` when the eigen-solver gave up; solves then take the fallback.
    pub(super) eigen_ok: bool,
    pub(super) pt: Vec<f64>,
    pub(super) g_rot: Vec<f64>,
    pub(super) ct: Vec<f64>,
    // The rows cp[(o, k), a] = cᵀ[o, a] Pᵀ[k, a], `y_width` apart, and
    // their transpose `cpt` (rows `t_width` apart).
    pub(super) y_width: usize,
    pub(super) t_width: usize,
    pub(super) cp: Vec<f64>,
    pub(super) cpt: Vec<f64>,
}

/// The buffers of each damped solve.
#[derive(Debug)]
pub(super) struct Solve {
    // w_ok = (u_o² λ_k + μ)^(−½) and Y[a, (o, k)] = cp[(o, k), a] w_ok,
    // kept as the rows of Yᵀ, so that C (D + μI)⁻¹ Cᵀ = Y Yᵀ (in `yy`).
    pub(super) w: Vec<f64>,
    pub(super) yt: Vec<f64>,
    pub(super) yy: Vec<f64>,
    /// The Schur complement on and above the diagonal, rows `y_width`
    /// apart, then its factor ([`cholesky`]) and the factor's reciprocal
    /// diagonal.
    pub(super) schur: Vec<f64>,
    pub(super) inverse_diagonal: Vec<f64>,
    /// Right-hand side, then step, of the hidden block.
    pub(super) rhs: Vec<f64>,
    /// `(cpᵀ)ᵀ δ_hidden`: `Yᵀ δ_hidden` before the weights `w`.
    pub(super) back_out: Vec<f64>,
    /// The output block in the eigenbasis, then in weights.
    pub(super) z_out: Vec<f64>,
    pub(super) y_out: Vec<f64>,
}

impl TwoLayer {
    /// `None` unless `net` has one hidden layer under a purelin output
    /// layer. The Schur complement is used when it is at most half the size
    /// of the smaller dense system, else the dual system when there are
    /// fewer residuals than weights (the 3-24-5 net on 28 rows: 140
    /// residuals, a Schur complement of 96); otherwise `None`.
    pub(super) fn new(net: &Mlp, rows: usize) -> Option<Self> {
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
        let widest = Packing::widest();
        let (width, y_width) = (widest.padded(nh + hh), widest.padded(nh));
        let t_width = widest.padded(o * hh);
        let mut system = Self {
            dims: Dims {
                inputs: i,
                hidden: h,
                outputs: o,
                activation: layers[0].activation(),
            },
            output_layer: OutputLayer {
                w2: vec![0.0; o * h],
                units: vec![0.0; o],
            },
            grams: Grams {
                width,
                pieces: schur(rows * width),
                sums: schur((nh + hh) * width),
                g: schur(hh * hh),
                rt: schur(hh * nh),
            },
            gradient: Gradient {
                g_hidden: vec![0.0; nh],
                g_output: vec![0.0; o * hh],
                grad: vec![0.0; net.parameter_count()],
                order: Vec::new(),
            },
            batch: Batch {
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
            },
            epoch: Epoch {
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
            },
            solve: Solve {
                w: schur(o * hh),
                yt: schur(o * hh * y_width),
                yy: schur(nh * y_width),
                schur: schur(nh * y_width),
                inverse_diagonal: schur(nh),
                rhs: schur(nh),
                back_out: schur(t_width),
                z_out: schur(o * hh),
                y_out: schur(o * hh),
            },
            dual,
        };
        let order = (0..nh)
            .map(|a| system.hidden_index(a / (i + 1), a % (i + 1)))
            .chain((0..o * hh).map(|b| system.output_index(b / hh, b % hh)))
            .collect();
        system.gradient.order = order;
        Some(system)
    }

    pub(super) fn nh(&self) -> usize {
        self.dims.hidden * (self.dims.inputs + 1)
    }

    #[inline(always)]
    pub(super) fn linearise<S: Simd>(
        &mut self,
        simd: S,
        net: &Mlp,
        problem: &Problem<'_>,
        rows: &[usize],
    ) -> f64 {
        let (ni, h, hh, n) = (
            self.dims.inputs,
            self.dims.hidden,
            self.dims.hidden + 1,
            self.batch.rows,
        );
        let nh = self.nh();
        self.output_layer
            .w2
            .copy_from_slice(net.layers()[1].weights());
        self.output_layer.units.copy_from_slice(&problem.units);
        for (s, &row) in rows.iter().enumerate() {
            for (i, &x) in problem.input(row).iter().enumerate() {
                self.batch.x_hat[i * n + s] = x;
            }
            for (o, &t) in problem.target(row).iter().enumerate() {
                self.batch.targets[o * n + s] = t;
            }
        }
        let sse = self.forward::<S>(net);
        // f'(z) from h, then back_j = Σ_o u_o e_o W₂[o, j].
        for j in 0..h {
            let (hj, dj) = (
                &self.batch.h_hat[j * n..(j + 1) * n],
                &mut self.batch.d[j * n..(j + 1) * n],
            );
            dj.fill(1.0);
            self.dims.activation.scale_by_derivative(hj, dj);
            let back = &mut self.batch.back[j * n..(j + 1) * n];
            back.fill(0.0);
            for (o, ue) in self.batch.ue.chunks_exact(n).enumerate() {
                axpy(self.output_layer.w2[o * h + j], ue, back);
            }
        }
        // v_(j, i) = d_j x̂_i, one row per hidden parameter.
        for (a, v) in self.batch.v_rows.chunks_exact_mut(n).enumerate() {
            let (dj, xi) = (
                &self.batch.d[(a / (ni + 1)) * n..],
                &self.batch.x_hat[(a % (ni + 1)) * n..],
            );
            v.iter_mut()
                .zip(dj)
                .zip(xi)
                .for_each(|((v, d), x)| *v = d * x);
        }
        // Jᵀe: hidden parameter (j, i) gets v_(j, i) · back_j, output
        // parameter (o, k) gets (u_o e_o) · ĥ_k.
        for (a, va) in self.batch.v_rows.chunks_exact(n).enumerate() {
            let j = a / (ni + 1);
            self.gradient.g_hidden[a] = dot(va, &self.batch.back[j * n..(j + 1) * n]);
        }
        for (o, ue) in self.batch.ue.chunks_exact(n).enumerate() {
            for (k, hk) in self.batch.h_hat.chunks_exact(n).enumerate() {
                self.gradient.g_output[o * hh + k] = dot(ue, hk);
            }
        }
        let mut grad = core::mem::take(&mut self.gradient.grad);
        self.scatter(&self.gradient.g_hidden, &self.gradient.g_output, &mut grad);
        self.gradient.grad = grad;
        if let Some(mut dual) = self.dual.take() {
            dual.build(self);
            self.dual = Some(dual);
            return sse;
        }
        // The sums over samples G = Σ ĥĥᵀ, V = Σ vvᵀ and R = Σ vĥᵀ are
        // blocks of the Gram matrix of the rows [v; ĥ], one per sample.
        let (features, width) = (nh + hh, self.grams.width);
        for (p, row) in self.grams.pieces.chunks_exact_mut(width).enumerate() {
            for (a, x) in row[..nh].iter_mut().enumerate() {
                *x = self.batch.v_rows[a * n + p];
            }
            for (k, x) in row[nh..features].iter_mut().enumerate() {
                *x = self.batch.h_hat[k * n + p];
            }
        }
        gram(
            simd,
            Rows::new(&self.grams.pieces, width, n),
            features,
            &mut self.grams.sums,
        );
        let sums = &self.grams.sums;
        // Entry (r, c) for r ≥ c, the part `gram` writes.
        let packing = Packing::of::<S>();
        let sum = |r: usize, c: usize| sums[packing.index(features, c, r)];
        for k in 0..hh {
            for m in 0..=k {
                self.grams.g[k * hh + m] = sum(nh + k, nh + m);
            }
        }
        for a in 0..nh {
            for k in 0..hh {
                self.grams.rt[k * nh + a] = sum(nh + k, a);
            }
        }
        // M = W₂ᵀ diag(u²) W₂, row j spread over the hidden parameters
        // (entry b is M[j, l] for b = (l, i)), then the hidden block
        // M[j, l] · V[(j, i), (l, m)] a whole vector at a time from the
        // Gram matrix's vectors (see `gram`): right on and above the
        // diagonal, finite below it, zero in the padding.
        let (h, w, yw) = (self.dims.hidden, ni + 1, self.epoch.y_width);
        for (j, row) in self.epoch.m.chunks_exact_mut(yw).enumerate() {
            for (l, columns) in row[..nh].chunks_exact_mut(w).enumerate() {
                let m: f64 = (0..self.dims.outputs)
                    .map(|o| {
                        let u = self.output_layer.units[o];
                        u * u * self.output_layer.w2[o * h + j] * self.output_layer.w2[o * h + l]
                    })
                    .sum();
                columns.fill(m);
            }
        }
        {
            let v = Packing::of::<S>().vectors(yw);
            let (sums, _) = S::as_simd_f64s(&self.grams.sums);
            let (m, _) = S::as_simd_f64s(&self.epoch.m);
            let (block, _) = S::as_mut_simd_f64s(&mut self.epoch.hidden_block);
            for (a, row) in block.chunks_exact_mut(v).enumerate() {
                let m_row = &m[(a / w) * v..][..v];
                for (u, (x, m)) in row.iter_mut().zip(m_row).enumerate() {
                    *x = simd.mul_f64s(*m, sums[u * features + a]);
                }
            }
        }
        for (o, ct) in self.epoch.ct.chunks_exact_mut(nh).enumerate() {
            let u2 = self.output_layer.units[o] * self.output_layer.units[o];
            for (neuron, c) in ct.chunks_exact_mut(w).enumerate() {
                c.fill(u2 * self.output_layer.w2[o * h + neuron]);
            }
        }
        // G = Q Λ Qᵀ: every output block u_o² G + μI shares Q.
        let g = DMatrix::from_fn(hh, hh, |r, c| self.grams.g[r.max(c) * hh + r.min(c)]);
        self.epoch.eigen_ok = match SymmetricEigen::try_new(g, f64::EPSILON, 10_000) {
            Some(e) => {
                for k in 0..hh {
                    // G is a Gram matrix: a negative eigenvalue is round-off.
                    self.epoch.lambda[k] = e.eigenvalues[k].max(0.0);
                    for r in 0..hh {
                        self.epoch.q[r * hh + k] = e.eigenvectors[(r, k)];
                    }
                }
                true
            }
            None => false,
        };
        for (k, pk) in self.epoch.pt.chunks_exact_mut(nh).enumerate() {
            pk.fill(0.0);
            for (rm, qm) in self
                .grams
                .rt
                .chunks_exact(nh)
                .zip(self.epoch.q.chunks_exact(hh))
            {
                axpy(qm[k], rm, pk);
            }
        }
        for (gr, go) in self
            .epoch
            .g_rot
            .chunks_exact_mut(hh)
            .zip(self.gradient.g_output.chunks_exact(hh))
        {
            gr.fill(0.0);
            for (&gm, qm) in go.iter().zip(self.epoch.q.chunks_exact(hh)) {
                axpy(gm, qm, gr);
            }
        }
        let mut rows = self.epoch.cp.chunks_exact_mut(self.epoch.y_width);
        for ct in self.epoch.ct.chunks_exact(nh) {
            for (pk, row) in self.epoch.pt.chunks_exact(nh).zip(&mut rows) {
                row[..nh]
                    .iter_mut()
                    .zip(ct)
                    .zip(pk)
                    .for_each(|((x, c), p)| *x = c * p);
            }
        }
        let (tw, yw) = (self.epoch.t_width, self.epoch.y_width);
        for (ok, row) in self.epoch.cp.chunks_exact(yw).enumerate() {
            for (a, &x) in row[..nh].iter().enumerate() {
                self.epoch.cpt[a * tw + ok] = x;
            }
        }
        sse
    }

    /// Forward pass of `net` over the batch: `ĥ`, `e_o` and `u_o e_o`
    /// kept, the sum of squared residuals `Σ e_o²` returned.
    #[inline(always)]
    pub(super) fn forward<S: Simd>(&mut self, net: &Mlp) -> f64 {
        let (ni, h, n) = (self.dims.inputs, self.dims.hidden, self.batch.rows);
        let (l1, l2) = (&net.layers()[0], &net.layers()[1]);
        for (j, (w, &b)) in l1.weights().chunks_exact(ni).zip(l1.bias()).enumerate() {
            let z = &mut self.batch.h_hat[j * n..(j + 1) * n];
            z.fill(b);
            for (&wi, xi) in w.iter().zip(self.batch.x_hat.chunks_exact(n)) {
                axpy(wi, xi, z);
            }
            if S::IS_SCALAR {
                self.dims.activation.apply_slice(z);
            } else {
                self.dims.activation.apply_slice_fma(z);
            }
        }
        let mut sse = 0.0;
        for (o, (w, &b)) in l2.weights().chunks_exact(h).zip(l2.bias()).enumerate() {
            let y = &mut self.batch.y_row;
            y.fill(b);
            for (&wj, hj) in w.iter().zip(self.batch.h_hat.chunks_exact(n)) {
                axpy(wj, hj, y);
            }
            let (u, t) = (
                self.output_layer.units[o],
                &self.batch.targets[o * n..(o + 1) * n],
            );
            let span = o * n..(o + 1) * n;
            let (ue, es) = (&mut self.batch.ue[span.clone()], &mut self.batch.e[span]);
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
    pub(super) fn sse<S: Simd>(&mut self, net: &Mlp) -> f64 {
        self.forward::<S>(net)
    }

    /// Position in [`Mlp::parameters`] of hidden weight `(j, i)`; `i = I`
    /// is the bias of neuron `j`.
    #[inline(always)]
    pub(super) fn hidden_index(&self, j: usize, i: usize) -> usize {
        let (ni, h) = (self.dims.inputs, self.dims.hidden);
        if i < ni { j * ni + i } else { h * ni + j }
    }

    /// Position in [`Mlp::parameters`] of output weight `(o, k)`; `k = H`
    /// is the bias of output `o`.
    #[inline(always)]
    pub(super) fn output_index(&self, o: usize, k: usize) -> usize {
        let (h, base) = (self.dims.hidden, self.dims.hidden * (self.dims.inputs + 1));
        if k < h {
            base + o * h + k
        } else {
            base + self.dims.outputs * h + o
        }
    }

    /// Blocked vectors (hidden `(j, i)`, then output `(o, k)`) → parameter order.
    #[inline(always)]
    pub(super) fn scatter(&self, hidden: &[f64], output: &[f64], to: &mut [f64]) {
        for (v, &at) in hidden.iter().chain(output).zip(&self.gradient.order) {
            to[at] = *v;
        }
    }

    #[inline(always)]
    pub(super) fn solve<S: Simd>(&mut self, simd: S, mu: f64, step: &mut [f64]) {
        if let Some(mut dual) = self.dual.take() {
            dual.solve(self, mu, step);
            self.dual = Some(dual);
            return;
        }
        if !self.solve_by_blocks(simd, mu, step) {
            // Round-off or the eigen-solver spoilt a block: solve the
            // assembled system instead.
            let gram = self.assemble();
            let mut rhs = Mat::from_fn(self.gradient.grad.len(), 1, |k, _| self.gradient.grad[k]);
            lblt_solve(&gram, mu, rhs.as_mut());
            for (k, s) in step.iter_mut().enumerate() {
                *s = rhs[(k, 0)];
            }
        }
    }

    /// The Schur-complement solve; `false` when it cannot be trusted.
    #[inline(always)]
    pub(super) fn solve_by_blocks<S: Simd>(&mut self, simd: S, mu: f64, step: &mut [f64]) -> bool {
        if !self.epoch.eigen_ok {
            return false;
        }
        let (nh, hh, no) = (self.nh(), self.dims.hidden + 1, self.dims.outputs);
        let oh = no * hh;
        // One test after the loop, so that the loop vectorises.
        let mut finite = true;
        for (w, u) in self
            .solve
            .w
            .chunks_exact_mut(hh)
            .zip(&self.output_layer.units)
        {
            let u2 = u * u;
            for (w, lambda) in w.iter_mut().zip(&self.epoch.lambda) {
                let d = u2 * lambda + mu;
                finite &= d > 0.0 && d.is_finite();
                *w = 1.0 / d.sqrt();
            }
        }
        if !finite {
            return false;
        }
        // Yᵀ and z = W Qᵀ g_output.
        let yw = self.epoch.y_width;
        for ((yt, cp), &w) in self
            .solve
            .yt
            .chunks_exact_mut(yw)
            .zip(self.epoch.cp.chunks_exact(yw))
            .zip(&self.solve.w)
        {
            yt.iter_mut().zip(cp).for_each(|(y, c)| *y = c * w);
        }
        for ((z, g), w) in self
            .solve
            .z_out
            .iter_mut()
            .zip(&self.epoch.g_rot)
            .zip(&self.solve.w)
        {
            *z = g * w;
        }
        // S = A + μI − Y Yᵀ on and above the diagonal, a whole vector at a
        // time: `yy` holds vector u of row a at u·H(I + 1) + a.
        gram(
            simd,
            Rows::new(&self.solve.yt, yw, oh),
            nh,
            &mut self.solve.yy,
        );
        {
            let v = Packing::of::<S>().vectors(yw);
            let (yy, _) = S::as_simd_f64s(&self.solve.yy);
            let (block, _) = S::as_simd_f64s(&self.epoch.hidden_block);
            let (schur, _) = S::as_mut_simd_f64s(&mut self.solve.schur);
            let rows = schur.chunks_exact_mut(v).zip(block.chunks_exact(v));
            for (a, (row, block)) in rows.enumerate() {
                for (u, (s, b)) in row.iter_mut().zip(block).enumerate() {
                    *s = simd.sub_f64s(*b, yy[u * nh + a]);
                }
            }
        }
        for (a, row) in self.solve.schur.chunks_exact_mut(yw).enumerate() {
            row[a] += mu;
        }
        // rhs = g_hidden − Y z.
        self.solve.rhs.copy_from_slice(&self.gradient.g_hidden);
        for (yt, &z) in self.solve.yt.chunks_exact(yw).zip(&self.solve.z_out) {
            axpy(-z, &yt[..nh], &mut self.solve.rhs);
        }
        let (factor, inverse) = (&mut self.solve.schur, &mut self.solve.inverse_diagonal);
        if !cholesky(factor, nh, yw, inverse) {
            return false;
        }
        forward_substitute(factor, nh, yw, inverse, &mut self.solve.rhs);
        backward_substitute(factor, nh, yw, inverse, &mut self.solve.rhs);
        // δ_o = Q W_o (z_o − (Yᵀ δ_hidden)_o), with Yᵀ δ = w ∘ (cpᵀ)ᵀ δ.
        let tw = self.epoch.t_width;
        self.solve.back_out.fill(0.0);
        for (row, &d) in self.epoch.cpt.chunks_exact(tw).zip(&self.solve.rhs) {
            axpy(d, row, &mut self.solve.back_out);
        }
        for ((z, b), w) in self
            .solve
            .z_out
            .iter_mut()
            .zip(&self.solve.back_out)
            .zip(&self.solve.w)
        {
            *z -= w * b;
        }
        for (t, w) in self.solve.z_out.iter_mut().zip(&self.solve.w) {
            *t *= w;
        }
        for o in 0..no {
            let t = &self.solve.z_out[o * hh..(o + 1) * hh];
            let out = &mut self.solve.y_out[o * hh..(o + 1) * hh];
            for (r, v) in out.iter_mut().enumerate() {
                *v = dot(&self.epoch.q[r * hh..(r + 1) * hh], t);
            }
        }
        self.scatter(&self.solve.rhs, &self.solve.y_out, step);
        true
    }

    /// Lower triangle of the whole `JᵀJ` in parameter order.
    pub(super) fn assemble(&self) -> Mat<f64> {
        let (nh, hh) = (self.nh(), self.dims.hidden + 1);
        let mut gram = Mat::zeros(self.gradient.grad.len(), self.gradient.grad.len());
        let mut put = |r: usize, c: usize, v: f64| gram[(r.max(c), r.min(c))] = v;
        let w = self.dims.inputs + 1;
        let hidden = |a: usize| self.hidden_index(a / w, a % w);
        for a in 0..nh {
            for b in 0..=a {
                put(
                    hidden(a),
                    hidden(b),
                    self.epoch.hidden_block[b * self.epoch.y_width + a],
                );
            }
            for o in 0..self.dims.outputs {
                for k in 0..hh {
                    let v = self.epoch.ct[o * nh + a] * self.grams.rt[k * nh + a];
                    put(hidden(a), self.output_index(o, k), v);
                }
            }
        }
        for o in 0..self.dims.outputs {
            let u2 = self.output_layer.units[o] * self.output_layer.units[o];
            for k in 0..hh {
                for m in 0..=k {
                    let v = u2 * self.grams.g[k * hh + m];
                    put(self.output_index(o, k), self.output_index(o, m), v);
                }
            }
        }
        gram
    }
}
