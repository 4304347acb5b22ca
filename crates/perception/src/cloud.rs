//! The point cloud: positions in metres, optional unit normals and RGB
//! colours, every coordinate finite and within ±1e100 m.

use crate::bbox::Aabb;
use crate::error::{Error, Result};
use crate::grid::CellKeys;
use crate::neighbours::Neighbours;
use phalanx_math::na::{Isometry3, Matrix3, Point3, SymmetricEigen, Vector3};

/// Largest cloud any operation builds or reads: 50 million points (1.2 GB
/// of positions). Larger requests are refused before allocating.
pub const MAX_POINTS: usize = 50_000_000;

/// A point cloud. Built by [`PointCloud::from_points`], which drops
/// points that are not finite or lie beyond ±1e100 m
/// ([`phalanx_math::check::MAX_MAGNITUDE`], so that every extent, squared
/// distance and sum over the cloud is finite) and says how many; normals
/// and colours, when present, have one entry per point.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    points: Vec<Point3<f64>>,
    normals: Option<Vec<Vector3<f64>>>,
    colors: Option<Vec<[u8; 3]>>,
}

impl PointCloud {
    /// The points of `points` that a cloud holds, in order, and how many
    /// were dropped for a NaN or infinite coordinate or one beyond
    /// ±1e100 m.
    ///
    /// ```
    /// use phalanx_perception::PointCloud;
    /// use phalanx_math::na::Point3;
    /// let (cloud, dropped) = PointCloud::from_points(vec![
    ///     Point3::new(0.0, 0.0, 1.0),
    ///     Point3::new(f64::NAN, 0.0, 1.0),
    ///     Point3::new(1e300, 0.0, 1.0),
    /// ]);
    /// assert_eq!((cloud.len(), dropped), (1, 2));
    /// ```
    pub fn from_points(mut points: Vec<Point3<f64>>) -> (Self, usize) {
        let before = points.len();
        points.retain(holds);
        let dropped = before - points.len();
        (
            Self {
                points,
                normals: None,
                colors: None,
            },
            dropped,
        )
    }

    /// The same points with these normals (normalised here, unless they
    /// are unit already).
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless there is one per point;
    /// [`Error::NonFinite`] or [`Error::InvalidParameter`] for a normal
    /// that is not finite or has no direction.
    pub fn with_normals(mut self, normals: Vec<Vector3<f64>>) -> Result<Self> {
        phalanx_math::check::same_len("normals", self.points.len(), normals.len())?;
        let mut unit = Vec::with_capacity(normals.len());
        for n in normals {
            phalanx_math::check::all_finite("normals", n.iter())?;
            let len = n.norm();
            if !(len > 1e-12 && len.is_finite()) {
                return Err(Error::InvalidParameter {
                    name: "normals",
                    value: len,
                    reason: "a normal needs a direction",
                });
            }
            // Unit already (to round-off): kept as given, so files round-trip.
            unit.push(if (len - 1.0).abs() < 1e-12 {
                n
            } else {
                n / len
            });
        }
        self.normals = Some(unit);
        Ok(self)
    }

