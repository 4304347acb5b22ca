//! Servos on a robot hand's joints: each servo's pulse a straight line of
//! one joint's position, so that a URDF hand whose joints come from
//! `phalanx retarget` drives a servo board.
//!
//! ```
//! use phalanx_io::{JointServo, JointServos};
//! // One servo closing an Allegro index knuckle: 0 rad at 1000 µs,
//! // 1.6 rad at 2000 µs.
//! let servo = JointServo {
//!     joint: "joint_1.0".into(),
//!     joint_range: [0.0, 1.6],
//!     pulse_us: [1000, 2000],
//!     safe_us: None,
//! };
//! let servos = JointServos::new(&[servo], &["joint_0.0", "joint_1.0"])?;
//! assert_eq!(servos.limits_us(), [(1000, 2000)]);
//! assert_eq!(servos.safe_us(), [1000]); // the pulse at the position nearest 0
//! let mut pulses = [0.0];
//! servos.pulses_into(&[0.3, 0.8], &mut pulses)?;
//! assert_eq!(pulses, [1500.0]);
//! servos.pulses_into(&[0.0, 7.0], &mut pulses)?; // past the range: its end
//! assert_eq!(pulses, [2000.0]);
//! # Ok::<(), phalanx_io::Error>(())
//! ```

use crate::error::{Error, Result};
use phalanx_wire::servo::MAX_CHANNELS;
use serde::Deserialize;

/// The largest joint position a servo's range may name, rad or m: far
/// past any joint, small enough that spans and products stay finite.
pub const MAX_JOINT_POSITION: f64 = 1e4;

/// One servo of a profile's `[[retarget.servos]]`: the joint it moves and
/// its pulse at two positions of that joint. Entries are channels 0, 1, …
/// of the board, in order.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointServo {
    /// The URDF joint's name.
    pub joint: String,
    /// Two positions of the joint, radians (metres for a prismatic joint).
    /// Between them the pulse is a straight line; past them it stays at
    /// the nearer end.
    pub joint_range: [f64; 2],
    /// The pulses at those two positions, µs: the servo's limits. The
    /// first may be the larger, for a servo mounted the other way.
    pub pulse_us: [u16; 2],
    /// The pulse held until the first frame, µs; by default the pulse at
    /// the joint position nearest 0 (a URDF hand's zero pose is most often
    /// its open hand).
    pub safe_us: Option<u16>,
}

/// A profile's servos, each tied to the index of its joint among the
/// retargeter's joints: joint positions in, pulses out, every pulse
/// inside its servo's limits.
#[derive(Debug, Clone, PartialEq)]
pub struct JointServos {
    /// The joint of each servo, as an index into the positions.
    joint: Vec<usize>,
    /// Each servo's joint range, low end first, and the pulses there.
    line: Vec<([f64; 2], [f64; 2])>,
    limits: Vec<(u16, u16)>,
    safe: Vec<u16>,
    joints: usize,
}

/// Checks `servos` as a profile holds them, before any URDF is read: the
/// errors of [`JointServos::new`] but the joints' names.
pub(crate) fn check(servos: &[JointServo]) -> Result<()> {
    if servos.is_empty() || servos.len() > MAX_CHANNELS {
        return Err(Error::Setting {
            key: "retarget.servos".into(),
            reason: format!(
                "{} servos: a board drives 1 to {MAX_CHANNELS}",
                servos.len()
            ),
        });
    }
    for (k, s) in servos.iter().enumerate() {
        let bad = |field: &str, reason: String| Error::Setting {
            key: format!("retarget.servos[{k}].{field} ({})", s.joint),
            reason,
        };
        let [a, b] = s.joint_range;
        if !(a.abs() <= MAX_JOINT_POSITION && b.abs() <= MAX_JOINT_POSITION) || a == b {
            return Err(bad(
                "joint_range",
                format!(
                    "[{a}, {b}]: two different positions within ±{MAX_JOINT_POSITION} (rad or m)"
                ),
            ));
        }
        let [p, q] = s.pulse_us;
        if p == q {
            return Err(bad(
                "pulse_us",
                format!("[{p}, {q}]: the two pulses must differ"),
            ));
        }
        if let Some(safe) = s.safe_us
            && !(p.min(q)..=p.max(q)).contains(&safe)
        {
            return Err(bad(
                "safe_us",
                format!("{safe}: outside the servo's pulses [{p}, {q}]"),
            ));
        }
    }
    Ok(())
}

