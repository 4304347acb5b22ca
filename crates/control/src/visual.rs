//! The hierarchical visual servo of the soft-hand paper, section IV-E:
//! the vision layer measures the object's pose (an ArUco marker); the
//! tactical layer turns each pose error into a finger motion primitive;
//! the execution layer runs one PID per primitive and moves the motors.
//!
//! Motors are a [`HandMotors`]: per finger, a bend and a lateral motor
//! angle, as in [`crate::presets::soft_hand::slip_compensator`].

use crate::error::Result;
use crate::motors::{FingerMotors, HandMotors, MotorGuard};
use crate::pid::{Pid, PidGains};
use phalanx_math::check;
use phalanx_math::{Finger, Hand, Limits, Rad};

/// The six in-hand manipulations of Fig. 14 of the soft-hand paper, each with the finger
/// motion section IV-D gives it. "Thumb" and "fingers" are the thumb and
/// the four opposing fingers; bend is flexion/extension (F/E), lateral is
/// ad/abduction (AD/AB).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Primitive {
    /// Translation along x: every finger ad/abducts the same way.
    TranslateX,
    /// Translation along y: the thumb and the fingers bend in opposite
    /// directions.
    TranslateY,
    /// Translation along z (toward the palm): every finger flexes together.
    TranslateZ,
    /// Rotation about x: "the same finger motions as the y-axis
    /// translation", so the two are coupled and cannot be servoed apart.
    RotateX,
    /// Rotation about y: the thumb ad/abducts while the fingers bend.
    RotateY,
    /// Rotation about the palm normal z: thumb and fingers ad/abduct in
    /// opposite directions.
    RotateZ,
}

impl Primitive {
    /// All six, in the order of [`ObjectPose`]'s fields.
    pub const ALL: [Primitive; 6] = [
        Primitive::TranslateX,
        Primitive::TranslateY,
        Primitive::TranslateZ,
        Primitive::RotateX,
        Primitive::RotateY,
        Primitive::RotateZ,
    ];

    /// The three the paper servoes (Fig. 17 of the soft-hand paper), chosen there for
    /// their "minimal coupling with motions in other directions".
    pub const SERVOED: [Primitive; 3] = [
        Primitive::RotateZ,
        Primitive::TranslateX,
        Primitive::TranslateZ,
    ];

    /// Direction of each of the ten motors for a positive command.
    pub fn pattern(self) -> HandMotors<f64> {
        Hand::from_fn(|finger| {
            let thumb = finger == Finger::Thumb;
            let opposed = if thumb { 1.0 } else { -1.0 };
            let mut m = FingerMotors::default();
            match self {
                Primitive::TranslateX => m.lateral = 1.0,
                Primitive::TranslateY | Primitive::RotateX => m.bend = opposed,
                Primitive::TranslateZ => m.bend = 1.0,
                Primitive::RotateY if thumb => m.lateral = 1.0,
                Primitive::RotateY => m.bend = 1.0,
                Primitive::RotateZ => m.lateral = opposed,
            }
            m
        })
    }

    /// Whether this is a rotation (its pose component in rad, else m).
    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Primitive::RotateX | Primitive::RotateY | Primitive::RotateZ
        )
    }
}

/// An object pose relative to its grasp: translations in m, rotations in
/// rad, the axes of Fig. 14 of the soft-hand paper (z toward the palm).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObjectPose {
    /// Translation along x, m.
    pub x: f64,
    /// Translation along y, m.
    pub y: f64,
    /// Translation along z, m.
    pub z: f64,
    /// Rotation about x, rad.
    pub rot_x: f64,
    /// Rotation about y, rad.
    pub rot_y: f64,
    /// Rotation about z, rad.
    pub rot_z: f64,
}

impl ObjectPose {
    /// The component `p` controls.
    pub fn get(&self, p: Primitive) -> f64 {
        match p {
            Primitive::TranslateX => self.x,
            Primitive::TranslateY => self.y,
            Primitive::TranslateZ => self.z,
            Primitive::RotateX => self.rot_x,
            Primitive::RotateY => self.rot_y,
            Primitive::RotateZ => self.rot_z,
        }
    }
}

