//! The hierarchical visual servo of 003_ec059cf30876ebd3.txt, section IV-E:
//! the vision layer measures the object's pose (an ArUco marker); the
//! tactical layer turns each pose error into a finger motion primitive;
//! the execution layer runs one PID per primitive and moves the motors.
//!
//! Motors are ordered thumb, index, middle, ring, little, each
//! `[bend, lateral]` (rad), as [`crate::SlipCompensator::soft_hand`].

use crate::error::Result;
use crate::pid::{Pid, PidGains};
use phalanx_math::check;

/// The three manipulations the paper servoes, with the primitive of each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Primitive {
    /// Rotation about the palm normal z: thumb and fingers ad/abduct in
    /// opposite directions.
    RotateZ,
    /// Translation along x: every finger ad/abducts the same way.
    TranslateX,
    /// Translation along z (toward the palm): every finger flexes together.
    TranslateZ,
}

impl Primitive {
    /// All three, in the order of [`ObjectPose`]'s fields.
    pub const ALL: [Primitive; 3] = [
        Primitive::RotateZ,
        Primitive::TranslateX,
        Primitive::TranslateZ,
    ];

    /// Direction of each of the ten motors for a positive command.
    pub fn pattern(self) -> [f64; 10] {
        let mut p = [0.0; 10];
        for finger in 0..5 {
            let (bend, lateral) = (2 * finger, 2 * finger + 1);
            match self {
                Primitive::RotateZ => p[lateral] = if finger == 0 { 1.0 } else { -1.0 },
                Primitive::TranslateX => p[lateral] = 1.0,
                Primitive::TranslateZ => p[bend] = 1.0,
            }
        }
        p
    }
}

/// The components of an object pose the servo controls.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObjectPose {
    /// Rotation about z, rad.
    pub rot_z: f64,
    /// Translation along x, m.
    pub x: f64,
    /// Translation along z, m.
    pub z: f64,
}

impl ObjectPose {
    fn get(&self, p: Primitive) -> f64 {
        match p {
            Primitive::RotateZ => self.rot_z,
            Primitive::TranslateX => self.x,
            Primitive::TranslateZ => self.z,
        }
    }
}

/// Tactical and execution layers.
///
/// | setting | default | unit | meaning |
/// | --- | --- | --- | --- |
/// | gains | `K_P` 0.3, `K_I` 0.008, `K_D` 0.05 (Fig. 18 of 003) | per unit of scaled error | one PID per primitive |
/// | `error_scale` | 1/deg, 1/mm, 1/mm | 1 / unit | pose error → PID input (the paper tunes on degrees and millimetres) |
/// | `max_step` | 0.02 | rad per update | motor increment at PID output ±1 |
/// | `motor_limits` | from the kinematic presets | rad | motors never leave them |
#[derive(Debug, Clone, PartialEq)]
pub struct VisualServo {
    pids: [Pid; 3],
    error_scale: [f64; 3],
    max_step: f64,
    motor_limits: Vec<(f64, f64)>,
}

