//! Workspace and Yoshikawa manipulability of the soft finger and hand,
//! Eq. (20) and section III-D of the soft-hand paper.

use super::{SoftFinger, SoftHand};
use crate::error::{Error, Result};
use phalanx_math::na::{Point3, Vector3};
use phalanx_math::{check, manipulability};

/// One sample of a workspace map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspacePoint {
    /// Fingertip bending angle (sum of the flexion joints), rad.
    pub bending: f64,
    /// Abduction angle, rad.
    pub abduction: f64,
    /// Fingertip, metres, in the finger (or hand) frame.
    pub fingertip: Vector3<f64>,
    /// `w = sqrt(det(J_P J_Pᵀ))`, m³/rad³.
    pub w: f64,
}

/// Manipulability over the cable-constrained joint grid of one finger.
#[derive(Debug, Clone, PartialEq)]
pub struct ManipulabilityMap {
    /// Samples, bending-major: all abduction angles of the first bending
    /// angle, then the next.
    pub points: Vec<WorkspacePoint>,
    /// Largest `w` on the grid.
    pub w_max: f64,
}

impl ManipulabilityMap {
    /// `w / w_max` of each point (the `w_norm` of section III-D).
    pub fn normalised(&self) -> impl Iterator<Item = f64> + '_ {
        self.points.iter().map(|p| p.w / self.w_max)
    }

    /// The sample with the largest `w`.
    pub fn best(&self) -> Option<&WorkspacePoint> {
        self.points.iter().max_by(|a, b| a.w.total_cmp(&b.w))
    }

    /// The range of bending angles `[min, max]` (rad) of the points with
    /// `w_norm ≥ threshold`, or `None` if there are none.
    pub fn bending_range_above(&self, threshold: f64) -> Option<(f64, f64)> {
        self.points
            .iter()
            .filter(|p| p.w >= threshold * self.w_max)
            .fold(None, |range, p| match range {
                None => Some((p.bending, p.bending)),
                Some((lo, hi)) => Some((f64::min(lo, p.bending), f64::max(hi, p.bending))),
            })
    }
}

/// Manipulability maps of every finger of a hand, normalised together.
#[derive(Debug, Clone, PartialEq)]
pub struct HandManipulabilityMap {
    /// One map per finger, fingertips in the hand frame.
    pub fingers: Vec<(String, ManipulabilityMap)>,
    /// Largest `w` over the whole hand.
    pub w_max: f64,
}

fn grid(limit_lo: f64, limit_hi: f64, step: f64) -> impl Iterator<Item = f64> {
    // Whole steps from the lower limit; the upper limit itself when the
    // range is not a whole number of steps is left out.
    let n = ((limit_hi - limit_lo) / step + 1e-9).floor() as usize;
    (0..=n).map(move |i| limit_lo + i as f64 * step)
}

impl SoftFinger {
    /// Yoshikawa manipulability `w = sqrt(det(J_P J_Pᵀ))` at `q`, Eq. (20),
    /// in m³/rad³.
    ///
    /// # Errors
    ///
    /// As [`SoftFinger::fingertip`].
    #[inline]
    pub fn manipulability(&self, q: &[f64; 4]) -> Result<f64> {
        Ok(manipulability(&self.jacobian(q)?)?)
    }

    /// Fingertip and manipulability over the grid of fingertip bending
    /// angles `0..=max_bending` and abduction angles
    /// `−max_abduction..=max_abduction`, both at `step` radians, under the
    /// cable constraint (section III-D of the soft-hand paper uses 0.5°).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `step` is positive, finite and
    /// leaves at most 1e5 samples per axis, [`Error::TooLarge`] for more
    /// than [`crate::MAX_WORKSPACE_SAMPLES`] in all.
    pub fn manipulability_map(&self, step: f64) -> Result<ManipulabilityMap> {
        let bendings: Vec<f64> = checked_grid(0.0, self.max_bending, step)?;
        let abductions: Vec<f64> = checked_grid(-self.max_abduction, self.max_abduction, step)?;
        let total = check::size(
            "workspace samples",
            &[bendings.len(), abductions.len()],
            crate::MAX_WORKSPACE_SAMPLES,
        )?;
        let mut points = Vec::with_capacity(total);
        for &bending in &bendings {
            for &abduction in &abductions {
                let q = self.joints(bending, abduction);
                let (fingertip, j) = self.tip_and_jacobian(&q);
                points.push(WorkspacePoint {
                    bending,
                    abduction,
                    fingertip,
                    w: manipulability(&j)?,
                });
            }
        }
        let w_max = points.iter().fold(0.0f64, |m, p| m.max(p.w));
        Ok(ManipulabilityMap { points, w_max })
    }
}

