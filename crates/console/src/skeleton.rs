//! The hand the page draws in 3-D: each finger a planar chain of TELESAR
//! V's finger (`phalanx_kinematics::presets::telesar::finger`, the TELESAR V paper),
//! its bases across the palm from the same preset, bent by the commands.
//!
//! A finger bends by the fraction of its curl output's electrical range
//! (`HandMapping::curl_output`; low end open, high end closed): the
//! knuckle over its range of flexion, the middle joint over its own, the
//! last joint coupled to it. It shows
//! whether a calibration opens and closes each finger before a robot is
//! connected; it is not any hand's exact geometry.

use phalanx_glove::HandMapping;
use phalanx_kinematics::presets::telesar;
use phalanx_math::Finger;

/// Points per finger: its base and the ends of its three phalanges.
pub const POINTS_PER_FINGER: usize = 4;

/// How far the finger bases sit from the wrist, metres.
const PALM_LENGTH: f64 = 0.085;

/// Finger joints of a hand commanded `values` (one per output of
/// `mapping`, in its unit) into `points`, thumb first, in the hand frame:
/// x across the palm towards the little finger, y from the wrist along the
/// fingers, z out of the palm (fingers bend towards +z).
pub fn fill(mapping: &HandMapping, values: &[f64], points: &mut Vec<[f64; 3]>) {
    let finger = phalanx_kinematics::presets::telesar::finger();
    let lengths = finger.lengths();
    let [(_, mcp_max), (_, pip_max)] = finger.limits();
    points.clear();
    for f in Finger::ALL {
        let bend = mapping
            .curl_output(f)
            .and_then(|k| {
                let (lo, hi) = mapping.outputs()[k].limits().electrical();
                let v = *values.get(k)?;
                (hi > lo && v.is_finite()).then(|| ((v - lo) / (hi - lo)).clamp(0.0, 1.0))
            })
            .unwrap_or(0.0);
        let angles = [
            bend * mcp_max,
            bend * pip_max,
            bend * pip_max * finger.coupling(),
        ];
        // The thumb leaves the palm's side, turned 50° towards the index.
        let (base, turn) = match f {
            Finger::Thumb => ([-0.035, 0.025, 0.0], 50f64.to_radians()),
            _ => ([telesar::base_of(f).z, PALM_LENGTH, 0.0], 0.0),
        };
        let (mut p, mut pitch) = (base, 0.0_f64);
        points.push(p);
        for (len, q) in lengths.iter().zip(angles) {
            pitch += q;
            let along = len * pitch.cos();
            p = [
                p[0] + along * turn.sin(),
                p[1] + along * turn.cos(),
                p[2] + len * pitch.sin(),
            ];
            points.push(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phalanx_glove::presets;

    /// The fingertips, thumb first, with every output at the low or the
    /// high end of its range.
    fn tips(mapping: &HandMapping, high: bool) -> Vec<[f64; 3]> {
        let values: Vec<f64> = mapping
            .outputs()
            .iter()
            .map(|o| {
                let (lo, hi) = o.limits().electrical();
                if high { hi } else { lo }
            })
            .collect();
        let mut points = Vec::new();
        fill(mapping, &values, &mut points);
        assert_eq!(points.len(), 5 * POINTS_PER_FINGER);
        points.chunks(POINTS_PER_FINGER).map(|f| f[3]).collect()
    }

    #[test]
    fn every_finger_of_the_inmoov_and_telesar_hands_closes() {
        for mapping in [presets::inmoov::mapping(), presets::telesar::mapping()] {
            let (open, closed) = (tips(&mapping, false), tips(&mapping, true));
            for (f, (o, c)) in open.iter().zip(&closed).enumerate() {
                // Open, the finger lies flat in the palm's plane; closed,
                // its tip has moved well out of it.
                assert!(o[2].abs() < 1e-12, "finger {f} is bent when open: {o:?}");
                let moved =
                    ((c[0] - o[0]).powi(2) + (c[1] - o[1]).powi(2) + (c[2] - o[2]).powi(2)).sqrt();
                assert!(
                    moved > 0.04,
                    "finger {f} hardly closes: its tip moved {moved} m"
                );
            }
        }
    }
}
