//! Small dense linear algebra on nalgebra matrices: Moore–Penrose
//! pseudo-inverse, damped least squares and Yoshikawa manipulability.
//!
//! These take any nalgebra matrix, fixed-size (a 3×4 finger Jacobian) or
//! dynamic. They are meant for the small matrices of fingers and arms; data
//! that grows with the number of samples belongs to faer.

use crate::check;
use crate::error::{Error, Result};
use crate::na::allocator::Allocator;
use crate::na::{DefaultAllocator, Dim, DimMin, Matrix, OMatrix, OVector, Storage, U1};

/// Sweep budget of the Jacobi SVD; small matrices converge in under ten.
const MAX_JACOBI_SWEEPS: usize = 60;

/// A pseudo-inverse together with what the SVD revealed about the matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct PseudoInverse<R: Dim, C: Dim>
where
    DefaultAllocator: Allocator<C, R>,
{
    /// The pseudo-inverse `A⁺` (shape: columns × rows of `A`).
    pub matrix: OMatrix<f64, C, R>,
    /// Number of singular values above the rank threshold.
    pub rank: usize,
    /// Largest singular value of `A`.
    pub max_singular_value: f64,
    /// Smallest of the `min(rows, cols)` singular values of `A`, including
    /// those treated as zero. Zero or tiny means `A` is at or near a
    /// singularity.
    pub min_singular_value: f64,
}

/// Default relative rank tolerance: `max(rows, cols) · ε`, as in NumPy's
/// `pinv` and MATLAB's `rank`.
pub fn default_rank_tolerance(rows: usize, cols: usize) -> f64 {
    rows.max(cols).max(1) as f64 * f64::EPSILON
}

/// Moore–Penrose pseudo-inverse with the default rank tolerance
/// ([`default_rank_tolerance`]).
///
/// ```
/// use phalanx_math::{na::Matrix3x4, pseudo_inverse};
/// let j = Matrix3x4::new(1.0, 0.0, 0.0, 0.0,
///                        0.0, 2.0, 0.0, 0.0,
///                        0.0, 0.0, 0.0, 0.0);
/// let p = pseudo_inverse(&j)?;
/// assert_eq!(p.rank, 2);
/// assert!((p.matrix[(1, 1)] - 0.5).abs() < 1e-15);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// As [`pseudo_inverse_with_tolerance`].
pub fn pseudo_inverse<R, C, S>(a: &Matrix<f64, R, C, S>) -> Result<PseudoInverse<R, C>>
where
    R: Dim,
    C: Dim,
    S: Storage<f64, R, C>,
    DefaultAllocator: Allocator<R, C>
        + Allocator<C, R>
        + Allocator<C, C>
        + Allocator<R, R>
        + Allocator<R>
        + Allocator<C>,
{
    let (rows, cols) = a.shape();
    pseudo_inverse_with_tolerance(a, default_rank_tolerance(rows, cols))
}

