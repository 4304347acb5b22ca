//! Everything of each paper's system in one module: chains, sensor layouts
//! and calibrations, mappings, holds, controllers, knowledge base.
//!
//! Each crate keeps its presets in its own `presets` module
//! (`phalanx_control::presets::soft_hand`, …); these modules re-export
//! them per paper under the same names, and compose the values that need
//! two crates (the soft hand's motor limits come from its kinematics and
//! feed its controllers).
//!
//! | module | paper | system |
//! | --- | --- | --- |
//! | [`extra_fingers`] | The extra-fingers paper | extra robotic fingers on a flex glove |
//! | [`telesar`] | The TELESAR V paper | TELESAR V glove-to-hand mapping |
//! | [`inmoov`] | The InMoov thesis | InMoov hand, glove and grasp knowledge base |
//! | [`soft_hand`] | The soft-hand paper | cable-driven soft hand |

/// The extra robotic fingers: DH chains of
/// Table 1, the three-flex glove, the learned servo mapping around a
/// trained network, and the position hold of Table 4.
pub mod extra_fingers {
    pub use phalanx_control::presets::extra_fingers::position_hold;
    pub use phalanx_glove::presets::extra_fingers::{SERVOS, mapping};
    pub use phalanx_kinematics::presets::extra_fingers::{robotic_finger, robotic_thumb};
    pub use phalanx_sensors::presets::extra_fingers::{flex_divider, glove};

    /// A flex-to-servo training set shaped like the 30-point set of
    /// section 3.1: 30 synthetic samples of two flex readings (ADC counts,
    /// `flex1_adc`, `flex2_adc`) to six servo angles (degrees), the net A
    /// workload of the peer benchmarks (`data/flex_to_servo.csv`).
    // The embedded table is fixed and tested.
    #[allow(clippy::expect_used)]
    pub fn flex_to_servo_set() -> phalanx_learn::Dataset {
        const SERVOS: [&str; 6] = [
            "thumb_rot_deg",
            "index_deg",
            "middle_deg",
            "ring_deg",
            "pinky_deg",
            "wrist_deg",
        ];
        let text = include_str!("../data/flex_to_servo.csv");
        phalanx_learn::Dataset::from_csv(text, &["flex1_adc", "flex2_adc"], &SERVOS)
            .expect("flex_to_servo.csv parses")
    }

    /// The hold of Table 4 over the six servos, starting from the mapping's
    /// safe pose (0° on every servo) inside its limits (0..180°).
    pub fn hold_gate() -> phalanx_control::HoldGate {
        use phalanx_math::{Deg, Limits};
        // 0° lies inside 0..180°: the constructors cannot refuse them.
        #[allow(clippy::expect_used)]
        let servo = Limits::same(Deg(0.0), Deg(180.0)).expect("ordered limits");
        #[allow(clippy::expect_used)]
        phalanx_control::HoldGate::new(position_hold(), &[Deg(0.0); 6], &[servo; 6])
            .expect("safe pose inside the limits")
    }