impl VisualServo {
    /// A servo with the given PID gains (shared by the three primitives),
    /// error scales, largest motor step and motor limits (ten motors).
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] for bad gains, scales, step or limits;
    /// [`crate::Error::LengthMismatch`] unless there are ten motor limits.
    pub fn new(
        gains: PidGains,
        error_scale: [f64; 3],
        max_step: f64,
        motor_limits: Vec<(f64, f64)>,
    ) -> Result<Self> {
        check::same_len("motor limits", 10, motor_limits.len())?;
        for l in &motor_limits {
            check::ordered("motor limits", *l)?;
        }
        for s in error_scale {
            check::positive("error_scale", s)?;
        }
        let pid = Pid::new(gains)?;
        Ok(Self {
            pids: [pid; 3],
            error_scale,
            max_step: check::positive("max_step", max_step)?,
            motor_limits,
        })
    }

    /// The controller of 003 over the ten motor limits of
    /// [`crate::SlipCompensator::soft_hand`] (rad, thumb first,
    /// `[bend, lateral]` per finger).
    ///
    /// # Errors
    ///
    /// As [`VisualServo::new`].
    pub fn soft_hand(motor_limits: Vec<(f64, f64)>) -> Result<Self> {
        Self::new(
            PidGains::soft_hand_visual_servo(),
            [1f64.to_degrees(), 1e3, 1e3],
            0.02,
            motor_limits,
        )
    }

    /// The motor limits.
    pub fn motor_limits(&self) -> &[(f64, f64)] {
        &self.motor_limits
    }

    /// One control step of `dt` s: measured and target poses in, motor
    /// angles moved (and clamped to their limits). Returns the three
    /// primitive commands in [−1, 1].
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] unless there are ten motor angles.
    pub fn update(
        &mut self,
        target: &ObjectPose,
        measured: &ObjectPose,
        dt: f64,
        motors: &mut [f64],
    ) -> Result<[f64; 3]> {
        check::same_len("motor angles", 10, motors.len())?;
        let mut commands = [0.0; 3];
        for (k, p) in Primitive::ALL.into_iter().enumerate() {
            let scale = self.error_scale[k];
            commands[k] = self.pids[k].update(target.get(p) * scale, measured.get(p) * scale, dt);
            let pattern = p.pattern();
            for (m, d) in motors.iter_mut().zip(pattern) {
                *m += d * commands[k] * self.max_step;
            }
        }
        for (m, &(lo, hi)) in motors.iter_mut().zip(&self.motor_limits) {
            *m = if m.is_nan() { lo } else { m.clamp(lo, hi) };
        }
        Ok(commands)
    }
}

/// A toy model of a box held in a pinch, for testing the servo: the
/// object's pose follows the motors' departure from the grasp pose through
/// a first-order lag. Not from the paper, which servoes a real box; its
/// constants are chosen so that the paper's ranges (±20° about z, tens of
/// mm along x, a few mm along z) lie within the motor limits.
///
/// With `ml` the lateral and `mb` the bend motors' departure from the
/// grasp: `rot_z = c_r · (ml_thumb − mean ml_fingers) / 2`,
/// `x = c_x · (ml_thumb + mean ml_fingers) / 2`, `z = c_z · mean mb`, each
/// approached with time constant `tau`; the thumb weighs as much as the
/// four fingers, which is what makes the primitives independent.
#[derive(Debug, Clone, PartialEq)]
pub struct InHandObject {
    /// Object rotation per rad of opposite lateral motion, rad/rad.
    pub c_r: f64,
    /// Object x per rad of common lateral motion, m/rad.
    pub c_x: f64,
    /// Object z per rad of common bending, m/rad.
    pub c_z: f64,
    /// Lag of the object behind the fingers, s.
    pub tau: f64,
    /// Bend motor angles of the grasp, rad.
    pub grasp: [f64; 10],
    /// The current pose.
    pub pose: ObjectPose,
}

impl InHandObject {
    /// A box held at `grasp` (ten motor angles).
    pub fn new(grasp: [f64; 10]) -> Self {
        Self {
            c_r: 0.6,
            c_x: 0.04,
            c_z: 0.01,
            tau: 0.5,
            grasp,
            pose: ObjectPose::default(),
        }
    }

