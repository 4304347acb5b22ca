//! Points binned into cubes of one side: the shared step of voxel
//! down-sampling and grid DBSCAN. Cubes are keyed by their integer
//! coordinates from the cloud's lower corner, packed into a `u64`, and
//! points are sorted by key, so each cube's points are one run.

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
        let key_of = |p: &Point3<f64>| {
            let c = (p - origin) / side;
            let axis = |v: f64| (v.max(0.0) as u64).min(MAX_CELLS_PER_AXIS - 1);
            (axis(c.x) << 42) | (axis(c.y) << 21) | axis(c.z)
        };
        // Sorting (key, index) pairs in place keeps the keys next to the
        // indices: one contiguous sort, no lookups while comparing.
        let mut pairs: Vec<(u64, usize)> = points.iter().map(key_of).zip(0..).collect();
        pairs.sort_unstable();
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
        let coord = [
            key >> 42,
            (key >> 21) & (MAX_CELLS_PER_AXIS - 1),
            key & (MAX_CELLS_PER_AXIS - 1),
        ];
        let mut packed = 0u64;
        for (v, dv) in coord.into_iter().zip(d) {
            let moved = v as i64 + dv;
            if moved < 0 || moved >= MAX_CELLS_PER_AXIS as i64 {
                return None;
            }
            packed = (packed << 21) | moved as u64;
        }
        self.keys.binary_search(&packed).ok()
    }
}