    /// The same points with these colours.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] unless there is one per point.
    pub fn with_colors(mut self, colors: Vec<[u8; 3]>) -> Result<Self> {
        phalanx_math::check::same_len("colors", self.points.len(), colors.len())?;
        self.colors = Some(colors);
        Ok(self)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The positions, metres.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// The unit normals, if any.
    pub fn normals(&self) -> Option<&[Vector3<f64>]> {
        self.normals.as_deref()
    }

    /// The colours, if any.
    pub fn colors(&self) -> Option<&[[u8; 3]]> {
        self.colors.as_deref()
    }

    /// The axis-aligned bounds, `None` for an empty cloud.
    pub fn bounds(&self) -> Option<Aabb> {
        Aabb::of(&self.points)
    }

    /// The points at `indices` (with their normals and colours), in that
    /// order; indices past the end are skipped.
    pub fn select(&self, indices: &[usize]) -> Self {
        let keep: Vec<usize> = indices
            .iter()
            .copied()
            .filter(|&i| i < self.len())
            .collect();
        Self {
            points: keep.iter().map(|&i| self.points[i]).collect(),
            normals: self
                .normals
                .as_ref()
                .map(|n| keep.iter().map(|&i| n[i]).collect()),
            colors: self
                .colors
                .as_ref()
                .map(|c| keep.iter().map(|&i| c[i]).collect()),
        }
    }

    /// The points inside `bounds` (faces included).
    pub fn crop(&self, bounds: &Aabb) -> Self {
        let inside: Vec<usize> = (0..self.len())
            .filter(|&i| bounds.contains(&self.points[i]))
            .collect();
        self.select(&inside)
    }

    /// The cloud moved by `pose` (normals turned with it). A pose that
    /// sends a point beyond ±1e100 m drops that point.
    pub fn transform(&self, pose: &Isometry3<f64>) -> Self {
        let moved: Vec<Point3<f64>> = self.points.iter().map(|p| pose * p).collect();
        let finite: Vec<usize> = (0..moved.len()).filter(|&i| holds(&moved[i])).collect();
        let turned = self
            .normals
            .as_ref()
            .map(|n| n.iter().map(|v| pose.rotation * v).collect::<Vec<_>>());
        Self {
            points: moved,
            normals: turned,
            colors: self.colors.clone(),
        }
        .select(&finite)
    }

    /// Both clouds in one; normals and colours are kept when both have them.
    ///
    /// # Errors
    ///
    /// [`Error::TooLarge`] past [`MAX_POINTS`].
    pub fn merge(&self, other: &Self) -> Result<Self> {
        let total = self.len().saturating_add(other.len());
        if total > MAX_POINTS {
            return Err(Error::TooLarge {
                what: "merged cloud",
                requested: total as u128,
                cap: MAX_POINTS,
            });
        }
        fn join<T: Clone>(a: Option<&Vec<T>>, b: Option<&Vec<T>>) -> Option<Vec<T>> {
            Some([a?.as_slice(), b?.as_slice()].concat())
        }
        Ok(Self {
            points: [self.points.as_slice(), other.points.as_slice()].concat(),
            normals: join(self.normals.as_ref(), other.normals.as_ref()),
            colors: join(self.colors.as_ref(), other.colors.as_ref()),
        })
    }

    /// One point per occupied cube of side `voxel` metres: the centroid of
    /// the points in it (normals averaged and renormalised, colours
    /// averaged), cubes in the order of their grid key.
    ///
    /// ```
    /// use phalanx_perception::PointCloud;
    /// use phalanx_math::na::Point3;
    /// let (cloud, _) = PointCloud::from_points(vec![
    ///     Point3::new(0.001, 0.0, 0.0),
    ///     Point3::new(0.003, 0.0, 0.0),
    ///     Point3::new(0.051, 0.0, 0.0),
    /// ]);
    /// let down = cloud.voxel_down_sample(0.01)?;
    /// assert_eq!(down.len(), 2);
    /// assert!((down.points()[0].x - 0.002).abs() < 1e-12);
    /// # Ok::<(), phalanx_perception::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a voxel that is not positive and
    /// finite, [`Error::TooLarge`] when the cloud spans more than 2²¹
    /// voxels along an axis.
    pub fn voxel_down_sample(&self, voxel: f64) -> Result<Self> {
        let Some(keys) = CellKeys::new(&self.points, voxel, "voxel")? else {
            return Ok(Self::default());
        };
        let mut points = Vec::with_capacity(keys.cells());
        let mut normals = self
            .normals
            .as_ref()
            .map(|_| Vec::with_capacity(keys.cells()));
        let mut colors = self
            .colors
            .as_ref()
            .map(|_| Vec::with_capacity(keys.cells()));
        for members in keys.groups() {
            let n = members.len() as f64;
            // Offsets from the cube's first point stay within a voxel, so
            // the sum cannot overflow whatever the coordinates.
            let first = self.points[members[0]];
            let sum = members
                .iter()
                .fold(Vector3::zeros(), |s, &i| s + (self.points[i] - first));
            points.push(first + sum / n);
            if let (Some(out), Some(src)) = (normals.as_mut(), self.normals.as_ref()) {
                let s = members.iter().fold(Vector3::zeros(), |s, &i| s + src[i]);
                // Opposite normals can cancel: keep the first one then.
                out.push(s.try_normalize(1e-12).unwrap_or(src[members[0]]));
            }
            if let (Some(out), Some(src)) = (colors.as_mut(), self.colors.as_ref()) {
                let mut s = [0u64; 3];
                for &i in members {
                    for (acc, c) in s.iter_mut().zip(src[i]) {
                        *acc += u64::from(c);
                    }
                }
                out.push(s.map(|v| (v as f64 / n).round() as u8));
            }
        }
        Ok(Self {
            points,
            normals,
            colors,
        })
    }

    /// Normals by principal components of each point's `k` nearest
    /// neighbours (itself included), turned to face `viewpoint` (the
    /// sensor's position): the eigenvector of the smallest eigenvalue of
    /// the neighbourhood's covariance.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for `k < 3` or a non-finite viewpoint;
    /// [`Error::TooFewPoints`] for fewer than 3 points.
    pub fn estimate_normals(&self, k: usize, viewpoint: &Point3<f64>) -> Result<Self> {
        if k < 3 {
            return Err(Error::InvalidParameter {
                name: "k",
                value: k as f64,
                reason: "a plane needs at least 3 neighbours",
            });
        }
        phalanx_math::check::all_finite("viewpoint", viewpoint.iter())?;
        if self.len() < 3 {
            return Err(Error::TooFewPoints {
                what: "normal estimation",
                needed: 3,
                got: self.len(),
            });
        }
        let tree = Neighbours::new(&self.points)?;
        let tree = tree.kd();
        let mut normals = vec![Vector3::z(); self.len()];
        tree.for_each_nearest(k, |slot, near| {
            let p = tree.point(slot);
            let n = normal_of_scatter(&scatter_about(p, near.iter().map(|&(_, s)| tree.point(s))));
            let p = Point3::from(*p);
            normals[tree.index(slot)] = if n.dot(&(viewpoint - p)) < 0.0 { -n } else { n };
        });
        Ok(Self {
            normals: Some(normals),
            ..self.clone()
        })
    }

    /// Drops points whose mean distance to their `k` nearest neighbours is
    /// more than `std_ratio` standard deviations above the cloud's mean of
    /// it. Returns the kept cloud and the kept indices.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for `k = 0` or a ratio that is not
    /// finite and non-negative; [`Error::TooFewPoints`] for fewer than
    /// `k + 1` points.
    pub fn remove_statistical_outliers(
        &self,
        k: usize,
        std_ratio: f64,
    ) -> Result<(Self, Vec<usize>)> {
        if k == 0 {
            return Err(Error::InvalidParameter {
                name: "k",
                value: 0.0,
                reason: "needs at least one neighbour",
            });
        }
        phalanx_math::check::non_negative("std_ratio", std_ratio)?;
        if self.len() <= k {
            return Err(Error::TooFewPoints {
                what: "outlier removal",
                needed: k.saturating_add(1),
                got: self.len(),
            });
        }
        let tree = Neighbours::new(&self.points)?;
        let tree = tree.kd();
        let mut mean_distance = vec![0.0; self.len()];
        tree.for_each_nearest(k + 1, |slot, near| {
            // One of the neighbours is the point itself, at distance 0.
            mean_distance[tree.index(slot)] =
                near.iter().map(|n| n.0.sqrt()).sum::<f64>() / k as f64;
        });
        let n = mean_distance.len() as f64;
        let mean = mean_distance.iter().sum::<f64>() / n;
        let var = mean_distance
            .iter()
            .map(|d| (d - mean).powi(2))
            .sum::<f64>()
            / n;
        let limit = mean + std_ratio * var.sqrt();
        let kept: Vec<usize> = (0..self.len())
            .filter(|&i| mean_distance[i] <= limit)
            .collect();
        Ok((self.select(&kept), kept))
    }
}

/// Whether a cloud can hold `p`: every coordinate finite and within
/// ±[`phalanx_math::check::MAX_MAGNITUDE`] (NaN fails the comparison).
fn holds(p: &Point3<f64>) -> bool {
    p.iter()
        .all(|v| v.abs() <= phalanx_math::check::MAX_MAGNITUDE)
}

/// The centroid and scatter matrix `Σ (p − c)(p − c)ᵀ` of `points`
/// (sums of offsets from the first point, so they stay finite); `None`
/// for no points.
pub(crate) fn centre_and_scatter<'a>(
    points: impl Iterator<Item = &'a Point3<f64>> + Clone,
) -> Option<(Point3<f64>, Matrix3<f64>)> {
    let first = *points.clone().next()?;
    let (sum, n) = points
        .clone()
        .fold((Vector3::zeros(), 0usize), |(s, n), p| {
            (s + (p - first), n + 1)
        });
    let centre = first + sum / n as f64;
    let scatter = points.fold(Matrix3::zeros(), |c, p| {
        let d = p - centre;
        c + d * d.transpose()
    });
    Some((centre, scatter))
}

