//! Everything of each paper's system in one module: chains, sensor layouts
//! and calibrations, mappings, holds, controllers, knowledge base.
//!
//! Each crate keeps its own constructors; these modules gather them per
//! paper and compose the values that need two crates (the soft hand's
//! motor limits come from its kinematics and feed its controllers).
//!
//! | module | paper | system |
//! | --- | --- | --- |
//! | [`extra_fingers`] | 000_fb375101f8a70ec3.txt | extra robotic fingers on a flex glove |
//! | [`telesar`] | 001_7bacaab08d08830a.txt | TELESAR V glove-to-hand mapping |
//! | [`inmoov`] | 002_e7a614811c84d710.txt | InMoov hand, glove and grasp knowledge base |
//! | [`soft_hand`] | 003_ec059cf30876ebd3.txt | cable-driven soft hand |

/// The extra robotic fingers of 000_fb375101f8a70ec3.txt: DH chains of
/// Table 1, the three-flex glove, the learned servo mapping around a
/// trained network, and the position hold of Table 4.
pub mod extra_fingers {
    pub use phalanx_glove::presets::extra_fingers::{SERVOS, mapping};
    pub use phalanx_kinematics::presets::extra_fingers::{robotic_finger, robotic_thumb};
    pub use phalanx_sensors::presets::extra_fingers::glove;

    /// The 22 kΩ flex divider on the Arduino's 5 V.
    pub fn flex_divider() -> phalanx_sensors::VoltageDivider {
        phalanx_sensors::VoltageDivider::extra_fingers_flex()
    }

    /// A flex-to-servo training set shaped like the 30-point set of
    /// section 3.1: 30 synthetic samples of two flex readings (ADC counts,
    /// `flex1_adc`, `flex2_adc`) to six servo angles (degrees), the net A
    /// workload of the peer benchmarks (`data/peers/netA.csv`).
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
        let text = include_str!("../data/peers/netA.csv");
        phalanx_learn::Dataset::from_csv(text, &["flex1_adc", "flex2_adc"], &SERVOS)
            .expect("netA.csv parses")
    }

    /// Table 4: hold on 115 counts of the middle-finger flex or 9.3 N.
    pub fn position_hold() -> phalanx_control::PositionHold {
        phalanx_control::PositionHold::extra_fingers()
    }
}

/// TELESAR V, 001_7bacaab08d08830a.txt: the 5DT-14 glove, the joint limits
/// of Table 1, the arcsin mapping with the 0.7 coupling, and the coupled
/// planar finger with its closed-form IK.
pub mod telesar {
    pub use phalanx_glove::presets::telesar::{
        COUPLING, JOINT_LIMITS_DEG, JointRow, SENSOR_OF_JOINT, joint_limits, mapping,
        nominal_calibration,
    };
    pub use phalanx_kinematics::presets::telesar::finger;
    pub use phalanx_sensors::presets::telesar::{CHANNELS, glove};
}

/// The InMoov hand of 002_e7a614811c84d710.txt: the five-flex glove and its
/// bounds (Tables 3.1, 3.3), the servo limits and pulses (Table 3.1,
/// Eq. (3.4)), the tendon tables (Table 2.1), the glove mapping
/// (Eq. (3.5)), and the knowledge base of Appendix C with the tolerances of
/// section 4.3.
pub mod inmoov {
    pub use phalanx_glove::presets::inmoov::{mapping, mapping_actual_bounds};
    pub use phalanx_grasp::inmoov_tolerances as tolerances;
    use phalanx_math::Hand;
    pub use phalanx_sensors::presets::inmoov::{
        FRAME_ORDER, FlexBounds, actual_bounds, actual_calibration, calibrated_bounds,
        calibrated_calibration, final_servo_angles, glove, servo_limits,
    };

    /// The flex divider Table 3.1 implies (sensor on the upper leg); see
    /// `VoltageDivider::inmoov_eq_3_1` for the one Eq. (3.1) states.
    pub fn divider() -> phalanx_sensors::VoltageDivider {
        phalanx_sensors::VoltageDivider::inmoov_table_3_1()
    }

