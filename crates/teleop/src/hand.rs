//! A hand mapping seen from both ends of the link: the operator turns its
//! commands into joint targets in radians, the robot turns the deadman's
//! command back into servo pulses, and both read the joint names, limits
//! and safe pose from the same profile.

use crate::deadman::DeadmanConfig;
use crate::error::Result;
use phalanx_glove::{Command, HandMapping, ServoSpec};
use phalanx_math::{AngleUnit, Deg, Limits, Rad};

/// The joints of a [`HandMapping`], in radians.
#[derive(Debug, Clone, PartialEq)]
pub struct HandJoints {
    names: Vec<String>,
    limits: Vec<Limits<Rad>>,
    safe: Vec<f64>,
    servos: Vec<Option<ServoSpec>>,
}

impl HandJoints {
    /// The mapping's outputs as joints: names, electrical limits and safe
    /// values converted to radians, and their servos.
    // A mapping's limits are finite and ordered; degrees to radians keeps
    // them so.
    #[allow(clippy::expect_used)]
    pub fn of(mapping: &HandMapping) -> Self {
        let rad = |unit: AngleUnit, v: f64| unit.convert(v, AngleUnit::Rad);
        let outputs = mapping.outputs();
        Self {
            names: joint_names(outputs.iter().map(|o| o.name())),
            limits: outputs
                .iter()
                .map(|o| {
                    let (lo, hi) = o.limits().electrical();
                    Limits::same(Rad(rad(o.unit(), lo)), Rad(rad(o.unit(), hi)))
                        .expect("a mapping's limits are ordered and finite")
                })
                .collect(),
            safe: outputs.iter().map(|o| rad(o.unit(), o.safe())).collect(),
            servos: outputs.iter().map(|o| o.servo().cloned()).collect(),
        }
    }

    /// Joint names, as the targets' `JointState` carries them.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Electrical limits.
    pub fn limits(&self) -> &[Limits<Rad>] {
        &self.limits
    }

    /// Safe pose, rad.
    pub fn safe_pose(&self) -> &[f64] {
        &self.safe
    }

    /// TELESAR V's deadman timing ([`crate::presets::telesar::deadman_config`]) on these
    /// joints.
    pub fn deadman(&self) -> DeadmanConfig {
        crate::presets::telesar::deadman_config(self.safe.clone(), self.limits.clone())
    }

    /// The operator's side: the mapping's commands as targets, rad.
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] for another number of commands
    /// than joints.
    pub fn targets(&self, commands: &[Command], out: &mut Vec<f64>) -> Result<()> {
        phalanx_math::check::same_len("commands", self.names.len(), commands.len())?;
        out.clear();
        out.extend(commands.iter().map(|c| c.value_in(AngleUnit::Rad)));
        Ok(())
    }

    /// The robot's side: each joint's servo pulse for the command `rad`
    /// (clamped into the joint's limits first), µs; `None` for a joint
    /// without a servo.
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] for another number of values than
    /// joints; [`crate::Error::NonFinite`] for a NaN or infinite one.
    pub fn pulses_us(&self, rad: &[f64], out: &mut Vec<Option<f64>>) -> Result<()> {
        phalanx_math::check::same_len("command", self.names.len(), rad.len())?;
        phalanx_math::check::all_finite("command", rad.iter())?;
        out.clear();
        for ((&v, limits), servo) in rad.iter().zip(&self.limits).zip(&self.servos) {
            let (Rad(lo), Rad(hi)) = limits.electrical();
            let deg = AngleUnit::Rad.convert(v.clamp(lo, hi), AngleUnit::Deg);
            out.push(servo.as_ref().map(|s| s.pulse_us(Deg(deg))));
        }
        Ok(())
    }
}

/// The mapping's output names as ROS joint names, which a `JointState`
/// subscriber matches against a URDF: letters, digits and underscores,
/// not starting with a digit ("thumb servo" becomes `thumb_servo`); a
/// name that two outputs would share gets `_2`, `_3` and so on.
fn joint_names<'a>(outputs: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for output in outputs {
        let mut name: String = output
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        if !name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            name.insert_str(0, "joint_");
        }
        let base = name.clone();
        // Each output is one more name, so `names.len() + 2` suffixes
        // always leave one free.
        for k in 2..names.len() + 3 {
            if !names.contains(&name) {
                break;
            }
            name = format!("{base}_{k}");
        }
        names.push(name);
    }
    names
}

impl From<&HandMapping> for HandJoints {
    fn from(mapping: &HandMapping) -> Self {
        Self::of(mapping)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::deadman::Deadman;
    use phalanx_glove::presets;

    #[test]
    fn the_inmoov_hand_at_both_ends() {
        let mapping = presets::inmoov::mapping();
        let joints = HandJoints::of(&mapping);
        assert_eq!(joints.names().len(), mapping.outputs().len());
        for (limits, &safe) in joints.limits().iter().zip(joints.safe_pose()) {
            let (Rad(lo), Rad(hi)) = limits.electrical();
            assert!(lo <= safe && safe <= hi);
            assert!(hi <= std::f64::consts::PI);
        }
        // Safe pose → pulses inside each servo's range.
        let mut pulses = Vec::new();
        joints.pulses_us(joints.safe_pose(), &mut pulses).unwrap();
        assert!(
            pulses
                .iter()
                .all(|p| p.is_some_and(|us| (500.0..=2500.0).contains(&us)))
        );
        // Far past the limits: the pulse of the limit.
        let far = vec![1e308; joints.names().len()];
        let mut at_limit = Vec::new();
        joints.pulses_us(&far, &mut at_limit).unwrap();
        let highs: Vec<f64> = joints.limits().iter().map(|l| l.electrical().1.0).collect();
        let mut expected = Vec::new();
        joints.pulses_us(&highs, &mut expected).unwrap();
        assert_eq!(at_limit, expected);
        assert!(
            joints
                .pulses_us(&[f64::NAN; 5][..joints.names().len()], &mut pulses)
                .is_err()
        );
        assert!(joints.pulses_us(&[0.0], &mut pulses).is_err());
        // The deadman on these joints starts at the safe pose.
        let d = Deadman::new(joints.deadman(), joints.safe_pose(), 0.0).unwrap();
        assert_eq!(d.command(), joints.safe_pose());
    }

    #[test]
    fn joint_names_are_ros_names_and_unique() {
        let names = joint_names(
            [
                "thumb servo",
                "index",
                "2nd finger",
                "",
                "a b",
                "a_b",
                "a-b",
                "wrist",
            ]
            .into_iter(),
        );
        assert_eq!(
            names,
            [
                "thumb_servo",
                "index",
                "joint_2nd_finger",
                "joint_",
                "a_b",
                "a_b_2",
                "a_b_3",
                "wrist"
            ]
        );
        let joints = HandJoints::of(&presets::inmoov::mapping());
        for n in joints.names() {
            assert!(
                n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'),
                "{n}"
            );
        }
    }

    #[test]
    fn commands_become_targets_in_radians() {
        let mut mapping = presets::inmoov::mapping();
        let joints = HandJoints::of(&mapping);
        let mut commands = vec![Command::default(); mapping.outputs().len()];
        let frame = vec![1.5; 5];
        mapping.apply(&frame, &mut commands).unwrap();
        let mut targets = Vec::new();
        joints.targets(&commands, &mut targets).unwrap();
        for (t, c) in targets.iter().zip(&commands) {
            assert!((t - c.deg().0.to_radians()).abs() < 1e-12);
        }
        assert!(joints.targets(&commands[..1], &mut targets).is_err());
    }
}