    /// One row of Table 6: the task and its outcomes over eight trials
    /// (success, missed object, object slipped, extra fingers obstruct the
    /// grasp).
    pub type TrialRow = (&'static str, [u8; 4]);

    /// Table 6 of the extra-fingers paper: bimanual tasks (and the egg of the haptic test),
    /// eight trials each. Experimental counts: nothing in the model
    /// predicts them; they are here so reports can cite them exactly.
    pub const TABLE_6: [TrialRow; 11] = [
        ("Aluminum mug", [5, 1, 1, 1]),
        ("Volleyball", [6, 1, 0, 1]),
        ("Bottled-water", [4, 2, 2, 0]),
        ("Extension cord reel", [7, 0, 0, 1]),
        ("First jar lid", [5, 2, 0, 1]),
        ("Second jar lid", [6, 1, 1, 0]),
        ("Tighten a bolt", [5, 2, 0, 1]),
        ("Dipper and bucket", [8, 0, 0, 0]),
        ("6\" tablet", [7, 1, 0, 0]),
        ("8\" tablet", [8, 0, 0, 0]),
        ("Egg", [4, 3, 1, 0]),
    ];

    /// Trials per task in Table 6.
    pub const TRIALS: u8 = 8;

    /// The heaviest object the extra fingers hold gripped from the sides
    /// before it slips, section 4 of the extra-fingers paper (they "cannot be applied to lift an
    /// object weighing more than 400 g" gripped from the right and left), kg.
    pub const SIDE_GRIP_MAX_KG: f64 = 0.4;

    /// The least fingertip friction coefficient that holds `kg` between
    /// the two fingertips, each squeezing with `newtons`: `m·g / (2·F)`.
    /// With the squeeze frozen at Table 4's 9.3 N by the position hold,
    /// the side-grip limit says the latex glove's coefficient is about 0.21.
    ///
    /// ```
    /// use phalanx::presets::extra_fingers::{SIDE_GRIP_MAX_KG, friction_to_hold};
    /// let mu = friction_to_hold(SIDE_GRIP_MAX_KG, 9.3);
    /// assert!((mu - 0.211).abs() < 1e-3);
    /// ```
    pub fn friction_to_hold(kg: f64, newtons: f64) -> f64 {
        let mu = kg * phalanx_sensors::STANDARD_GRAVITY / (2.0 * newtons);
        if mu.is_finite() && mu >= 0.0 {
            mu
        } else {
            f64::NAN
        }
    }
}

/// TELESAR V: the 5DT-14 glove, the joint limits
/// of Table 1, the arcsin mapping with the 0.7 coupling, and the coupled
/// planar finger with its closed-form IK.
pub mod telesar {
    pub use phalanx_control::presets::telesar::{contact_finger, finger_torque_limiters};
    pub use phalanx_glove::presets::telesar::{
        COUPLING, DRIVE_OF_JOINT, INPUT_OF_JOINT, JOINT_LIMITS_DEG, JointInput, JointRow,
        OPPOSITION, joint_limits, mapping, nominal_calibration,
    };
    pub use phalanx_kinematics::presets::telesar::{
        SPREAD_MAX, base_of, finger, pinch_gap, spread_finger, spread_of, thumb,
    };

    /// The first joint of each finger (and the thumb's and the spread's
    /// base joints), which section 3.2 of the TELESAR V paper gives "the highest limiting
    /// torque"; every other joint gets "much less".
    pub const FIRST_JOINTS: [&str; 6] = ["J1", "J8", "J11", "J12", "J14", "J16"];

    /// A [`TorqueLimiter`](phalanx_control::TorqueLimiter) per joint of
    /// Table 1, in its order: the knuckle's of
    /// [`finger_torque_limiters`] on [`FIRST_JOINTS`], the middle joint's
    /// on the others. The values are ours (the paper prints none).
    pub fn torque_limits() -> Vec<(&'static str, phalanx_control::TorqueLimiter)> {
        let [first, other] = finger_torque_limiters();
        JOINT_LIMITS_DEG
            .iter()
            .map(|(name, ..)| {
                (
                    *name,
                    if FIRST_JOINTS.contains(name) {
                        first
                    } else {
                        other
                    },
                )
            })
            .collect()
    }
    pub use phalanx_sensors::presets::telesar::{CHANNELS, glove};
    #[cfg(feature = "teleop")]
    pub use phalanx_teleop::presets::telesar::deadman_config;
}

/// The InMoov hand: the five-flex glove and its
/// bounds (Tables 3.1, 3.3), the servo limits and pulses (Table 3.1,
/// Eq. (3.4)), the tendon tables (Table 2.1), the glove mapping
/// (Eq. (3.5)), and the knowledge base of Appendix C with the tolerances of
/// section 4.2.2.
pub mod inmoov {
    pub use phalanx_glove::presets::inmoov::{
        index_joints, mapping, mapping_actual_bounds, middle_joints, pinky_joints, ring_joints,
        servo_pwm, thumb_joints,
    };
    #[cfg(feature = "grasp")]
    pub use phalanx_grasp::presets::inmoov::{grasp_space, knowledge_base, tolerances};
    use phalanx_math::Hand;
    pub use phalanx_sensors::presets::inmoov::{
        FRAME_ORDER, FlexBounds, actual_bounds, actual_calibration, calibrated_bounds,
        calibrated_calibration, divider, divider_eq_3_1, final_servo_angles, glove, servo_limits,
    };

