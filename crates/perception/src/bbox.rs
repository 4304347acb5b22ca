//! Bounding boxes: axis-aligned, PCA-oriented, and the smallest box with
//! one axis along a given direction (exact, by rotating calipers).
//!
//! [`Obb::upright`] is the box of least volume among those with one axis
//! along `up`: the points' projection on the plane normal to `up` has a
//! minimum-area enclosing rectangle with a side on an edge of its convex
//! hull (Freeman and Shapira, 1975), so trying every hull edge finds it
//! exactly; the height is the points' range along `up`. For an object on
//! a table with `up` the table's normal, this is the box a grasp planner
//! wants. [`Obb::min_volume`] takes the smallest of the PCA box and the
//! upright boxes about each principal axis: never larger than the PCA box,
//! and exact among boxes with an axis along a principal axis; it is not
//! the global minimum-volume box (O'Rourke's algorithm), which can be
//! smaller for shapes whose best box has no principal axis.

use crate::error::{Error, Result};
use phalanx_math::na::{Point3, Rotation3, SymmetricEigen, Unit, Vector2, Vector3};

/// An axis-aligned box. Built by [`Aabb::new`] or [`Aabb::of`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    min: Point3<f64>,
    max: Point3<f64>,
}

impl Aabb {
    /// The box from `min` to `max`.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a non-finite corner,
    /// [`Error::InvalidParameter`] when `min` exceeds `max` on an axis.
    pub fn new(min: Point3<f64>, max: Point3<f64>) -> Result<Self> {
        phalanx_math::check::all_finite("min", min.iter())?;
        phalanx_math::check::all_finite("max", max.iter())?;
        for k in 0..3 {
            phalanx_math::check::ordered("bounds", (min[k], max[k]))?;
        }
        Ok(Self { min, max })
    }

    /// The bounds of finite `points`; `None` for none.
    pub fn of(points: &[Point3<f64>]) -> Option<Self> {
        let first = points.first()?;
        let (min, max) = points
            .iter()
            .fold((*first, *first), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
        Some(Self { min, max })
    }

    /// The lower corner.
    pub fn min(&self) -> Point3<f64> {
        self.min
    }

    /// The upper corner.
    pub fn max(&self) -> Point3<f64> {
        self.max
    }

    /// Edge lengths.
    pub fn extent(&self) -> Vector3<f64> {
        self.max - self.min
    }

    /// Whether `p` lies inside or on the box.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|k| self.min[k] <= p[k] && p[k] <= self.max[k])
    }
}

/// An oriented box: centre, axes (the columns of `rotation`) and the
/// half-lengths along them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    /// Centre, metres.
    pub centre: Point3<f64>,
    /// The box axes as the columns of a rotation.
    pub rotation: Rotation3<f64>,
    /// Half edge lengths along each axis, metres.
    pub half_extents: Vector3<f64>,
}

