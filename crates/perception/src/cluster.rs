//! Segmentation: DBSCAN on a grid of cells (Gunawan's method), and
//! Euclidean cluster extraction on the k-d tree.
//!
//! DBSCAN bins points into cubes of side `ε/√3`, so any two points of a
//! cube are within `ε`: a cube holding at least `min_points` points is all
//! core points without a single distance computed, which is what makes
//! dense depth clouds (thousands of neighbours within 2.5 cm) fast. Other
//! points count neighbours in the 5 × 5 × 5 cubes around theirs that can
//! hold points within `ε`, stopping at `min_points`. Core cubes are joined
//! when two of their core points are within `ε` (union–find, pairs already
//! joined skipped); a border point takes the cluster of the first core
//! point within `ε` found, in index order of cubes, which is the one place
//! where DBSCAN itself depends on an order. Every loop is bounded by the
//! points and cubes it visits.

use crate::error::{Error, Result};
use crate::grid::CellKeys;
use crate::neighbours::Neighbours;
use phalanx_math::na::Point3;

/// The soft-hand paper's DBSCAN radius, section IV-B: 0.025 m.
pub const SOFT_HAND_EPS: f64 = 0.025;
/// The soft-hand paper's DBSCAN minimum points, section IV-B: 225.
pub const SOFT_HAND_MIN_POINTS: usize = 225;

/// A segmentation: a cluster index per point, `None` for noise.
#[derive(Debug, Clone, PartialEq)]
pub struct Labels {
    /// Per point.
    pub labels: Vec<Option<usize>>,
    /// Number of clusters (labels run from 0).
    pub clusters: usize,
}

impl Labels {
    /// The point indices of each cluster.
    pub fn members(&self) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.clusters];
        for (i, l) in self.labels.iter().enumerate() {
            if let Some(c) = l {
                out[*c].push(i);
            }
        }
        out
    }

    /// Points labelled noise.
    pub fn noise(&self) -> usize {
        self.labels.iter().filter(|l| l.is_none()).count()
    }

    /// Renumbers clusters in order of their first point, so that two
    /// segmentations of the same partition compare equal.
    fn canonical(mut self) -> Self {
        let mut map = vec![None; self.clusters];
        let mut next = 0;
        for l in self.labels.iter_mut().flatten() {
            let m = *map[*l].get_or_insert_with(|| {
                next += 1;
                next - 1
            });
            *l = m;
        }
        self.clusters = next;
        self
    }
}

/// DBSCAN settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dbscan {
    /// Neighbourhood radius, metres.
    pub eps: f64,
    /// Points within `eps` (the point itself included) that make a core.
    pub min_points: usize,
}

impl Default for Dbscan {
    /// The soft-hand paper's parameters: ε = 0.025 m, 225 points.
    fn default() -> Self {
        Self {
            eps: SOFT_HAND_EPS,
            min_points: SOFT_HAND_MIN_POINTS,
        }
    }
}

/// Disjoint sets with path halving.
struct UnionFind(Vec<usize>);

impl UnionFind {
    fn find(&mut self, mut a: usize) -> usize {
        while self.0[a] != a {
            self.0[a] = self.0[self.0[a]];
            a = self.0[a];
        }
        a
    }

    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb)] = ra.min(rb);
        }
    }
}

