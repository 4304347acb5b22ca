//! The human hand as 21 keypoints in MediaPipe's order.

use crate::error::{Error, Result};
use phalanx_math::check;
use phalanx_math::na::{Matrix3, Vector3};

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

/// The index and middle knuckles (mcp), which with the wrist fix the
/// hand frame.
const INDEX_MCP: usize = 5;
const MIDDLE_MCP: usize = 9;

/// Which hand the keypoints are of; it fixes the sign of the hand frame's
/// y axis, so a left hand's frame is the mirror image of a right's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Handedness {
    /// A right hand: y points from the middle knuckle toward the index.
    Right,
    /// A left hand: y points from the index knuckle toward the middle.
    Left,
}

/// One frame of a human hand: 21 points in metres, in the **hand frame**,
/// the frame of dex-retargeting's detector, in which its configs and the
/// shared sequences are written:
///
/// - the origin is the wrist;
/// - z points from the wrist to the middle knuckle (mcp);
/// - y lies in the plane of the wrist and the index and middle knuckles,
///   across the palm, toward the index for a right hand (away from it for
///   a left hand);
/// - x = y × z, out of the palm: bending fingers curl toward +x.
///
/// [`HandKeypoints::from_camera`] puts a tracker's keypoints in any frame
/// (a camera's, a headset's) into this one.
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

    /// A frame from keypoints in any frame (a camera's, metres): moved so
    /// the wrist is the origin and turned into the hand frame, as
    /// dex-retargeting's detector does with MediaPipe's world landmarks.
    /// Only directions are used, so the tracker's frame may be any
    /// rotation and translation of the hand's.
    ///
    /// ```
    /// use phalanx_retarget::{Handedness, HandKeypoints};
    /// use phalanx_math::na::Vector3;
    /// // A right hand 40 cm in front of a camera, fingers along the
    /// // camera's -y, the index knuckle toward -x: its palm faces +z.
    /// let mut points = [Vector3::new(0.0, 0.0, 0.4); 21];
    /// points[5] = Vector3::new(-0.025, -0.088, 0.4); // index mcp
    /// points[9] = Vector3::new(0.0, -0.092, 0.4); // middle mcp
    /// points[8] = Vector3::new(-0.03, -0.13, 0.45); // index tip, bent 5 cm
    /// let hand = HandKeypoints::from_camera(&points, Handedness::Right)?;
    /// assert!((hand.point(9) - Vector3::new(0.0, 0.0, 0.092)).norm() < 1e-12);
    /// let tip = hand.point(8);
    /// assert!((tip - Vector3::new(0.05, 0.03, 0.13)).norm() < 1e-12);
    /// # Ok::<(), phalanx_retarget::Error>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a point that is not finite or beyond a
    /// kilometre; [`Error::InvalidParameter`] when the wrist and the index
    /// and middle knuckles do not span a plane (closer than a micrometre
    /// to a line), which leaves the frame undefined.
    pub fn from_camera(points: &[Vector3<f64>; KEYPOINTS], hand: Handedness) -> Result<Self> {
        for (k, p) in points.iter().enumerate() {
            if let Some(&value) = p.iter().find(|v| !(v.is_finite() && v.abs() <= 1e3)) {
                return Err(Error::NonFinite {
                    what: "camera keypoint",
                    index: k,
                    value,
                });
            }
        }
        let wrist = points[WRIST];
        let up = points[MIDDLE_MCP] - wrist;
        let across = points[INDEX_MCP] - points[MIDDLE_MCP];
        let z = up.try_normalize(1e-6);
        let y = z.and_then(|z| (across - z * across.dot(&z)).try_normalize(1e-6));
        let (Some(z), Some(y)) = (z, y) else {
            return Err(Error::InvalidParameter {
                name: "keypoints",
                value: up.norm(),
                reason: "the wrist and the index and middle knuckles must span a plane",
            });
        };
        let y = match hand {
            Handedness::Right => y,
            Handedness::Left => -y,
        };
        // Rows are the hand axes in the tracker's frame.
        let to_hand = Matrix3::from_rows(&[y.cross(&z).transpose(), y.transpose(), z.transpose()]);
        Ok(Self {
            points: core::array::from_fn(|k| to_hand * (points[k] - wrist)),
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
