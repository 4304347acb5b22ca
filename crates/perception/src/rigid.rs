//! The closed-form rigid fits the registration and calibration share:
//! the rotation that best aligns two sets of directions, and the rigid
//! motion that best takes one point set onto another (Kabsch).

use phalanx_math::na::{
    Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};

/// The rotation `R` maximising `tr(Rᵀ M)`: from `M = U S Vᵀ`,
/// `R = U diag(1, 1, det(U Vᵀ)) Vᵀ`. `None` when the decomposition fails.
pub(crate) fn best_rotation(m: &Matrix3<f64>) -> Option<UnitQuaternion<f64>> {
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let d = (u * v_t).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t;
    Some(UnitQuaternion::from_rotation_matrix(
        &Rotation3::from_matrix_unchecked(r),
    ))
}

/// The rigid motion best taking the first point of each pair onto the
/// second, in least squares (Kabsch, no scale); `None` for fewer than
/// three pairs or a non-finite result.
pub(crate) fn rigid_fit<'a>(
    pairs: impl Iterator<Item = (&'a Point3<f64>, &'a Point3<f64>)> + Clone,
) -> Option<Isometry3<f64>> {
    let (first, n) = pairs
        .clone()
        .fold((None, 0usize), |(f, n), pq| (f.or(Some(pq)), n + 1));
    let (p0, q0) = first?;
    if n < 3 {
        return None;
    }
    // Offsets from the first pair keep the sums finite.
    let (sp, sq) = pairs
        .clone()
        .fold((Vector3::zeros(), Vector3::zeros()), |(sp, sq), (p, q)| {
            (sp + (p - p0), sq + (q - q0))
        });
    let (cp, cq) = (p0 + sp / n as f64, q0 + sq / n as f64);
    // Σ (q − c_q)(p − c_p)ᵀ: the rotation maximising Σ q̃ᵀ R p̃.
    let m = pairs.fold(Matrix3::zeros(), |m, (p, q)| {
        m + (q - cq) * (p - cp).transpose()
    });
    let rotation = best_rotation(&m)?;
    let t = cq.coords - rotation * cp.coords;
    t.iter()
        .all(|v| v.is_finite())
        .then(|| Isometry3::from_parts(Translation3::from(t), rotation))
}