impl Obb {
    /// Edge lengths along the box axes.
    pub fn extents(&self) -> Vector3<f64> {
        2.0 * self.half_extents
    }

    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        let e = self.extents();
        e.x * e.y * e.z
    }

    /// Whether `p` lies inside the box, allowing `tolerance` metres.
    pub fn contains(&self, p: &Point3<f64>, tolerance: f64) -> bool {
        let local = self.rotation.inverse() * (p - self.centre);
        (0..3).all(|k| local[k].abs() <= self.half_extents[k] + tolerance)
    }

    /// The box with the axes of `rotation` that holds `points` tightly.
    fn fit(points: &[Point3<f64>], rotation: Rotation3<f64>) -> Self {
        let inverse = rotation.inverse();
        let local: Vec<Point3<f64>> = points.iter().map(|p| inverse * p).collect();
        // `points` is non-empty here.
        let b = Aabb::of(&local).unwrap_or(Aabb {
            min: Point3::origin(),
            max: Point3::origin(),
        });
        let centre = rotation * Point3::from((b.min.coords + b.max.coords) / 2.0);
        Self {
            centre,
            rotation,
            half_extents: b.extent() / 2.0,
        }
    }

    /// This box's axes refitted to `points` with a share `trim` of them
    /// left out at each end of each axis: the sides at the `trim` and
    /// `1 − trim` quantiles of the points' coordinates. Zero gives the
    /// tight box; a percent or so drops the tails of sensor noise and
    /// stray points while a solid's true extreme is barely touched (on a
    /// cylinder seen all round, 1 % at each end moves a side by 0.05 % of
    /// the radius).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for `trim` outside `[0, 0.25]` or NaN;
    /// as [`Obb::pca`] for the points.
    pub fn trimmed(&self, points: &[Point3<f64>], trim: f64) -> Result<Self> {
        if !(0.0..=0.25).contains(&trim) {
            return Err(Error::InvalidParameter {
                name: "trim",
                value: trim,
                reason: "must be a share in [0, 0.25] at each end",
            });
        }
        check_points("trimmed box", points)?;
        if trim == 0.0 {
            return Ok(Self::fit(points, self.rotation));
        }
        let inverse = self.rotation.inverse();
        let local: Vec<Point3<f64>> = points.iter().map(|p| inverse * p).collect();
        let last = local.len() - 1;
        // Quantile ranks, rounded outwards so that trimming never cuts
        // more than asked for.
        let (lo, hi) = (
            (trim * last as f64).floor() as usize,
            ((1.0 - trim) * last as f64).ceil() as usize,
        );
        let mut along: Vec<f64> = Vec::with_capacity(local.len());
        let mut min = Point3::origin();
        let mut max = Point3::origin();
        for k in 0..3 {
            along.clear();
            along.extend(local.iter().map(|p| p[k]));
            min[k] = *along.select_nth_unstable_by(lo, f64::total_cmp).1;
            max[k] = *along.select_nth_unstable_by(hi.min(last), f64::total_cmp).1;
        }
        Ok(Self {
            centre: self.rotation * Point3::from((min.coords + max.coords) / 2.0),
            rotation: self.rotation,
            half_extents: (max - min) / 2.0,
        })
    }

    /// The box along the principal axes of `points` (largest spread first).
    ///
    /// # Errors
    ///
    /// [`Error::TooFewPoints`] for no points; [`Error::NonFinite`] for a
    /// non-finite point; [`Error::InvalidParameter`] for a coordinate
    /// beyond 10¹⁵⁰ m.
    pub fn pca(points: &[Point3<f64>]) -> Result<Self> {
        check_points("PCA box", points)?;
        Ok(Self::fit(points, principal_axes(points)))
    }

    /// The smallest box with one axis along `up` (exact, see the module
    /// documentation). Its first two axes lie in the plane normal to `up`,
    /// the longer first; the third is `up`.
    ///
    /// # Errors
    ///
    /// As [`Obb::pca`], and [`Error::InvalidParameter`] for an `up` that
    /// is not finite or has no direction.
    pub fn upright(points: &[Point3<f64>], up: &Vector3<f64>) -> Result<Self> {
        check_points("upright box", points)?;
        phalanx_math::check::all_finite("up", up.iter())?;
        let Some(up) = Unit::try_new(*up, 1e-12) else {
            return Err(Error::InvalidParameter {
                name: "up",
                value: up.norm(),
                reason: "needs a direction",
            });
        };
        // A basis (u, v, up) of the plane and its normal.
        let helper = if up.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = up.cross(&helper).normalize();
        let v = up.cross(&u);
        let flat: Vec<Vector2<f64>> = points
            .iter()
            .map(|p| Vector2::new(p.coords.dot(&u), p.coords.dot(&v)))
            .collect();
        let hull = convex_hull(flat);
        let angle = min_area_angle(&hull);
        let (s, c) = angle.sin_cos();
        let a = c * u + s * v;
        let b = up.cross(&a);
        let rotation = Rotation3::from_basis_unchecked(&[a, b, up.into_inner()]);
        let mut best = Self::fit(points, rotation);
        // Longer in-plane edge first, keeping a right-handed frame.
        if best.half_extents.y > best.half_extents.x {
            let rotation = Rotation3::from_basis_unchecked(&[b, -a, up.into_inner()]);
            best = Self::fit(points, rotation);
        }
        Ok(best)
    }

    /// The box of an object standing on `plane` (a table): the smallest
    /// box with an axis along the plane's normal ([`Obb::upright`]), its
    /// bottom face moved down onto the plane. A table removal that keeps
    /// only points some way above the plane cuts the object's foot off;
    /// this puts it back, so the box's height is the object's.
    ///
    /// # Errors
    ///
    /// As [`Obb::upright`].
    pub fn standing_on(points: &[Point3<f64>], plane: &crate::plane::Plane) -> Result<Self> {
        Self::standing_on_trimmed(points, plane, 0.0)
    }

    /// [`Obb::standing_on`] with the sides set by [`Obb::trimmed`]: on a
    /// depth camera's cloud, whose noise widens every side by its tails.
    ///
    /// # Errors
    ///
    /// As [`Obb::upright`] and [`Obb::trimmed`].
    pub fn standing_on_trimmed(
        points: &[Point3<f64>],
        plane: &crate::plane::Plane,
        trim: f64,
    ) -> Result<Self> {
        // The normal facing the points.
        let side = points.iter().map(|p| plane.distance(p)).sum::<f64>();
        let n = if side >= 0.0 {
            plane.normal.into_inner()
        } else {
            -plane.normal.into_inner()
        };
        let b = Self::upright(points, &n)?.trimmed(points, trim)?;
        let height =
            |p: &Point3<f64>| n.dot(&p.coords) + if side >= 0.0 { plane.d } else { -plane.d };
        let top = height(&b.centre) + b.half_extents.z;
        let bottom = height(&b.centre) - b.half_extents.z;
        if bottom <= 0.0 || !top.is_finite() {
            return Ok(b);
        }
        let half = top / 2.0;
        Ok(Self {
            centre: b.centre - n * (bottom / 2.0),
            rotation: b.rotation,
            half_extents: Vector3::new(b.half_extents.x, b.half_extents.y, half),
        })
    }

    /// The smallest of the PCA box and the upright boxes about each
    /// principal axis (see the module documentation for what that
    /// guarantees).
    ///
    /// # Errors
    ///
    /// As [`Obb::pca`].
    pub fn min_volume(points: &[Point3<f64>]) -> Result<Self> {
        let mut best = Self::pca(points)?;
        let axes = best.rotation;
        for k in 0..3 {
            let candidate = Self::upright(points, &axes.matrix().column(k).into_owned())?;
            if candidate.volume() < best.volume() {
                best = candidate;
            }
        }
        Ok(best)
    }
}

