//! Fast point feature histograms (Rusu, Blodow and Beetz, 2009) and the
//! global registration that matches them: RANSAC over feature
//! correspondences, as the initial alignment of section IV-B of
//! the soft-hand paper before ICP.
//!
//! For a point `p` with normal `n_p` and a neighbour `q` at distance `d`,
//! the Darboux frame `u = n_p`, `v = u × (q − p)/d`, `w = u × v` gives
//! three angles: `α = v · n_q`, `φ = u · (q − p)/d`, `θ = atan2(w · n_q,
//! u · n_q)`, the pair taken in the order that makes `|φ|` the smaller
//! (so the features do not depend on which point is first). Each is
//! binned into 11 bins over its range; a point's simple histogram (SPFH)
//! counts its neighbours within the radius, and its FPFH adds its
//! neighbours' SPFHs weighted by `1/d`, each 11-bin block scaled to sum
//! to 100.

use crate::cloud::PointCloud;
use crate::error::{Error, Result};
use crate::kdtree::KdTree;
use crate::neighbours::Neighbours;
use crate::rigid::rigid_fit;
use core::f64::consts::PI;
use phalanx_math::SplitMix64;
use phalanx_math::na::{Isometry3, Point3, Vector3};

/// Bins per angle.
const BINS: usize = 11;
/// Length of a feature: three angles of 11 bins.
pub const FPFH_LEN: usize = 3 * BINS;

/// One point's feature.
pub type Fpfh = [f64; FPFH_LEN];

fn bin(value: f64, lo: f64, hi: f64) -> usize {
    let t = ((value - lo) / (hi - lo) * BINS as f64).floor();
    if t.is_nan() {
        0
    } else {
        (t.max(0.0) as usize).min(BINS - 1)
    }
}

/// The three pair angles, in the order with the smaller `|φ|`.
fn pair_features(
    p: &Point3<f64>,
    np: &Vector3<f64>,
    q: &Point3<f64>,
    nq: &Vector3<f64>,
) -> Option<[f64; 3]> {
    let diff = q - p;
    let d = diff.norm();
    if d < 1e-12 {
        return None;
    }
    let dir = diff / d;
    let (src_n, tgt_n, line) = if np.dot(&dir).abs() <= nq.dot(&dir).abs() {
        (np, nq, dir)
    } else {
        (nq, np, -dir)
    };
    let u = *src_n;
    let v = u.cross(&line).try_normalize(1e-12)?;
    let w = u.cross(&v);
    Some([v.dot(tgt_n), u.dot(&line), w.dot(tgt_n).atan2(u.dot(tgt_n))])
}

impl PointCloud {
    /// The FPFH of every point over neighbours within `radius` (at most
    /// `max_neighbours` of the nearest), from the cloud's normals.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a cloud without normals, a radius
    /// that is not positive and finite, or `max_neighbours < 2`;
    /// [`Error::TooFewPoints`] for an empty cloud.
    pub fn fpfh(&self, radius: f64, max_neighbours: usize) -> Result<Vec<Fpfh>> {
        phalanx_math::check::positive("radius", radius)?;
        if max_neighbours < 2 {
            return Err(Error::InvalidParameter {
                name: "max_neighbours",
                value: max_neighbours as f64,
                reason: "needs at least 2",
            });
        }
        let normals = self.normals().ok_or(Error::InvalidParameter {
            name: "cloud",
            value: 0.0,
            reason: "FPFH needs normals (PointCloud::estimate_normals)",
        })?;
        let points = self.points();
        let tree = Neighbours::new(points)?;
        let neighbours: Vec<Vec<(usize, f64)>> = points
            .iter()
            .map(|p| {
                tree.nearest(p, max_neighbours.saturating_add(1))
                    .into_iter()
                    .filter(|&(_, d)| d <= radius && d > 0.0)
                    .collect()
            })
            .collect();
        let spfh: Vec<Fpfh> = (0..points.len())
            .map(|i| {
                let mut h = [0.0; FPFH_LEN];
                for &(j, _) in &neighbours[i] {
                    if let Some([a, phi, theta]) =
                        pair_features(&points[i], &normals[i], &points[j], &normals[j])
                    {
                        h[bin(a, -1.0, 1.0)] += 1.0;
                        h[BINS + bin(phi, -1.0, 1.0)] += 1.0;
                        h[2 * BINS + bin(theta, -PI, PI)] += 1.0;
                    }
                }
                h
            })
            .collect();
        Ok((0..points.len())
            .map(|i| {
                let mut f = spfh[i];
                let k = neighbours[i].len().max(1) as f64;
                for &(j, d) in &neighbours[i] {
                    for (a, b) in f.iter_mut().zip(&spfh[j]) {
                        *a += b / (k * d);
                    }
                }
                for block in f.chunks_exact_mut(BINS) {
                    let sum: f64 = block.iter().sum();
                    if sum > 0.0 && sum.is_finite() {
                        for v in block {
                            *v *= 100.0 / sum;
                        }
                    }
                }
                f
            })
            .collect())
    }
}

