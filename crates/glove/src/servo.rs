//! The servo side: angle ↔ pulse width and duty cycle (Eq. (3.4) of
//! the InMoov thesis), direction, trim, and the tendon tables that
//! relate one servo to the three joints of a finger (Table 2.1 of the InMoov thesis).

use crate::error::{Error, Result};
use phalanx_math::check;
use phalanx_math::{Deg, OutOfRange, Table1d};

/// The pulse a hobby servo reads: `pulse_ms = m · angle_deg + C`, Eq. (3.4)
/// of the InMoov thesis, over `[0, range_deg]`, repeated at `frequency_hz`.
///
/// | preset | pulse range | angle range | frequency | source |
/// | --- | --- | --- | --- | --- |
/// | [`crate::presets::inmoov::servo_pwm`] | 0.5–2 ms | 0–180° | 50 Hz | Eq. (3.4) of the InMoov thesis |
/// | [`ServoPwm::arduino_default`] | 0.544–2.4 ms | 0–180° | 50 Hz | Arduino `Servo` library defaults |
///
/// ```
/// use phalanx_glove::ServoPwm;
/// use phalanx_math::Deg;
/// let pwm = phalanx_glove::presets::inmoov::servo_pwm();
/// assert!((pwm.pulse_ms(Deg(90.0)) - 1.25).abs() < 1e-12); // midpoint
/// assert!((pwm.duty_cycle(Deg(180.0)) - 0.1).abs() < 1e-12); // 2 ms of 20 ms
/// assert_eq!(pwm.pulse_ms(Deg(f64::NAN)), pwm.pulse_ms(Deg(0.0))); // NaN: the safe end
/// # Ok::<(), phalanx_glove::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "PwmData"))]
pub struct ServoPwm {
    min_pulse_ms: f64,
    max_pulse_ms: f64,
    range_deg: f64,
    frequency_hz: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    ServoPwm as PwmData {
        min_pulse_ms: f64,
        max_pulse_ms: f64,
        range_deg: f64,
        frequency_hz: f64,
    }
    load(d) => Self::new(d.min_pulse_ms, d.max_pulse_ms, d.range_deg, d.frequency_hz);
}

impl ServoPwm {
    /// Pulse widths at 0° and at `range_deg`, and the frame rate.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 < min < max`, the range is
    /// positive and the whole pulse fits in one period.
    pub fn new(
        min_pulse_ms: f64,
        max_pulse_ms: f64,
        range_deg: f64,
        frequency_hz: f64,
    ) -> Result<Self> {
        for (name, v) in [
            ("min_pulse_ms", min_pulse_ms),
            ("max_pulse_ms", max_pulse_ms),
            ("range_deg", range_deg),
            ("frequency_hz", frequency_hz),
        ] {
            check::positive(name, v)?;
        }
        if min_pulse_ms >= max_pulse_ms {
            return Err(Error::InvalidParameter {
                name: "max_pulse_ms",
                value: max_pulse_ms,
                reason: "must exceed min_pulse_ms",
            });
        }
        if max_pulse_ms * frequency_hz > 1000.0 {
            return Err(Error::InvalidParameter {
                name: "frequency_hz",
                value: frequency_hz,
                reason: "the longest pulse must fit in one period",
            });
        }
        Ok(Self {
            min_pulse_ms,
            max_pulse_ms,
            range_deg,
            frequency_hz,
        })
    }

    /// The Arduino `Servo` library's defaults: 544 µs to 2400 µs over 0..180°.
    pub fn arduino_default() -> Self {
        Self {
            min_pulse_ms: 0.544,
            max_pulse_ms: 2.4,
            range_deg: 180.0,
            frequency_hz: 50.0,
        }
    }

    /// Angle range: the servo turns over `0..range`.
    pub fn range(&self) -> Deg {
        Deg(self.range_deg)
    }

    /// Pulse widths at 0° and at the end of the range, ms.
    pub fn pulse_range_ms(&self) -> (f64, f64) {
        (self.min_pulse_ms, self.max_pulse_ms)
    }

