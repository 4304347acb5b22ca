//! Hand–eye calibration, `A X = X B`: where a camera sits on a robot's
//! gripper (eye in hand) or in its workspace (eye to hand), from the
//! gripper's poses and the poses of a calibration target seen by the
//! camera.
//!
//! Eq. (21) of the soft-hand paper writes `A_i X = X B_i` with `A_i`
//! the camera's motion, `B_i` the end effector's and `X = H_C^E`; with
//! those `A_i` and `B_i` the equation that holds is `B_i X = X A_i` (the
//! board is fixed in G, so `H_E^G(i) X H_B^C(i)` is the same for every
//! `i`), or `A_i Y = Y B_i` for `Y = X⁻¹`. Here `A` is always the
//! gripper's motion and `B` the camera's, so `X` is the camera's pose in
//! the gripper frame, the `H_C^E` that Eq. (22) then uses
//! (`P_G = H_E^G H_C^E P_C`); a test checks both equations on the soft-hand paper's
//! set-up.
//!
//! Rotation by Tsai and Lenz (1989, modified Rodrigues vectors) or by Park
//! and Martin (1994, the rotation that best aligns the motions' rotation
//! vectors, here by SVD); translation by linear least squares; optionally
//! a Levenberg–Marquardt refinement of `X` and the target's pose together
//! over every station, each error weighed by its spread.

use crate::error::{Error, Result};
use phalanx_math::na::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3,
};

/// Where the camera is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Setup {
    /// On the gripper (the soft-hand paper's in-hand camera): the result is the camera's
    /// pose in the gripper frame.
    EyeInHand,
    /// Fixed, watching a target on the gripper: the result is the
    /// camera's pose in the robot's base frame.
    EyeToHand,
}

/// How the rotation is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Tsai and Lenz: modified Rodrigues vectors, linear least squares.
    TsaiLenz,
    /// Park and Martin: rotation vectors aligned by SVD.
    ParkMartin,
}

/// Which pose pairs make motions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pairs {
    /// Pose `i` with pose `i + 1`, as Eq. (21) of the soft-hand paper.
    Consecutive,
    /// Every pair `i < j`.
    All,
}

/// Hand–eye calibration settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEye {
    /// Camera placement.
    pub setup: Setup,
    /// Rotation solver.
    pub method: Method,
    /// Pose pairs.
    pub pairs: Pairs,
    /// Refine the linear solution by Levenberg–Marquardt.
    pub refine: bool,
}

impl Default for HandEye {
    /// The soft-hand paper's set-up: eye in hand, consecutive pairs; Park–Martin, refined.
    fn default() -> Self {
        Self {
            setup: Setup::EyeInHand,
            method: Method::ParkMartin,
            pairs: Pairs::Consecutive,
            refine: true,
        }
    }
}

/// The calibration and how well it explains the motions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandEyeReport {
    /// The camera's pose: in the gripper frame (eye in hand) or the base
    /// frame (eye to hand).
    pub camera: Isometry3<f64>,
    /// RMS over the motions of the rotation left in `A X (X B)⁻¹`, rad.
    pub rotation_rms: f64,
    /// RMS over the motions of the translation left in `A X (X B)⁻¹`, m.
    pub translation_rms: f64,
    /// Both residuals in one number: `rotation_rms² + (translation_rms /
    /// d)²` with `d` the gripper's RMS travel between stations (so that a
    /// radian weighs like a travel).
    pub cost: f64,
    /// Motions used.
    pub motions: usize,
    /// Refinement iterations run (0 without refinement).
    pub iterations: usize,
}

/// Most poses accepted: enough for any calibration, and `All` pairs of
/// them stay under 20 000 motions.
pub const MAX_POSES: usize = 200;