/// Global registration settings: RANSAC over FPFH correspondences.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalRegistration {
    /// A correspondence is an inlier when the moved source point lands
    /// within this of its target point, m.
    pub inlier_distance: f64,
    /// Sampled triples whose pairwise distances differ by more than this
    /// ratio between the clouds are skipped before any fit (0..1).
    pub edge_ratio: f64,
    /// Keep only mutual nearest features (fewer, cleaner matches) rather
    /// than every source point's nearest target feature.
    pub mutual: bool,
    /// Most triples sampled.
    pub max_iterations: usize,
    /// Stop once a triple of inliers has been drawn with this probability
    /// at the best inlier ratio so far (0..1).
    pub confidence: f64,
    /// Seed of the sampler.
    pub seed: u64,
}

impl Default for GlobalRegistration {
    /// 1.5 cm, edge ratio 0.9, mutual matches, 100 000 triples, 0.999
    /// confidence, seed 0.
    fn default() -> Self {
        Self {
            inlier_distance: 0.015,
            edge_ratio: 0.9,
            mutual: true,
            max_iterations: 100_000,
            confidence: 0.999,
            seed: 0,
        }
    }
}

/// What [`GlobalRegistration::register`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalReport {
    /// The pose taking the source onto the target.
    pub pose: Isometry3<f64>,
    /// Correspondences that agree with it.
    pub inliers: usize,
    /// Correspondences tried.
    pub correspondences: usize,
    /// Triples sampled.
    pub iterations: usize,
}

impl GlobalRegistration {
    /// Aligns `source` onto `target` from their features (one per point,
    /// from [`PointCloud::fpfh`]): nearest neighbours in feature space
    /// (mutual ones, or all), then RANSAC on triples of them, refined on
    /// the inliers.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] when a feature list does not match its
    /// cloud; [`Error::InvalidParameter`] for bad settings;
    /// [`Error::TooFewPoints`] for fewer than three correspondences;
    /// [`Error::Degenerate`] when no sampled triple gives a pose.
    pub fn register(
        &self,
        source: &PointCloud,
        source_features: &[Fpfh],
        target: &PointCloud,
        target_features: &[Fpfh],
    ) -> Result<GlobalReport> {
        phalanx_math::check::same_len("source features", source.len(), source_features.len())?;
        phalanx_math::check::same_len("target features", target.len(), target_features.len())?;
        phalanx_math::check::positive("inlier_distance", self.inlier_distance)?;
        phalanx_math::check::in_range(
            "edge_ratio",
            self.edge_ratio,
            (0.0, 1.0),
            "must lie in 0..1",
        )?;
        phalanx_math::check::in_range(
            "confidence",
            self.confidence,
            (0.0, 1.0),
            "must lie in 0..1",
        )?;
        crate::check_iterations("max_iterations", self.max_iterations)?;
        let pairs = matches(source_features, target_features, self.mutual);
        if pairs.len() < 3 {
            return Err(Error::TooFewPoints {
                what: "global registration (correspondences)",
                needed: 3,
                got: pairs.len(),
            });
        }
        let (s, t) = (source.points(), target.points());
        let mut rng = SplitMix64::new(self.seed);
        let mut best: Option<(usize, Isometry3<f64>)> = None;
        let (mut iterations, mut needed) = (0, self.max_iterations);
        let d2 = self.inlier_distance * self.inlier_distance;
        let count = |pose: &Isometry3<f64>| {
            pairs
                .iter()
                .filter(|&&(i, j)| (pose * s[i] - t[j]).norm_squared() <= d2)
                .count()
        };
        while iterations < needed {
            iterations += 1;
            let k = [
                rng.below(pairs.len()),
                rng.below(pairs.len()),
                rng.below(pairs.len()),
            ];
            let tri: Vec<(Point3<f64>, Point3<f64>)> =
                k.iter().map(|&k| (s[pairs[k].0], t[pairs[k].1])).collect();
            let consistent = (0..3).all(|a| {
                let b = (a + 1) % 3;
                let (ls, lt) = ((tri[a].0 - tri[b].0).norm(), (tri[a].1 - tri[b].1).norm());
                ls > 1e-9 && lt > 1e-9 && ls.min(lt) >= self.edge_ratio * ls.max(lt)
            });
            if !consistent {
                continue;
            }
            let Some(pose) = rigid_fit(tri.iter().map(|(p, q)| (p, q))) else {
                continue;
            };
            let n = count(&pose);
            if best.is_none_or(|b| n > b.0) {
                best = Some((n, pose));
                let w = n as f64 / pairs.len() as f64;
                let k = ((1.0 - self.confidence).ln() / (1.0 - w * w * w).ln()).ceil();
                if k.is_finite() && k >= 0.0 {
                    needed = needed.min((k as usize).max(iterations));
                } else if w >= 1.0 {
                    needed = iterations;
                }
            }
        }
        let (_, pose) = best.ok_or(Error::Degenerate {
            what: "global registration",
            reason: "no sampled triple of correspondences gives a consistent pose",
        })?;
        // Refit on every inlier.
        let inlier_pairs: Vec<(Point3<f64>, Point3<f64>)> = pairs
            .iter()
            .filter(|&&(i, j)| (pose * s[i] - t[j]).norm_squared() <= d2)
            .map(|&(i, j)| (s[i], t[j]))
            .collect();
        let pose = rigid_fit(inlier_pairs.iter().map(|(p, q)| (p, q)))
            .filter(|p| count(p) >= count(&pose))
            .unwrap_or(pose);
        Ok(GlobalReport {
            pose,
            inliers: count(&pose),
            correspondences: pairs.len(),
            iterations,
        })
    }
}

