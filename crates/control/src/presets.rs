//! The controllers of the papers, with the papers' settings, as values
//! the caller can change.
//!
//! | module | what |
//! | --- | --- |
//! | [`extra_fingers`] | the position hold of Table 4 of the extra-fingers paper |
//! | [`telesar`] | the torque caps and the contact finger of section 3.2 of the TELESAR V paper |
//! | [`soft_hand`] | slip detection and compensation (Eq. (24)-(25)) and the visual servo (section IV-E) of the soft-hand paper |
//! | [`glove_feedback`] | force feedback to an OpenGloves glove (no paper gives settings; ours) |
//!
//! The settings are constants that the constructors accept; the tests of
//! each module build them.

/// The extra robotic fingers.
pub mod extra_fingers {
    use crate::PositionHold;

    /// Table 4 of the extra-fingers paper: hold on 115 counts of the
    /// middle finger's flex (x3) or 9.3 N on either FSR.
    // Constant, valid thresholds.
    #[allow(clippy::expect_used)]
    pub fn position_hold() -> PositionHold {
        PositionHold::new(115.0, 9.3).expect("Table 4's thresholds are valid")
    }
}

/// TELESAR V.
pub mod telesar {
    use crate::{ContactFinger, Obstacle, TorqueLimiter};

    /// A finger's two driven joints, `[knuckle, middle]`: both 1 N·m/rad,
    /// capped at 0.3 N·m on the knuckle and 0.03 N·m on the middle joint
    /// (which also carries the coupled distal joint). The paper prints no
    /// values; these are ours.
    // Constant, valid settings.
    #[allow(clippy::expect_used)]
    pub fn finger_torque_limiters() -> [TorqueLimiter; 2] {
        [
            TorqueLimiter::new(1.0, 0.3).expect("valid"),
            TorqueLimiter::new(1.0, 0.03).expect("valid"),
        ]
    }

    /// The finger (45, 30, 25 mm, coupling 0.7; the mechanical stops of
    /// Table 1 for J8 and J7, −45..90° and −5..115°), open, with
    /// `obstacle`.
    pub fn contact_finger(obstacle: Obstacle) -> ContactFinger {
        let rad = f64::to_radians;
        ContactFinger {
            lengths: [0.045, 0.030, 0.025],
            coupling: 0.7,
            stops: [(rad(-45.0), rad(90.0)), (rad(-5.0), rad(115.0))],
            inertia: 1e-5,
            damping: 2e-3,
            obstacle,
            q: [0.0; 2],
            rate: [0.0; 2],
        }
    }
}

/// The cable-driven soft hand. Its motor limits follow from its
/// kinematics (the motor angles at full bending and at ±full abduction),
/// which `phalanx::presets::soft_hand::motor_limits()` computes.
pub mod soft_hand {
    use crate::{
        FingerMotors, HandMotors, Pid, PidGains, Primitive, Result, SlipCompensator, SlipDetector,
        SlipMotor, VisualServo,
    };
    use phalanx_math::{Finger, Hand, Limits, Rad};

    /// Eq. (24): 0.18 mm within 0.2 s, the water-filling experiment.
    // Constant, valid settings.
    #[allow(clippy::expect_used)]
    pub fn slip_detector() -> SlipDetector {
        SlipDetector::new(0.18e-3, 0.2).expect("the paper's threshold and interval are valid")
    }

    /// Eq. (25) within the motor `limits`: `k_s` = 7.75 (thumb) and 9.46
    /// (fingers), read as degrees of motor per millimetre of slip (the
    /// paper gives no unit; its Fig. 16 plots motor angles in degrees and
    /// displacement in mm). The paper compensates by closing the fingers,
    /// so the gain acts on the bend motors; lateral motors get 0.
    // Finite gains and the caller's (already ordered) limits.
    #[allow(clippy::expect_used)]
    pub fn slip_compensator(limits: HandMotors<Limits<Rad>>) -> SlipCompensator {
        let per_mm = |k: f64| k.to_radians() / 1e-3;
        let motors = Hand::from_fn(|f| {
            let k_s = if f == Finger::Thumb { 7.75 } else { 9.46 };
            FingerMotors {
                bend: SlipMotor {
                    gain: per_mm(k_s),
                    limits: limits[f].bend,
                },
                lateral: SlipMotor {
                    gain: 0.0,
                    limits: limits[f].lateral,
                },
            }
        });
        SlipCompensator::new(slip_detector(), motors).expect("finite gains")
    }

