//! Iterative closest point: Eq. (23) of 003_ec059cf30876ebd3.txt
//! (point to point, `min Σ |R x_new + T − x_acc|²`, solved each iteration
//! in closed form by SVD) and its point-to-plane form (the distance along
//! the target's normal, linearised in the rotation), with correspondences
//! gated by distance and a report of how it ended.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::rigid::rigid_fit;
use crate::tree::Neighbours;
use phalanx_math::na::{
    Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6,
};

/// What each iteration minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IcpMetric {
    /// Eq. (23) of 003: squared distances between matched points.
    PointToPoint,
    /// Squared distances along the target's normals (the target needs
    /// normals); converges in fewer iterations on smooth surfaces.
    PointToPlane,
}

/// ICP settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Icp {
    /// The error minimised.
    pub metric: IcpMetric,
    /// Pairs farther apart than this (m) are not matched.
    pub max_distance: f64,
    /// Most iterations.
    pub max_iterations: usize,
    /// Converged when an iteration moves the cloud by less than this (m,
    /// and rad for the rotation).
    pub tolerance: f64,
    /// Converged, too, when the inlier RMSE changes by less than this (m)
    /// from one iteration to the next: on noisy clouds a few matches can
    /// flip back and forth for ever, each flip a step above `tolerance`,
    /// with nothing left to gain. Zero turns the test off.
    pub rmse_change: f64,
}

impl Default for Icp {
    /// Point to point, 2 cm gate, 50 iterations, 1e-7 tolerance, settled
    /// when the RMSE moves by less than 1 µm.
    fn default() -> Self {
        Self {
            metric: IcpMetric::PointToPoint,
            max_distance: 0.02,
            max_iterations: 50,
            tolerance: 1e-7,
            rmse_change: 1e-6,
        }
    }
}

/// How ICP ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IcpStatus {
    /// The last step was below the tolerance, or the RMSE changed by
    /// less than [`Icp::rmse_change`].
    Converged,
    /// The iteration cap came first.
    MaxIterations,
    /// Fewer than three (six for point to plane) pairs were within the gate.
    TooFewCorrespondences,
}

/// The result of [`Icp::register`].
#[derive(Debug, Clone, PartialEq)]
pub struct IcpReport {
    /// The pose taking the source onto the target.
    pub pose: Isometry3<f64>,
    /// Share of source points matched within the gate at the end.
    pub fitness: f64,
    /// RMS distance of those matches, m.
    pub inlier_rmse: f64,
    /// Iterations run.
    pub iterations: usize,
    /// How it ended.
    pub status: IcpStatus,
    /// Inlier RMSE before each iteration, then at the end, m.
    pub history: Vec<f64>,
}

impl Icp {
    /// Aligns `source` onto `target` from `initial`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for bad settings or a non-finite initial
    /// pose; [`Error::TooFewPoints`] for an empty cloud;
    /// [`Error::InvalidParameter`] for point to plane on a target without
    /// normals.
    pub fn register(
        &self,
        source: &PointCloud,
        target: &PointCloud,
        initial: &Isometry3<f64>,
    ) -> Result<IcpReport> {
        phalanx_math::check::positive("max_distance", self.max_distance)?;
        phalanx_math::check::positive("tolerance", self.tolerance)?;
        phalanx_math::check::non_negative("rmse_change", self.rmse_change)?;
        let q = initial.rotation.as_ref();
        phalanx_math::check::all_finite(
            "initial",
            initial
                .translation
                .vector
                .iter()
                .chain([&q.w, &q.i, &q.j, &q.k]),
        )?;
        if source.is_empty() || target.is_empty() {
            return Err(Error::TooFewPoints {
                what: "ICP",
                needed: 1,
                got: 0,
            });
        }
        let normals = match self.metric {
            IcpMetric::PointToPoint => None,
            IcpMetric::PointToPlane => Some(target.normals().ok_or(Error::InvalidParameter {
                name: "target",
                value: 0.0,
                reason: "point-to-plane ICP needs target normals (PointCloud::estimate_normals)",
            })?),
        };
        let tree = Neighbours::new(target.points())?;
        let mut pose = *initial;
        crate::check_iterations("max_iterations", self.max_iterations)?;
        let mut history = Vec::with_capacity(self.max_iterations.min(1000) + 1);
        let mut status = IcpStatus::MaxIterations;
        let mut iterations = 0;
        let needed = if normals.is_some() { 6 } else { 3 };
        let mut last = vec![None; source.len()];
        for _ in 0..self.max_iterations {
            let pairs = self.match_points(&tree, source, target, &pose, &mut last);
            history.push(rmse(&pairs));
            if pairs.len() < needed {
                status = IcpStatus::TooFewCorrespondences;
                break;
            }
            if let [.., before, now] = history[..]
                && (now - before).abs() < self.rmse_change
            {
                status = IcpStatus::Converged;
                break;
            }
            iterations += 1;
            let step = match normals {
                // Eq. (23) in closed form.
                None => rigid_fit(pairs.iter().map(|(p, _, q)| (p, q))),
                Some(n) => point_to_plane_step(&pairs, n),
            };
            let Some(step) = step else {
                status = IcpStatus::TooFewCorrespondences;
                break;
            };
            pose = step * pose;
            if step.translation.vector.norm() < self.tolerance
                && step.rotation.angle() < self.tolerance
            {
                status = IcpStatus::Converged;
                break;
            }
        }
        let pairs = self.match_points(&tree, source, target, &pose, &mut last);
        history.push(rmse(&pairs));
        Ok(IcpReport {
            pose,
            fitness: pairs.len() as f64 / source.len() as f64,
            inlier_rmse: rmse(&pairs),
            iterations,
            status,
            history,
        })
    }