impl JointServos {
    /// `servos` on the joints called `joints`, in the order their
    /// positions will come.
    ///
    /// # Errors
    ///
    /// [`Error::Setting`] naming the entry: none or more than
    /// [`MAX_CHANNELS`] servos, a joint range that is not two different
    /// finite positions within ±[`MAX_JOINT_POSITION`], two equal pulses,
    /// a safe pulse outside them, or a joint not among `joints` (listing
    /// them) or driven by two servos.
    pub fn new(servos: &[JointServo], joints: &[&str]) -> Result<Self> {
        check(servos)?;
        let mut joint = Vec::with_capacity(servos.len());
        for (k, s) in servos.iter().enumerate() {
            let key = || format!("retarget.servos[{k}].joint");
            let at = joints
                .iter()
                .position(|&j| j == s.joint)
                .ok_or_else(|| Error::Setting {
                    key: key(),
                    reason: format!(
                        "{:?} is not a moving joint of the hand: {}",
                        s.joint,
                        joints.join(", ")
                    ),
                })?;
            if let Some(first) = joint.iter().position(|&j| j == at) {
                return Err(Error::Setting {
                    key: key(),
                    reason: format!("{:?} already has servo {first}", s.joint),
                });
            }
            joint.push(at);
        }
        let line: Vec<([f64; 2], [f64; 2])> = servos
            .iter()
            .map(|s| {
                let [a, b] = s.joint_range;
                let [p, q] = s.pulse_us.map(f64::from);
                if a < b {
                    ([a, b], [p, q])
                } else {
                    ([b, a], [q, p])
                }
            })
            .collect();
        let limits = servos
            .iter()
            .map(|s| {
                let [p, q] = s.pulse_us;
                (p.min(q), p.max(q))
            })
            .collect();
        let safe = servos
            .iter()
            .zip(&line)
            .map(|(s, l)| s.safe_us.unwrap_or_else(|| pulse(l, 0.0).round() as u16))
            .collect();
        Ok(Self {
            joint,
            line,
            limits,
            safe,
            joints: joints.len(),
        })
    }

    /// Each servo's pulse limits, µs, for the [`crate::ServoBridge`].
    pub fn limits_us(&self) -> &[(u16, u16)] {
        &self.limits
    }

    /// Each servo's pulse until the first frame, µs.
    pub fn safe_us(&self) -> &[u16] {
        &self.safe
    }

    /// The pulse of each servo, µs, from the positions of all the joints
    /// (as many as were named to [`JointServos::new`]). A position that is
    /// not a number gives a NaN pulse, which the bridge turns into the
    /// channel's last one.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for another number of positions or
    /// pulses.
    pub fn pulses_into(&self, positions: &[f64], pulses: &mut [f64]) -> Result<()> {
        phalanx_math::check::same_len("joint positions", self.joints, positions.len())?;
        phalanx_math::check::same_len("servo pulses", self.joint.len(), pulses.len())?;
        for ((out, &j), line) in pulses.iter_mut().zip(&self.joint).zip(&self.line) {
            *out = pulse(line, positions[j]);
        }
        Ok(())
    }
}

