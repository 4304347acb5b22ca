//! Hand mappings for the three gloves of the papers, as values to change.

use crate::bend::{ArcsinBend, LinearBend};
use crate::mapping::{BendModel, HandMapping, LearnedMapper, OutputSource, OutputSpec, ServoSpec};
use crate::servo::{ServoPwm, TendonFinger};
use phalanx_math::{Deg, Hand, Limits, check};

/// The InMoov hand: five flex voltages (in
/// the frame order of `phalanx_sensors::presets::inmoov`, thumb first)
/// → Eq. (3.5) with the calibrated bounds of Table 3.3 → servo degrees in
/// `[0, final]` (Table 3.1) → 0.5–2 ms pulses (Eq. (3.4)). Safe value:
/// 0°, the open hand. Each output is marked with its finger and named
/// after it (`thumb servo` … `little servo`), and clamps to
/// `phalanx_sensors::presets::inmoov::servo_limits()`.
pub mod inmoov {
    use super::*;
    use phalanx_sensors::presets::inmoov as glove;

    // Table 3.3 bounds are distinct and the finals positive, so the
    // models and the mapping are valid.
    #[allow(clippy::expect_used)]
    fn with_bounds(bounds: Hand<glove::FlexBounds>) -> HandMapping {
        let finals = glove::final_servo_angles();
        let limits = glove::servo_limits();
        let outputs = glove::FRAME_ORDER
            .fingers()
            .into_iter()
            .enumerate()
            .map(|(channel, finger)| {
                let b = bounds[finger];
                let model = LinearBend::new(b.flat_volts, b.bent_volts, finals[finger].0)
                    .expect("Table 3.3 bounds differ");
                let source = OutputSource::Channel {
                    channel,
                    model: BendModel::Linear(model),
                };
                OutputSpec::new(format!("{finger} servo"), source, limits[finger], Deg(0.0))
                    .expect("0° is inside the limits")
                    .with_servo(ServoSpec::new(crate::presets::inmoov::servo_pwm()))
                    .for_finger(finger)
            })
            .collect();
        HandMapping::new(None, None, outputs).expect("the preset is consistent")
    }

    /// 0.5 ms at 0° to 2 ms at 180°, 50 Hz: Eq. (3.4) of the InMoov thesis
    /// (slope 1.5 / 180 = 0.00833 ms/°, which the thesis rounds to
    /// 0.0083). The thesis calls this a duty cycle of "5% (0.5 ms) to 20%
    /// (2 ms)"; of a 20 ms period those pulses are 2.5 % and 10 %, which
    /// [`ServoPwm::duty_cycle`] returns (the pulse widths are what the
    /// servo sees).
    // Constant, valid pulses.
    #[allow(clippy::expect_used)]
    pub fn servo_pwm() -> ServoPwm {
        ServoPwm::new(0.5, 2.0, 180.0, 50.0).expect("Eq. (3.4) is a valid servo")
    }

    // Table 2.1 rows are sorted and finite, so this cannot fail.
    #[allow(clippy::expect_used)]
    fn table(servo: &[f64], joints: &[&[f64]]) -> TendonFinger {
        TendonFinger::new(servo, joints).expect("Table 2.1 is a valid table")
    }

    /// The index finger's joints as its servo turns (Table 2.1). The text
    /// of section 2.2.3 puts the intermediate position (joints at 90°,
    /// 20°, 30°) at 90° of servo; the table puts it at 55°, and the table
    /// is followed.
    pub fn index_joints() -> TendonFinger {
        table(
            &[0.0, 20.0, 35.0, 55.0, 130.0],
            &[
                &[0.0, 50.0, 80.0, 90.0, 90.0],
                &[0.0, 0.0, 10.0, 20.0, 90.0],
                &[0.0, 0.0, 0.0, 30.0, 45.0],
            ],
        )
    }

    /// The middle finger's joints (Table 2.1).
    pub fn middle_joints() -> TendonFinger {
        table(
            &[0.0, 30.0, 100.0, 175.0],
            &[
                &[0.0, 60.0, 90.0, 90.0],
                &[0.0, 0.0, 10.0, 70.0],
                &[0.0, 0.0, 10.0, 30.0],
            ],
        )
    }

    /// The ring finger's joints (Table 2.1).
    pub fn ring_joints() -> TendonFinger {
        table(
            &[0.0, 30.0, 60.0, 130.0],
            &[
                &[0.0, 60.0, 90.0, 90.0],
                &[0.0, 0.0, 10.0, 50.0],
                &[0.0, 0.0, 10.0, 30.0],
            ],
        )
    }