    /// The visual servo's gains (section IV-E, Fig. 18): `K_P = 0.3`,
    /// `K_I = 0.008`, `K_D = 0.05`, output limited to ±1 (a normalised
    /// motor increment; scale to the motor), derivative filtered over
    /// 0.1 s.
    pub fn visual_servo_gains() -> PidGains {
        PidGains {
            kp: 0.3,
            ki: 0.008,
            kd: 0.05,
            output: (-1.0, 1.0),
            derivative_tau: 0.1,
        }
    }

    /// [`visual_servo_gains`] as one controller.
    // The gains above are valid.
    #[allow(clippy::expect_used)]
    pub fn visual_servo_pid() -> Pid {
        Pid::new(visual_servo_gains()).expect("the paper's gains are valid")
    }

    /// The visual servo within `motor_limits`: the primitives of Fig. 17.
    ///
    /// # Errors
    ///
    /// As [`VisualServo::new`] (the paper's settings pass).
    pub fn visual_servo(motor_limits: HandMotors<Limits<Rad>>) -> Result<VisualServo> {
        visual_servo_with(&Primitive::SERVOED, motor_limits)
    }

    /// The paper's gains and scales on another set of primitives.
    ///
    /// ```
    /// use phalanx_control::{Primitive, presets::soft_hand::visual_servo_with};
    /// use phalanx_math::{Hand, Limits, Rad};
    /// let limits = Hand::splat(phalanx_control::FingerMotors {
    ///     bend: Limits::same(Rad(0.0), Rad(0.95))?,
    ///     lateral: Limits::same(Rad(-1.2), Rad(1.2))?,
    /// });
    /// use Primitive::*;
    /// assert!(visual_servo_with(&[TranslateX, TranslateY, TranslateZ, RotateZ], limits).is_ok());
    /// // Rotation about x moves the fingers as translation along y does.
    /// assert!(visual_servo_with(&[TranslateY, RotateX], limits).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    ///
    /// As [`VisualServo::new`].
    pub fn visual_servo_with(
        primitives: &[Primitive],
        motor_limits: HandMotors<Limits<Rad>>,
    ) -> Result<VisualServo> {
        let scaled: Vec<(Primitive, f64)> = primitives
            .iter()
            .map(|&p| {
                let per_unit = if p.is_rotation() {
                    1f64.to_degrees()
                } else {
                    1e3
                };
                (p, per_unit)
            })
            .collect();
        VisualServo::new(visual_servo_gains(), &scaled, 0.02, motor_limits)
    }
}

/// Force feedback to a glove's force-feedback servos or brakes. No paper
/// gives settings; these are ours.
pub mod glove_feedback {
    use crate::{FingerFeedback, HapticLaw, Result};
    use phalanx_math::Hand;

    /// Every finger: 5 N (the extra fingers' FSR hold is at 9.3 N) or a
    /// full share counts as 1; no feedback below 5 %; up to the glove's
    /// whole range, rising at 10 shares a second and releasing at 100;
    /// released once no contact has come for 30 ms, so that a lost stream
    /// frees a fully held finger within 40 ms.
    pub fn finger() -> FingerFeedback {
        FingerFeedback {
            full_force: 5.0,
            gain: 1.0,
            dead_band: 0.05,
            ceiling: 1.0,
            rise_rate: 10.0,
            release_rate: 100.0,
        }
    }

    /// [`finger`] on every finger of a glove taking `0..=max_command`
    /// (OpenGloves: 1000), from `now` (s).
    ///
    /// # Errors
    ///
    /// As [`HapticLaw::new`], for a `max_command` of 0 or a non-finite
    /// `now`.
    pub fn haptic_law(max_command: u16, now: f64) -> Result<HapticLaw> {
        HapticLaw::new(Hand::splat(finger()), max_command, 0.03, now)
    }
}
