//! Points binned into cubes of one side: the shared step of voxel
//! down-sampling and grid DBSCAN. Cubes are keyed by their integer
//! coordinates from the cloud's lower corner, packed into a `u64` in
//! mixed radix (`(x · ny + y) · nz + z`, so keys use only the bits the
//! cloud's extent needs), and points are sorted by key with a radix sort
//! (passes of up to 12 bits, two on the bench's clouds), so each cube's
//! points are one run, in their own order within it.

use crate::error::{Error, Result};
use phalanx_math::na::Point3;

/// Cubes per axis at most: 2²¹, so three coordinates pack into 63 bits.
pub(crate) const MAX_CELLS_PER_AXIS: u64 = 1 << 21;

/// The cubes of a cloud.
#[derive(Debug)]
pub(crate) struct CellKeys {
    /// Point indices sorted by cube key.
    pub(crate) order: Vec<usize>,
    /// Start of each cube's run in `order`, plus `order.len()` at the end.
    pub(crate) starts: Vec<usize>,
    /// The key of each cube, ascending.
    pub(crate) keys: Vec<u64>,
    /// Cubes along each axis.
    dims: [u64; 3],
}

impl CellKeys {
    /// Bins `points` (finite) into cubes of `side`; `None` for no points.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] (named `name`) for a side that is not
    /// positive and finite; [`Error::TooLarge`] when the points span more
    /// than 2²¹ cubes along an axis.
    pub(crate) fn new(
        points: &[Point3<f64>],
        side: f64,
        name: &'static str,
    ) -> Result<Option<Self>> {
        phalanx_math::check::positive(name, side)?;
        let Some(bounds) = crate::bbox::Aabb::of(points) else {
            return Ok(None);
        };
        let origin = bounds.min();
        let span = bounds.max() - origin;
        let widest = span.max() / side;
        if widest.is_nan() || widest >= (MAX_CELLS_PER_AXIS - 1) as f64 {
            return Err(Error::TooLarge {
                what: "grid cells along an axis",
                requested: if widest.is_finite() {
                    widest as u128
                } else {
                    u128::MAX
                },
                cap: MAX_CELLS_PER_AXIS as usize,
            });
        }
        let dims =
            [span.x, span.y, span.z].map(|v| ((v / side) as u64).min(MAX_CELLS_PER_AXIS - 1) + 1);
        let key_of = |p: &Point3<f64>| {
            let c = (p - origin) / side;
            let axis = |v: f64, n: u64| (v.max(0.0) as u64).min(n - 1);
            (axis(c.x, dims[0]) * dims[1] + axis(c.y, dims[1])) * dims[2] + axis(c.z, dims[2])
        };
        // (key, index) pairs sorted together: one contiguous sort, no
        // lookups while sorting.
        let mut pairs: Vec<(u64, usize)> = points.iter().map(key_of).zip(0..).collect();
        radix_sort(&mut pairs, dims[0] * dims[1] * dims[2] - 1);
        let mut starts = Vec::new();
        let mut keys = Vec::new();
        for (at, &(key, _)) in pairs.iter().enumerate() {
            if keys.last() != Some(&key) {
                keys.push(key);
                starts.push(at);
            }
        }
        starts.push(pairs.len());
        let order: Vec<usize> = pairs.into_iter().map(|(_, i)| i).collect();
        Ok(Some(Self {
            order,
            starts,
            keys,
            dims,
        }))
    }

    /// Number of occupied cubes.
    pub(crate) fn cells(&self) -> usize {
        self.keys.len()
    }

    /// The point indices of cube `c`.
    pub(crate) fn members(&self, c: usize) -> &[usize] {
        &self.order[self.starts[c]..self.starts[c + 1]]
    }

    /// Each cube's point indices, in key order.
    pub(crate) fn groups(&self) -> impl Iterator<Item = &[usize]> {
        (0..self.cells()).map(|c| self.members(c))
    }

