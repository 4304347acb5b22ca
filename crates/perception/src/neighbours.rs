//! Nearest neighbours of a cloud's points, by point index, on the k-d
//! tree of `kdtree.rs`.

use crate::error::{Error, Result};
use crate::kdtree::KdTree;
use phalanx_math::na::{Point3, Vector3};

/// A k-d tree over a cloud's points, answering by index into them.
/// Built by [`Neighbours::new`]; never empty.
#[derive(Debug, Clone)]
pub struct Neighbours {
    tree: KdTree<3>,
    len: usize,
}

/// Largest query coordinate the tree answers directly, metres: the
/// tree's points lie within ±[`phalanx_math::check::MAX_MAGNITUDE`], so
/// squared distances to such a query stay finite. A query farther out is
/// answered by a scan that ranks points without squaring the distance.
const FAR: f64 = 1e150;

impl Neighbours {
    /// A tree over `points` (finite, as a [`crate::PointCloud`] holds them).
    ///
    /// # Errors
    ///
    /// [`Error::TooFewPoints`] for no points; [`Error::NonFinite`] for a
    /// NaN or infinite coordinate, [`Error::InvalidParameter`] for one
    /// beyond ±[`phalanx_math::check::MAX_MAGNITUDE`] (squared distances
    /// between points would overflow).
    pub fn new(points: &[Point3<f64>]) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::TooFewPoints {
                what: "k-d tree",
                needed: 1,
                got: 0,
            });
        }
        let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        phalanx_math::check::all_magnitudes("points", coords.iter().flatten())?;
        Ok(Self {
            tree: KdTree::new(&coords),
            len: points.len(),
        })
    }

    /// Points in the tree.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a tree has at least one point.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The `k` nearest points to `query` (at most as many as the tree
    /// holds), nearest first, as `(index, distance)`; a non-finite query
    /// finds nothing. A distance beyond `f64::MAX` (a query near ±1e308)
    /// reads `f64::MAX`.
    pub fn nearest(&self, query: &Point3<f64>, k: usize) -> Vec<(usize, f64)> {
        let k = k.min(self.len);
        match Query::of(query) {
            Query::NonFinite => Vec::new(),
            Query::Near(q) => self
                .tree
                .nearest(&q, k)
                .into_iter()
                .map(|(i, d2)| (i, d2.sqrt()))
                .collect(),
            Query::Far(far) => {
                let mut all = self.scan(&far);
                if k < all.len() {
                    all.select_nth_unstable_by(k, |a, b| a.1.total_cmp(&b.1));
                    all.truncate(k);
                }
                all.sort_by(|a, b| a.1.total_cmp(&b.1));
                all.into_iter()
                    .map(|(i, key)| (i, far.distance(key)))
                    .collect()
            }
        }
    }

    /// The nearest point to `query` as `(index, distance)`, without
    /// allocating when the query lies within 1e150 m; `None` for a
    /// non-finite query.
    pub fn nearest_one(&self, query: &Point3<f64>) -> Option<(usize, f64)> {
        self.nearest_within(query, f64::INFINITY)
    }

    /// The nearest point to `query` no farther than `radius`, as `(index,
    /// distance)`; `None` when there is none or for a non-finite query or
    /// a negative or NaN radius. Faster than [`Neighbours::nearest_one`]
    /// for a small radius: the search never leaves it.
    pub fn nearest_within(&self, query: &Point3<f64>, radius: f64) -> Option<(usize, f64)> {
        if radius.is_nan() || radius < 0.0 {
            return None;
        }
        match Query::of(query) {
            Query::NonFinite => None,
            Query::Near(q) => {
                let (i, d2) = self.tree.nearest_within(&q, radius * radius)?;
                Some((i, d2.sqrt()))
            }
            Query::Far(far) => {
                let (i, key) = self
                    .scan(&far)
                    .into_iter()
                    .filter(|&(_, key)| far.within(key, radius))
                    .min_by(|a, b| a.1.total_cmp(&b.1))?;
                Some((i, far.distance(key)))
            }
        }
    }

    /// The slots (see [`KdTree`]) of the points within `radius` of
    /// `query`, appended to `found`; false when there are more than
    /// `most` (`found` then holds some of them), and false with nothing
    /// appended for a query the tree does not answer directly (beyond
    /// ±1e150 m, or not finite) or a radius that is not finite.
    pub(crate) fn within_slots(
        &self,
        query: &Point3<f64>,
        radius: f64,
        most: usize,
        found: &mut Vec<usize>,
    ) -> bool {
        match Query::of(query) {
            Query::Near(q) if radius.is_finite() => {
                self.tree.within_slots(&q, radius * radius, most, found)
            }
            _ => false,
        }
    }

    /// The tree itself, for queries slot by slot.
    pub(crate) fn kd(&self) -> &KdTree<3> {
        &self.tree
    }

    /// Indices of the points within `radius` of `query`, in no order; a
    /// non-finite query or radius finds nothing.
    pub fn within(&self, query: &Point3<f64>, radius: f64) -> Vec<usize> {
        if !(radius.is_finite() && radius >= 0.0) {
            return Vec::new();
        }
        match Query::of(query) {
            Query::NonFinite => Vec::new(),
            Query::Near(q) => self.tree.within(&q, radius * radius),
            Query::Far(far) => self
                .scan(&far)
                .into_iter()
                .filter(|&(_, key)| far.within(key, radius))
                .map(|(i, _)| i)
                .collect(),
        }
    }

    /// Every point as `(index, key)` for a far query: the key orders
    /// points as their distances do (see [`Far`]).
    fn scan(&self, far: &Far) -> Vec<(usize, f64)> {
        (0..self.len)
            .map(|slot| (self.tree.index(slot), far.key(self.tree.point(slot))))
            .collect()
    }
}