/// Moore–Penrose pseudo-inverse: singular values at or below
/// `rtol · σ_max` are treated as zero.
///
/// The SVD is one-sided Jacobi (Hestenes) on whichever of `A` and `Aᵀ` is
/// tall. For the small matrices of fingers and arms it is fast, accurate to
/// round-off even for rank-deficient input, and needs no heap allocation
/// for fixed-size matrices. (nalgebra's own SVD is not used: it returns
/// wrong factorisations for some inputs, nalgebra issue #1172, which the
/// property test of this function found as well.)
///
/// # Errors
///
/// [`Error::InvalidParameter`] if `rtol` is negative or not finite,
/// [`Error::Empty`] for a matrix without rows or columns,
/// [`Error::NonFinite`] if `a` holds NaN or infinity,
/// [`Error::NoConvergence`] if the SVD does not converge.
pub fn pseudo_inverse_with_tolerance<R, C, S>(
    a: &Matrix<f64, R, C, S>,
    rtol: f64,
) -> Result<PseudoInverse<R, C>>
where
    R: Dim,
    C: Dim,
    S: Storage<f64, R, C>,
    DefaultAllocator: Allocator<R, C>
        + Allocator<C, R>
        + Allocator<C, C>
        + Allocator<R, R>
        + Allocator<R>
        + Allocator<C>,
{
    check::non_negative("rtol", rtol)?;
    if a.is_empty() {
        return Err(Error::Empty { what: "matrix" });
    }
    check_matrix_finite("matrix", a)?;

    // For W = A V with orthogonal columns w_j = σ_j u_j, A⁺ = V Σ⁺ Uᵀ
    // = Σ_j v_j w_jᵀ / σ_j².
    let (matrix, spectrum) = if a.nrows() >= a.ncols() {
        let (w, v, sigma_sq) = jacobi_svd(a.clone_owned())?;
        let spectrum = Spectrum::new(sigma_sq.as_slice(), rtol);
        (
            &v * scaled_transpose(&w, sigma_sq.as_slice(), spectrum.threshold),
            spectrum,
        )
    } else {
        // SVD of the tall Aᵀ; A⁺ = (Aᵀ)⁺ᵀ = W Σ⁻² Vᵀ.
        let (w, v, sigma_sq) = jacobi_svd(a.transpose())?;
        let spectrum = Spectrum::new(sigma_sq.as_slice(), rtol);
        let scaled = scaled_transpose(&w, sigma_sq.as_slice(), spectrum.threshold);
        (scaled.tr_mul(&v.transpose()), spectrum)
    };
    Ok(PseudoInverse {
        matrix,
        rank: spectrum.rank,
        max_singular_value: spectrum.max,
        min_singular_value: spectrum.min,
    })
}

/// What the singular values say: extremes, rank and the rank threshold.
struct Spectrum {
    max: f64,
    min: f64,
    threshold: f64,
    rank: usize,
}

impl Spectrum {
    fn new(sigma_sq: &[f64], rtol: f64) -> Self {
        let max = sigma_sq.iter().copied().fold(0.0, f64::max).sqrt();
        let min = sigma_sq
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .sqrt();
        let threshold = rtol * max;
        let rank = sigma_sq.iter().filter(|&&s2| s2.sqrt() > threshold).count();
        Self {
            max,
            min,
            threshold,
            rank,
        }
    }
}

/// `Σ⁻² Wᵀ` with the columns of singular values at or below `threshold`
/// zeroed: the rows of the result are `w_jᵀ / σ_j²`.
fn scaled_transpose<R: Dim, C: Dim>(
    w: &OMatrix<f64, R, C>,
    sigma_sq: &[f64],
    threshold: f64,
) -> OMatrix<f64, C, R>
where
    DefaultAllocator: Allocator<R, C> + Allocator<C, R>,
{
    let mut out = w.transpose();
    for (mut row, &s2) in out.row_iter_mut().zip(sigma_sq) {
        let inv = if s2.sqrt() > threshold { 1.0 / s2 } else { 0.0 };
        row *= inv;
    }
    out
}

/// One-sided Jacobi SVD of a tall matrix `A` (rows ≥ cols): returns
/// `W = A V` with mutually orthogonal columns, the orthogonal `V`, and the
/// squared column norms `σ_j²`.
#[allow(clippy::type_complexity)]
fn jacobi_svd<R: Dim, C: Dim>(
    mut w: OMatrix<f64, R, C>,
) -> Result<(OMatrix<f64, R, C>, OMatrix<f64, C, C>, OVector<f64, C>)>
where
    DefaultAllocator: Allocator<R, C> + Allocator<C, C> + Allocator<C>,
{
    let (rows, cols) = w.shape_generic();
    let n = cols.value();
    // Columns count as orthogonal when |w_p·w_q| ≤ tol ‖w_p‖ ‖w_q‖ (LAPACK's choice).
    let tol = (rows.value() as f64).sqrt() * f64::EPSILON;
    let mut v = OMatrix::<f64, C, C>::identity_generic(cols, cols);
    let mut norms = OVector::<f64, C>::from_iterator_generic(
        cols,
        crate::na::Const::<1>,
        w.column_iter().map(|c| c.norm_squared()),
    );
    for _ in 0..MAX_JACOBI_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let (alpha, beta) = (norms[p], norms[q]);
                let gamma = w.column(p).dot(&w.column(q));
                if gamma.abs() <= tol * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                // Rotation that zeroes the (p, q) entry of WᵀW.
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                rotate_columns(&mut w, p, q, c, s);
                rotate_columns(&mut v, p, q, c, s);
                norms[p] = alpha - t * gamma;
                norms[q] = beta + t * gamma;
            }
        }
        // Fresh norms, so that the updates above do not drift.
        for (norm, column) in norms.iter_mut().zip(w.column_iter()) {
            *norm = column.norm_squared();
        }
        if !rotated {
            return Ok((w, v, norms));
        }
    }
    Err(Error::NoConvergence { what: "Jacobi SVD" })
}