    /// The cube at integer offset `d` from cube `c`, if occupied.
    pub(crate) fn neighbour(&self, c: usize, d: [i64; 3]) -> Option<usize> {
        let key = self.keys[c];
        let [_, ny, nz] = self.dims;
        let coord = [key / (ny * nz), key / nz % ny, key % nz];
        let mut packed = 0u64;
        for ((v, dv), n) in coord.into_iter().zip(d).zip(self.dims) {
            let moved = v as i64 + dv;
            if moved < 0 || moved >= n as i64 {
                return None;
            }
            packed = packed * n + moved as u64;
        }
        self.keys.binary_search(&packed).ok()
    }
}

/// Sorts `pairs` by key, stably (equal keys keep their order), for keys
/// up to `max_key`: least significant digit first, as few passes of at
/// most 12 bits as the largest key needs.
fn radix_sort(pairs: &mut Vec<(u64, usize)>, max_key: u64) {
    let bits = u64::BITS - max_key.leading_zeros();
    if bits == 0 {
        // Every key is 0.
        return;
    }
    // Digits of at most 12 bits, as few passes as that allows.
    let passes = bits.div_ceil(12);
    let width = bits.div_ceil(passes);
    let mask = (1u64 << width) - 1;
    let mut sorted = vec![(0u64, 0usize); pairs.len()];
    let mut next = vec![0usize; 1 << width];
    for shift in (0..bits).step_by(width as usize) {
        let digit = |key: u64| ((key >> shift) & mask) as usize;
        next.fill(0);
        for &(key, _) in pairs.iter() {
            next[digit(key)] += 1;
        }
        let mut at = 0;
        for slot in &mut next {
            (*slot, at) = (at, at + *slot);
        }
        for &pair in pairs.iter() {
            let d = digit(pair.0);
            sorted[next[d]] = pair;
            next[d] += 1;
        }
        core::mem::swap(pairs, &mut sorted);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The radix sort orders as a stable sort by key does, for keys of
        /// no bits (one cube) to the full 63.
        #[test]
        fn radix_sort_is_a_stable_sort_by_key(
            keys in proptest::collection::vec(any::<u64>(), 0..300),
            bits in 0u32..64,
        ) {
            let max_key = (1u64 << bits) - 1;
            let mut pairs: Vec<(u64, usize)> = keys.iter().map(|k| k & max_key).zip(0..).collect();
            let mut want = pairs.clone();
            want.sort_by_key(|p| p.0);
            radix_sort(&mut pairs, max_key);
            prop_assert_eq!(pairs, want);
        }
    }

    #[test]
    fn neighbours_across_the_packed_axes() {
        let points: Vec<Point3<f64>> = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [0.0, 0.0, 3.0],
            [1.0, 2.0, 3.0],
        ]
        .iter()
        .map(|p| Point3::new(p[0], p[1], p[2]))
        .collect();
        let grid = CellKeys::new(&points, 1.0, "side").unwrap().unwrap();
        assert_eq!(grid.cells(), 5);
        let origin = grid.neighbour(0, [0, 0, 0]).unwrap();
        assert_eq!(grid.members(origin), &[0]);
        let corner = grid.neighbour(origin, [1, 2, 3]).unwrap();
        assert_eq!(grid.members(corner), &[4]);
        assert!(grid.neighbour(corner, [-1, 0, 0]).is_none());
        assert_eq!(
            grid.members(grid.neighbour(origin, [0, 2, 0]).unwrap()),
            &[2]
        );
        assert!(grid.neighbour(origin, [-1, 0, 0]).is_none());
        assert!(grid.neighbour(corner, [0, 0, 1]).is_none());
        assert!(grid.neighbour(origin, [0, 1, 0]).is_none());
        assert_eq!(
            grid.members(grid.neighbour(origin, [0, 0, 3]).unwrap()),
            &[3]
        );
    }
}