/// A query sorted by how it can be answered.
enum Query {
    NonFinite,
    /// Within ±[`FAR`]: the tree's squared distances are finite.
    Near([f64; 3]),
    /// Beyond.
    Far(Far),
}

impl Query {
    fn of(p: &Point3<f64>) -> Self {
        let q = [p.x, p.y, p.z];
        let size = q.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if !q.iter().all(|v| v.is_finite()) {
            Query::NonFinite
        } else if size <= FAR {
            Query::Near(q)
        } else {
            // Scaled by the largest coordinate first, so that the norm
            // does not overflow before the direction is known.
            let scaled = Vector3::new(p.x / size, p.y / size, p.z / size);
            let norm = scaled.norm();
            Query::Far(Far {
                unit: scaled / norm,
                norm: size * norm,
            })
        }
    }
}

/// A query `q = norm · unit` beyond [`FAR`]. For a point `p`,
/// `|q − p|² = norm² + norm · key(p)` with `key(p) = |p|²/norm − 2
/// unit·p`: the key orders points as their distances do, and stays
/// finite (|p| ≤ 1e100) where the squares would not.
struct Far {
    unit: Vector3<f64>,
    norm: f64,
}

impl Far {
    fn key(&self, p: &[f64; 3]) -> f64 {
        let p = Vector3::new(p[0], p[1], p[2]);
        p.norm_squared() / self.norm - 2.0 * self.unit.dot(&p)
    }

    /// The distance of a point with this key, at most `f64::MAX`.
    fn distance(&self, key: f64) -> f64 {
        (self.norm * (1.0 + key / self.norm).max(0.0).sqrt()).min(f64::MAX)
    }