fn rotate_columns<R: Dim, C: Dim>(m: &mut OMatrix<f64, R, C>, p: usize, q: usize, c: f64, s: f64)
where
    DefaultAllocator: Allocator<R, C>,
{
    for i in 0..m.nrows() {
        let (x, y) = (m[(i, p)], m[(i, q)]);
        m[(i, p)] = c * x - s * y;
        m[(i, q)] = s * x + c * y;
    }
}

/// Damped least squares: the `x` that minimises `‖A x − b‖² + λ² ‖x‖²`.
///
/// Solved through the smaller of the two normal systems,
/// `x = Aᵀ (A Aᵀ + λ² I)⁻¹ b` when `A` is wide and
/// `x = (Aᵀ A + λ² I)⁻¹ Aᵀ b` when it is tall, by Cholesky. With `λ > 0` the
/// system is positive definite for any `A`, which is why damped least
/// squares stays well-behaved at singular configurations. `λ = 0` gives the
/// ordinary least-squares (or minimum-norm) solution when `A` has full rank.
///
/// ```
/// use phalanx_math::{damped_least_squares, na::{Matrix6x3, Vector6}};
/// let a = Matrix6x3::from_fn(|r, c| if r == c { 1.0 } else { 0.0 });
/// let b = Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
/// let x = damped_least_squares(&a, &b, 0.0)?;
/// assert!((x[2] - 3.0).abs() < 1e-12);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::InvalidParameter`] for a negative or non-finite `lambda`,
/// [`Error::LengthMismatch`] if `b` does not have one entry per row of `a`,
/// [`Error::NonFinite`] for NaN or infinity in `a` or `b`, and
/// [`Error::Singular`] when `lambda = 0` and `A` is rank deficient.
pub fn damped_least_squares<R, C, S, SB>(
    a: &Matrix<f64, R, C, S>,
    b: &Matrix<f64, R, U1, SB>,
    lambda: f64,
) -> Result<OVector<f64, C>>
where
    R: Dim,
    C: Dim,
    S: Storage<f64, R, C>,
    SB: Storage<f64, R, U1>,
    DefaultAllocator:
        Allocator<R, R> + Allocator<C, C> + Allocator<C, R> + Allocator<R> + Allocator<C>,
{
    if !(lambda.is_finite() && lambda >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "lambda",
            value: lambda,
            reason: "damping must be finite and non-negative",
        });
    }
    check::same_len("right-hand side", a.nrows(), b.nrows())?;
    check_matrix_finite("matrix", a)?;
    check_matrix_finite("right-hand side", b)?;
    let lambda2 = lambda * lambda;
    if a.nrows() <= a.ncols() {
        let mut normal = a * a.transpose();
        let mut y = b.clone_owned();
        shifted_cholesky_solve(&mut normal, lambda2, &mut y)?;
        Ok(a.tr_mul(&y))
    } else {
        let mut normal = a.tr_mul(a);
        let mut x = a.tr_mul(b);
        shifted_cholesky_solve(&mut normal, lambda2, &mut x)?;
        Ok(x)
    }
}

/// Solves `(M + shift·I) x = rhs` in place for a symmetric `M` by
/// [`cholesky_solve`]; `m` is overwritten by the factor.
fn shifted_cholesky_solve<D: Dim>(
    m: &mut OMatrix<f64, D, D>,
    shift: f64,
    rhs: &mut OVector<f64, D>,
) -> Result<()>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let n = m.nrows();
    for i in 0..n {
        m[(i, i)] += shift;
    }
    // Symmetric, so column-major storage reads as the row-major matrix.
    cholesky_solve(m.as_mut_slice(), n, rhs.as_mut_slice())
}