/// A rigid transform from a homogeneous matrix.
///
/// # Errors
///
/// [`Error::NonFinite`] for a non-finite entry; [`Error::InvalidParameter`]
/// when the rotation block is not orthonormal with determinant 1 (within
/// 1e-6) or the last row is not `0 0 0 1`.
pub fn rigid(m: &Matrix4<f64>) -> Result<Isometry3<f64>> {
    phalanx_math::check::all_finite("pose", m.iter())?;
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let orthonormal = (r.transpose() * r - Matrix3::identity()).amax();
    let bottom =
        (m[(3, 0)].abs() + m[(3, 1)].abs() + m[(3, 2)].abs() + (m[(3, 3)] - 1.0).abs()).max(0.0);
    if orthonormal > 1e-6 || (r.determinant() - 1.0).abs() > 1e-6 || bottom > 1e-9 {
        return Err(Error::InvalidParameter {
            name: "pose",
            value: orthonormal.max(bottom),
            reason: "not a rigid transform (rotation not orthonormal with determinant 1, or last row not 0 0 0 1)",
        });
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rotation,
    ))
}

/// One motion: the gripper's (`a`) and the camera's (`b`).
#[derive(Debug, Clone, Copy)]
struct Motion {
    a: Isometry3<f64>,
    b: Isometry3<f64>,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl HandEye {
    /// Calibrates from the gripper's poses in the base frame and the
    /// target's poses in the camera frame, one of each per station.
    ///
    /// ```
    /// use phalanx_perception::HandEye;
    /// use phalanx_math::na::{Isometry3, Vector3};
    /// // The camera 5 cm ahead of the gripper, looking along its z.
    /// let x = Isometry3::translation(0.0, 0.0, 0.05);
    /// let board = Isometry3::translation(0.4, 0.0, 0.0); // in the base frame
    /// let gripper: Vec<Isometry3<f64>> = (0..6)
    ///     .map(|k| {
    ///         let k = k as f64;
    ///         Isometry3::new(Vector3::new(0.3, 0.05 * k, 0.5), Vector3::new(0.3 * k.sin(), 0.2 * k, 0.1))
    ///     })
    ///     .collect();
    /// let target: Vec<Isometry3<f64>> = gripper.iter().map(|g| (g * x).inverse() * board).collect();
    /// let r = HandEye::default().calibrate(&gripper, &target)?;
    /// assert!((r.camera.translation.vector - x.translation.vector).norm() < 1e-9);
    /// # Ok::<(), phalanx_perception::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for lists of different lengths;
    /// [`Error::TooFewPoints`] for fewer than 3 stations; [`Error::TooLarge`]
    /// past [`MAX_POSES`]; [`Error::NonFinite`] for a non-finite pose,
    /// [`Error::InvalidParameter`] for a translation beyond
    /// ±[`phalanx_math::check::MAX_MAGNITUDE`]; [`Error::Degenerate`] when the
    /// gripper's rotations do not turn about two different axes (the rotation
    /// about a single axis leaves the camera's position along it unknown).
    pub fn calibrate(
        &self,
        gripper: &[Isometry3<f64>],
        target: &[Isometry3<f64>],
    ) -> Result<HandEyeReport> {
        let motions = self.motions(gripper, target)?;
        let rotation = match self.method {
            Method::TsaiLenz => tsai_lenz_rotation(&motions),
            Method::ParkMartin => park_martin_rotation(&motions),
        }?;
        let translation = solve_translation(&motions, &rotation)?;
        let mut x = Isometry3::from_parts(Translation3::from(translation), rotation);
        let mut iterations = 0;
        if self.refine {
            let gripper: Vec<Isometry3<f64>> = match self.setup {
                Setup::EyeInHand => gripper.to_vec(),
                Setup::EyeToHand => gripper.iter().map(Isometry3::inverse).collect(),
            };
            (x, iterations) = refine(&gripper, target, x)?;
        }
        let (rotation_rms, translation_rms) = residuals(&motions, &x);
        let scale = travel(&motions);
        Ok(HandEyeReport {
            camera: x,
            rotation_rms,
            translation_rms,
            cost: rotation_rms.powi(2) + (translation_rms / scale).powi(2),
            motions: motions.len(),
            iterations,
        })
    }

    fn motions(
        &self,
        gripper: &[Isometry3<f64>],
        target: &[Isometry3<f64>],
    ) -> Result<Vec<Motion>> {
        phalanx_math::check::same_len("target poses", gripper.len(), target.len())?;
        if gripper.len() < 3 {
            return Err(Error::TooFewPoints {
                what: "hand-eye calibration (stations)",
                needed: 3,
                got: gripper.len(),
            });
        }
        if gripper.len() > MAX_POSES {
            return Err(Error::TooLarge {
                what: "hand-eye stations",
                requested: gripper.len() as u128,
                cap: MAX_POSES,
            });
        }
        for p in gripper.iter().chain(target) {
            let q = p.rotation.as_ref();
            phalanx_math::check::all_finite("pose rotation", [q.w, q.i, q.j, q.k])?;
            // Motions subtract and rotate translations, the solve squares
            // them: bounded, so that none overflows.
            phalanx_math::check::all_magnitudes("pose translation", p.translation.vector.iter())?;
        }
        let pairs: Vec<(usize, usize)> = match self.pairs {
            Pairs::Consecutive => (0..gripper.len() - 1).map(|i| (i, i + 1)).collect(),
            Pairs::All => (0..gripper.len())
                .flat_map(|i| (i + 1..gripper.len()).map(move |j| (i, j)))
                .collect(),
        };
        let motions: Vec<Motion> = pairs
            .into_iter()
            .map(|(i, j)| {
                // Eye in hand: A = G_j⁻¹ G_i, B = C_j C_i⁻¹ (C = target in camera).
                // Eye to hand: the gripper's poses enter inverted.
                let (gi, gj) = match self.setup {
                    Setup::EyeInHand => (gripper[i], gripper[j]),
                    Setup::EyeToHand => (gripper[i].inverse(), gripper[j].inverse()),
                };
                Motion {
                    a: gj.inverse() * gi,
                    b: target[j] * target[i].inverse(),
                }
            })
            .collect();
        check_two_axes(&motions)?;
        Ok(motions)
    }
}

/// The gripper's motions must turn about at least two directions.
fn check_two_axes(motions: &[Motion]) -> Result<()> {
    let axes: Vec<Vector3<f64>> = motions
        .iter()
        .filter_map(|m| {
            let v = m.a.rotation.scaled_axis();
            (v.norm() > 1e-3).then(|| v.normalize())
        })
        .collect();
    let spread = axes
        .iter()
        .flat_map(|a| axes.iter().map(move |b| a.cross(b).norm()))
        .fold(0.0f64, f64::max);
    // At least about 1° between two rotation axes.
    if spread < 0.0175 {
        return Err(Error::Degenerate {
            what: "hand-eye calibration",
            reason: "the gripper's rotations all turn about one axis (or not at all); turn it about two",
        });
    }
    Ok(())
}

/// Park–Martin: `R_A R_X = R_X R_B` means `α = R_X β` for the rotation
/// vectors, so `R_X` is the rotation best aligning the `β` onto the `α`.
fn park_martin_rotation(motions: &[Motion]) -> Result<UnitQuaternion<f64>> {
    let m = motions.iter().fold(Matrix3::zeros(), |m, mo| {
        m + mo.a.rotation.scaled_axis() * mo.b.rotation.scaled_axis().transpose()
    });
    procrustes(&m)
}

/// The rotation best aligning the `β` onto the `α`, for `M = Σ α βᵀ`.
fn procrustes(m: &Matrix3<f64>) -> Result<UnitQuaternion<f64>> {
    crate::rigid::best_rotation(m).ok_or(Error::Degenerate {
        what: "hand-eye rotation",
        reason: "no singular value decomposition",
    })
}

/// Tsai–Lenz: with `P = 2 sin(θ/2) n`, `skew(P_A + P_B) P' = P_B − P_A`,
/// then `P_X = 2 P' / √(1 + |P'|²)`.
fn tsai_lenz_rotation(motions: &[Motion]) -> Result<UnitQuaternion<f64>> {
    let p = |q: &UnitQuaternion<f64>| {
        let v = q.scaled_axis();
        let angle = v.norm();
        if angle < 1e-15 {
            Vector3::zeros()
        } else {
            v * (2.0 * (angle / 2.0).sin() / angle)
        }
    };
    let rows = 3 * motions.len();
    let mut lhs = DMatrix::zeros(rows, 3);
    let mut rhs = DVector::zeros(rows);
    for (k, m) in motions.iter().enumerate() {
        let (pa, pb) = (p(&m.a.rotation), p(&m.b.rotation));
        lhs.fixed_view_mut::<3, 3>(3 * k, 0)
            .copy_from(&skew(&(pa + pb)));
        rhs.fixed_rows_mut::<3>(3 * k).copy_from(&(pb - pa));
    }
    let solved = lhs
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|_| Error::Degenerate {
            what: "hand-eye rotation (Tsai-Lenz)",
            reason: "the least-squares system has no solution",
        })?;
    let pp = Vector3::new(solved[0], solved[1], solved[2]);
    let px = 2.0 * pp / (1.0 + pp.norm_squared()).sqrt();
    let n2 = px.norm_squared();
    let r = (1.0 - n2 / 2.0) * Matrix3::identity()
        + 0.5 * (px * px.transpose() + (4.0 - n2).max(0.0).sqrt() * skew(&px));
    // Re-orthonormalise the round-off away.
    procrustes(&r)
}

