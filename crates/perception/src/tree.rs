//! Nearest neighbours of a cloud's points, by point index, on the k-d
//! tree of `kdtree.rs`.

use crate::error::{Error, Result};
use crate::kdtree::KdTree;
use phalanx_math::na::Point3;

/// A k-d tree over a cloud's points, answering by index into them.
/// Built by [`Neighbours::new`]; never empty.
#[derive(Debug, Clone)]
pub struct Neighbours {
    tree: KdTree<3>,
    len: usize,
}

impl Neighbours {
    /// A tree over `points` (finite, as a [`crate::PointCloud`] holds them).
    ///
    /// # Errors
    ///
    /// [`Error::TooFewPoints`] for no points; [`Error::NonFinite`] for a
    /// NaN or infinite coordinate.
    pub fn new(points: &[Point3<f64>]) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::TooFewPoints {
                what: "k-d tree",
                needed: 1,
                got: 0,
            });
        }
        let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        phalanx_math::check::all_finite("points", coords.iter().flatten())?;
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
    /// finds nothing.
    pub fn nearest(&self, query: &Point3<f64>, k: usize) -> Vec<(usize, f64)> {
        if !query.iter().all(|v| v.is_finite()) {
            return Vec::new();
        }
        self.tree
            .nearest(&[query.x, query.y, query.z], k.min(self.len))
            .into_iter()
            .map(|(i, d2)| (i, d2.sqrt()))
            .collect()
    }

    /// The nearest point to `query` as `(index, distance)`, without
    /// allocating; `None` for a non-finite query.
    pub fn nearest_one(&self, query: &Point3<f64>) -> Option<(usize, f64)> {
        if !query.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (i, d2) = self.tree.nearest_one(&[query.x, query.y, query.z]);
        Some((i, d2.sqrt()))
    }

    /// The nearest point to `query` no farther than `radius`, as `(index,
    /// distance)`; `None` when there is none or for a non-finite query or
    /// a negative or NaN radius. Faster than [`Neighbours::nearest_one`]
    /// for a small radius: the search never leaves it.
    pub fn nearest_within(&self, query: &Point3<f64>, radius: f64) -> Option<(usize, f64)> {
        if !(radius >= 0.0 && query.iter().all(|v| v.is_finite())) {
            return None;
        }
        let (i, d2) = self
            .tree
            .nearest_within(&[query.x, query.y, query.z], radius * radius)?;
        Some((i, d2.sqrt()))
    }

    /// The tree itself, for queries slot by slot.
    pub(crate) fn kd(&self) -> &KdTree<3> {
        &self.tree
    }

    /// Indices of the points within `radius` of `query`, in no order; a
    /// non-finite query or radius finds nothing.
    pub fn within(&self, query: &Point3<f64>, radius: f64) -> Vec<usize> {
        if !(radius.is_finite() && radius >= 0.0 && query.iter().all(|v| v.is_finite())) {
            return Vec::new();
        }
        self.tree
            .within(&[query.x, query.y, query.z], radius * radius)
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