    /// Eq. (3.4): 0.5–2 ms over 0–180° at 50 Hz.
    pub fn servo_pwm() -> phalanx_glove::ServoPwm {
        phalanx_glove::ServoPwm::inmoov()
    }

    /// Table 2.1: how each finger's joints follow its servo. The thesis
    /// tabulates no thumb.
    pub fn tendons() -> Hand<Option<phalanx_glove::TendonFinger>> {
        use phalanx_glove::TendonFinger;
        Hand {
            thumb: None,
            index: Some(TendonFinger::inmoov_index()),
            middle: Some(TendonFinger::inmoov_middle()),
            ring: Some(TendonFinger::inmoov_ring()),
            little: Some(TendonFinger::inmoov_pinky()),
        }
    }

    /// The 28 grasp records of Appendix C, with the servo limits above.
    pub fn knowledge_base() -> phalanx_grasp::KnowledgeBase {
        phalanx_grasp::KnowledgeBase::inmoov()
    }
}

/// The cable-driven soft hand of 003_ec059cf30876ebd3.txt: finger, thumb
/// and hand (Tables I-III), and the controllers of section IV clamped to
/// the motor ranges the kinematics gives.
pub mod soft_hand {
    pub use phalanx_kinematics::presets::soft_hand::{finger, hand, thumb};

    /// The ten motor ranges (rad), thumb then the four fingers, each
    /// `[bend, lateral]`: [`phalanx_kinematics::SoftFinger::motor_limits`]
    /// of [`thumb`] and [`finger`].
    pub fn motor_limits() -> Vec<(f64, f64)> {
        let (thumb, finger) = (thumb().motor_limits(), finger().motor_limits());
        let mut limits = thumb.to_vec();
        for _ in 0..4 {
            limits.extend(finger);
        }
        limits
    }

    /// Eq. (24): 0.18 mm within 0.2 s.
    pub fn slip_detector() -> phalanx_control::SlipDetector {
        phalanx_control::SlipDetector::soft_hand()
    }

    /// Eq. (25) with the paper's gains over [`motor_limits`].
    // The kinematic presets give ten finite, ordered ranges.
    #[allow(clippy::expect_used)]
    pub fn slip_compensator() -> phalanx_control::SlipCompensator {
        phalanx_control::SlipCompensator::soft_hand(&motor_limits())
            .expect("ten ordered motor ranges")
    }

    /// The visual servo of section IV-E (Fig. 18 gains) over
    /// [`motor_limits`].
    // As above: ten finite, ordered ranges.
    #[allow(clippy::expect_used)]
    pub fn visual_servo() -> phalanx_control::VisualServo {
        phalanx_control::VisualServo::soft_hand(motor_limits()).expect("ten ordered motor ranges")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn soft_hand_limits_come_from_the_kinematics() {
        let limits = soft_hand::motor_limits();
        assert_eq!(limits.len(), 10);
        let [bend, lateral] = soft_hand::thumb().motor_limits();
        assert_eq!((limits[0], limits[1]), (bend, lateral));
        assert!(bend.1 > 0.5 && lateral.1 > 0.5, "{bend:?} {lateral:?}");
        let slip = soft_hand::slip_compensator();
        let from_slip: Vec<(f64, f64)> = slip.motors().iter().map(|m| m.limits).collect();
        assert_eq!(from_slip, limits);
        assert_eq!(soft_hand::visual_servo().motor_limits(), &limits[..]);
    }

    #[test]
    fn inmoov_presets_agree_on_the_servo_limits() {
        let kb = inmoov::knowledge_base();
        assert_eq!(kb.servo_limits(), &inmoov::servo_limits());
        assert!(inmoov::tendons().thumb.is_none());
        assert_eq!(inmoov::tendons().little.map(|t| t.joints()), Some(3));
    }
}