fn check_points(what: &'static str, points: &[Point3<f64>]) -> Result<()> {
    if points.is_empty() {
        return Err(Error::TooFewPoints {
            what,
            needed: 1,
            got: 0,
        });
    }
    // Far beyond any scene, and small enough that no extent or projection
    // overflows.
    phalanx_math::check::all_magnitudes("points", points.iter().flat_map(|p| p.iter()))?;
    Ok(())
}

/// Principal axes of `points`, largest variance first, as a right-handed
/// rotation; the identity when the spread cannot be decomposed.
fn principal_axes(points: &[Point3<f64>]) -> Rotation3<f64> {
    let Some((_, cov)) = crate::cloud::centre_and_scatter(points.iter()) else {
        return Rotation3::identity();
    };
    if !cov.iter().all(|v| v.is_finite()) {
        return Rotation3::identity();
    }
    let Some(eig) = SymmetricEigen::try_new(cov, 1e-15, 200) else {
        return Rotation3::identity();
    };
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let a = eig.eigenvectors.column(order[0]).into_owned();
    let b = eig.eigenvectors.column(order[1]).into_owned();
    let c = a.cross(&b);
    match (
        a.try_normalize(1e-9),
        b.try_normalize(1e-9),
        c.try_normalize(1e-9),
    ) {
        (Some(a), Some(b), Some(c)) => Rotation3::from_basis_unchecked(&[a, b, c]),
        _ => Rotation3::identity(),
    }
}

/// The convex hull of `points`, counter-clockwise (Andrew's monotone
/// chain); fewer than three distinct points come back as they are.
fn convex_hull(mut points: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    hull
}