/// The pivot at or below which an `n × n` Cholesky calls its matrix
/// singular: `n·ε` times the largest entry of `diagonal`.
///
/// # Errors
///
/// [`Error::NonFinite`] for a diagonal that is not finite: a NaN on it,
/// or finite input whose squares overflowed.
fn pivot_floor(n: usize, diagonal: impl Iterator<Item = f64>) -> Result<f64> {
    // A NaN stays once met (`f64::max` would pass over it).
    let largest = diagonal.fold(0.0, |m, v| if v > m || v.is_nan() { v } else { m });
    if !largest.is_finite() {
        return Err(Error::NonFinite {
            what: "cholesky matrix diagonal",
            index: 0,
            value: largest,
        });
    }
    Ok(n as f64 * f64::EPSILON * largest)
}

/// Solves `A x = b` in place for a symmetric positive definite `A` of
/// `n × n` (row-major, or column-major: it is symmetric), `b` becoming
/// `x` and `A`'s lower triangle its Cholesky factor. The one dense
/// Cholesky of the workspace, for the small systems of damped least
/// squares and IK steps: nalgebra's generic one costs twice as much at
/// 3×3 (benches/math.rs).
///
/// A pivot at or below `n·ε` times the largest diagonal entry means the
/// matrix is singular to working precision.
///
/// ```
/// // [[4, 2], [2, 3]] x = [2, 1] → x = [0.5, 0].
/// let (mut a, mut b) = ([4.0, 2.0, 2.0, 3.0], [2.0, 1.0]);
/// phalanx_math::cholesky_solve(&mut a, 2, &mut b)?;
/// assert!((b[0] - 0.5).abs() < 1e-15 && b[1].abs() < 1e-15);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::LengthMismatch`] for `a` not `n × n` or `b` not `n` long;
/// [`Error::NonFinite`] for a diagonal or a solution that is not finite;
/// [`Error::Singular`] for a matrix that is not positive definite to
/// working precision.
pub fn cholesky_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> Result<()> {
    crate::check::same_len("cholesky matrix", n.saturating_mul(n), a.len())?;
    crate::check::same_len("cholesky right-hand side", n, b.len())?;
    let tiny = pivot_floor(n, (0..n).map(|i| a[i * n + i]))?;
    // `s − Σ x_k y_k` in index order, over slices (no bounds checks in
    // the loop).
    let less_dot = |s: f64, x: &[f64], y: &[f64]| x.iter().zip(y).fold(s, |s, (p, q)| s - p * q);
    for c in 0..n {
        let (row_c, below) = a[c * n..].split_at_mut(n);
        let d = less_dot(row_c[c], &row_c[..c], &row_c[..c]);
        if d.is_nan() || d <= tiny {
            return Err(Error::Singular {
                what: "cholesky matrix",
            });
        }
        let l = d.sqrt();
        row_c[c] = l;
        for row_r in below.chunks_exact_mut(n) {
            row_r[c] = less_dot(row_r[c], &row_r[..c], &row_c[..c]) / l;
        }
    }
    // L y = b, then Lᵀ x = y.
    for r in 0..n {
        let row = &a[r * n..r * n + r];
        b[r] = less_dot(b[r], row, &b[..r]) / a[r * n + r];
    }
    for r in (0..n).rev() {
        let mut s = b[r];
        for k in r + 1..n {
            s -= a[k * n + r] * b[k];
        }
        b[r] = s / a[r * n + r];
    }
    Ok(crate::check::all_finite("cholesky solution", b.iter())?)
}