    /// Table 2.1: how each finger's joints follow its servo (the thumb
    /// has two joints).
    pub fn tendons() -> Hand<Option<phalanx_glove::TendonFinger>> {
        Hand {
            thumb: Some(thumb_joints()),
            index: Some(index_joints()),
            middle: Some(middle_joints()),
            ring: Some(ring_joints()),
            little: Some(pinky_joints()),
        }
    }
}

/// The cable-driven soft hand: finger, thumb
/// and hand (Tables I-III), and the controllers of section IV clamped to
/// the motor ranges the kinematics gives.
pub mod soft_hand {
    pub use phalanx_control::presets::soft_hand::{
        slip_detector, visual_servo_gains, visual_servo_pid, visual_servo_with,
    };
    use phalanx_control::{FingerMotors, HandMotors};
    #[cfg(feature = "grasp")]
    pub use phalanx_grasp::presets::soft_hand::size_bins;
    pub use phalanx_kinematics::presets::soft_hand::{finger, hand, thumb};
    use phalanx_math::{Finger, Hand, Limits, Rad};

    /// Each finger's motor ranges:
    /// [`phalanx_kinematics::SoftFinger::motor_limits`] of [`thumb`] for
    /// the thumb and of [`finger`] for the four fingers.
    // The kinematic presets give finite, ordered ranges.
    #[allow(clippy::expect_used)]
    pub fn motor_limits() -> HandMotors<Limits<Rad>> {
        let of = |f: phalanx_kinematics::SoftFinger| {
            let [bend, lateral] = f
                .motor_limits()
                .map(|(lo, hi)| Limits::same(Rad(lo), Rad(hi)).expect("ordered"));
            FingerMotors { bend, lateral }
        };
        let (thumb, finger) = (of(thumb()), of(finger()));
        Hand::from_fn(|f| if f == Finger::Thumb { thumb } else { finger })
    }

    /// Eq. (25) with the paper's gains over [`motor_limits`]
    /// (`phalanx_control::presets::soft_hand::slip_compensator` over
    /// other limits).
    pub fn slip_compensator() -> phalanx_control::SlipCompensator {
        phalanx_control::presets::soft_hand::slip_compensator(motor_limits())
    }