/// The direction (angle of the rectangle's first side) of the
/// minimum-area rectangle around a convex polygon: one of its edges'.
fn min_area_angle(hull: &[Vector2<f64>]) -> f64 {
    if hull.len() < 2 {
        return 0.0;
    }
    let mut best = (f64::INFINITY, 0.0);
    for k in 0..hull.len() {
        let edge = hull[(k + 1) % hull.len()] - hull[k];
        let Some(d) = edge.try_normalize(1e-15) else {
            continue;
        };
        let n = Vector2::new(-d.y, d.x);
        let (mut lo_d, mut hi_d, mut lo_n, mut hi_n) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in hull {
            let (a, b) = (p.dot(&d), p.dot(&n));
            lo_d = lo_d.min(a);
            hi_d = hi_d.max(a);
            lo_n = lo_n.min(b);
            hi_n = hi_n.max(b);
        }
        let area = (hi_d - lo_d) * (hi_n - lo_n);
        if area < best.0 {
            best = (area, d.y.atan2(d.x));
        }
    }
    best.1
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use phalanx_math::na::UnitQuaternion;
    use proptest::prelude::*;

    /// The corners and a grid of surface points of a box of `size`.
    fn box_points(size: [f64; 3], pose: &phalanx_math::na::Isometry3<f64>) -> Vec<Point3<f64>> {
        let mut out = Vec::new();
        for i in 0..=4 {
            for j in 0..=4 {
                for k in 0..=4 {
                    let on_face = [i, j, k].iter().any(|&v| v == 0 || v == 4);
                    if on_face {
                        let p = Point3::new(
                            size[0] * (f64::from(i) / 4.0 - 0.5),
                            size[1] * (f64::from(j) / 4.0 - 0.5),
                            size[2] * (f64::from(k) / 4.0 - 0.5),
                        );
                        out.push(pose * p);
                    }
                }
            }
        }
        out
    }

    fn sorted(v: Vector3<f64>) -> [f64; 3] {
        let mut a = [v.x, v.y, v.z];
        a.sort_by(f64::total_cmp);
        a
    }

    #[test]
    fn upright_box_of_a_turned_box_on_a_table_is_exact() {
        let pose = phalanx_math::na::Isometry3::from_parts(
            phalanx_math::na::Translation3::new(0.3, -0.1, 0.05),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.6),
        );
        let points = box_points([0.06, 0.09, 0.06], &pose);
        let b = Obb::upright(&points, &Vector3::z()).unwrap();
        assert_relative_eq!(b.extents(), Vector3::new(0.09, 0.06, 0.06), epsilon = 1e-12);
        assert_relative_eq!(b.centre, Point3::new(0.3, -0.1, 0.05), epsilon = 1e-12);
        assert!(points.iter().all(|p| b.contains(p, 1e-12)));
        let m = Obb::min_volume(&points).unwrap();
        assert_relative_eq!(m.volume(), 0.06 * 0.09 * 0.06, epsilon = 1e-12);
    }

    #[test]
    fn a_box_cut_at_its_foot_stands_on_the_table() {
        // The top 3 cm of a 4 cm box: the standing box is 4 cm tall again.
        let pose = phalanx_math::na::Isometry3::translation(0.2, 0.1, 0.02);
        let points: Vec<Point3<f64>> = box_points([0.06, 0.05, 0.04], &pose)
            .into_iter()
            .filter(|p| p.z > 0.01)
            .collect();
        let table = crate::plane::Plane {
            normal: Unit::new_normalize(Vector3::z()),
            d: 0.0,
        };
        let b = Obb::standing_on(&points, &table).unwrap();
        assert_relative_eq!(b.extents(), Vector3::new(0.06, 0.05, 0.04), epsilon = 1e-12);
        assert_relative_eq!(b.centre.z, 0.02, epsilon = 1e-12);
    }

    #[test]
    fn a_trimmed_box_drops_noise_tails_and_stray_points() {
        // A 6 × 5 × 4 cm box of 98 surface points and one far out.
        let mut points = box_points([0.06, 0.05, 0.04], &phalanx_math::na::Isometry3::identity());
        points.push(Point3::new(0.5, 0.0, 0.0));
        let tight = Obb::upright(&points, &Vector3::z()).unwrap();
        assert!(tight.extents().max() > 0.5);
        // 1 % of 99 points rounds outwards to none trimmed; 2 % is one.
        assert_eq!(tight.trimmed(&points, 0.01).unwrap(), tight);
        let trimmed = tight.trimmed(&points, 0.02).unwrap();
        for (got, want) in sorted(trimmed.extents()).iter().zip([0.04, 0.05, 0.06]) {
            assert_relative_eq!(*got, want, epsilon = 1e-3);
        }
        assert_eq!(tight.trimmed(&points, 0.0).unwrap(), tight);
        for bad in [-0.01, 0.3, f64::NAN, f64::INFINITY] {
            assert!(tight.trimmed(&points, bad).is_err(), "{bad}");
        }
        assert!(tight.trimmed(&[], 0.01).is_err());
    }

    #[test]
    fn trimming_a_noisy_cylinder_brings_its_width_back() {
        // 75.6 mm across (the red chip of the soft-hand paper), 1.5 mm of noise on each
        // point along the radius: the tight box grows by the tails (9 mm
        // here), the box trimmed by 1 % at each end by about 2σ.
        let mut seed = 3u64;
        let mut normal = || {
            let mut u = || {
                seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            (-2.0 * u().ln()).sqrt() * (core::f64::consts::TAU * u()).cos()
        };
        let points: Vec<Point3<f64>> = (0..20_000)
            .map(|i| {
                let a = f64::from(i) * 2.399_963;
                let r = 0.0378 + 0.0015 * normal();
                Point3::new(r * a.cos(), r * a.sin(), 0.16 * f64::from(i % 97) / 96.0)
            })
            .collect();
        let tight = Obb::upright(&points, &Vector3::z()).unwrap();
        let trimmed = tight.trimmed(&points, 0.01).unwrap();
        for k in 0..2 {
            let (wide, trim) = (tight.extents()[k] - 0.0756, trimmed.extents()[k] - 0.0756);
            assert!(wide > 0.002, "{wide}");
            // About one σ per side is left: the quantile of a noisy edge.
            assert!(
                trim.abs() < 0.0035 && trim.abs() < wide / 2.0,
                "{trim} vs {wide}"
            );
        }
    }

    #[test]
    fn degenerate_and_bad_input() {
        assert!(Obb::pca(&[]).is_err());
        assert!(Obb::upright(&[Point3::origin()], &Vector3::zeros()).is_err());
        assert!(Obb::pca(&[Point3::new(f64::NAN, 0.0, 0.0)]).is_err());
        // One repeated point: a box of no size, not an error.
        let b = Obb::min_volume(&[Point3::new(1.0, 2.0, 3.0); 10]).unwrap();
        assert_eq!(b.volume(), 0.0);
        assert_relative_eq!(b.centre, Point3::new(1.0, 2.0, 3.0));
        // Collinear points: a box with two zero edges.
        let line: Vec<Point3<f64>> = (0..10)
            .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
            .collect();
        let b = Obb::min_volume(&line).unwrap();
        assert_relative_eq!(sorted(b.extents())[2], 9.0, epsilon = 1e-9);
        assert!(b.volume().abs() < 1e-12);
        assert!(Aabb::new(Point3::new(1.0, 0.0, 0.0), Point3::origin()).is_err());
    }

    proptest! {
        #[test]
        fn boxes_hold_every_point_and_min_volume_is_no_larger_than_pca(
            coords in proptest::collection::vec(-1.0..1.0f64, 12..200),
            yaw in -3.0..3.0f64,
        ) {
            let points: Vec<Point3<f64>> = coords.chunks_exact(3).map(|c| Point3::new(c[0], c[1], 0.3 * c[2])).collect();
            let pca = Obb::pca(&points).unwrap();
            let min = Obb::min_volume(&points).unwrap();
            let up = Obb::upright(&points, &Vector3::new(yaw.sin(), 0.2, 1.0)).unwrap();
            for b in [&pca, &min, &up] {
                prop_assert!(points.iter().all(|p| b.contains(p, 1e-9)));
                prop_assert!((b.rotation.matrix().determinant() - 1.0).abs() < 1e-9);
            }
            prop_assert!(min.volume() <= pca.volume() + 1e-12);
            // The upright box about z is no larger than the axis-aligned one.
            let z = Obb::upright(&points, &Vector3::z()).unwrap();
            let aabb = Aabb::of(&points).unwrap().extent();
            prop_assert!(z.volume() <= aabb.x * aabb.y * aabb.z + 1e-12);
            // Trimming never grows a side.
            let t = up.trimmed(&points, 0.05).unwrap();
            for k in 0..3 {
                prop_assert!(t.half_extents[k] <= up.half_extents[k] + 1e-12);
            }
        }
    }
}
