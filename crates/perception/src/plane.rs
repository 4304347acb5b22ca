//! RANSAC plane fitting, for removing the table under the objects
//! (section IV-B of the soft-hand paper).

use crate::error::{Error, Result};
use phalanx_math::SplitMix64;
use phalanx_math::na::{Point3, Unit, Vector3};

/// A plane `n · p + d = 0` with a unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Unit<Vector3<f64>>,
    /// Offset: `−n · p` for any point `p` on the plane.
    pub d: f64,
}

impl Plane {
    /// Signed distance of `p`, metres (positive on the normal's side).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&p.coords) + self.d
    }

    /// The plane as seen from the frame that `pose` maps into this one's:
    /// `moved.distance(p) == self.distance(pose * p)`.
    pub fn pulled_back(&self, pose: &phalanx_math::na::Isometry3<f64>) -> Self {
        Self {
            normal: pose.rotation.inverse() * self.normal,
            d: self.normal.dot(&pose.translation.vector) + self.d,
        }
    }

    /// The plane through three points, `None` when they are (nearly) on a
    /// line.
    fn through(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>) -> Option<Self> {
        let n = Unit::try_new((b - a).cross(&(c - a)), 1e-18)?;
        Some(Self {
            normal: n,
            d: -n.dot(&a.coords),
        })
    }
}

/// What [`Ransac::fit_plane`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFit {
    /// The plane, refined by least squares on its inliers.
    pub plane: Plane,
    /// Indices of the points within the threshold of it.
    pub inliers: Vec<usize>,
    /// Hypotheses tried.
    pub iterations: usize,
}

/// RANSAC settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ransac {
    /// Inlier distance, metres.
    pub threshold: f64,
    /// Most hypotheses to try.
    pub max_iterations: usize,
    /// Stop once a hypothesis is this likely to be all-inlier (0..1).
    pub confidence: f64,
    /// Seed of the sampler: the same seed, the same result.
    pub seed: u64,
}

impl Default for Ransac {
    /// 1 cm, 1000 hypotheses, 0.999 confidence, seed 0.
    fn default() -> Self {
        Self {
            threshold: 0.01,
            max_iterations: 1000,
            confidence: 0.999,
            seed: 0,
        }
    }
}

impl Ransac {
    /// The plane with the most points within `threshold`.
    ///
    /// ```
    /// use phalanx_perception::Ransac;
    /// use phalanx_math::na::Point3;
    /// let mut points: Vec<Point3<f64>> = (0..400)
    ///     .map(|i| Point3::new(0.01 * (i % 20) as f64, 0.01 * (i / 20) as f64, 0.7))
    ///     .collect();
    /// points.push(Point3::new(0.1, 0.1, 0.9)); // an object on the table
    /// let fit = Ransac::default().fit_plane(&points)?;
    /// assert_eq!(fit.inliers.len(), 400);
    /// assert!((fit.plane.distance(&Point3::new(0.0, 0.0, 0.7))).abs() < 1e-9);
    /// # Ok::<(), phalanx_perception::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for bad settings; [`Error::TooFewPoints`]
    /// for fewer than three points; [`Error::Degenerate`] when no three
    /// sampled points span a plane (all on a line).
    pub fn fit_plane(&self, points: &[Point3<f64>]) -> Result<PlaneFit> {
        phalanx_math::check::positive("threshold", self.threshold)?;
        phalanx_math::check::in_range(
            "confidence",
            self.confidence,
            (0.0, 1.0),
            "must lie in 0..1",
        )?;
        crate::check_iterations("max_iterations", self.max_iterations)?;
        if points.len() < 3 {
            return Err(Error::TooFewPoints {
                what: "plane fit",
                needed: 3,
                got: points.len(),
            });
        }
        phalanx_math::check::all_finite("points", points.iter().flat_map(|p| p.iter()))?;
        let mut rng = SplitMix64::new(self.seed);
        let n = points.len();
        let (mut best, mut best_count, mut needed, mut tried) =
            (None, 0usize, self.max_iterations, 0);
        while tried < needed.min(self.max_iterations) {
            tried += 1;
            let (a, b, c) = (rng.below(n), rng.below(n), rng.below(n));
            let Some(plane) = Plane::through(&points[a], &points[b], &points[c]) else {
                continue;
            };
            let count = points
                .iter()
                .filter(|p| plane.distance(p).abs() <= self.threshold)
                .count();
            if count > best_count {
                best_count = count;
                best = Some(plane);
                // Hypotheses for `confidence` at this inlier ratio.
                let w = count as f64 / n as f64;
                let miss = 1.0 - w * w * w;
                if miss <= 0.0 {
                    needed = tried;
                } else {
                    let k = ((1.0 - self.confidence).ln() / miss.ln()).ceil();
                    if k.is_finite() && k >= 0.0 {
                        needed = (k as usize).max(tried);
                    }
                }
            }
        }
        let plane = best.ok_or(Error::Degenerate {
            what: "plane fit",
            reason: "no three sampled points span a plane",
        })?;
        let inliers: Vec<usize> = (0..n)
            .filter(|&i| plane.distance(&points[i]).abs() <= self.threshold)
            .collect();
        let refined = refine(points, &inliers).unwrap_or(plane);
        let inliers: Vec<usize> = (0..n)
            .filter(|&i| refined.distance(&points[i]).abs() <= self.threshold)
            .collect();
        Ok(PlaneFit {
            plane: refined,
            inliers,
            iterations: tried,
        })
    }
}

