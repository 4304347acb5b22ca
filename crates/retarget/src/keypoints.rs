//! The human hand as 21 keypoints in MediaPipe's order.

use crate::error::Result;
use phalanx_math::check;
use phalanx_math::na::Vector3;

/// Keypoints of one hand.
pub const KEYPOINTS: usize = 21;

/// The keypoints' names in MediaPipe's order: the wrist, then for the
/// thumb cmc, mcp, ip, tip and for each finger mcp, pip, dip, tip (index,
/// middle, ring, little).
pub const KEYPOINT_NAMES: [&str; KEYPOINTS] = [
    "wrist",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_ip",
    "thumb_tip",
    "index_mcp",
    "index_pip",
    "index_dip",
    "index_tip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "middle_tip",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "ring_tip",
    "little_mcp",
    "little_pip",
    "little_dip",
    "little_tip",
];

/// The wrist's index.
pub const WRIST: usize = 0;

/// The fingertips' indices, thumb to little.
pub const TIPS: [usize; 5] = [4, 8, 12, 16, 20];

/// One frame of a human hand: 21 points in metres, in the hand frame
/// (wrist at the origin; the frame of dex-retargeting's detector, in which
/// its configs and the shared sequences are written).
///
/// A frame may hold NaN or infinite values (a tracker that lost the
/// hand); [`HandKeypoints::is_finite`] tells, and a retargeter holds its
/// last answer for such a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandKeypoints {
    points: [Vector3<f64>; KEYPOINTS],
}

impl HandKeypoints {
    /// A frame from 63 numbers: x, y, z of each keypoint in order.
    ///
    /// ```
    /// use phalanx_retarget::{HandKeypoints, TIPS};
    /// let mut row = [0.0; 63];
    /// row[3 * TIPS[1] + 1] = 0.15; // the index tip 15 cm along y
    /// let hand = HandKeypoints::from_slice(&row)?;
    /// assert_eq!(hand.point(TIPS[1]).y, 0.15);
    /// # Ok::<(), phalanx_retarget::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] for other than 63 numbers.
    pub fn from_slice(values: &[f64]) -> Result<Self> {
        check::same_len("keypoint values (21 × xyz)", 3 * KEYPOINTS, values.len())?;
        Ok(Self {
            points: core::array::from_fn(|k| {
                Vector3::new(values[3 * k], values[3 * k + 1], values[3 * k + 2])
            }),
        })
    }

    /// A frame from its points.
    pub fn from_points(points: [Vector3<f64>; KEYPOINTS]) -> Self {
        Self { points }
    }

    /// Keypoint `k` (0 to 20); the wrist for an index past the last.
    pub fn point(&self, k: usize) -> Vector3<f64> {
        self.points.get(k).copied().unwrap_or(self.points[WRIST])
    }

    /// All 21 points.
    pub fn points(&self) -> &[Vector3<f64>; KEYPOINTS] {
        &self.points
    }

    /// Whether every coordinate is finite and the hand spans at most a
    /// kilometre (larger values are a tracker's garbage, and their
    /// squares would overflow).
    pub fn is_finite(&self) -> bool {
        self.points
            .iter()
            .all(|p| p.iter().all(|v| v.is_finite() && v.abs() <= 1e3))
    }
}