/// `(R_A − I) t_X = R_X t_B − t_A`, stacked, by least squares.
fn solve_translation(motions: &[Motion], r_x: &UnitQuaternion<f64>) -> Result<Vector3<f64>> {
    let rows = 3 * motions.len();
    let mut lhs = DMatrix::zeros(rows, 3);
    let mut rhs = DVector::zeros(rows);
    for (k, m) in motions.iter().enumerate() {
        let ra = m.a.rotation.to_rotation_matrix().into_inner();
        lhs.fixed_view_mut::<3, 3>(3 * k, 0)
            .copy_from(&(ra - Matrix3::identity()));
        rhs.fixed_rows_mut::<3>(3 * k)
            .copy_from(&(r_x * m.b.translation.vector - m.a.translation.vector));
    }
    let t = lhs
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|_| Error::Degenerate {
            what: "hand-eye translation",
            reason: "the least-squares system has no solution",
        })?;
    let t = Vector3::new(t[0], t[1], t[2]);
    phalanx_math::check::all_finite("hand-eye translation", t.iter())?;
    Ok(t)
}

/// The error transform `A X (X B)⁻¹` of one motion.
fn error_of(m: &Motion, x: &Isometry3<f64>) -> Isometry3<f64> {
    m.a * x * (x * m.b).inverse()
}