    /// Slope `m` of Eq. (3.4), ms per degree.
    pub fn slope_ms_per_deg(&self) -> f64 {
        (self.max_pulse_ms - self.min_pulse_ms) / self.range_deg
    }

    /// Pulse width, ms, for an angle, clamped to the servo's range; NaN
    /// gives the 0° pulse.
    #[inline]
    pub fn pulse_ms(&self, angle: Deg) -> f64 {
        let a = if angle.0.is_nan() {
            0.0
        } else {
            angle.0.clamp(0.0, self.range_deg)
        };
        // The clamp keeps rounding (2.4000000000000004 at 180°) inside.
        (self.min_pulse_ms + self.slope_ms_per_deg() * a)
            .clamp(self.min_pulse_ms, self.max_pulse_ms)
    }

    /// Duty cycle (0..1) for an angle: pulse width times frequency.
    #[inline]
    pub fn duty_cycle(&self, angle: Deg) -> f64 {
        self.pulse_ms(angle) * self.frequency_hz / 1000.0
    }

    /// The angle a pulse commands, the inverse of [`ServoPwm::pulse_ms`].
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN, [`Error::InvalidParameter`] outside
    /// the pulse range.
    pub fn angle(&self, pulse_ms: f64) -> Result<Deg> {
        check::finite("pulse width", pulse_ms)?;
        if !(self.min_pulse_ms..=self.max_pulse_ms).contains(&pulse_ms) {
            return Err(Error::InvalidParameter {
                name: "pulse_ms",
                value: pulse_ms,
                reason: "outside the servo's pulse range",
            });
        }
        Ok(Deg((pulse_ms - self.min_pulse_ms) / self.slope_ms_per_deg()))
    }
}

/// How one finger's joints follow its servo: Table 2.1 of the InMoov thesis, one
/// piecewise-linear table per joint over the servo angle (degrees in,
/// degrees out), clamped beyond the measured range.
///
/// ```
/// use phalanx_glove::TendonFinger;
/// let index = phalanx_glove::presets::inmoov::index_joints();
/// assert_eq!(index.joints_deg(55.0)?, vec![90.0, 20.0, 30.0]);
/// // Joint 1 reaches 90° at 55° of servo and stays: its inverse covers 0..90°.
/// assert!((index.servo_deg_for(0, 65.0)? - 27.5).abs() < 1e-9);
/// # Ok::<(), phalanx_glove::Error>(())
/// ```
///
/// Loaded through the checks of [`TendonFinger::new`]: at least one joint,
/// every joint on the same servo knots.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "TendonData", into = "TendonData"))]
pub struct TendonFinger {
    joints: Vec<Table1d>,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    TendonFinger as TendonData {
        joints: Vec<Table1d>,
    }
    load(d) => {
        let first = d
            .joints
            .first()
            .ok_or(Error::Degenerate("a finger needs a joint"))?;
        let servo = first.x().to_vec();
        let columns: Vec<&[f64]> = d.joints.iter().map(|t| t.y()).collect();
        if d.joints.iter().any(|t| t.x() != servo.as_slice()) {
            return Err(Error::Degenerate(
                "every joint must use the same servo angles",
            ));
        }
        Self::new(&servo, &columns)
    };
    save;
}