/// The least-squares plane of the points at `indices` (smallest principal
/// axis through their centroid), facing the way of... any normal.
fn refine(points: &[Point3<f64>], indices: &[usize]) -> Option<Plane> {
    if indices.len() < 3 {
        return None;
    }
    let (centre, scatter) = crate::cloud::centre_and_scatter(indices.iter().map(|&i| &points[i]))?;
    let normal = crate::cloud::normal_of_scatter(&scatter);
    let normal = Unit::new_normalize(normal);
    Some(Plane {
        normal,
        d: -normal.dot(&centre.coords),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn degenerate_input() {
        let line: Vec<Point3<f64>> = (0..10)
            .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
            .collect();
        assert!(matches!(
            Ransac::default().fit_plane(&line),
            Err(Error::Degenerate { .. })
        ));
        assert!(matches!(
            Ransac::default().fit_plane(&line[..2]),
            Err(Error::TooFewPoints { .. })
        ));
        let endless = Ransac {
            max_iterations: usize::MAX,
            ..Ransac::default()
        };
        assert!(endless.fit_plane(&line).is_err());
        let bad = Ransac {
            threshold: 0.0,
            ..Ransac::default()
        };
        assert!(bad.fit_plane(&line).is_err());
    }

    proptest! {
        #[test]
        fn finds_a_tilted_table_under_clutter(
            tilt in -0.5..0.5f64,
            clutter in proptest::collection::vec(proptest::array::uniform3(0.0..0.3f64), 0..150),
            seed in 0u64..1000,
        ) {
            let n = Unit::new_normalize(Vector3::new(tilt, 0.1, 1.0));
            let u = n.cross(&Vector3::x()).normalize();
            let v = n.cross(&u);
            let mut points: Vec<Point3<f64>> = (0..400)
                .map(|i| Point3::from(0.02 * f64::from(i % 20) * u + 0.02 * f64::from(i / 20) * v))
                .collect();
            // Clutter above the table, at least 2 cm off it.
            points.extend(clutter.iter().map(|c| Point3::from(c[0] * u + c[1] * v + (0.02 + c[2]) * n.into_inner())));
            let fit = Ransac { seed, ..Ransac::default() }.fit_plane(&points).unwrap();
            prop_assert!(fit.plane.normal.dot(&n).abs() > 1.0 - 1e-9);
            prop_assert!(fit.inliers.iter().all(|&i| i < 400));
            prop_assert_eq!(fit.inliers.len(), 400);
        }

        #[test]
        fn a_pulled_back_plane_measures_what_the_moved_point_measures(
            n in proptest::array::uniform3(-1.0..1.0f64),
            d in -2.0..2.0f64,
            t in proptest::array::uniform3(-1.0..1.0f64),
            r in proptest::array::uniform3(-3.0..3.0f64),
            p in proptest::array::uniform3(-1.0..1.0f64),
        ) {
            let Some(normal) = Unit::try_new(Vector3::from(n), 1e-3) else {
                return Ok(());
            };
            let plane = Plane { normal, d };
            let pose = phalanx_math::na::Isometry3::new(Vector3::from(t), Vector3::from(r));
            let p = Point3::from(p);
            let back = plane.pulled_back(&pose);
            prop_assert!((back.distance(&p) - plane.distance(&(pose * p))).abs() < 1e-12);
            prop_assert!((back.normal.norm() - 1.0).abs() < 1e-12);
        }
    }
}