    /// The pinky's ("pink finger") joints, all five rows of Table 2.1. Two
    /// things in the printed table are odd, and kept as printed: the third
    /// joint jumps to 70° by 12° of servo and stays there, while the
    /// second joint stays at 0° until the final row (50° at 90°).
    pub fn pinky_joints() -> TendonFinger {
        table(
            &[0.0, 12.0, 30.0, 40.0, 90.0],
            &[
                &[0.0, 10.0, 60.0, 80.0, 80.0],
                &[0.0, 0.0, 0.0, 0.0, 50.0],
                &[0.0, 70.0, 70.0, 70.0, 70.0],
            ],
        )
    }

    /// The thumb's two joints (Table 2.1; its third column is "NA");
    /// neither moves before 10° of servo.
    pub fn thumb_joints() -> TendonFinger {
        table(
            &[0.0, 10.0, 20.0, 90.0],
            &[&[0.0, 0.0, 35.0, 60.0], &[0.0, 0.0, 0.0, 50.0]],
        )
    }

    /// With the calibrated bounds of Table 3.3, narrower than the measured
    /// ones so that both ends are reached.
    pub fn mapping() -> HandMapping {
        with_bounds(glove::calibrated_bounds())
    }

    /// With the actual (measured) bounds of Table 3.1.
    pub fn mapping_actual_bounds() -> HandMapping {
        with_bounds(glove::actual_bounds())
    }
}

/// The extra robotic fingers: flex channels x1
/// (thumb) and x2 (index) → a trained 2-input, 6-output regressor run at
/// 20 Hz of the 50 Hz frames → the offset block → 0..180° → Arduino servo
/// pulses. x3 (middle) is read by the position hold, not by this mapping.
/// Outputs: RT servos y1..y3, RF servos y4..y6; safe value 0°.
pub mod extra_fingers {
    use super::*;
    use phalanx_learn::Regressor;
    use phalanx_sensors::RateDivider;

    /// Output names, y1..y6.
    pub const SERVOS: [&str; 6] = [
        "RT servo 1",
        "RT servo 2",
        "RT servo 3",
        "RF servo 1",
        "RF servo 2",
        "RF servo 3",
    ];

    /// The mapping around a trained regressor (2 inputs, 6 outputs, in the
    /// units the frames carry), with `offset` added to every network
    /// output (the paper's offset block; 0 when the network was trained on
    /// 0..180° angles).
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] for a regressor of another shape,
    /// [`crate::Error::InvalidMapping`] for a non-finite offset.
    pub fn mapping(regressor: Regressor, offset: Deg) -> crate::Result<HandMapping> {
        check::same_len("regressor outputs", 6, regressor.outputs())?;
        let learned = LearnedMapper::new(regressor, vec![0, 1], RateDivider::new(50, 20)?)?;
        let limits = Limits::same(Deg(0.0), Deg(180.0))?;
        let outputs = SERVOS
            .iter()
            .enumerate()
            .map(|(k, name)| {
                Ok(
                    OutputSpec::new(*name, OutputSource::Learned { index: k }, limits, Deg(0.0))?
                        .with_offset(offset)?
                        .with_servo(ServoSpec::new(ServoPwm::arduino_default())),
                )
            })
            .collect::<crate::Result<_>>()?;
        HandMapping::new(None, Some(learned), outputs)
    }
}

/// TELESAR V: 14 bend sensors (5DT-14, names of
/// `phalanx_sensors::presets::telesar`, sensor 10 moved to the thumb's
/// opposition), min/max normalised (Eq. (1)) over 1.0–2.4 V → Eq. (4) per
/// joint → the 16 joints of Table 1 in radians, clamped to their
/// electrical limits, plus the coupled distal joints of the four fingers
/// (0.7 of the middle joint, sections 3.1 and 3.3).
///
/// The paper does not say which sensor drives which joint (its Fig. 7 is
/// not in the text). [`INPUT_OF_JOINT`](telesar::INPUT_OF_JOINT) is our reading, as data: per
/// finger, the knuckle sensor drives the joint of range −40..85° and the
/// middle sensor the joint of range 0..112° (J8/J7 index, J11/J10 middle,
/// J16/J15 little; the ring's J13 from its middle sensor, and its knuckle
/// J14, whose sensor became sensor 10, follows the middle finger's J11);
/// the thumb's five joints (see `phalanx_kinematics::presets::telesar`)
/// from sensor 10 (J1, opposition), the thumb–index sensor (J2,
/// abduction), the roll of sensors 1, 2, 3 and 10 ([`ThumbRoll`](crate::ThumbRoll), J3) and
/// its knuckle and middle sensors (J5, J4); the ring–little sensor drives
/// the spread J12. J6 and J9 are held at 0 as the paper holds them; the
/// index–middle and middle–ring sensors are unused.
///
/// Until the user is calibrated, each joint's model is the default
/// `A = 0`, `B = bound / (π/2)`: an open hand (n = 0) at 0 and full bend
/// (n = 1) at the electrical bound in the flexing direction. Fit real `A`,
/// `B` with [`ArcsinBend::fit`] from the open hand and the OK sign.
pub mod telesar {
    use super::*;
    use crate::ThumbRoll;
    use core::f64::consts::FRAC_PI_2;
    use phalanx_math::{Coupling, Rad};
    use phalanx_sensors::{ChannelCalibration, Direction, GloveCalibration};