/// Tactical and execution layers.
///
/// | setting | default | unit | meaning |
/// | --- | --- | --- | --- |
/// | primitives | [`Primitive::SERVOED`] | | the pose components servoed, one PID each |
/// | gains | `K_P` 0.3, `K_I` 0.008, `K_D` 0.05 (Fig. 18 of the soft-hand paper) | per unit of scaled error | shared by every primitive |
/// | `error_scale` | 1/deg for rotations, 1/mm for translations | 1 / unit | pose error → PID input (the paper tunes on degrees and millimetres) |
/// | `max_step` | 0.02 | rad per update | motor increment at PID output ±1 |
/// | `motor_limits` | from the kinematic presets | rad | motors never leave them |
#[derive(Debug, Clone, PartialEq)]
pub struct VisualServo {
    loops: Vec<(Primitive, Pid, f64)>,
    max_step: f64,
    guard: MotorGuard,
    replaced: usize,
}

impl VisualServo {
    /// A servo of `primitives`, each with its error scale, the given PID
    /// gains, largest motor step and motor limits.
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] for bad gains, scales or step,
    /// an empty set, or a primitive whose finger pattern is a combination
    /// of the others' (the hand's thumb-versus-fingers motions span four
    /// directions: [`Primitive::RotateX`] moves the fingers as
    /// [`Primitive::TranslateY`] does, and [`Primitive::RotateY`] is half
    /// the sum of x, z, rot z minus y). The value of the error is the
    /// primitive's position in `primitives`.
    pub fn new(
        gains: PidGains,
        primitives: &[(Primitive, f64)],
        max_step: f64,
        motor_limits: HandMotors<Limits<Rad>>,
    ) -> Result<Self> {
        // Ten motors: at most ten independent patterns.
        let mut basis: Vec<[f64; 10]> = Vec::with_capacity(10);
        for (k, &(p, scale)) in primitives.iter().enumerate() {
            check::positive("error_scale", scale)?;
            if !independent(&mut basis, p) {
                return Err(crate::Error::InvalidParameter {
                    name: "primitives",
                    value: k as f64,
                    reason: "its finger motion is a combination of the earlier primitives'",
                });
            }
        }
        if primitives.is_empty() {
            return Err(crate::Error::InvalidParameter {
                name: "primitives",
                value: 0.0,
                reason: "servo at least one primitive",
            });
        }
        let pid = Pid::new(gains)?;
        Ok(Self {
            loops: primitives.iter().map(|&(p, s)| (p, pid, s)).collect(),
            max_step: check::positive("max_step", max_step)?,
            guard: MotorGuard::new(motor_limits),
            replaced: 0,
        })
    }

    /// The primitives servoed, in order.
    pub fn primitives(&self) -> impl Iterator<Item = Primitive> + '_ {
        self.loops.iter().map(|l| l.0)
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
    /// Returns each primitive's command in [−1, 1], in the order of
    /// [`Primitive::ALL`] (0 for those not servoed); a non-finite pose
    /// holds each PID's last command.
    pub fn update(
        &mut self,
        target: &ObjectPose,
        measured: &ObjectPose,
        dt: f64,
        motors: &mut HandMotors<Rad>,
    ) -> [f64; 6] {
        let restored = self.guard.restore(motors);
        let mut commands = [0.0; 6];
        for (p, pid, scale) in &mut self.loops {
            let command = pid.update(target.get(*p) * *scale, measured.get(*p) * *scale, dt);
            if let Some(slot) = Primitive::ALL.iter().position(|q| q == p) {
                commands[slot] = command;
            }
            let step = command * self.max_step;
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

/// Adds `p`'s pattern to an orthonormal `basis` if it is independent of
/// it (Gram–Schmidt on the ten motor directions).
fn independent(basis: &mut Vec<[f64; 10]>, p: Primitive) -> bool {
    let pattern = p.pattern();
    let mut v = [0.0; 10];
    for (k, f) in Finger::ALL.into_iter().enumerate() {
        v[2 * k] = pattern[f].bend;
        v[2 * k + 1] = pattern[f].lateral;
    }
    for b in basis.iter() {
        let dot: f64 = v.iter().zip(b).map(|(a, b)| a * b).sum();
        for (a, b) in v.iter_mut().zip(b) {
            *a -= dot * b;
        }
    }
    let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
    if norm < 1e-9 {
        return false;
    }
    basis.push(v.map(|a| a / norm));
    true
}

/// A toy model of a box held in a pinch, for testing the servo: the
/// object's pose follows the motors' departure from the grasp pose through
/// a first-order lag. Not from the paper, which servoes a real box; its
/// constants are chosen so that the paper's ranges (Fig. 14 and 17 of
/// the soft-hand paper: ±20° about z and x, tens of mm along x and y, a few mm along z)
/// lie within the motor limits.
///
/// With `l` the lateral and `b` the bend motors' departure from the grasp,
/// thumb (`ₜ`) against the mean of the four fingers (`f`), the thumb
/// weighing as much as the four fingers:
/// `x = c_x (lₜ + l_f)/2`, `rot_z = c_r (lₜ − l_f)/2`, `z = c_z (bₜ + b_f)/2`,
/// and the opposed bend `(bₜ − b_f)/2` moves both `y` (by `c_y`) and `rot_x`
/// (by `c_rx`), the coupling the paper reports. The model leaves `rot_y`
/// at 0: in it, as in the patterns of [`Primitive`], rotation about y is a
/// combination of the other motions, and it takes the contact geometry of
/// a real box (Fig. 14(e), ±15°) to turn it about y.
#[derive(Debug, Clone, PartialEq)]
pub struct InHandObject {
    /// Object x per rad of common lateral motion, m/rad.
    pub c_x: f64,
    /// Object y per rad of opposed bending, m/rad.
    pub c_y: f64,
    /// Object z per rad of common bending, m/rad.
    pub c_z: f64,
    /// Object rotation about x per rad of opposed bending, rad/rad.
    pub c_rx: f64,
    /// Object rotation about z per rad of opposed lateral motion, rad/rad.
    pub c_r: f64,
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
            c_x: 0.04,
            c_y: 0.06,
            c_z: 0.01,
            c_rx: 0.6,
            c_r: 0.6,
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
        let mean =
            |g: &dyn Fn(Finger) -> f64| Finger::ALL[1..].iter().map(|&f| g(f)).sum::<f64>() / 4.0;
        let (lt, lf) = (lateral(Finger::Thumb), mean(&lateral));
        let (bt, bf) = (bend(Finger::Thumb), mean(&bend));
        let opposed_bend = (bt - bf) / 2.0;
        let goal = ObjectPose {
            x: self.c_x * (lt + lf) / 2.0,
            y: self.c_y * opposed_bend,
            z: self.c_z * (bt + bf) / 2.0,
            rot_x: self.c_rx * opposed_bend,
            rot_y: 0.0,
            rot_z: self.c_r * (lt - lf) / 2.0,
        };
        let a = dt / (self.tau + dt);
        let toward = |now: f64, goal: f64| (1.0 - a) * now + a * goal;
        let next = ObjectPose {
            x: toward(self.pose.x, goal.x),
            y: toward(self.pose.y, goal.y),
            z: toward(self.pose.z, goal.z),
            rot_x: toward(self.pose.rot_x, goal.rot_x),
            rot_y: toward(self.pose.rot_y, goal.rot_y),
            rot_z: toward(self.pose.rot_z, goal.rot_z),
        };
        let sane = (0.0..=1.0).contains(&a) && self.tau >= 0.0;
        let all = [next.x, next.y, next.z, next.rot_x, next.rot_y, next.rot_z];
        if sane && all.iter().all(|v| v.is_finite()) {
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
        run_with(&Primitive::SERVOED, target, seconds)
    }

    fn run_with(
        primitives: &[Primitive],
        target: ObjectPose,
        seconds: f64,
    ) -> (InHandObject, VisualServo) {
        let limits = crate::slip::tests::motor_limits();
        let mut servo = crate::presets::soft_hand::visual_servo_with(primitives, limits).unwrap();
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
        let servo =
            crate::presets::soft_hand::visual_servo(crate::slip::tests::motor_limits()).unwrap();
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

    #[test]
    fn patterns_follow_section_iv_d_and_span_four_directions() {
        use Primitive::*;
        let y = TranslateY.pattern();
        assert_eq!(y.thumb.bend, 1.0);
        assert!(
            Finger::ALL[1..]
                .iter()
                .all(|&f| y[f].bend == -1.0 && y[f].lateral == 0.0)
        );
        // "The x-axis rotation employed the same finger motions as the
        // y-axis translation".
        assert_eq!(RotateX.pattern(), y);
        // Rotation about y: thumb AD/AB, the other fingers bend.
        let ry = RotateY.pattern();
        assert_eq!((ry.thumb.lateral, ry.thumb.bend), (1.0, 0.0));
        assert!(
            Finger::ALL[1..]
                .iter()
                .all(|&f| ry[f].bend == 1.0 && ry[f].lateral == 0.0)
        );
        // ... which is ½ (x + rot z + z − y) motor for motor.
        let (x, z, rz) = (
            TranslateX.pattern(),
            TranslateZ.pattern(),
            RotateZ.pattern(),
        );
        for f in Finger::ALL {
            assert_eq!(
                ry[f].bend,
                0.5 * (x[f].bend + rz[f].bend + z[f].bend - y[f].bend)
            );
            assert_eq!(
                ry[f].lateral,
                0.5 * (x[f].lateral + rz[f].lateral + z[f].lateral - y[f].lateral)
            );
        }
        // So four can be servoed together, and no fifth.
        let limits = crate::slip::tests::motor_limits();
        let four = [TranslateX, TranslateY, TranslateZ, RotateZ];
        assert!(crate::presets::soft_hand::visual_servo_with(&four, limits).is_ok());
        for fifth in [RotateX, RotateY] {
            let mut five = four.to_vec();
            five.push(fifth);
            assert!(
                crate::presets::soft_hand::visual_servo_with(&five, limits).is_err(),
                "{fifth:?}"
            );
        }
        assert!(crate::presets::soft_hand::visual_servo_with(&[], limits).is_err());
    }

    #[test]
    fn translation_along_y_is_servoed_and_turns_the_object_about_x() {
        // Fig. 14(b): y from −11.5 to 22.5 mm; the same finger motion
        // rotates the object about x (Fig. 14(d)), as in the toy.
        use Primitive::*;
        let four = [TranslateX, TranslateY, TranslateZ, RotateZ];
        for y in [-11.5e-3, 22.5e-3] {
            let target = ObjectPose {
                y,
                ..ObjectPose::default()
            };
            let (object, _) = run_with(&four, target, 60.0);
            let p = object.pose;
            assert!((p.y - y).abs() < 0.5e-3, "{p:?}");
            assert!(
                p.x.abs() < 0.5e-3 && p.z.abs() < 0.5e-3 && p.rot_z.abs() < 0.01,
                "{p:?}"
            );
            assert!(p.rot_x * y > 0.0 && p.rot_x.abs() > 0.1, "{p:?}");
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
            let mut servo = crate::presets::soft_hand::visual_servo(crate::slip::tests::motor_limits()).unwrap();
            let mut motors = Hand::from_fn(|f| FingerMotors {
                bend: Rad(start[2 * f as usize]),
                lateral: Rad(start[2 * f as usize + 1]),
            });
            for (p, dt) in steps {
                let pose = |o: usize| ObjectPose { rot_z: p[o], x: p[o + 1], z: p[o + 2], ..ObjectPose::default() };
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
            let mut servo = crate::presets::soft_hand::visual_servo(crate::slip::tests::motor_limits()).unwrap();
            let mut motors = grasp(&servo);
            for (target, measured, x) in steps {
                let t = ObjectPose { rot_z: target, x, z: measured, y: x, rot_x: target, rot_y: measured };
                let m = ObjectPose { rot_z: measured, x: -x, z: target, ..ObjectPose::default() };
                servo.update(&t, &m, 0.03, &mut motors);
                for f in Finger::ALL {
                    let (a, l) = (motors[f], servo.motor_limits()[f]);
                    prop_assert!(l.bend.contains(a.bend) && l.lateral.contains(a.lateral));
                }
            }
        }
    }
}