/// [`cholesky_solve`] for an `N × N` system known when compiling (the
/// 3 × 3 and 6 × 6 steps of IK), with its loops unrolled: the same
/// factor to the last bit, the same test for singularity, far fewer
/// instructions. Reads `a`'s lower triangle only.
///
/// ```
/// let (mut a, mut b) = ([[4.0, 2.0], [2.0, 3.0]], [2.0, 1.0]);
/// phalanx_math::cholesky_solve_fixed(&mut a, &mut b)?;
/// assert!((b[0] - 0.5).abs() < 1e-15 && b[1].abs() < 1e-15);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// As [`cholesky_solve`], but for the lengths, which the types fix.
#[inline]
pub fn cholesky_solve_fixed<const N: usize>(a: &mut [[f64; N]; N], b: &mut [f64; N]) -> Result<()> {
    let tiny = pivot_floor(N, a.iter().enumerate().map(|(i, row)| row[i]))?;
    for c in 0..N {
        // In index order, as `cholesky_solve` sums.
        let d = a[c][..c].iter().fold(a[c][c], |s, v| s - v * v);
        if d.is_nan() || d <= tiny {
            return Err(Error::Singular {
                what: "cholesky matrix",
            });
        }
        let l = d.sqrt();
        a[c][c] = l;
        for r in c + 1..N {
            let v = a[r][..c]
                .iter()
                .zip(&a[c][..c])
                .fold(a[r][c], |s, (x, y)| s - x * y);
            a[r][c] = v / l;
        }
    }
    for r in 0..N {
        let mut s = b[r];
        for k in 0..r {
            s -= a[r][k] * b[k];
        }
        b[r] = s / a[r][r];
    }
    for r in (0..N).rev() {
        let mut s = b[r];
        for k in r + 1..N {
            s -= a[k][r] * b[k];
        }
        b[r] = s / a[r][r];
    }
    Ok(crate::check::all_finite("cholesky solution", b.iter())?)
}

/// Yoshikawa's manipulability measure `w = sqrt(det(J Jᵀ))`, Eq. (20) of
/// the soft-hand paper.
///
/// `w` is the volume of the velocity ellipsoid; it is zero at a singular
/// configuration and for a tall `J` (more rows than columns). Round-off that
/// makes `det(J Jᵀ)` slightly negative is reported as zero.
///
/// ```
/// use phalanx_math::{manipulability, na::Matrix2};
/// let j = Matrix2::new(2.0, 0.0, 0.0, 3.0);
/// assert!((manipulability(&j)? - 6.0).abs() < 1e-12);
/// # Ok::<(), phalanx_math::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::NonFinite`] if `j` holds NaN or infinity, or its entries are so
/// large that `det(J Jᵀ)` overflows.
pub fn manipulability<R, C, S>(j: &Matrix<f64, R, C, S>) -> Result<f64>
where
    R: DimMin<R, Output = R>,
    C: Dim,
    S: Storage<f64, R, C>,
    DefaultAllocator: Allocator<R, R> + Allocator<C, R> + Allocator<R>,
{
    check_matrix_finite("jacobian", j)?;
    let det = (j * j.transpose()).determinant();
    Ok(crate::check::finite("det(J Jᵀ)", det)?.max(0.0).sqrt())
}