    /// The visual servo of section IV-E (Fig. 18 gains) over
    /// [`motor_limits`] ([`visual_servo_with`] for other primitives).
    // The paper's gains, scales and step are valid settings.
    #[allow(clippy::expect_used)]
    pub fn visual_servo() -> phalanx_control::VisualServo {
        phalanx_control::presets::soft_hand::visual_servo(motor_limits())
            .expect("the paper's settings")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn telesar_first_joints_get_the_highest_torque() {
        let limits = super::telesar::torque_limits();
        assert_eq!(limits.len(), 16);
        let (first, rest): (Vec<&(&str, phalanx_control::TorqueLimiter)>, Vec<_>) = limits
            .iter()
            .partition(|(n, _)| super::telesar::FIRST_JOINTS.contains(n));
        assert_eq!(first.len(), 6);
        let weakest_first = first
            .iter()
            .map(|l| l.1.limit())
            .fold(f64::INFINITY, f64::min);
        assert!(rest.iter().all(|l| l.1.limit() < weakest_first));
    }

    #[test]
    fn table_6_rows_count_eight_trials_and_match_the_text() {
        use super::extra_fingers::{TABLE_6, TRIALS};
        for (task, counts) in TABLE_6 {
            assert_eq!(counts.iter().sum::<u8>(), TRIALS, "{task}");
        }
        // "the bottled-water and egg have the lowest success rate, which
        // accounts for 50%"; dipper and bucket succeed every time.
        let least = TABLE_6.iter().map(|r| r.1[0]).min().unwrap();
        let lowest: Vec<_> = TABLE_6
            .iter()
            .filter(|r| r.1[0] == least)
            .map(|r| r.0)
            .collect();
        assert_eq!((least, lowest), (4, vec!["Bottled-water", "Egg"]));
        assert_eq!(TABLE_6[7], ("Dipper and bucket", [8, 0, 0, 0]));
    }

    use super::*;

    #[test]
    fn soft_hand_limits_come_from_the_kinematics() {
        use phalanx_math::{Finger, Rad};
        let limits = soft_hand::motor_limits();
        let [bend, lateral] = soft_hand::thumb().motor_limits();
        let thumb = limits.thumb;
        assert_eq!(thumb.bend.electrical(), (Rad(bend.0), Rad(bend.1)));
        assert_eq!(thumb.lateral.electrical(), (Rad(lateral.0), Rad(lateral.1)));
        assert!(bend.1 > 0.5 && lateral.1 > 0.5, "{bend:?} {lateral:?}");
        let [finger_bend, _] = soft_hand::finger().motor_limits();
        assert_eq!(limits.little.bend.electrical().1, Rad(finger_bend.1));
        let slip = soft_hand::slip_compensator();
        for f in Finger::ALL {
            assert_eq!(slip.motors()[f].bend.limits, limits[f].bend);
            assert_eq!(slip.motors()[f].lateral.limits, limits[f].lateral);
        }
        assert_eq!(soft_hand::visual_servo().motor_limits(), &limits);
    }

    #[test]
    fn telesar_glove_and_kinematics_read_the_coupling_one_way() {
        // Section 3.3 of the TELESAR V paper: knuckle −40..85°, middle joint 0..112°, the
        // third joint at 0.7 of the middle one, in both crates.
        let finger = telesar::finger();
        let [mcp, pip] = finger.limits();
        let mapping = telesar::mapping();
        let limits = |name: &str| {
            let o = mapping.outputs().iter().find(|o| o.name() == name).unwrap();
            o.limits().electrical()
        };
        for (knuckle, middle, distal) in [
            ("J8", "J7", "index distal"),
            ("J11", "J10", "middle distal"),
            ("J14", "J13", "ring distal"),
            ("J16", "J15", "little distal"),
        ] {
            assert_eq!(limits(knuckle), mcp, "{knuckle}");
            assert_eq!(limits(middle), pip, "{middle}");
            let (lo, hi) = limits(distal);
            assert!((lo - finger.coupling() * pip.0).abs() < 1e-12, "{distal}");
            assert!((hi - finger.coupling() * pip.1).abs() < 1e-12, "{distal}");
        }
        assert_eq!(finger.coupling(), telesar::COUPLING);
        assert!((pip.1.to_degrees() - 112.0).abs() < 1e-12);
        assert!((mcp.0.to_degrees() + 40.0).abs() < 1e-12);
    }

    #[cfg(feature = "grasp")]
    #[test]
    fn inmoov_presets_agree_on_the_servo_limits() {
        let kb = inmoov::knowledge_base();
        assert_eq!(kb.servo_limits(), &inmoov::servo_limits());
        assert_eq!(inmoov::tendons().thumb.map(|t| t.joints()), Some(2));
        assert_eq!(inmoov::tendons().little.map(|t| t.joints()), Some(3));
    }
}