    /// A row of Table 1: joint, mechanical `(negative, positive)` and
    /// electrical `(negative, positive)` limits, degrees.
    pub type JointRow = (&'static str, (f64, f64), (f64, f64));

    /// Table 1 of the TELESAR V paper, degrees: (joint, mechanical, electrical). J12's
    /// negative mechanical limit is "N/A" and is taken as its electrical 0;
    /// J6 and J9 are unused and held at 0.
    pub const JOINT_LIMITS_DEG: [JointRow; 16] = [
        ("J1", (-125.0, 5.0), (-120.0, 0.0)),
        ("J2", (-70.0, 2.0), (-65.0, 0.0)),
        ("J3", (-2.0, 47.0), (0.0, 45.0)),
        ("J4", (-5.0, 115.0), (0.0, 112.0)),
        ("J5", (-45.0, 90.0), (-40.0, 85.0)),
        ("J6", (0.0, 0.0), (0.0, 0.0)),
        ("J7", (-5.0, 115.0), (0.0, 112.0)),
        ("J8", (-45.0, 90.0), (-40.0, 85.0)),
        ("J9", (0.0, 0.0), (0.0, 0.0)),
        ("J10", (-5.0, 115.0), (0.0, 112.0)),
        ("J11", (-45.0, 90.0), (-40.0, 85.0)),
        ("J12", (0.0, 16.0), (0.0, 15.0)),
        ("J13", (-5.0, 115.0), (0.0, 112.0)),
        ("J14", (-45.0, 90.0), (-40.0, 85.0)),
        ("J15", (-5.0, 115.0), (0.0, 112.0)),
        ("J16", (-45.0, 90.0), (-40.0, 85.0)),
    ];

    /// The drive of each joint, Table 1 of the TELESAR V paper (D1–D16). Table 1 leaves J6
    /// and J9 blank; the text names their drives ("D9 - J9, D16 - J6") and
    /// says they "were not used", so they are listed with `used = false`.
    pub const DRIVE_OF_JOINT: [(&str, &str, bool); 16] = [
        ("J1", "D12", true),
        ("J2", "D2", true),
        ("J3", "D8", true),
        ("J4", "D1", true),
        ("J5", "D5", true),
        ("J6", "D16", false),
        ("J7", "D4", true),
        ("J8", "D3", true),
        ("J9", "D9", false),
        ("J10", "D6", true),
        ("J11", "D7", true),
        ("J12", "D13", true),
        ("J13", "D10", true),
        ("J14", "D11", true),
        ("J15", "D14", true),
        ("J16", "D15", true),
    ];

    /// What drives a joint of the preset (see the module documentation).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum JointInput {
        /// One glove channel (index into the 14) through Eq. (4).
        Sensor(usize),
        /// The thumb roll of [`ThumbRoll`] on sensors 10, 1, 2 and 3.
        ThumbRoll,
        /// The same angle as an earlier joint of Table 1.
        SameAs(&'static str),
        /// Held at 0.
        Held,
    }

    /// The joint that measures each finger's flexion, thumb to little:
    /// its middle joint (the thumb's J4, then J7, J10, J13, J15), each bent
    /// over 0–112° by one sensor of the glove: the mapping's
    /// [`HandMapping::curl_output`](crate::HandMapping::curl_output)s.
    pub const FLEXION_OF_FINGER: [&str; 5] = ["J4", "J7", "J10", "J13", "J15"];

    /// Sensor 10 of the paper (0-based channel 9): the thumb's opposition.
    pub const OPPOSITION: usize = 9;

    /// The input of each joint of Table 1, in its order.
    pub const INPUT_OF_JOINT: [JointInput; 16] = [
        JointInput::Sensor(OPPOSITION), // J1 ← sensor 10, thumb opposition
        JointInput::Sensor(2),          // J2 ← sensor 3, thumb-index spread
        JointInput::ThumbRoll,          // J3 ← sensors 1, 2, 3, 10
        JointInput::Sensor(1),          // J4 ← sensor 2, thumb middle
        JointInput::Sensor(0),          // J5 ← sensor 1, thumb knuckle
        JointInput::Held,               // J6 (unused in the TELESAR V paper)
        JointInput::Sensor(4),          // J7 ← index middle
        JointInput::Sensor(3),          // J8 ← index knuckle
        JointInput::Held,               // J9 (unused in the TELESAR V paper)
        JointInput::Sensor(7),          // J10 ← middle middle
        JointInput::Sensor(6),          // J11 ← middle knuckle
        JointInput::Sensor(11),         // J12 ← ring-little spread
        JointInput::Sensor(10),         // J13 ← ring middle
        JointInput::SameAs("J11"),      // J14: its sensor is now sensor 10
        JointInput::Sensor(13),         // J15 ← little middle
        JointInput::Sensor(12),         // J16 ← little knuckle
    ];

    /// Coupling of the distal joint to the middle joint (section 3.1).
    pub const COUPLING: f64 = 0.7;

    /// Table 1 in radians, joint by joint.
    // Table 1's rows are finite, ordered and nested.
    #[allow(clippy::expect_used)]
    pub fn joint_limits() -> Vec<(&'static str, Limits<Rad>)> {
        let rad = |(a, b): (f64, f64)| (Deg(a).to_rad(), Deg(b).to_rad());
        JOINT_LIMITS_DEG
            .iter()
            .map(|&(n, m, e)| (n, Limits::new(rad(m), rad(e)).expect("Table 1 nests")))
            .collect()
    }

    /// Min/max calibration of the 14 channels over the nominal 1.0–2.4 V
    /// signal range (section 2.1), rising with flexion, full scale 1.
    // The nominal range is valid and one calibration per channel.
    #[allow(clippy::expect_used)]
    pub fn nominal_calibration() -> GloveCalibration {
        let layout = phalanx_sensors::presets::telesar::glove();
        let channels = layout
            .channels()
            .iter()
            .map(|c| ChannelCalibration::new(c.name(), 1.0, 2.4, 1.0, Direction::Rising))
            .collect::<phalanx_sensors::Result<Vec<_>>>()
            .expect("nominal range is valid");
        GloveCalibration::from_channels(layout, channels).expect("one calibration per channel")
    }

    /// The mapping with the nominal calibration and uncalibrated models.
    // The tables above are consistent, so the mapping is valid.
    #[allow(clippy::expect_used)]
    pub fn mapping() -> HandMapping {
        let mut outputs: Vec<OutputSpec> = joint_limits()
            .into_iter()
            .zip(INPUT_OF_JOINT)
            .map(|((name, l), input)| {
                let (Rad(lo), Rad(hi)) = l.electrical();
                let bound = if hi > 0.0 { hi } else { lo };
                let source = match input {
                    JointInput::Sensor(channel) => {
                        let model = ArcsinBend::new(0.0, bound / FRAC_PI_2).expect("finite limits");
                        OutputSource::Channel {
                            channel,
                            model: BendModel::Arcsin(model),
                        }
                    }
                    JointInput::ThumbRoll => OutputSource::ThumbRoll(
                        ThumbRoll::new([OPPOSITION, 0, 1, 2], bound).expect("finite limits"),
                    ),
                    JointInput::SameAs(master) => OutputSource::Coupled(
                        Coupling::new(master, 1.0, 0.0).expect("finite ratio"),
                    ),
                    JointInput::Held => OutputSource::Fixed(0.0),
                };
                OutputSpec::new(name, source, l, Rad(0.0)).expect("0 is inside Table 1")
            })
            .collect();
        for (finger, middle_joint) in [
            ("index", "J7"),
            ("middle", "J10"),
            ("ring", "J13"),
            ("little", "J15"),
        ] {
            let range = Limits::same(Rad(0.0), Deg(COUPLING * 112.0).to_rad()).expect("ordered");
            let coupling = Coupling::new(middle_joint, COUPLING, 0.0).expect("finite ratio");
            outputs.push(
                OutputSpec::new(
                    format!("{finger} distal"),
                    OutputSource::Coupled(coupling),
                    range,
                    Rad(0.0),
                )
                .expect("0 is inside the range"),
            );
        }
        HandMapping::new(Some(nominal_calibration()), None, outputs)
            .expect("the preset is consistent")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::Command;
    use approx::assert_relative_eq;

    #[test]
    fn telesar_preset_follows_table_1() {
        let mut m = telesar::mapping();
        assert_eq!(m.outputs().len(), 20);
        // Fully bent glove: every driven joint at its bound, distal at 0.7 × middle joint.
        let mut c = [Command::default(); 20];
        m.apply(&[2.4; 14], &mut c).unwrap();
        assert_relative_eq!(c[0].deg().0, -120.0, epsilon = 1e-12); // J1
        assert_relative_eq!(c[6].rad().0, 112f64.to_radians(), epsilon = 1e-12); // J7
        assert_relative_eq!(c[7].rad().0, 85f64.to_radians(), epsilon = 1e-12); // J8
        assert_eq!((c[5].rad().0, c[8].rad().0), (0.0, 0.0)); // J6, J9 fixed
        assert_relative_eq!(c[16].rad().0, 0.7 * c[6].rad().0, epsilon = 1e-12);
        // The thumb: J2 spread, J4/J5 flexed, J3 rolled by ThumbRoll with the
        // thumb spread wide (sensor 3 full): 45° · (1 + 1 + 1 + 0) / 4.
        assert_relative_eq!(c[1].deg().0, -65.0, epsilon = 1e-12);
        assert_relative_eq!(c[2].deg().0, 33.75, epsilon = 1e-12);
        assert_relative_eq!(c[3].deg().0, 112.0, epsilon = 1e-12);
        assert_relative_eq!(c[4].deg().0, 85.0, epsilon = 1e-12);
        // The ring knuckle follows the middle finger's.
        assert_eq!(c[13].rad(), c[10].rad());
        assert!(c.iter().all(|c| c.unit() == phalanx_math::AngleUnit::Rad));
        // Only the opposition sensor bent: J1 opposes, J3 rolls half way
        // (an opposed, straight thumb next to the index), the rest is open.
        let mut frame = [1.0; 14];
        frame[telesar::OPPOSITION] = 2.4;
        m.apply(&frame, &mut c).unwrap();
        assert_relative_eq!(c[0].deg().0, -120.0, epsilon = 1e-12);
        assert_relative_eq!(c[2].deg().0, 22.5, epsilon = 1e-12);
        assert!(c[3..].iter().all(|c| c.rad().0.abs() < 1e-12));
        // A bad opposition channel faults the roll: it holds its last
        // good value for three frames, then goes to its safe value.
        frame[telesar::OPPOSITION] = f64::NAN;
        for _ in 0..3 {
            m.apply(&frame, &mut c).unwrap();
            assert!(c[2].fault.is_some() && c[2].held);
            assert_relative_eq!(c[2].deg().0, 22.5, epsilon = 1e-12);
        }
        m.apply(&frame, &mut c).unwrap();
        assert!(c[2].fault.is_some() && !c[2].held && c[2].rad().0 == 0.0);
        // Table 1's drives: fourteen used, J6 and J9 named by the text.
        let used: Vec<_> = telesar::DRIVE_OF_JOINT.iter().filter(|d| d.2).collect();
        assert_eq!(used.len(), 14);
        assert_eq!(telesar::DRIVE_OF_JOINT[0], ("J1", "D12", true));
        assert_eq!(telesar::DRIVE_OF_JOINT[5], ("J6", "D16", false));
        let mut drives: Vec<_> = telesar::DRIVE_OF_JOINT.iter().map(|d| d.1).collect();
        drives.sort_unstable();
        drives.dedup();
        assert_eq!(drives.len(), 16);
        // Open hand: zeros.
        m.apply(&[1.0; 14], &mut c).unwrap();
        assert!(c.iter().all(|c| c.rad().0.abs() < 1e-12));
    }

    #[test]
    fn inmoov_final_angles_and_pulses() {
        let mut m = inmoov::mapping();
        let mut c = [Command::default(); 5];
        // Fully bent past the calibrated bounds: final angles, Table 3.1.
        m.apply(&[0.2; 5], &mut c).unwrap();
        let finals = phalanx_sensors::presets::inmoov::final_servo_angles();
        for (finger, f) in finals.iter() {
            let k = m.finger_output(finger).unwrap();
            assert_eq!(m.outputs()[k].name(), format!("{finger} servo"));
            assert_eq!(c[k].deg(), *f);
            assert_relative_eq!(
                c[k].pulse_us.unwrap(),
                500.0 + 1500.0 * f.0 / 180.0,
                epsilon = 1e-9
            );
        }
    }
}