/// The scatter matrix of `points` in one pass, from sums of their offsets
/// from `origin`, a point among or near them: the offsets are as small as
/// the neighbourhood, so the difference of sums loses nothing that
/// matters. Zero for no points.
fn scatter_about<'a>(
    origin: &[f64; 3],
    points: impl Iterator<Item = &'a [f64; 3]>,
) -> Matrix3<f64> {
    let (mut n, mut s, mut ss) = (0.0, [0.0; 3], [0.0; 6]);
    for p in points {
        let d = [p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]];
        n += 1.0;
        for k in 0..3 {
            s[k] += d[k];
        }
        ss[0] += d[0] * d[0];
        ss[1] += d[0] * d[1];
        ss[2] += d[0] * d[2];
        ss[3] += d[1] * d[1];
        ss[4] += d[1] * d[2];
        ss[5] += d[2] * d[2];
    }
    if n == 0.0 {
        return Matrix3::zeros();
    }
    let c = |a: usize, b: usize, sab: f64| sab - s[a] * s[b] / n;
    let (xx, xy, xz) = (c(0, 0, ss[0]), c(0, 1, ss[1]), c(0, 2, ss[2]));
    let (yy, yz, zz) = (c(1, 1, ss[3]), c(1, 2, ss[4]), c(2, 2, ss[5]));
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// The unit eigenvector of a scatter matrix's smallest eigenvalue; `z`
/// when it cannot be found.
pub(crate) fn normal_of_scatter(cov: &Matrix3<f64>) -> Vector3<f64> {
    let cov = *cov;
    if !cov.iter().all(|v| v.is_finite()) {
        return Vector3::z();
    }
    if let Some(v) = smallest_eigenvector(&cov) {
        return v;
    }
    // Repeated smallest eigenvalues (a line, a point): the iterative
    // solver, with a bounded number of sweeps, picks one direction.
    let Some(eig) = SymmetricEigen::try_new(cov, 1e-15, 200) else {
        return Vector3::z();
    };
    let k = eig.eigenvalues.imin();
    let v = eig.eigenvectors.column(k).into_owned();
    v.try_normalize(1e-12).unwrap_or_else(Vector3::z)
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric 3 × 3
/// matrix in closed form: the eigenvalues by the trigonometric solution of
/// the characteristic cubic, the vector as the longest cross product of
/// two rows of `A − λI`. `None` when that eigenvalue is (nearly) repeated,
/// where the cross products vanish and the direction is not unique.
fn smallest_eigenvector(a: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let scale = a.amax();
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let m = a / scale;
    let q = m.trace() / 3.0;
    let off = m[(0, 1)].powi(2) + m[(0, 2)].powi(2) + m[(1, 2)].powi(2);
    let p2 =
        (m[(0, 0)] - q).powi(2) + (m[(1, 1)] - q).powi(2) + (m[(2, 2)] - q).powi(2) + 2.0 * off;
    let p = (p2 / 6.0).sqrt();
    if p < 1e-12 {
        return None;
    }
    let b = (m - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    // The smallest of the three roots q + 2p·cos(φ + 2πk/3).
    let lambda = q + 2.0 * p * (phi + 2.0 * core::f64::consts::PI / 3.0).cos();
    let s = m - Matrix3::identity() * lambda;
    let (r0, r1, r2) = (
        s.row(0).transpose(),
        s.row(1).transpose(),
        s.row(2).transpose(),
    );
    let candidates = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    let best = candidates
        .iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    // Too short relative to the rows: the eigenvalue is repeated.
    let rows = r0
        .norm_squared()
        .max(r1.norm_squared())
        .max(r2.norm_squared());
    if best.norm_squared().is_nan() || best.norm_squared() <= 1e-16 * rows * rows {
        return None;
    }
    best.try_normalize(1e-300)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn grid_plane(n: usize, spacing: f64) -> PointCloud {
        let mut points = Vec::new();
        for i in 0..n {
            for j in 0..n {
                points.push(Point3::new(i as f64 * spacing, j as f64 * spacing, 0.5));
            }
        }
        PointCloud::from_points(points).0
    }

    proptest! {
        #[test]
        fn the_closed_form_eigenvector_agrees_with_the_iterative_one(m in proptest::array::uniform6(-1.0..1.0f64)) {
            let a = Matrix3::new(m[0], m[1], m[2], m[1], m[3], m[4], m[2], m[4], m[5]);
            let a = a * a.transpose(); // symmetric positive semi-definite
            let eig = SymmetricEigen::new(a);
            let mut values: Vec<f64> = eig.eigenvalues.iter().copied().collect();
            values.sort_by(f64::total_cmp);
            if let Some(v) = smallest_eigenvector(&a) {
                // A v = λ_min v, to round-off relative to the matrix.
                let residual = (a * v - v * values[0]).norm();
                prop_assert!(residual <= 1e-6 * a.amax().max(1e-300), "{residual}");
                prop_assert!((v.norm() - 1.0).abs() < 1e-12);
            } else {
                // Only where the smallest eigenvalue is (nearly) repeated.
                prop_assert!((values[1] - values[0]) <= 1e-3 * a.amax());
            }
        }
    }

    #[test]
    fn normals_of_a_plane_face_the_sensor() {
        let cloud = grid_plane(20, 0.01);
        let with = cloud
            .estimate_normals(8, &Point3::new(0.1, 0.1, 2.0))
            .unwrap();
        for n in with.normals().unwrap() {
            assert_relative_eq!(*n, Vector3::z(), epsilon = 1e-9);
        }
        let below = cloud
            .estimate_normals(8, &Point3::new(0.1, 0.1, -2.0))
            .unwrap();
        assert!(below.normals().unwrap().iter().all(|n| n.z < -0.999));
        assert!(cloud.estimate_normals(2, &Point3::origin()).is_err());
        assert!(
            cloud
                .estimate_normals(5, &Point3::new(f64::NAN, 0.0, 0.0))
                .is_err()
        );
    }

    #[test]
    fn voxel_down_sampling_keeps_one_centroid_per_cube() {
        let cloud = grid_plane(10, 0.01); // 100 points over 9 cm
        let down = cloud.voxel_down_sample(0.02).unwrap();
        assert_eq!(down.len(), 25);
        let total: f64 = down.points().iter().map(|p| p.x).sum();
        assert_relative_eq!(total / 25.0, 0.045, epsilon = 1e-12);
        assert!(cloud.voxel_down_sample(0.0).is_err());
        assert!(cloud.voxel_down_sample(f64::NAN).is_err());
        assert!(matches!(
            cloud.voxel_down_sample(1e-12),
            Err(Error::TooLarge { .. })
        ));
        assert!(
            PointCloud::default()
                .voxel_down_sample(0.01)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn outliers_far_from_the_plane_are_removed() {
        let mut points = grid_plane(20, 0.01).points().to_vec();
        points.push(Point3::new(0.1, 0.1, 3.0));
        points.push(Point3::new(-2.0, 0.1, 0.5));
        let (cloud, _) = PointCloud::from_points(points);
        let (kept, idx) = cloud.remove_statistical_outliers(6, 2.0).unwrap();
        assert_eq!(kept.len(), 400);
        assert!(idx.iter().all(|&i| i < 400));
        assert!(cloud.remove_statistical_outliers(0, 1.0).is_err());
        assert!(matches!(
            cloud.remove_statistical_outliers(usize::MAX, 1.0),
            Err(Error::TooFewPoints {
                needed: usize::MAX,
                got: 402,
                ..
            })
        ));
        assert!(
            PointCloud::default()
                .remove_statistical_outliers(3, 1.0)
                .is_err()
        );
    }

    #[test]
    fn select_crop_transform_merge() {
        let (cloud, _) =
            PointCloud::from_points(vec![Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0)]);
        let cloud = cloud.with_colors(vec![[255, 0, 0], [0, 255, 0]]).unwrap();
        assert_eq!(cloud.select(&[1, 7]).colors().unwrap(), &[[0, 255, 0]]);
        let b = Aabb::new(Point3::new(-0.5, -1.0, -1.0), Point3::new(0.5, 1.0, 1.0)).unwrap();
        assert_eq!(cloud.crop(&b).len(), 1);
        let moved = cloud.transform(&Isometry3::translation(0.0, 2.0, 0.0));
        assert_relative_eq!(moved.points()[1], Point3::new(1.0, 2.0, 0.0));
        assert_eq!(cloud.merge(&moved).unwrap().len(), 4);
        let far = cloud.transform(&Isometry3::translation(f64::MAX, 0.0, 0.0));
        assert!(far.points().iter().all(|p| p.x.is_finite()));
        assert!(
            cloud
                .clone()
                .with_normals(vec![Vector3::zeros(); 2])
                .is_err()
        );
        assert!(cloud.with_colors(vec![[0; 3]]).is_err());
    }

    proptest! {
        #[test]
        fn hostile_points_are_dropped_and_counted(coords in phalanx_testkit::hostile_vec(60)) {
            let points: Vec<Point3<f64>> = coords.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])).collect();
            // Dropped: NaN, ±inf, and beyond ±1e100 m (1e154, 1e308, MAX).
            let bad = points.iter().filter(|p| !p.iter().all(|v| v.is_finite() && v.abs() <= 1e100)).count();
            let (cloud, dropped) = PointCloud::from_points(points);
            prop_assert_eq!(dropped, bad);
            prop_assert!(cloud.points().iter().all(|p| p.iter().all(|v| v.is_finite())));
            if let Some(b) = cloud.bounds() {
                prop_assert!(b.extent().norm_squared().is_finite());
            }
            // Every operation on it is an error or a finite cloud.
            if let Ok(down) = cloud.voxel_down_sample(0.05) {
                prop_assert!(down.points().iter().all(|p| p.iter().all(|v| v.is_finite())));
                prop_assert!(down.len() <= cloud.len());
            }
            if let Ok(with) = cloud.estimate_normals(4, &Point3::origin()) {
                prop_assert!(with.normals().unwrap().iter().all(|n| (n.norm() - 1.0).abs() < 1e-9));
            }
        }
    }
}