    /// Whether a point with this key lies within `radius` (not
    /// negative): `norm + key <= radius² / norm`.
    fn within(&self, key: f64, radius: f64) -> bool {
        radius == f64::INFINITY || self.norm + key <= radius / self.norm * radius
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute(points: &[Point3<f64>], q: &Point3<f64>) -> Vec<f64> {
        let mut d: Vec<f64> = points.iter().map(|p| (p - q).norm()).collect();
        d.sort_by(f64::total_cmp);
        d
    }

    #[test]
    fn empty_and_bad_input() {
        assert!(Neighbours::new(&[]).is_err());
        assert!(Neighbours::new(&[Point3::new(f64::NAN, 0.0, 0.0)]).is_err());
        let t = Neighbours::new(&[Point3::origin()]).unwrap();
        assert!(t.nearest(&Point3::new(f64::NAN, 0.0, 0.0), 3).is_empty());
        assert_eq!(t.nearest(&Point3::origin(), 0), vec![]);
        assert_eq!(t.nearest(&Point3::origin(), 5).len(), 1);
        assert!(t.within(&Point3::origin(), f64::INFINITY).is_empty());
        assert_eq!(
            t.nearest_within(&Point3::new(3.0, 4.0, 0.0), f64::INFINITY),
            Some((0, 5.0))
        );
        assert_eq!(t.nearest_within(&Point3::new(3.0, 4.0, 0.0), 4.9), None);
        assert_eq!(t.nearest_within(&Point3::origin(), f64::NAN), None);
        assert_eq!(t.nearest_within(&Point3::origin(), -1.0), None);
        assert_eq!(
            t.nearest_within(&Point3::new(f64::INFINITY, 0.0, 0.0), 1.0),
            None
        );
    }

    #[test]
    fn far_queries_find_the_nearest_point() {
        let points = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(-1e99, 0.0, 0.0),
        ];
        let t = Neighbours::new(&points).unwrap();
        // Squared distances to these overflow; the nearest is still known.
        let far = Point3::new(1e300, 0.0, 0.0);
        let (i, d) = t.nearest_one(&far).unwrap();
        assert_eq!(i, 1);
        assert!((d - 1e300).abs() < 1e285, "{d}");
        let two: Vec<usize> = t.nearest(&far, 2).into_iter().map(|n| n.0).collect();
        assert_eq!(two, [1, 0]);
        let back = Point3::new(-1e300, 0.0, 0.0);
        assert_eq!(t.nearest_one(&back).unwrap().0, 2);
        assert_eq!(t.nearest_within(&far, 1.0), None);
        assert!(t.within(&far, 1e200).is_empty());
        assert_eq!(t.within(&far, 1e301).len(), 3);
        let corner = Point3::new(f64::MAX, f64::MAX, f64::MAX);
        let (_, d) = t.nearest_one(&corner).unwrap();
        assert_eq!(d, f64::MAX);
        // Points that far are refused when the tree is built.
        assert!(matches!(
            Neighbours::new(&[Point3::new(1e300, 0.0, 0.0)]),
            Err(Error::InvalidParameter { .. })
        ));
    }

    #[test]
    fn many_equal_points() {
        let points = vec![Point3::new(1.0, 1.0, 1.0); 1000];
        let t = Neighbours::new(&points).unwrap();
        assert_eq!(t.within(&Point3::new(1.0, 1.0, 1.0), 0.0).len(), 1000);
        assert_eq!(t.nearest(&Point3::origin(), 10).len(), 10);
    }

    proptest! {
        #[test]
        fn matches_brute_force(
            coords in proptest::collection::vec(-1.0..1.0f64, 3..300),
            q in proptest::array::uniform3(-1.0..1.0f64),
            k in 1usize..20,
            r in 0.0..0.8f64,
        ) {
            let points: Vec<Point3<f64>> = coords.chunks_exact(3).map(|c| Point3::new(c[0], c[1], c[2])).collect();
            let t = Neighbours::new(&points).unwrap();
            let q = Point3::from(q);
            let want = brute(&points, &q);
            let got: Vec<f64> = t.nearest(&q, k).into_iter().map(|n| n.1).collect();
            prop_assert_eq!(got.len(), k.min(points.len()));
            let one = t.nearest_one(&q).unwrap();
            prop_assert!((one.1 - want[0]).abs() < 1e-12);
            for (g, w) in got.iter().zip(&want) {
                prop_assert!((g - w).abs() < 1e-12);
            }
            match t.nearest_within(&q, r) {
                Some((i, d)) => prop_assert!((d - want[0]).abs() < 1e-12 && d <= r && (points[i] - q).norm() == d),
                None => prop_assert!(want[0] > r - 1e-12),
            }
            let inside = want.iter().filter(|d| **d <= r).count();
            let found = t.within(&q, r);
            // Round-off at the boundary may differ by a point exactly at r.
            prop_assert!(found.len().abs_diff(inside) <= usize::from(want.iter().any(|d| (d - r).abs() < 1e-12)));
            for i in found {
                prop_assert!((points[i] - q).norm() <= r + 1e-12);
            }
        }
    }
}