/// The pulse of a servo's line at joint position `x`, clamped into its
/// range; NaN for NaN.
fn pulse(([a, b], [p, q]): &([f64; 2], [f64; 2]), x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    p + t * (q - p)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn servo(joint: &str, range: [f64; 2], pulses: [u16; 2]) -> JointServo {
        JointServo {
            joint: joint.into(),
            joint_range: range,
            pulse_us: pulses,
            safe_us: None,
        }
    }

    #[test]
    fn a_reversed_servo_runs_the_other_way_and_stays_in_its_limits() {
        // Mounted the other way: the joint's upper end at the small pulse.
        let s = JointServos::new(&[servo("b", [-0.5, 1.5], [2300, 700])], &["a", "b"]).unwrap();
        assert_eq!(s.limits_us(), [(700, 2300)]);
        // 0 rad is a quarter of the way from -0.5 to 1.5: 2300 - 400.
        assert_eq!(s.safe_us(), [1900]);
        let mut p = [0.0];
        for (x, want) in [
            (1.0, 1100.0),
            (-0.5, 2300.0),
            (1.5, 700.0),
            (1e308, 700.0),
            (f64::NEG_INFINITY, 2300.0),
        ] {
            s.pulses_into(&[9.0, x], &mut p).unwrap();
            assert!((p[0] - want).abs() < 1e-9, "{x}: {} against {want}", p[0]);
        }
        s.pulses_into(&[0.0, f64::NAN], &mut p).unwrap();
        assert!(p[0].is_nan(), "a lost position is the bridge's to hold");
    }

    #[test]
    fn servos_follow_their_own_joints_in_channel_order() {
        let servos = [
            servo("c", [0.0, 1.0], [1000, 2000]),
            JointServo {
                safe_us: Some(1234),
                ..servo("a", [0.0, 0.02], [500, 1500])
            },
        ];
        let s = JointServos::new(&servos, &["a", "b", "c"]).unwrap();
        assert_eq!(s.safe_us(), [1000, 1234]);
        let mut p = [0.0; 2];
        s.pulses_into(&[0.01, 0.7, 0.25], &mut p).unwrap();
        assert_eq!(p, [1250.0, 1000.0]);
        assert!(s.pulses_into(&[0.0; 2], &mut p).is_err());
        assert!(s.pulses_into(&[0.0; 3], &mut [0.0; 3]).is_err());
    }

    #[test]
    fn impossible_servos_are_refused_by_entry_and_reason() {
        let refused = |servos: &[JointServo]| {
            JointServos::new(servos, &["a", "b"])
                .unwrap_err()
                .to_string()
        };
        let ok = servo("a", [0.0, 1.0], [1000, 2000]);
        assert!(refused(&[]).contains("0 servos"));
        assert!(refused(&vec![ok.clone(); 17]).contains("17 servos"));
        // A full board, 16 servos on 16 joints, is fine.
        let names: Vec<String> = (0..16).map(|k| format!("j{k}")).collect();
        let joints: Vec<&str> = names.iter().map(String::as_str).collect();
        let full: Vec<JointServo> = joints
            .iter()
            .map(|j| servo(j, [0.0, 1.0], [1000, 2000]))
            .collect();
        assert_eq!(
            JointServos::new(&full, &joints).unwrap().limits_us().len(),
            16
        );
        let e = refused(&[ok.clone(), servo("z", [0.0, 1.0], [1000, 2000])]);
        assert!(e.contains("servos[1].joint") && e.contains("a, b"), "{e}");
        let e = refused(&[ok.clone(), ok.clone()]);
        assert!(e.contains("already has servo 0"), "{e}");
        for range in [
            [0.0, 0.0],
            [0.0, f64::NAN],
            [f64::INFINITY, 0.0],
            [0.0, 2e4],
        ] {
            let e = refused(&[servo("b", range, [1000, 2000])]);
            assert!(e.contains("servos[0].joint_range (b)"), "{e}");
        }
        let e = refused(&[servo("a", [0.0, 1.0], [1500, 1500])]);
        assert!(e.contains("pulse_us"), "{e}");
        for safe in [999, 2001] {
            let e = refused(&[JointServo {
                safe_us: Some(safe),
                ..ok.clone()
            }]);
            assert!(
                e.contains("safe_us") && e.contains(&safe.to_string()),
                "{e}"
            );
        }
    }
}