/// `(source, target)` index pairs: each source feature's nearest target
/// feature, kept only when it is mutual if `mutual`.
fn matches(a: &[Fpfh], b: &[Fpfh], mutual: bool) -> Vec<(usize, usize)> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let (tree_a, tree_b) = (KdTree::new(a), KdTree::new(b));
    a.iter()
        .enumerate()
        .filter_map(|(i, f)| {
            let j = tree_b.nearest_one(f).0;
            let keep = !mutual || tree_a.nearest_one(&b[j]).0 == i;
            keep.then_some((i, j))
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A lumpy object: a sphere with bumps, so features differ by place.
    fn lumpy(n: usize) -> PointCloud {
        let mut points = Vec::new();
        let golden = PI * (3.0 - 5f64.sqrt());
        for i in 0..n {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).sqrt();
            let a = golden * i as f64;
            let dir = Vector3::new(r * a.cos(), y, r * a.sin());
            let bump =
                1.0 + 0.25 * (3.0 * dir.x).sin() * (2.0 * dir.y).cos() + 0.15 * (4.0 * dir.z).cos();
            points.push(Point3::from(0.05 * bump * dir));
        }
        PointCloud::from_points(points).0
    }

    #[test]
    fn features_do_not_change_with_the_pose() {
        let cloud = lumpy(1500);
        let cloud = cloud
            .estimate_normals(15, &Point3::new(0.0, 0.0, 0.0))
            .unwrap();
        let pose = Isometry3::new(Vector3::new(0.3, -0.1, 0.2), Vector3::new(0.5, 1.0, -0.7));
        let moved = cloud.transform(&pose);
        let (f, g) = (
            cloud.fpfh(0.015, 60).unwrap(),
            moved.fpfh(0.015, 60).unwrap(),
        );
        for (a, b) in f.iter().zip(&g) {
            let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum();
            assert!(diff < 1e-6, "{diff}");
        }
        // Each 11-bin block sums to 100.
        for block in f[0].chunks(BINS) {
            assert!((block.iter().sum::<f64>() - 100.0).abs() < 1e-9);
        }
    }

    #[test]
    fn global_registration_recovers_a_large_motion() {
        let cloud = lumpy(2000).estimate_normals(15, &Point3::origin()).unwrap();
        let truth = Isometry3::new(Vector3::new(0.2, 0.05, -0.1), Vector3::new(0.4, -0.8, 1.1));
        // Normals face outwards in both: flip them to face away from the centre.
        let flip = |c: &PointCloud| {
            let n: Vec<Vector3<f64>> = c
                .points()
                .iter()
                .zip(c.normals().unwrap())
                .map(|(p, n)| if n.dot(&p.coords) < 0.0 { -n } else { *n })
                .collect();
            c.clone().with_normals(n).unwrap()
        };
        let source = flip(&cloud);
        let target = source.transform(&truth);
        let (fs, ft) = (
            source.fpfh(0.015, 60).unwrap(),
            target.fpfh(0.015, 60).unwrap(),
        );
        let r = GlobalRegistration {
            inlier_distance: 0.003,
            max_iterations: 5000,
            ..GlobalRegistration::default()
        }
        .register(&source, &fs, &target, &ft)
        .unwrap();
        let e = truth.inverse() * r.pose;
        assert!(
            e.rotation.angle() < 1e-6 && e.translation.vector.norm() < 1e-6,
            "{e:?} {r:?}"
        );
    }

    #[test]
    fn bad_input() {
        let cloud = lumpy(100);
        assert!(cloud.fpfh(0.01, 10).is_err()); // no normals
        let cloud = cloud.estimate_normals(8, &Point3::origin()).unwrap();
        assert!(cloud.fpfh(0.0, 10).is_err());
        assert!(cloud.fpfh(0.01, 1).is_err());
        let f = cloud.fpfh(0.02, 20).unwrap();
        // As many neighbours as there are: the same as all of them.
        assert_eq!(
            cloud.fpfh(0.02, usize::MAX).unwrap(),
            cloud.fpfh(0.02, 100).unwrap()
        );
        let g = GlobalRegistration::default();
        assert!(g.register(&cloud, &f[..5], &cloud, &f).is_err());
        assert!(g.register(&PointCloud::default(), &[], &cloud, &f).is_err());
    }
}