/// RMS rotation (rad) and translation (m) of the error transforms.
fn residuals(motions: &[Motion], x: &Isometry3<f64>) -> (f64, f64) {
    let n = motions.len().max(1) as f64;
    let (r, t) = motions.iter().fold((0.0, 0.0), |(r, t), m| {
        let e = error_of(m, x);
        (
            r + e.rotation.angle().powi(2),
            t + e.translation.vector.norm_squared(),
        )
    });
    ((r / n).sqrt(), (t / n).sqrt())
}

/// RMS translation of the gripper's motions, m (at least 1 µm).
fn travel(motions: &[Motion]) -> f64 {
    let n = motions.len().max(1) as f64;
    (motions
        .iter()
        .map(|m| m.a.translation.vector.norm_squared())
        .sum::<f64>()
        / n)
        .sqrt()
        .max(1e-6)
}

/// The maximum-likelihood refinement over the stations rather than the
/// motions: the unknowns are `X` and the target's fixed pose `W` (in the
/// base frame eye in hand, in the gripper frame eye to hand), and each
/// station's residual is the rotation vector and translation of
/// `E_i = T_i W⁻¹ G_i X`, the error of the target pose the camera
/// reported (the identity when `X` and `W` explain it). Motions share
/// stations, so their errors are correlated and a fit over them counts
/// some noise twice; the stations' errors are independent. Rotation and
/// translation are weighed by their own spread, estimated from the
/// residuals of a first pass (feasible generalised least squares).
fn refine(
    gripper: &[Isometry3<f64>],
    target: &[Isometry3<f64>],
    start: Isometry3<f64>,
) -> Result<(Isometry3<f64>, usize)> {
    // The target's pose from each station, averaged: the start for `W`.
    let seen: Vec<Isometry3<f64>> = gripper
        .iter()
        .zip(target)
        .map(|(g, t)| g * start * t)
        .collect();
    let n = seen.len() as f64;
    let rotation_sum = seen.iter().fold(Matrix3::zeros(), |m, w| {
        m + w.rotation.to_rotation_matrix().into_inner()
    });
    let w_rotation = procrustes(&rotation_sum)?;
    let w_translation = seen
        .iter()
        .fold(Vector3::zeros(), |s, w| s + w.translation.vector)
        / n;
    let (x0, w0) = (start.rotation, w_rotation);
    let build = |p: &[f64]| {
        let pose = |at: usize, r0: &UnitQuaternion<f64>| {
            Isometry3::from_parts(
                Translation3::new(p[at + 3], p[at + 4], p[at + 5]),
                UnitQuaternion::from_scaled_axis(Vector3::new(p[at], p[at + 1], p[at + 2])) * r0,
            )
        };
        (pose(0, &x0), pose(6, &w0))
    };
    let errors = |p: &[f64]| {
        let (x, w) = build(p);
        let w_inv = w.inverse();
        gripper
            .iter()
            .zip(target)
            .map(move |(g, t)| t * w_inv * g * x)
    };
    let t = start.translation.vector;
    let mut p = vec![0.0, 0.0, 0.0, t.x, t.y, t.z, 0.0, 0.0, 0.0];
    p.extend(w_translation.iter());
    // First pass: a radian against the stations' spread of position.
    let spread = (seen
        .iter()
        .map(|w| (w.translation.vector - w_translation).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    let mut weights = (1.0, 1.0 / spread.max(1e-3));
    let mut iterations = 0;
    for _pass in 0..2 {
        let residual = |p: &[f64], out: &mut [f64]| {
            for (k, e) in errors(p).enumerate() {
                let r = e.rotation.scaled_axis() * weights.0;
                let t = e.translation.vector * weights.1;
                out[6 * k..6 * k + 3].copy_from_slice(r.as_slice());
                out[6 * k + 3..6 * k + 6].copy_from_slice(t.as_slice());
            }
        };
        let (found, used) = levenberg_marquardt(residual, p, 6 * gripper.len())?;
        p = found;
        iterations += used;
        // Each block's spread per component, floored so that exact data
        // does not divide by zero.
        let (r2, t2) = errors(&p).fold((0.0, 0.0), |(r, t), e| {
            (
                r + e.rotation.scaled_axis().norm_squared(),
                t + e.translation.vector.norm_squared(),
            )
        });
        weights = (
            1.0 / (r2 / (3.0 * n)).sqrt().max(1e-12),
            1.0 / (t2 / (3.0 * n)).sqrt().max(1e-12),
        );
    }
    Ok((build(&p).0, iterations))
}

/// Levenberg–Marquardt from `p` on `residual` (`outputs` values), with a
/// central-difference Jacobian: at most 50 iterations, only steps that
/// lower the cost taken. Returns the parameters and the iterations run.
fn levenberg_marquardt(
    residual: impl Fn(&[f64], &mut [f64]),
    mut p: Vec<f64>,
    outputs: usize,
) -> Result<(Vec<f64>, usize)> {
    let cost = |p: &[f64]| {
        let mut r = vec![0.0; outputs];
        residual(p, &mut r);
        r.iter().map(|v| v * v).sum::<f64>()
    };
    let mut current = cost(&p);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for _ in 0..50 {
        iterations += 1;
        let j = phalanx_math::central_difference_jacobian(&residual, &p, outputs)?;
        let mut r = vec![0.0; outputs];
        residual(&p, &mut r);
        let r = DVector::from_vec(r);
        let jt = j.transpose();
        let g = &jt * &r;
        let h = &jt * &j;
        let mut improved = false;
        for _ in 0..10 {
            let damped = &h + DMatrix::from_diagonal(&h.diagonal().map(|d| lambda * d.max(1e-12)));
            let Some(step) = damped.cholesky().map(|c| c.solve(&(-&g))) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = p.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let c = cost(&trial);
            if c.is_finite() && c < current {
                p = trial;
                current = c;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved || g.amax() < 1e-14 {
            break;
        }
    }
    Ok((p, iterations))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use phalanx_math::SplitMix64;

    /// The soft-hand paper's set-up: a camera on the UR5's flange looking down at a board
    /// on the table; twenty flange poses around the board.
    fn stations(
        x: &Isometry3<f64>,
        noise: (f64, f64),
        seed: u64,
    ) -> (Vec<Isometry3<f64>>, Vec<Isometry3<f64>>, Isometry3<f64>) {
        let mut rng = SplitMix64::new(seed);
        let board = Isometry3::translation(0.5, 0.1, 0.0);
        let mut gripper = Vec::new();
        let mut target = Vec::new();
        for _ in 0..20 {
            let g = Isometry3::new(
                Vector3::new(
                    0.5 + 0.1 * rng.symmetric(),
                    0.1 + 0.1 * rng.symmetric(),
                    0.4 + 0.05 * rng.symmetric(),
                ),
                Vector3::new(
                    std::f64::consts::PI + 0.3 * rng.symmetric(),
                    0.3 * rng.symmetric(),
                    0.5 * rng.symmetric(),
                ),
            );
            let jitter = Isometry3::new(
                Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * noise.1,
                Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * noise.0,
            );
            target.push(jitter * (g * x).inverse() * board);
            gripper.push(g);
        }
        (gripper, target, board)
    }

    fn truth() -> Isometry3<f64> {
        Isometry3::new(
            Vector3::new(0.03, -0.01, 0.06),
            Vector3::new(0.1, -0.05, 1.2),
        )
    }

    #[test]
    fn every_method_recovers_an_exact_set_up() {
        let (g, t, _) = stations(&truth(), (0.0, 0.0), 1);
        for method in [Method::TsaiLenz, Method::ParkMartin] {
            for pairs in [Pairs::Consecutive, Pairs::All] {
                for refine in [false, true] {
                    let r = HandEye {
                        setup: Setup::EyeInHand,
                        method,
                        pairs,
                        refine,
                    }
                    .calibrate(&g, &t)
                    .unwrap();
                    let e = truth().inverse() * r.camera;
                    assert!(
                        e.rotation.angle() < 1e-9 && e.translation.vector.norm() < 1e-9,
                        "{method:?} {pairs:?} {refine}: {e:?}"
                    );
                    assert!(r.rotation_rms < 1e-9 && r.translation_rms < 1e-9);
                }
            }
        }
    }

    #[test]
    fn eye_to_hand_recovers_the_camera_in_the_base() {
        // The camera fixed in the base, the board on the flange.
        let camera = Isometry3::new(Vector3::new(1.0, 0.2, 0.8), Vector3::new(2.0, 0.3, -0.4));
        let on_flange = Isometry3::translation(0.0, 0.0, 0.04);
        let (g, _, _) = stations(&truth(), (0.0, 0.0), 2);
        let t: Vec<Isometry3<f64>> = g.iter().map(|g| camera.inverse() * g * on_flange).collect();
        let r = HandEye {
            setup: Setup::EyeToHand,
            ..HandEye::default()
        }
        .calibrate(&g, &t)
        .unwrap();
        let e = camera.inverse() * r.camera;
        assert!(
            e.rotation.angle() < 1e-9 && e.translation.vector.norm() < 1e-9,
            "{e:?}"
        );
    }

    #[test]
    fn equations_21_and_22_of_003_on_its_set_up() {
        let x = truth();
        let (g, t, board) = stations(&x, (0.0, 0.0), 3);
        let r = HandEye::default().calibrate(&g, &t).unwrap();
        for i in 0..19 {
            // The paper's A_i (camera motion) and B_i (end-effector motion):
            let a = t[i + 1] * t[i].inverse();
            let b = g[i + 1].inverse() * g[i];
            // B_i X = X A_i holds for X = H_C^E; A_i X = X B_i for X⁻¹.
            let lhs = b * r.camera;
            let rhs = r.camera * a;
            assert!((lhs.inverse() * rhs).translation.vector.norm() < 1e-9);
            let y = r.camera.inverse();
            assert!(((a * y).inverse() * (y * b)).rotation.angle() < 1e-9);
        }
        // Eq. (22): a board point seen by the camera lands where it is.
        let corner_in_board = phalanx_math::na::Point3::new(0.03, 0.02, 0.0);
        let seen = t[5] * corner_in_board; // P_C
        let global = g[5] * r.camera * seen; // H_E^G H_C^E P_C
        assert_relative_eq!(global, board * corner_in_board, epsilon = 1e-9);
    }

    #[test]
    fn noisy_stations_and_the_refinement() {
        // 0.2° and 1 mm of noise on each board pose.
        let (g, t, _) = stations(&truth(), (0.2f64.to_radians(), 1e-3), 4);
        for method in [Method::TsaiLenz, Method::ParkMartin] {
            let linear = HandEye {
                method,
                refine: false,
                pairs: Pairs::All,
                ..HandEye::default()
            }
            .calibrate(&g, &t)
            .unwrap();
            let refined = HandEye {
                method,
                refine: true,
                pairs: Pairs::All,
                ..HandEye::default()
            }
            .calibrate(&g, &t)
            .unwrap();
            for r in [&linear, &refined] {
                let e = truth().inverse() * r.camera;
                assert!(
                    e.rotation.angle() < 0.5f64.to_radians(),
                    "{method:?}: {}",
                    e.rotation.angle().to_degrees()
                );
                assert!(
                    e.translation.vector.norm() < 5e-3,
                    "{method:?}: {}",
                    e.translation.vector.norm()
                );
            }
            assert!(refined.iterations > 0 && linear.iterations == 0);
        }
    }

    #[test]
    fn the_refinement_lands_nearer_the_truth_than_the_linear_solution() {
        // RMS errors over 40 noisy set-ups: the stations' least squares
        // beats the motions' linear solution in rotation and translation.
        let (mut linear, mut refined) = ([0.0; 2], [0.0; 2]);
        for seed in 0..40 {
            let (g, t, _) = stations(&truth(), (0.2f64.to_radians(), 1e-3), 100 + seed);
            for (refine, sums) in [(false, &mut linear), (true, &mut refined)] {
                let r = HandEye {
                    refine,
                    pairs: Pairs::All,
                    ..HandEye::default()
                }
                .calibrate(&g, &t)
                .unwrap();
                let e = truth().inverse() * r.camera;
                sums[0] += e.rotation.angle().powi(2);
                sums[1] += e.translation.vector.norm_squared();
            }
        }
        assert!(refined[0] < 0.8 * linear[0], "{refined:?} vs {linear:?}");
        assert!(refined[1] < linear[1], "{refined:?} vs {linear:?}");
    }

    #[test]
    fn bad_input_is_refused() {
        let (g, t, _) = stations(&truth(), (0.0, 0.0), 5);
        let he = HandEye::default();
        assert!(matches!(
            he.calibrate(&g[..2], &t[..2]),
            Err(Error::TooFewPoints { .. })
        ));
        assert!(matches!(
            he.calibrate(&g, &t[..5]),
            Err(Error::LengthMismatch { .. })
        ));
        // Rotations about one axis only.
        let flat: Vec<Isometry3<f64>> = (0..6)
            .map(|k| {
                Isometry3::new(
                    Vector3::new(0.1 * f64::from(k), 0.0, 0.0),
                    Vector3::new(0.0, 0.0, 0.3 * f64::from(k)),
                )
            })
            .collect();
        assert!(matches!(
            he.calibrate(&flat, &flat),
            Err(Error::Degenerate { .. })
        ));
        // Finite translations whose differences overflow.
        let mut far = g.clone();
        far[1].translation.vector.x = 1e308;
        far[2].translation.vector.x = -1e308;
        assert!(matches!(
            he.calibrate(&far, &t),
            Err(Error::InvalidParameter { value, .. }) if value == 1e308
        ));
        let mut m = Matrix4::identity();
        m[(0, 0)] = 2.0;
        assert!(rigid(&m).is_err());
        m[(0, 0)] = f64::NAN;
        assert!(rigid(&m).is_err());
        assert!(rigid(&truth().to_homogeneous()).is_ok());
    }
}
