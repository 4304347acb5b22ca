//! The Gauss–Newton system of one Levenberg–Marquardt epoch: the residual
//! sum of squares, the gradient `g = Jᵀe` and the damped solves
//! `δ = (JᵀJ + μI)⁻¹ g`, in two ways.
//!
//! [`Dense`] forms the residual Jacobian `J` and its Gram matrix with faer;
//! it takes any network. [`TwoLayer`] is for one hidden layer under a
//! purelin output layer, the networks of both papers (2-5-6 in
//! the extra-fingers paper, 3-24-5 in the InMoov thesis) and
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

use crate::kernel::{Packing, Rows, axpy, dot, gram};
use crate::mlp::{Activation, JacobianScratch, Mlp};
use crate::train::Problem;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::cholesky::llt::solve::solve_in_place_with_conj as llt_solve;
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::solvers::Solve;
use faer::{Accum, Conj, Mat, MatRef, Par, Side};
use phalanx_math::na::{DMatrix, SymmetricEigen};
use pulp::Simd;

mod cholesky;
mod dense;
mod dual;
mod schur;

use cholesky::*;
use dense::*;
use dual::*;
use schur::*;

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
            Self::TwoLayer(t) => &t.gradient.grad,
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
