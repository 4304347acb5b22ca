//! The padded, right-looking Cholesky of the Schur complement and its
//! division-free substitutions.

use super::*;

/// `A = Uᵀ U` in place, for `a` holding `A` on and above the diagonal in
/// `n` rows `width` apart (zero in the padding): on return `U` on and
/// above the diagonal, zeros below it, and `inverse[k] = 1 / U_kk`. Each
/// step subtracts whole padded rows, so the loops vectorise; what that
/// writes below the diagonal is cleared when its row becomes the pivot.
/// `false` unless `A` is numerically positive definite.
#[inline(always)]
pub(super) fn cholesky(a: &mut [f64], n: usize, width: usize, inverse: &mut [f64]) -> bool {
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
pub(super) fn forward_substitute(
    u: &[f64],
    n: usize,
    width: usize,
    inverse: &[f64],
    b: &mut [f64],
) {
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
pub(super) fn backward_substitute(
    u: &[f64],
    n: usize,
    width: usize,
    inverse: &[f64],
    b: &mut [f64],
) {
    for k in (0..n).rev() {
        let row = &u[k * width + k + 1..k * width + n];
        b[k] = (b[k] - dot(row, &b[k + 1..n])) * inverse[k];
    }
}