impl TendonFinger {
    /// A finger from knots: servo angles (strictly increasing) and, per
    /// joint, the joint angle at each.
    ///
    /// # Errors
    ///
    /// From [`Table1d::new`] for unsorted or non-finite knots;
    /// [`Error::LengthMismatch`] for a joint column of the wrong length.
    pub fn new(servo_deg: &[f64], joints_deg: &[&[f64]]) -> Result<Self> {
        if joints_deg.is_empty() {
            return Err(Error::Degenerate("a finger needs a joint"));
        }
        let joints = joints_deg
            .iter()
            .map(|col| {
                check::same_len("joint column", servo_deg.len(), col.len())?;
                Ok(Table1d::new(
                    servo_deg.to_vec(),
                    col.to_vec(),
                    OutOfRange::Clamp,
                )?)
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { joints })
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.joints.len()
    }

    /// Joint angles (degrees) at a servo angle.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a NaN or infinite angle.
    pub fn joints_deg(&self, servo_deg: f64) -> Result<Vec<f64>> {
        check::finite("servo angle", servo_deg)?;
        Ok(self
            .joints
            .iter()
            .map(|t| t.eval(servo_deg))
            .collect::<core::result::Result<_, _>>()?)
    }

    /// The servo angle that puts joint `joint` at `joint_deg`, on the part
    /// of the table from its start where that joint rises strictly (where
    /// the inverse is unique); beyond it the result is clamped.
    ///
    /// # Errors
    ///
    /// [`Error::LengthMismatch`] for a joint that does not exist;
    /// [`Error::Degenerate`] when the joint does not rise from the start
    /// (the pinky's second joint never moves); [`Error::NonFinite`] for NaN.
    pub fn servo_deg_for(&self, joint: usize, joint_deg: f64) -> Result<f64> {
        check::finite("joint angle", joint_deg)?;
        let t = self.joints.get(joint).ok_or(Error::LengthMismatch {
            what: "joint index",
            expected: self.joints.len(),
            got: joint,
        })?;
        let (x, y) = (t.x(), t.y());
        // Strictly rising run after the joint leaves its start value.
        let start = y
            .windows(2)
            .position(|w| w[1] > w[0])
            .ok_or(Error::Degenerate("this joint never rises"))?;
        let end = start
            + 1
            + y[start + 1..]
                .windows(2)
                .take_while(|w| w[1] > w[0])
                .count();
        let inverse = Table1d::new(
            y[start..=end].to_vec(),
            x[start..=end].to_vec(),
            OutOfRange::Clamp,
        )?;
        Ok(inverse.eval(joint_deg)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eq_3_4_endpoints_midpoint_and_slope() {
        let p = crate::presets::inmoov::servo_pwm();
        assert_relative_eq!(p.pulse_ms(Deg(0.0)), 0.5);
        assert_relative_eq!(p.pulse_ms(Deg(180.0)), 2.0);
        assert_relative_eq!(p.pulse_ms(Deg(90.0)), 1.25);
        // The thesis prints the slope rounded: 0.0083 ms/°.
        assert_relative_eq!(p.slope_ms_per_deg(), 0.0083, epsilon = 5e-5);
        assert_relative_eq!(p.duty_cycle(Deg(0.0)), 0.025);
        assert_relative_eq!(p.angle(1.25).unwrap().0, 90.0, epsilon = 1e-12);
        assert_eq!(p.pulse_ms(Deg(400.0)), 2.0);
        assert_eq!(p.pulse_ms(Deg(f64::NEG_INFINITY)), 0.5);
        let a = ServoPwm::arduino_default();
        assert_relative_eq!(a.pulse_ms(Deg(180.0)), 2.4);
        assert_relative_eq!(a.pulse_ms(Deg(90.0)), 1.472, epsilon = 1e-12);
        assert!(ServoPwm::new(2.0, 1.0, 180.0, 50.0).is_err());
        assert!(ServoPwm::new(0.5, 25.0, 180.0, 50.0).is_err());
        assert!(p.angle(3.0).is_err());
    }

    /// A row of Table 2.1: the servo angle and the joint angles, degrees.
    type Row = (f64, &'static [f64]);

    /// Table 2.1 of the InMoov thesis as printed, finger by finger.
    const TABLE_2_1: [(&str, &[Row]); 5] = [
        (
            "index",
            &[
                (0.0, &[0.0, 0.0, 0.0]),
                (20.0, &[50.0, 0.0, 0.0]),
                (35.0, &[80.0, 10.0, 0.0]),
                (55.0, &[90.0, 20.0, 30.0]),
                (130.0, &[90.0, 90.0, 45.0]),
            ],
        ),
        (
            "middle",
            &[
                (0.0, &[0.0, 0.0, 0.0]),
                (30.0, &[60.0, 0.0, 0.0]),
                (100.0, &[90.0, 10.0, 10.0]),
                (175.0, &[90.0, 70.0, 30.0]),
            ],
        ),
        (
            "ring",
            &[
                (0.0, &[0.0, 0.0, 0.0]),
                (30.0, &[60.0, 0.0, 0.0]),
                (60.0, &[90.0, 10.0, 10.0]),
                (130.0, &[90.0, 50.0, 30.0]),
            ],
        ),
        (
            "pinky",
            &[
                (0.0, &[0.0, 0.0, 0.0]),
                (12.0, &[10.0, 0.0, 70.0]),
                (30.0, &[60.0, 0.0, 70.0]),
                (40.0, &[80.0, 0.0, 70.0]),
                (90.0, &[80.0, 50.0, 70.0]),
            ],
        ),
        (
            "thumb",
            &[
                (0.0, &[0.0, 0.0]),
                (10.0, &[0.0, 0.0]),
                (20.0, &[35.0, 0.0]),
                (90.0, &[60.0, 50.0]),
            ],
        ),
    ];

    fn finger(name: &str) -> TendonFinger {
        match name {
            "index" => crate::presets::inmoov::index_joints(),
            "middle" => crate::presets::inmoov::middle_joints(),
            "ring" => crate::presets::inmoov::ring_joints(),
            "pinky" => crate::presets::inmoov::pinky_joints(),
            _ => crate::presets::inmoov::thumb_joints(),
        }
    }

    #[test]
    fn every_row_of_table_2_1_forward() {
        for (name, rows) in TABLE_2_1 {
            let f = finger(name);
            assert_eq!(f.joints(), rows[0].1.len(), "{name}");
            for &(servo, joints) in rows {
                assert_eq!(f.joints_deg(servo).unwrap(), joints, "{name} at {servo}°");
            }
            // Past the final position the last row holds.
            let (last, joints) = rows[rows.len() - 1];
            assert_eq!(f.joints_deg(last + 40.0).unwrap(), joints, "{name}");
        }
    }

    #[test]
    fn every_row_of_table_2_1_inverse_where_the_joint_rises() {
        for (name, rows) in TABLE_2_1 {
            let f = finger(name);
            for joint in 0..rows[0].1.len() {
                // The rows of the first strictly rising run of this joint.
                let ys: Vec<f64> = rows.iter().map(|r| r.1[joint]).collect();
                let Some(start) = ys.windows(2).position(|w| w[1] > w[0]) else {
                    panic!("{name} joint {joint} never moves in Table 2.1");
                };
                let run = ys[start..].windows(2).take_while(|w| w[1] > w[0]).count();
                for &(servo, joints) in &rows[start..=start + run] {
                    let back = f.servo_deg_for(joint, joints[joint]).unwrap();
                    assert_relative_eq!(back, servo, epsilon = 1e-9);
                }
            }
        }
    }

    #[test]
    fn table_2_1_inverses_between_rows_and_errors() {
        let m = crate::presets::inmoov::middle_joints();
        // Joint 2 of the middle finger rises from 30° of servo on.
        let s = m.servo_deg_for(1, 40.0).unwrap();
        assert_relative_eq!(m.joints_deg(s).unwrap()[1], 40.0, epsilon = 1e-9);
        // The pinky's second joint moves only in the final row: 25° is
        // half way from 40° to 90° of servo.
        let p = crate::presets::inmoov::pinky_joints();
        assert_relative_eq!(p.servo_deg_for(1, 25.0).unwrap(), 65.0, epsilon = 1e-9);
        assert!(m.servo_deg_for(5, 10.0).is_err());
        assert!(
            crate::presets::inmoov::thumb_joints()
                .servo_deg_for(2, 10.0)
                .is_err()
        );
        assert!(TendonFinger::new(&[0.0, 10.0], &[&[0.0]]).is_err());
    }
}