    /// `(moved source point, target index, target point)` within the
    /// gate. `last` holds each source point's match of the last call: the
    /// cloud has moved little since, so the distance to it bounds the
    /// search from the start (the nearest is still found).
    fn match_points(
        &self,
        tree: &Neighbours,
        source: &PointCloud,
        target: &PointCloud,
        pose: &Isometry3<f64>,
        last: &mut [Option<usize>],
    ) -> Vec<(Point3<f64>, usize, Point3<f64>)> {
        source
            .points()
            .iter()
            .zip(last.iter_mut())
            .filter_map(|(p, last)| {
                let moved = pose * p;
                let bound = last.map_or(self.max_distance, |j| {
                    // A hair above: the tree rounds its distances its own way.
                    let d = (moved - target.points()[j]).norm() * (1.0 + 1e-9);
                    d.min(self.max_distance)
                });
                *last = tree.nearest_within(&moved, bound).map(|(j, _)| j);
                last.map(|j| (moved, j, target.points()[j]))
            })
            .collect()
    }
}

fn rmse(pairs: &[(Point3<f64>, usize, Point3<f64>)]) -> f64 {
    if pairs.is_empty() {
        return 0.0;
    }
    (pairs
        .iter()
        .map(|(p, _, q)| (p - q).norm_squared())
        .sum::<f64>()
        / pairs.len() as f64)
        .sqrt()
}

/// One linearised point-to-plane step: minimise `Σ ((p + ω×p + t − q)·n)²`.
fn point_to_plane_step(
    pairs: &[(Point3<f64>, usize, Point3<f64>)],
    normals: &[Vector3<f64>],
) -> Option<Isometry3<f64>> {
    let mut a = Matrix6::zeros();
    let mut b = Vector6::zeros();
    for (p, j, q) in pairs {
        let n = normals[*j];
        let c = p.coords.cross(&n);
        let row = Vector6::new(c.x, c.y, c.z, n.x, n.y, n.z);
        let r = (p - q).dot(&n);
        a += row * row.transpose();
        b -= row * r;
    }
    let x = a.cholesky()?.solve(&b);
    let rotation = UnitQuaternion::from_scaled_axis(Vector3::new(x[0], x[1], x[2]));
    x.iter()
        .all(|v| v.is_finite())
        .then(|| Isometry3::from_parts(Translation3::new(x[3], x[4], x[5]), rotation))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A bumpy surface patch: no sliding direction, so ICP can lock.
    fn patch() -> PointCloud {
        let mut points = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (x, y) = (f64::from(i) * 0.005, f64::from(j) * 0.005);
                points.push(Point3::new(
                    x,
                    y,
                    0.02 * (20.0 * x).sin() * (15.0 * y).cos(),
                ));
            }
        }
        PointCloud::from_points(points).0
    }

    #[test]
    fn both_metrics_undo_a_small_motion() {
        let target = patch()
            .estimate_normals(10, &Point3::new(0.1, 0.1, 1.0))
            .unwrap();
        let truth = Isometry3::new(
            Vector3::new(0.004, -0.003, 0.002),
            Vector3::new(0.02, -0.01, 0.03),
        );
        let source = target.transform(&truth.inverse());
        for metric in [IcpMetric::PointToPoint, IcpMetric::PointToPlane] {
            let icp = Icp {
                metric,
                max_iterations: 100,
                ..Icp::default()
            };
            let r = icp
                .register(&source, &target, &Isometry3::identity())
                .unwrap();
            let e = truth.inverse() * r.pose;
            assert_eq!(r.status, IcpStatus::Converged, "{metric:?}");
            assert!(
                e.translation.vector.norm() < 1e-6 && e.rotation.angle() < 1e-5,
                "{metric:?}: {e:?}"
            );
            assert!(r.fitness > 0.99 && r.inlier_rmse < 1e-6);
            assert!(r.history.first().unwrap() > r.history.last().unwrap());
        }
    }

    #[test]
    fn far_clouds_and_bad_settings() {
        let target = patch();
        let source = target.transform(&Isometry3::translation(5.0, 0.0, 0.0));
        let r = Icp::default()
            .register(&source, &target, &Isometry3::identity())
            .unwrap();
        assert_eq!(r.status, IcpStatus::TooFewCorrespondences);
        assert_eq!(r.fitness, 0.0);
        let plane = Icp {
            metric: IcpMetric::PointToPlane,
            ..Icp::default()
        };
        assert!(
            plane
                .register(&source, &target, &Isometry3::identity())
                .is_err()
        );
        assert!(
            Icp {
                max_distance: 0.0,
                ..Icp::default()
            }
            .register(&source, &target, &Isometry3::identity())
            .is_err()
        );
        assert!(
            Icp::default()
                .register(&PointCloud::default(), &target, &Isometry3::identity())
                .is_err()
        );
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(Icp::default().register(&source, &target, &nan).is_err());
    }
}