/// Checks every entry of a matrix; the error index is the column-major
/// position.
fn check_matrix_finite<R: Dim, C: Dim, S: Storage<f64, R, C>>(
    what: &'static str,
    m: &Matrix<f64, R, C, S>,
) -> Result<()> {
    Ok(crate::check::all_finite(what, m.iter())?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::na::{DMatrix, Matrix3, Matrix3x4, Matrix6x3, SMatrix, Vector3, Vector6};
    use approx::{assert_relative_eq, relative_eq};
    use proptest::prelude::*;

    #[test]
    fn cholesky_solves_a_3x3_and_refuses_what_it_cannot() {
        // [[4, 12, -16], [12, 37, -43], [-16, -43, 98]] = L Lᵀ with
        // L = [[2, 0, 0], [6, 1, 0], [-8, 5, 3]]; x = [1, -2, 0.5].
        let mut a = [4.0, 12.0, -16.0, 12.0, 37.0, -43.0, -16.0, -43.0, 98.0];
        let mut b = [-28.0, -83.5, 119.0];
        cholesky_solve(&mut a, 3, &mut b).unwrap();
        for (x, want) in b.iter().zip([1.0, -2.0, 0.5]) {
            assert_relative_eq!(*x, want, epsilon = 1e-12);
        }
        assert_eq!(
            [a[0], a[3], a[4], a[6], a[7], a[8]],
            [2.0, 6.0, 1.0, -8.0, 5.0, 3.0]
        );
        // Singular, and singular to working precision.
        for tiny in [0.0, 1e-17] {
            let mut a = [1.0, 1.0, 1.0, 1.0 + tiny];
            assert!(matches!(
                cholesky_solve(&mut a, 2, &mut [1.0, 1.0]),
                Err(Error::Singular { .. })
            ));
        }
        assert!(matches!(
            cholesky_solve(&mut [1.0, 0.0, 0.0], 2, &mut [1.0, 1.0]),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            cholesky_solve(&mut [1.0], usize::MAX, &mut [1.0]),
            Err(Error::LengthMismatch { .. })
        ));
        for bad in [f64::NAN, f64::INFINITY] {
            assert!(matches!(
                cholesky_solve(&mut [bad, 0.0, 0.0, 1.0], 2, &mut [1.0, 1.0]),
                Err(Error::NonFinite { .. })
            ));
        }
    }

    /// The fixed-size Cholesky is the general one to the last bit: the
    /// same 3 × 3 by hand, random 6 × 6 systems, and the same refusals.
    #[test]
    fn the_fixed_size_cholesky_is_the_general_one() {
        let mut a = [
            [4.0, 12.0, -16.0],
            [12.0, 37.0, -43.0],
            [-16.0, -43.0, 98.0],
        ];
        // Only the lower triangle is read: garbage above it changes nothing.
        (a[0][1], a[0][2], a[1][2]) = (f64::NAN, 1e300, -7.0);
        let mut b = [-28.0, -83.5, 119.0];
        cholesky_solve_fixed(&mut a, &mut b).unwrap();
        for (x, want) in b.iter().zip([1.0, -2.0, 0.5]) {
            assert_relative_eq!(*x, want, epsilon = 1e-12);
        }
        assert_eq!([a[1][0], a[2][1], a[2][2]], [6.0, 5.0, 3.0]);
        let mut rng = crate::SplitMix64::new(3);
        for _ in 0..50 {
            // M Mᵀ + I: symmetric positive definite.
            let m: [[f64; 6]; 6] =
                std::array::from_fn(|_| std::array::from_fn(|_| rng.uniform() - 0.5));
            let mut fixed: [[f64; 6]; 6] = std::array::from_fn(|r| {
                std::array::from_fn(|c| {
                    (0..6).map(|k| m[r][k] * m[c][k]).sum::<f64>() + f64::from(u8::from(r == c))
                })
            });
            let mut flat = fixed.as_flattened().to_vec();
            let rhs: [f64; 6] = std::array::from_fn(|_| rng.uniform() - 0.5);
            let (mut x_fixed, mut x_flat) = (rhs, rhs);
            cholesky_solve_fixed(&mut fixed, &mut x_fixed).unwrap();
            cholesky_solve(&mut flat, 6, &mut x_flat).unwrap();
            assert_eq!(x_fixed, x_flat);
            assert_ne!(x_fixed, rhs);
        }
        for tiny in [0.0, 1e-17] {
            let mut a = [[1.0, 1.0], [1.0, 1.0 + tiny]];
            assert!(matches!(
                cholesky_solve_fixed(&mut a, &mut [1.0, 1.0]),
                Err(Error::Singular { .. })
            ));
        }
        for bad in [f64::NAN, f64::INFINITY] {
            assert!(matches!(
                cholesky_solve_fixed(&mut [[bad, 0.0], [0.0, 1.0]], &mut [1.0, 1.0]),
                Err(Error::NonFinite { .. })
            ));
        }
        // A finite matrix whose solution overflows.
        assert!(matches!(
            cholesky_solve_fixed(&mut [[1e-300]], &mut [1e300]),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn pinv_of_invertible_is_inverse() {
        let a = Matrix3::new(2.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 4.0);
        let p = pseudo_inverse(&a).unwrap();
        assert_eq!(p.rank, 3);
        assert_relative_eq!(p.matrix, a.try_inverse().unwrap(), epsilon = 1e-12);
        assert!(p.min_singular_value > 0.5);
    }

    #[test]
    fn pinv_reports_rank_deficiency() {
        // Third row is the sum of the first two.
        let a = Matrix3x4::new(1.0, 2.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 3.0, 1.0, 1.0);
        let p = pseudo_inverse(&a).unwrap();
        assert_eq!(p.rank, 2);
        assert!(p.min_singular_value < 1e-12);
        assert_relative_eq!(a * p.matrix * a, a, epsilon = 1e-12);
    }

    #[test]
    fn pinv_of_zero_matrix_is_zero() {
        let p = pseudo_inverse(&Matrix3x4::<f64>::zeros()).unwrap();
        assert_eq!(p.rank, 0);
        assert_eq!(p.matrix, SMatrix::<f64, 4, 3>::zeros());
    }

    #[test]
    fn pinv_tolerance_drops_small_singular_values() {
        let a = Matrix3::from_diagonal(&Vector3::new(1.0, 1e-3, 1e-9));
        assert_eq!(pseudo_inverse(&a).unwrap().rank, 3);
        let p = pseudo_inverse_with_tolerance(&a, 1e-6).unwrap();
        assert_eq!(p.rank, 2);
        assert_relative_eq!(p.matrix[(2, 2)], 0.0);
        assert_relative_eq!(p.matrix[(1, 1)], 1e3, max_relative = 1e-12);
    }

    #[test]
    fn pinv_of_rank_two_wide_matrix() {
        // Found by proptest: a 3×4 whose third row is the sum of the others,
        // on which an SVD with a too-tight threshold returned a wrong factorisation.
        let mut a = Matrix3x4::from_iterator([
            0.9643231512815372,
            -0.7757501042075502,
            0.0,
            -1.7051200753920919,
            0.0,
            0.0,
            0.0,
            -1.6029295673142598,
            0.0,
            -0.21539318267692853,
            1.9087525078140384,
            0.0,
        ]);
        let sum = a.row(0) + a.row(1);
        a.set_row(2, &sum);
        let p = pseudo_inverse(&a).unwrap();
        assert_eq!(p.rank, 2);
        assert_relative_eq!(a * p.matrix * a, a, epsilon = 1e-12);
        assert_relative_eq!(p.matrix * a * p.matrix, p.matrix, epsilon = 1e-12);
    }

    #[test]
    fn pinv_rejects_bad_input() {
        assert!(matches!(
            pseudo_inverse(&DMatrix::<f64>::zeros(0, 3)),
            Err(Error::Empty { .. })
        ));
        let mut a = Matrix3::identity();
        a[(1, 2)] = f64::NAN;
        assert!(matches!(
            pseudo_inverse(&a),
            Err(Error::NonFinite { index: 7, .. })
        ));
        let err = pseudo_inverse_with_tolerance(&Matrix3::<f64>::identity(), -1.0).unwrap_err();
        assert!(matches!(err, Error::InvalidParameter { name: "rtol", .. }));
    }

    #[test]
    fn dls_without_damping_is_least_squares() {
        let a =
            Matrix6x3::from_fn(|r, c| ((r * 3 + c) as f64).sin() + if r == c { 2.0 } else { 0.0 });
        let b = Vector6::from_fn(|r, _| r as f64 - 2.5);
        let x = damped_least_squares(&a, &b, 0.0).unwrap();
        let reference = pseudo_inverse(&a).unwrap().matrix * b;
        assert_relative_eq!(x, reference, epsilon = 1e-10);
    }

    #[test]
    fn dls_wide_and_tall_forms_agree() {
        // The same damped problem posed on A and solved both ways.
        let a = DMatrix::from_fn(3, 5, |r, c| ((r + 2 * c) as f64).cos());
        let b = OVector::<f64, crate::na::Dyn>::from_vec(vec![0.3, -0.2, 0.9]);
        let lambda = 0.1;
        let wide = damped_least_squares(&a, &b, lambda).unwrap();
        // Tall route by hand: (AᵀA + λ²I) x = Aᵀ b.
        let normal = a.tr_mul(&a) + DMatrix::identity(5, 5) * lambda * lambda;
        let tall = normal.lu().solve(&a.tr_mul(&b)).unwrap();
        assert_relative_eq!(wide, tall, epsilon = 1e-12);
    }

    #[test]
    fn dls_is_finite_at_a_singularity() {
        let a = Matrix3x4::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let x = damped_least_squares(&a, &Vector3::new(1.0, 1.0, 1.0), 0.1).unwrap();
        assert!(x.iter().all(|v| v.is_finite()));
        // Two equal rows: x₀ minimises 2(x₀ − 1)² + λ²x₀².
        assert_relative_eq!(x[0], 2.0 / (2.0 + 0.01), epsilon = 1e-12);
        assert!(matches!(
            damped_least_squares(&a, &Vector3::new(1.0, 1.0, 1.0), 0.0),
            Err(Error::Singular { .. })
        ));
    }

    #[test]
    fn dls_reports_overflow() {
        let a = Matrix3::<f64>::identity() * 1e200;
        let b = Vector3::new(1e200, 0.0, 0.0);
        assert!(matches!(
            damped_least_squares(&a, &b, 0.1),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn dls_rejects_bad_input() {
        let a = Matrix3::<f64>::identity();
        let b = Vector3::new(1.0, f64::INFINITY, 0.0);
        assert!(matches!(
            damped_least_squares(&a, &b, 0.1),
            Err(Error::NonFinite { index: 1, .. })
        ));
        let b = Vector3::new(1.0, 0.0, 0.0);
        assert!(matches!(
            damped_least_squares(&a, &b, f64::NAN),
            Err(Error::InvalidParameter { name: "lambda", .. })
        ));
        let a = DMatrix::<f64>::identity(3, 3);
        let b = OVector::<f64, crate::na::Dyn>::zeros(2);
        assert!(matches!(
            damped_least_squares(&a, &b, 0.1),
            Err(Error::LengthMismatch {
                expected: 3,
                got: 2,
                ..
            })
        ));
    }

    #[test]
    fn manipulability_is_product_of_singular_values() {
        let j = Matrix3x4::new(
            0.1, 0.0, 0.02, 0.0, 0.0, 0.05, 0.01, 0.0, 0.0, 0.0, 0.03, 0.2,
        );
        let product: f64 = j.singular_values().iter().product();
        assert_relative_eq!(manipulability(&j).unwrap(), product, max_relative = 1e-10);
        // Tall Jacobians have det(J Jᵀ) = 0.
        assert_relative_eq!(manipulability(&Matrix6x3::<f64>::identity()).unwrap(), 0.0);
    }

    #[test]
    fn manipulability_flags_nan() {
        let mut j = Matrix3::<f64>::identity();
        j[(0, 0)] = f64::NAN;
        assert!(manipulability(&j).is_err());
        // Finite entries whose determinant overflows.
        assert!(manipulability(&(Matrix3::<f64>::identity() * 1e200)).is_err());
    }

    proptest! {
        #[test]
        fn pinv_satisfies_penrose_conditions(
            entries in proptest::collection::vec(-2.0..2.0f64, 12),
            drop_rank in any::<bool>(),
        ) {
            let mut a = Matrix3x4::from_iterator(entries);
            if drop_rank {
                let sum = a.row(0) + a.row(1);
                a.set_row(2, &sum);
            }
            let pinv = pseudo_inverse(&a).unwrap();
            // Reported singular values agree with faer's SVD.
            let reference = faer::Mat::<f64>::from_fn(3, 4, |i, j| a[(i, j)]).singular_values().unwrap();
            prop_assert!((pinv.max_singular_value - reference[0]).abs() <= 1e-12 * (1.0 + reference[0]));
            prop_assert!((pinv.min_singular_value - reference[2]).abs() <= 1e-12 * (1.0 + reference[0]));
            let p = pinv.matrix;
            let tol = 1e-9 * (1.0 + a.norm() * p.norm()).powi(2);
            prop_assert!(relative_eq!(a * p * a, a, epsilon = tol));
            prop_assert!(relative_eq!(p * a * p, p, epsilon = tol));
            prop_assert!(relative_eq!((a * p).transpose(), a * p, epsilon = tol));
            prop_assert!(relative_eq!((p * a).transpose(), p * a, epsilon = tol));
        }

        #[test]
        fn dls_minimises_damped_cost(
            entries in proptest::collection::vec(-1.0..1.0f64, 18),
            rhs in proptest::collection::vec(-1.0..1.0f64, 6),
            lambda in 0.01..1.0f64,
            probe in proptest::collection::vec(-1.0..1.0f64, 3),
        ) {
            let a = Matrix6x3::from_iterator(entries);
            let b = Vector6::from_iterator(rhs);
            let x = damped_least_squares(&a, &b, lambda).unwrap();
            let cost = |x: &Vector3<f64>| (a * x - b).norm_squared() + lambda * lambda * x.norm_squared();
            // Any other point costs at least as much.
            let other = x + Vector3::from_iterator(probe) * 1e-3;
            prop_assert!(cost(&other) >= cost(&x) - 1e-14);
        }
    }
}