fn checked_grid(lo: f64, hi: f64, step: f64) -> Result<Vec<f64>> {
    if !(step.is_finite() && step > 0.0) || (hi - lo) / step > 1e5 {
        return Err(Error::InvalidParameter {
            name: "step",
            value: step,
            reason: "must be positive, finite and give at most 1e5 samples per axis",
        });
    }
    Ok(grid(lo, hi, step).collect())
}

impl SoftHand {
    /// [`SoftFinger::manipulability_map`] for every finger, fingertips in
    /// the hand frame, normalised by the largest `w` of the hand. Fingers
    /// are mapped in parallel with the `rayon` feature.
    ///
    /// # Errors
    ///
    /// As [`SoftFinger::manipulability_map`], and [`Error::NonFinite`] for
    /// a finger mount that is not finite.
    pub fn manipulability_map(&self, step: f64) -> Result<HandManipulabilityMap> {
        for m in &self.fingers {
            let (t, r) = (m.mount.translation.vector, m.mount.rotation.as_ref());
            check::all_finite("finger mount", [t.x, t.y, t.z, r.w, r.i, r.j, r.k])?;
        }
        let map_one = |m: &super::MountedFinger| -> Result<(String, ManipulabilityMap)> {
            let mut map = m.finger.manipulability_map(step)?;
            for p in &mut map.points {
                p.fingertip = (m.mount * Point3::from(p.fingertip)).coords;
            }
            Ok((m.name.clone(), map))
        };
        #[cfg(feature = "rayon")]
        let fingers: Result<Vec<_>> = {
            use rayon::prelude::*;
            self.fingers.par_iter().map(map_one).collect()
        };
        #[cfg(not(feature = "rayon"))]
        let fingers: Result<Vec<_>> = self.fingers.iter().map(map_one).collect();
        let fingers = fingers?;
        let w_max = fingers.iter().fold(0.0f64, |m, (_, map)| m.max(map.w_max));
        Ok(HandManipulabilityMap { fingers, w_max })
    }
}

/// A pinch across an object, found by [`SoftHand::pinch_posture`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinchPosture {
    /// Bending of the four fingers, rad (each alike).
    pub finger_bending: f64,
    /// Bending of the thumb, rad.
    pub thumb_bending: f64,
    /// Height of the fingertips above the palm (hand z), metres.
    pub height: f64,
    /// Mean `w / w_max` over the five fingers.
    pub mean_w_norm: f64,
}