impl Dbscan {
    /// Labels `points` (finite, as a [`crate::PointCloud`] holds them).
    ///
    /// ```
    /// use phalanx_perception::Dbscan;
    /// use phalanx_math::na::Point3;
    /// let mut points: Vec<Point3<f64>> = (0..50).map(|i| Point3::new(0.001 * i as f64, 0.0, 0.0)).collect();
    /// points.extend((0..50).map(|i| Point3::new(1.0 + 0.001 * i as f64, 0.0, 0.0)));
    /// points.push(Point3::new(0.5, 0.5, 0.5));
    /// let labels = Dbscan { eps: 0.01, min_points: 5 }.run(&points)?;
    /// assert_eq!((labels.clusters, labels.noise()), (2, 1));
    /// # Ok::<(), phalanx_perception::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for an ε that is not positive and finite
    /// or `min_points = 0`; [`Error::TooLarge`] when the points span more
    /// than 2²¹ cells of `ε/√3` along an axis; [`Error::NonFinite`] for a
    /// non-finite point.
    pub fn run(&self, points: &[Point3<f64>]) -> Result<Labels> {
        phalanx_math::check::positive("eps", self.eps)?;
        if self.min_points == 0 {
            return Err(Error::InvalidParameter {
                name: "min_points",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        phalanx_math::check::all_finite("points", points.iter().flat_map(|p| p.iter()))?;
        let Some(grid) = CellKeys::new(points, self.eps / 3f64.sqrt(), "eps")? else {
            return Ok(Labels {
                labels: Vec::new(),
                clusters: 0,
            });
        };
        let cells = Cells::new(points, &grid);
        let eps2 = self.eps * self.eps;

        // 1. Core points. A neighbour cell whose every point is within ε
        // counts whole, one beyond ε not at all; only the cells in between
        // are counted point by point.
        let mut core = vec![false; points.len()];
        for c in 0..cells.len() {
            let own = cells.range(c);
            if own.len() >= self.min_points {
                core[own].fill(true);
                continue;
            }
            for i in own {
                let q = &cells.points[i];
                let mut count = 0;
                for &n in cells.near(c) {
                    let (near2, far2) = cells.reach2(q, n);
                    if far2 <= eps2 {
                        count += cells.range(n).len();
                    } else if near2 <= eps2 {
                        count += cells.points[cells.range(n)]
                            .iter()
                            .filter(|p| distance2(p, q) <= eps2)
                            .count();
                    }
                    if count >= self.min_points {
                        break;
                    }
                }
                core[i] = count >= self.min_points;
            }
        }

        // 2. Join core cells: nearest offsets first, so most far pairs are
        // already joined by the time they come up; of each pair only the
        // core points near the other cell's bounds are tried.
        let cores = |c: usize| cells.range(c).filter(|&i| core[i]);
        let has_core: Vec<bool> = (0..cells.len())
            .map(|c| cores(c).next().is_some())
            .collect();
        let mut sets = UnionFind((0..cells.len()).collect());
        for c in (0..cells.len()).filter(|&c| has_core[c]) {
            for &n in cells.near(c) {
                if n <= c || !has_core[n] || sets.find(c) == sets.find(n) {
                    continue;
                }
                let linked = cores(c).any(|i| {
                    let q = &cells.points[i];
                    cells.reach2(q, n).0 <= eps2
                        && cores(n).any(|j| distance2(&cells.points[j], q) <= eps2)
                });
                if linked {
                    sets.union(c, n);
                }
            }
        }

        // 3. Labels: core points by their cell's set, border points by the
        // first core point within ε.
        let mut labels = vec![None; points.len()];
        for c in 0..cells.len() {
            for i in cells.range(c) {
                let q = &cells.points[i];
                labels[grid.order[i]] = if core[i] {
                    Some(sets.find(c))
                } else {
                    cells
                        .near(c)
                        .iter()
                        .copied()
                        .find(|&n| {
                            cells.reach2(q, n).0 <= eps2
                                && cores(n).any(|j| distance2(&cells.points[j], q) <= eps2)
                        })
                        .map(|n| sets.find(n))
                };
            }
        }
        Ok(Labels {
            labels,
            clusters: cells.len(),
        }
        .canonical())
    }
}

/// Squared distance, summed in one order everywhere here so that a bound
/// from a cell's box and a point's own distance round alike.
fn distance2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// The occupied cells of a grid with what DBSCAN asks of them: points in
/// cell order, each cell's bounds (of its points, so exact whatever the
/// binning rounded) and its occupied neighbours within reach.
struct Cells {
    /// Coordinates in cell order (`grid.order`).
    points: Vec<[f64; 3]>,
    starts: Vec<usize>,
    /// Lower and upper corner of each cell's points.
    bounds: Vec<([f64; 3], [f64; 3])>,
    /// Each cell's neighbours within reach (itself first), nearest
    /// offsets first: `near[near_starts[c]..near_starts[c + 1]]`.
    near: Vec<usize>,
    near_starts: Vec<usize>,
}

impl Cells {
    fn new(points: &[Point3<f64>], grid: &CellKeys) -> Self {
        let coords: Vec<[f64; 3]> = grid
            .order
            .iter()
            .map(|&i| [points[i].x, points[i].y, points[i].z])
            .collect();
        let bounds = (0..grid.cells())
            .map(|c| {
                let run = &coords[grid.starts[c]..grid.starts[c + 1]];
                run.iter().fold(
                    ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
                    |(mut lo, mut hi), p| {
                        for k in 0..3 {
                            lo[k] = lo[k].min(p[k]);
                            hi[k] = hi[k].max(p[k]);
                        }
                        (lo, hi)
                    },
                )
            })
            .collect();
        let offsets = reach_offsets();
        let mut near = Vec::new();
        let mut near_starts = Vec::with_capacity(grid.cells() + 1);
        for c in 0..grid.cells() {
            near_starts.push(near.len());
            near.extend(offsets.iter().filter_map(|d| grid.neighbour(c, *d)));
        }
        near_starts.push(near.len());
        Self {
            points: coords,
            starts: grid.starts.clone(),
            bounds,
            near,
            near_starts,
        }
    }

    fn len(&self) -> usize {
        self.bounds.len()
    }

    /// The positions in `points` of cell `c`'s points.
    fn range(&self, c: usize) -> core::ops::Range<usize> {
        self.starts[c]..self.starts[c + 1]
    }

    fn near(&self, c: usize) -> &[usize] {
        &self.near[self.near_starts[c]..self.near_starts[c + 1]]
    }

    /// The least and the greatest squared distance from `q` to the bounds
    /// of cell `n`: no point of `n` is nearer than the first or farther
    /// than the second (as [`distance2`] rounds).
    fn reach2(&self, q: &[f64; 3], n: usize) -> (f64, f64) {
        let (lo, hi) = &self.bounds[n];
        let (mut near, mut far) = ([0.0; 3], [0.0; 3]);
        for k in 0..3 {
            let (below, above) = (q[k] - lo[k], hi[k] - q[k]);
            near[k] = if below < 0.0 {
                -below
            } else if above < 0.0 {
                -above
            } else {
                0.0
            };
            far[k] = below.abs().max(above.abs());
        }
        let sum = |d: [f64; 3]| d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        (sum(near), sum(far))
    }
}

/// Cell offsets whose cells can hold points within ε of a point in the
/// centre cell, nearest first (side ε/√3: up to two cells away).
fn reach_offsets() -> Vec<[i64; 3]> {
    let mut out = Vec::with_capacity(125);
    for dx in -2i64..=2 {
        for dy in -2i64..=2 {
            for dz in -2i64..=2 {
                // Closest approach of the two cells, in cell sides, squared.
                let gap = |d: i64| (d.abs() - 1).max(0) as f64;
                if gap(dx).powi(2) + gap(dy).powi(2) + gap(dz).powi(2) <= 3.0 {
                    out.push([dx, dy, dz]);
                }
            }
        }
    }
    out.sort_by_key(|d| d[0].abs() + d[1].abs() + d[2].abs());
    out
}

/// Euclidean cluster extraction: connected components of the points
/// within `tolerance` of each other, keeping components of `min_size` to
/// `max_size` points (the others are labelled noise), larger first.
///
/// # Errors
///
/// [`Error::InvalidParameter`] for a tolerance that is not positive and
/// finite or sizes out of order; [`Error::NonFinite`] for a non-finite
/// point.
pub fn euclidean_clusters(
    points: &[Point3<f64>],
    tolerance: f64,
    (min_size, max_size): (usize, usize),
) -> Result<Labels> {
    phalanx_math::check::positive("tolerance", tolerance)?;
    if min_size > max_size {
        return Err(Error::InvalidParameter {
            name: "min_size",
            value: min_size as f64,
            reason: "must not exceed max_size",
        });
    }
    if points.is_empty() {
        return Ok(Labels {
            labels: Vec::new(),
            clusters: 0,
        });
    }
    let tree = Neighbours::new(points)?;
    let mut component = vec![usize::MAX; points.len()];
    let mut sizes = Vec::new();
    let mut queue = Vec::new();
    for seed in 0..points.len() {
        if component[seed] != usize::MAX {
            continue;
        }
        let id = sizes.len();
        component[seed] = id;
        queue.push(seed);
        let mut size = 0;
        // Each point enters the queue once.
        while let Some(i) = queue.pop() {
            size += 1;
            for j in tree.within(&points[i], tolerance) {
                if component[j] == usize::MAX {
                    component[j] = id;
                    queue.push(j);
                }
            }
        }
        sizes.push(size);
    }
    let mut kept: Vec<usize> = (0..sizes.len())
        .filter(|&c| (min_size..=max_size).contains(&sizes[c]))
        .collect();
    kept.sort_by_key(|&c| (core::cmp::Reverse(sizes[c]), c));
    let mut rank = vec![None; sizes.len()];
    for (r, &c) in kept.iter().enumerate() {
        rank[c] = Some(r);
    }
    Ok(Labels {
        labels: component.iter().map(|&c| rank[c]).collect(),
        clusters: kept.len(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Textbook DBSCAN by brute force, for comparison.
    fn reference(points: &[Point3<f64>], eps: f64, min_points: usize) -> (Vec<bool>, Labels) {
        let n = points.len();
        let near = |i: usize| (0..n).filter(move |&j| (points[i] - points[j]).norm() <= eps);
        let core: Vec<bool> = (0..n).map(|i| near(i).count() >= min_points).collect();
        let mut labels = vec![None; n];
        let mut clusters = 0;
        for seed in 0..n {
            if !core[seed] || labels[seed].is_some() {
                continue;
            }
            let mut stack = vec![seed];
            labels[seed] = Some(clusters);
            while let Some(i) = stack.pop() {
                for j in near(i) {
                    if core[j] && labels[j].is_none() {
                        labels[j] = Some(clusters);
                        stack.push(j);
                    }
                }
            }
            clusters += 1;
        }
        (core, Labels { labels, clusters }.canonical())
    }

    fn cloud(coords: &[f64]) -> Vec<Point3<f64>> {
        coords
            .chunks_exact(3)
            .map(|c| Point3::new(c[0], c[1], c[2]))
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn agrees_with_brute_force(
            coords in proptest::collection::vec(0.0..0.2f64, 3..450),
            eps in 0.01..0.08f64,
            min_points in 1usize..8,
        ) {
            let points = cloud(&coords);
            let got = Dbscan { eps, min_points }.run(&points).unwrap();
            let (core, want) = reference(&points, eps, min_points);
            prop_assert_eq!(got.clusters, want.clusters);
            // The same partition of the core points, up to numbering.
            let mut to_want = vec![None; got.clusters];
            for i in (0..points.len()).filter(|&i| core[i]) {
                let (g, w) = (got.labels[i], want.labels[i]);
                prop_assert!(g.is_some() && w.is_some());
                let slot = &mut to_want[g.unwrap_or(0)];
                prop_assert_eq!(*slot.get_or_insert(w), w);
            }
            for i in (0..points.len()).filter(|&i| !core[i]) {
                if let Some(c) = got.labels[i] {
                    // Border points: a cluster with a core point within ε.
                    let w = to_want[c].flatten();
                    let ok = (0..points.len()).any(|j| core[j] && want.labels[j] == w && (points[i] - points[j]).norm() <= eps);
                    prop_assert!(ok);
                } else {
                    // Noise: no core point within ε.
                    prop_assert!(!(0..points.len()).any(|j| core[j] && (points[i] - points[j]).norm() <= eps));
                }
            }
        }
    }

    #[test]
    fn settings_and_hostile_input() {
        let points = cloud(&[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        assert!(
            Dbscan {
                eps: 0.0,
                min_points: 3
            }
            .run(&points)
            .is_err()
        );
        assert!(
            Dbscan {
                eps: f64::NAN,
                min_points: 3
            }
            .run(&points)
            .is_err()
        );
        assert!(
            Dbscan {
                eps: 0.1,
                min_points: 0
            }
            .run(&points)
            .is_err()
        );
        assert!(matches!(
            Dbscan {
                eps: 1e-9,
                min_points: 3
            }
            .run(&points),
            Err(Error::TooLarge { .. })
        ));
        // A huge ε: one cell, one cluster, no unbounded allocation.
        let l = Dbscan {
            eps: 1e300,
            min_points: 2,
        }
        .run(&points)
        .unwrap();
        assert_eq!(l.clusters, 1);
        assert!(Dbscan::default().run(&[]).unwrap().labels.is_empty());
        assert!(
            Dbscan::default()
                .run(&cloud(&[f64::NAN, 0.0, 0.0]))
                .is_err()
        );
        // One repeated point.
        let same = vec![Point3::new(0.1, 0.2, 0.3); 300];
        assert_eq!(Dbscan::default().run(&same).unwrap().clusters, 1);
    }

    #[test]
    fn euclidean_clusters_by_size() {
        let mut points: Vec<Point3<f64>> = (0..30)
            .map(|i| Point3::new(0.01 * f64::from(i), 0.0, 0.0))
            .collect();
        points.extend((0..10).map(|i| Point3::new(5.0 + 0.01 * f64::from(i), 0.0, 0.0)));
        points.push(Point3::new(9.0, 9.0, 9.0));
        let l = euclidean_clusters(&points, 0.015, (5, 1000)).unwrap();
        assert_eq!(l.clusters, 2);
        assert_eq!(l.labels[0], Some(0)); // the larger first
        assert_eq!(l.labels[35], Some(1));
        assert_eq!(l.noise(), 1);
        assert!(euclidean_clusters(&points, 0.015, (5, 2)).is_err());
        assert!(euclidean_clusters(&points, -1.0, (1, 2)).is_err());
    }
}
