//! The hierarchical visual servo of 003_ec059cf30876ebd3.txt, section IV-E:
//! the vision layer measures the object's pose (an ArUco marker); the
//! tactical layer turns each pose error into a finger motion primitive;
//! the execution layer runs one PID per primitive and moves the motors.
//!
//! Motors are a [`HandMotors`]: per finger, a bend and a lateral motor
//! angle, as in [`crate::SlipCompensator::soft_hand`].

use crate::error::Result;
use crate::motors::{FingerMotors, HandMotors, MotorGuard};
use crate::pid::{Pid, PidGains};
use phalanx_math::check;
use phalanx_math::{Finger, Hand, Limits, Rad};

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
    pub fn pattern(self) -> HandMotors<f64> {
        Hand::from_fn(|finger| {
            let mut m = FingerMotors::default();
            match self {
                Primitive::RotateZ => m.lateral = if finger == Finger::Thumb { 1.0 } else { -1.0 },
                Primitive::TranslateX => m.lateral = 1.0,
                Primitive::TranslateZ => m.bend = 1.0,
            }
            m
        })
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
    guard: MotorGuard,
    replaced: usize,
}

impl VisualServo {
    /// A servo with the given PID gains (shared by the three primitives),
    /// error scales, largest motor step and motor limits.
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] for bad gains, scales or step.
    pub fn new(
        gains: PidGains,
        error_scale: [f64; 3],
        max_step: f64,
        motor_limits: HandMotors<Limits<Rad>>,
    ) -> Result<Self> {
        for s in error_scale {
            check::positive("error_scale", s)?;
        }
        let pid = Pid::new(gains)?;
        Ok(Self {
            pids: [pid; 3],
            error_scale,
            max_step: check::positive("max_step", max_step)?,
            guard: MotorGuard::new(motor_limits),
            replaced: 0,
        })
    }

    /// The controller of 003 within the motor limits of
    /// [`crate::SlipCompensator::soft_hand`].
    ///
    /// # Errors
    ///
    /// As [`VisualServo::new`] (the paper's settings pass).
    pub fn soft_hand(motor_limits: HandMotors<Limits<Rad>>) -> Result<Self> {
        Self::new(
            PidGains::soft_hand_visual_servo(),
            [1f64.to_degrees(), 1e3, 1e3],
            0.02,
            motor_limits,
        )
    }

    /// The motor limits.
    pub fn motor_limits(&self) -> &HandMotors<Limits<Rad>> {
        self.guard.limits()
    }

    /// Motor angles that were NaN or infinite in the last update (and were
    /// replaced by their last safe angle).
    pub fn replaced(&self) -> usize {
        self.replaced
    }

    /// One control step of `dt` s: measured and target poses in, motor
    /// angles moved, finite and clamped to their limits (a NaN or infinite
    /// angle is replaced by its last safe angle, see [`MotorGuard`]).
    /// Returns the three primitive commands in [−1, 1]; a non-finite pose
    /// holds each PID's last command.
    pub fn update(
        &mut self,
        target: &ObjectPose,
        measured: &ObjectPose,
        dt: f64,
        motors: &mut HandMotors<Rad>,
    ) -> [f64; 3] {
        let restored = self.guard.restore(motors);
        let mut commands = [0.0; 3];
        for (k, p) in Primitive::ALL.into_iter().enumerate() {
            let scale = self.error_scale[k];
            commands[k] = self.pids[k].update(target.get(p) * scale, measured.get(p) * scale, dt);
            let step = commands[k] * self.max_step;
            let pattern = p.pattern();
            for f in Finger::ALL {
                motors[f].bend.0 += pattern[f].bend * step;
                motors[f].lateral.0 += pattern[f].lateral * step;
            }
        }
        self.replaced = restored + self.guard.commit(motors);
        commands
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
    /// Motor angles of the grasp.
    pub grasp: HandMotors<Rad>,
    /// The current pose.
    pub pose: ObjectPose,
}

impl InHandObject {
    /// A box held at `grasp`.
    pub fn new(grasp: HandMotors<Rad>) -> Self {
        Self {
            c_r: 0.6,
            c_x: 0.04,
            c_z: 0.01,
            tau: 0.5,
            grasp,
            pose: ObjectPose::default(),
        }
    }