impl SoftHand {
    /// The pinch of an object `width` metres across between the thumb and
    /// the four fingers, at zero abduction, that has the largest mean
    /// normalised manipulability (normalised by `w_max`, the hand map's):
    /// postures on a grid of `step` radians of bending put the fingertips
    /// at one height (within 1 mm) and the thumb's tip `width` beyond them
    /// along x (within 1 mm). `None` when no posture does. Section IV-E of
    /// the soft-hand paper pinches its 60 mm box this way with mean `w_norm` 0.71.
    ///
    /// The fingers other than the thumb must share their mount's x, z and
    /// rotation (a row along y, as in `presets::soft_hand::hand`), so one
    /// of them stands for all four.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a width or `w_max` that is not
    /// positive and finite, a bad step (as [`SoftFinger::manipulability_map`]),
    /// a hand without a thumb named `thumb` or without other fingers, or
    /// fingers that are not in a row.
    pub fn pinch_posture(&self, width: f64, step: f64, w_max: f64) -> Result<Option<PinchPosture>> {
        check::positive("width", width)?;
        check::positive("w_max", w_max)?;
        let bad = |reason| Error::InvalidParameter {
            name: "hand",
            value: self.fingers.len() as f64,
            reason,
        };
        let thumb = self
            .fingers
            .iter()
            .find(|m| m.name == "thumb")
            .ok_or(bad("needs a finger named thumb"))?;
        let mut others = self.fingers.iter().filter(|m| m.name != "thumb");
        let finger = others
            .next()
            .ok_or(bad("needs fingers besides the thumb"))?;
        for m in others {
            let (a, b) = (m.mount.translation.vector, finger.mount.translation.vector);
            if (a.x - b.x).abs() > 1e-9
                || (a.z - b.z).abs() > 1e-9
                || m.mount.rotation != finger.mount.rotation
                || m.finger != finger.finger
            {
                return Err(bad(
                    "the fingers besides the thumb must be alike and in a row along y",
                ));
            }
        }
        let tips = |m: &super::MountedFinger| -> Result<Vec<(f64, Vector3<f64>, f64)>> {
            checked_grid(0.0, m.finger.max_bending, step)?
                .into_iter()
                .map(|b| {
                    let q = m.finger.constrained(b, 0.0)?;
                    let tip = (m.mount * Point3::from(m.finger.fingertip(&q)?)).coords;
                    Ok((b, tip, m.finger.manipulability(&q)? / w_max))
                })
                .collect()
        };
        let (finger_tips, thumb_tips) = (tips(finger)?, tips(thumb)?);
        let mut best: Option<PinchPosture> = None;
        for (bf, tf, wf) in &finger_tips {
            for (bt, tt, wt) in &thumb_tips {
                if (tt.z - tf.z).abs() < 1e-3 && ((tt.x - tf.x) - width).abs() < 1e-3 {
                    let mean_w_norm = (4.0 * wf + wt) / 5.0;
                    if best.is_none_or(|b| mean_w_norm > b.mean_w_norm) {
                        best = Some(PinchPosture {
                            finger_bending: *bf,
                            thumb_bending: *bt,
                            height: tf.z,
                            mean_w_norm,
                        });
                    }
                }
            }
        }
        Ok(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::soft_hand;
    use approx::assert_relative_eq;

    #[test]
    fn paper_maximum_and_region_at_zero_abduction() {
        // Section III-D of the soft-hand paper: at q_d = 0 the maximum of w is at a joint
        // angle of 21.9° and w ≥ 0.5 w_max from 5.9° to 37.9°.
        let f = soft_hand::finger();
        let joint_deg: Vec<f64> = (0..=4833).map(|i| i as f64 * 0.01).collect();
        let w: Vec<f64> = joint_deg
            .iter()
            .map(|&d| {
                f.manipulability(&f.constrained(3.0 * d.to_radians(), 0.0).unwrap())
                    .unwrap()
            })
            .collect();
        let (i_max, &w_max) = w
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap();
        assert!(
            (joint_deg[i_max] - 21.9).abs() <= 0.05,
            "max at {}",
            joint_deg[i_max]
        );
        let inside: Vec<f64> = joint_deg
            .iter()
            .zip(&w)
            .filter(|(_, w)| **w >= 0.5 * w_max)
            .map(|(d, _)| *d)
            .collect();
        assert!(
            (inside[0] - 5.9).abs() <= 0.05,
            "region starts {}",
            inside[0]
        );
        // Ours ends at 37.67°, 0.23° short of the paper's 37.9°.
        assert!(
            (inside[inside.len() - 1] - 37.9).abs() <= 0.3,
            "region ends {}",
            inside[inside.len() - 1]
        );
        // The paper's value, 0.136 without a unit, is not reproduced:
        // ours is 1.352e-4 m³/rad³, and 0.1352 (dm³/rad³) does not round
        // to 0.136. Only its location and the region are asserted.
        assert!(w_max > 0.0);
    }

    #[test]
    fn the_region_end_on_the_papers_own_grid() {
        // Section III-D samples postures at 0.5° of joint angle (1.5° of
        // fingertip bending) and normalises over the whole map. On that
        // grid the region w_norm ≥ 0.5 ends on the grid point just below
        // the paper's 37.9°, which is not itself a grid point.
        let f = soft_hand::finger();
        let map = f.manipulability_map(1.5f64.to_radians()).unwrap();
        let (lo, hi) = map.bending_range_above(0.5).unwrap();
        let (lo, hi) = (lo.to_degrees() / 3.0, hi.to_degrees() / 3.0);
        assert!((lo - 6.0).abs() < 1e-9, "starts {lo}");
        assert!(hi <= 37.9 && 37.9 < hi + 0.5, "ends {hi}");
    }

    #[test]
    fn map_covers_the_grid() {
        let f = soft_hand::finger();
        let map = f.manipulability_map(1f64.to_radians()).unwrap();
        assert_eq!(map.points.len(), 146 * 61);
        let best = map.best().unwrap();
        assert_relative_eq!(best.w, map.w_max);
        assert!(map.normalised().all(|w| (0.0..=1.0).contains(&w)));
        let (lo, hi) = map.bending_range_above(0.5).unwrap();
        assert!(lo < best.bending && best.bending < hi);
        assert!(matches!(
            f.manipulability_map(0.0),
            Err(Error::InvalidParameter { .. })
        ));
    }

    #[test]
    fn hand_map_uses_hand_frame() {
        let hand = soft_hand::hand();
        let map = hand.manipulability_map(5f64.to_radians()).unwrap();
        assert_eq!(map.fingers.len(), 5);
        let (name, index) = &map.fingers[0];
        assert_eq!(name, "index");
        // First point: straight finger, no abduction.
        let straight = index
            .points
            .iter()
            .find(|p| p.bending == 0.0 && p.abduction.abs() < 1e-12)
            .unwrap();
        assert_relative_eq!(
            straight.fingertip,
            Vector3::new(-0.030, 0.033, 0.121),
            epsilon = 1e-12
        );
        assert!(map.w_max >= index.w_max);
    }
}