    /// Advances `dt` s with the fingers at `motors`.
    pub fn step(&mut self, motors: &[f64], dt: f64) {
        let lateral = |f: usize| motors[2 * f + 1] - self.grasp[2 * f + 1];
        let bend = |f: usize| motors[2 * f] - self.grasp[2 * f];
        let fingers = (1..5).map(lateral).sum::<f64>() / 4.0;
        let goal = ObjectPose {
            rot_z: self.c_r * (lateral(0) - fingers) / 2.0,
            x: self.c_x * (lateral(0) + fingers) / 2.0,
            z: self.c_z * (0..5).map(bend).sum::<f64>() / 5.0,
        };
        let a = dt / (self.tau + dt);
        self.pose.rot_z += a * (goal.rot_z - self.pose.rot_z);
        self.pose.x += a * (goal.x - self.pose.x);
        self.pose.z += a * (goal.z - self.pose.z);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grasp(servo: &VisualServo) -> [f64; 10] {
        // Half way along every motor range: room to move both ways.
        core::array::from_fn(|k| {
            let (lo, hi) = servo.motor_limits()[k];
            0.5 * (lo + hi)
        })
    }

    fn run(target: ObjectPose, seconds: f64) -> (InHandObject, VisualServo) {
        let mut servo = VisualServo::soft_hand(crate::slip::tests::motor_limits()).unwrap();
        let mut motors = grasp(&servo);
        let mut object = InHandObject::new(motors);
        let dt = 1.0 / 30.0; // camera rate
        for _ in 0..(seconds / dt) as usize {
            let measured = object.pose;
            servo.update(&target, &measured, dt, &mut motors).unwrap();
            object.step(&motors, dt);
        }
        (object, servo)
    }

    #[test]
    fn each_primitive_moves_only_its_axis() {
        let rot = Primitive::RotateZ.pattern();
        assert_eq!(rot[1], 1.0);
        assert!((1..5).all(|f| rot[2 * f + 1] == -1.0 && rot[2 * f] == 0.0));
        assert!(
            Primitive::TranslateZ
                .pattern()
                .iter()
                .step_by(2)
                .all(|&v| v == 1.0)
        );
        // In the model, a rotation primitive leaves x and z alone.
        let servo = VisualServo::soft_hand(crate::slip::tests::motor_limits()).unwrap();
        let g = grasp(&servo);
        let mut obj = InHandObject::new(g);
        let moved: Vec<f64> = g.iter().zip(rot).map(|(a, d)| a + 0.1 * d).collect();
        for _ in 0..200 {
            obj.step(&moved, 0.05);
        }
        assert!(obj.pose.rot_z > 0.05 && obj.pose.x.abs() < 1e-12 && obj.pose.z.abs() < 1e-12);
    }

    #[test]
    fn servo_reaches_the_papers_targets() {
        // Fig. 17: rotations of −12°..12°, x translations of −10 and 12 mm,
        // z translations of −5 and 4 mm.
        for target in [
            ObjectPose {
                rot_z: 12f64.to_radians(),
                ..ObjectPose::default()
            },
            ObjectPose {
                rot_z: -12f64.to_radians(),
                ..ObjectPose::default()
            },
            ObjectPose {
                x: -10e-3,
                ..ObjectPose::default()
            },
            ObjectPose {
                x: 12e-3,
                ..ObjectPose::default()
            },
            ObjectPose {
                z: -5e-3,
                ..ObjectPose::default()
            },
            ObjectPose {
                z: 4e-3,
                ..ObjectPose::default()
            },
        ] {
            let (object, _) = run(target, 60.0);
            let p = object.pose;
            assert!(
                (p.rot_z - target.rot_z).abs() < 0.5f64.to_radians(),
                "{target:?} → {p:?}"
            );
            assert!((p.x - target.x).abs() < 0.5e-3, "{target:?} → {p:?}");
            assert!((p.z - target.z).abs() < 0.5e-3, "{target:?} → {p:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn motors_stay_inside_their_limits(
            steps in proptest::collection::vec((proptest::num::f64::ANY, proptest::num::f64::ANY, -1.0f64..1.0), 1..30)
        ) {
            let mut servo = VisualServo::soft_hand(crate::slip::tests::motor_limits()).unwrap();
            let mut motors = grasp(&servo);
            for (target, measured, x) in steps {
                let t = ObjectPose { rot_z: target, x, z: measured };
                let m = ObjectPose { rot_z: measured, x: -x, z: target };
                servo.update(&t, &m, 0.03, &mut motors).unwrap();
                for (a, &(lo, hi)) in motors.iter().zip(servo.motor_limits()) {
                    prop_assert!(*a >= lo && *a <= hi);
                }
            }
        }
    }
}