    /// Advances `dt` s with the fingers at `motors`. A step that could not
    /// give a finite pose (a non-positive or non-finite `dt` or `tau`,
    /// motors or constants that overflow) leaves the pose where it was.
    pub fn step(&mut self, motors: &HandMotors<Rad>, dt: f64) {
        let lateral = |f: Finger| motors[f].lateral.0 - self.grasp[f].lateral.0;
        let bend = |f: Finger| motors[f].bend.0 - self.grasp[f].bend.0;
        let fingers = Finger::ALL[1..].iter().map(|&f| lateral(f)).sum::<f64>() / 4.0;
        let thumb = lateral(Finger::Thumb);
        let goal = ObjectPose {
            rot_z: self.c_r * (thumb - fingers) / 2.0,
            x: self.c_x * (thumb + fingers) / 2.0,
            z: self.c_z * Finger::ALL.into_iter().map(bend).sum::<f64>() / 5.0,
        };
        let a = dt / (self.tau + dt);
        let toward = |now: f64, goal: f64| (1.0 - a) * now + a * goal;
        let next = ObjectPose {
            rot_z: toward(self.pose.rot_z, goal.rot_z),
            x: toward(self.pose.x, goal.x),
            z: toward(self.pose.z, goal.z),
        };
        let sane = (0.0..=1.0).contains(&a) && self.tau >= 0.0;
        if sane && [next.rot_z, next.x, next.z].iter().all(|v| v.is_finite()) {
            self.pose = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grasp(servo: &VisualServo) -> HandMotors<Rad> {
        // Half way along every motor range: room to move both ways.
        let mid = |l: Limits<Rad>| Rad(0.5 * (l.electrical().0.0 + l.electrical().1.0));
        servo.motor_limits().map(|m| m.map(mid))
    }

    fn run(target: ObjectPose, seconds: f64) -> (InHandObject, VisualServo) {
        let mut servo = VisualServo::soft_hand(crate::slip::tests::motor_limits()).unwrap();
        let mut motors = grasp(&servo);
        let mut object = InHandObject::new(motors);
        let dt = 1.0 / 30.0; // camera rate
        for _ in 0..(seconds / dt) as usize {
            let measured = object.pose;
            servo.update(&target, &measured, dt, &mut motors);
            object.step(&motors, dt);
        }
        (object, servo)
    }

    #[test]
    fn each_primitive_moves_only_its_axis() {
        let rot = Primitive::RotateZ.pattern();
        assert_eq!(rot.thumb.lateral, 1.0);
        assert!(
            Finger::ALL[1..]
                .iter()
                .all(|&f| rot[f].lateral == -1.0 && rot[f].bend == 0.0)
        );
        assert!(
            Primitive::TranslateZ
                .pattern()
                .values()
                .all(|m| m.bend == 1.0 && m.lateral == 0.0)
        );
        // In the model, a rotation primitive leaves x and z alone.
        let servo = VisualServo::soft_hand(crate::slip::tests::motor_limits()).unwrap();
        let g = grasp(&servo);
        let mut obj = InHandObject::new(g);
        let moved = Hand::from_fn(|f| FingerMotors {
            bend: Rad(g[f].bend.0 + 0.1 * rot[f].bend),
            lateral: Rad(g[f].lateral.0 + 0.1 * rot[f].lateral),
        });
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
        /// Any poses, time steps and motor angles: the motors come out
        /// finite and inside their limits, and the commands inside [−1, 1].
        #[test]
        fn hostile_input_never_leaves_the_limits(
            steps in proptest::collection::vec((phalanx_testkit::hostile_vec(6), phalanx_testkit::hostile_f64()), 1..10),
            start in phalanx_testkit::hostile_vec(10),
        ) {
            let mut servo = VisualServo::soft_hand(crate::slip::tests::motor_limits()).unwrap();
            let mut motors = Hand::from_fn(|f| FingerMotors {
                bend: Rad(start[2 * f as usize]),
                lateral: Rad(start[2 * f as usize + 1]),
            });
            for (p, dt) in steps {
                let pose = |o: usize| ObjectPose { rot_z: p[o], x: p[o + 1], z: p[o + 2] };
                let commands = servo.update(&pose(0), &pose(3), dt, &mut motors);
                prop_assert!(commands.iter().all(|c| phalanx_testkit::within(*c, (-1.0, 1.0))));
                for f in Finger::ALL {
                    let l = servo.motor_limits()[f];
                    prop_assert!(l.bend.contains(motors[f].bend) && l.lateral.contains(motors[f].lateral));
                }
            }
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
                servo.update(&t, &m, 0.03, &mut motors);
                for f in Finger::ALL {
                    let (a, l) = (motors[f], servo.motor_limits()[f]);
                    prop_assert!(l.bend.contains(a.bend) && l.lateral.contains(a.lateral));
                }
            }
        }
    }
}
