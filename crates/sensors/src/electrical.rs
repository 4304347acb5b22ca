//! Electrical front end: the voltage divider a flex sensor or FSR sits in,
//! and the ADC that reads it.

use crate::error::{Error, Result};
use phalanx_math::check;

/// Which leg of the divider the sensor is.
///
/// ```text
///  supply ─┬─ upper leg ─┬─ lower leg ─┬─ ground
///                        └── output
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SensorLeg {
    /// Sensor between output and ground: `V = Vs · Rs / (Rs + R)`, Eq. (3.1)
    /// of the InMoov thesis. The output rises as the sensor's
    /// resistance rises (a flex sensor bends).
    Lower,
    /// Sensor between supply and output: `V = Vs · R / (R + Rs)`. The output
    /// falls as the sensor bends, as the volts of Table 3.1 of the InMoov thesis and the
    /// ADC readings of the extra-fingers paper (highest when flat) do.
    Upper,
}

/// A resistive divider of a fixed resistor and a sensor.
///
/// ```
/// use phalanx_sensors::{SensorLeg, VoltageDivider};
/// let d = VoltageDivider::new(5.0, 3_300.0, SensorLeg::Lower)?; // Eq. (3.1) of the InMoov thesis
/// let v = d.volts(12_776.0)?;
/// assert!((v - 5.0 * 12_776.0 / 16_076.0).abs() < 1e-12);
/// assert!((d.sensor_ohms(v)? - 12_776.0).abs() < 1e-6);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "DividerData", into = "DividerData")
)]
pub struct VoltageDivider {
    supply_volts: f64,
    fixed_ohms: f64,
    sensor_leg: SensorLeg,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    VoltageDivider as DividerData {
        supply_volts: f64,
        fixed_ohms: f64,
        sensor_leg: SensorLeg,
    }
    load(d) => Self::new(d.supply_volts, d.fixed_ohms, d.sensor_leg);
    save;
}

impl VoltageDivider {
    /// A divider with supply `supply_volts` and fixed resistor `fixed_ohms`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless both are positive and finite.
    pub fn new(supply_volts: f64, fixed_ohms: f64, sensor_leg: SensorLeg) -> Result<Self> {
        Ok(Self {
            supply_volts: check::positive("supply_volts", supply_volts)?,
            fixed_ohms: check::positive("fixed_ohms", fixed_ohms)?,
            sensor_leg,
        })
    }

    /// Supply voltage, volts.
    pub fn supply_volts(&self) -> f64 {
        self.supply_volts
    }

    /// Fixed resistor, ohms.
    pub fn fixed_ohms(&self) -> f64 {
        self.fixed_ohms
    }

    /// Where the sensor sits.
    pub fn sensor_leg(&self) -> SensorLeg {
        self.sensor_leg
    }

    /// Output voltage for a sensor resistance in ohms.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a negative or non-finite resistance.
    pub fn volts(&self, sensor_ohms: f64) -> Result<f64> {
        check::non_negative("sensor_ohms", sensor_ohms)?;
        // The share of the supply across the output leg, in [0, 1], formed
        // first so that no product of two large values can overflow.
        let share = |leg: f64, other: f64| {
            let total = leg + other;
            if total == f64::INFINITY {
                // Both finite but their sum overflowed: scale both down.
                (leg / 2.0) / (leg / 2.0 + other / 2.0)
            } else {
                leg / total
            }
        };
        Ok(self.supply_volts
            * match self.sensor_leg {
                SensorLeg::Lower => share(sensor_ohms, self.fixed_ohms),
                SensorLeg::Upper => share(self.fixed_ohms, sensor_ohms),
            })
    }

    /// Sensor resistance in ohms that gives output `volts`.
    ///
    /// # Errors
    ///
    /// [`Error::AtRail`] unless `0 < volts < supply` (at a rail the sensor
    /// is open or shorted and its resistance is not finite or zero), or so
    /// close to a rail that the resistance is beyond `f64`.
    pub fn sensor_ohms(&self, volts: f64) -> Result<f64> {
        let at_rail = Error::AtRail {
            volts,
            supply_volts: self.supply_volts,
        };
        if !(volts > 0.0 && volts < self.supply_volts) {
            return Err(at_rail);
        }
        let ohms = match self.sensor_leg {
            SensorLeg::Lower => self.fixed_ohms * (volts / (self.supply_volts - volts)),
            SensorLeg::Upper => self.fixed_ohms * (self.supply_volts / volts - 1.0),
        };
        if ohms.is_finite() {
            Ok(ohms)
        } else {
            Err(at_rail)
        }
    }
}

/// A successive-approximation ADC as on the Arduino: `2^bits` codes over
/// `[0, reference_volts)`, code = `floor(V · 2^bits / Vref)` (the ATmega
/// data-sheet formula).
///
/// ```
/// use phalanx_sensors::{Adc, Saturation};
/// let adc = Adc::arduino_mega();
/// let r = adc.counts(2.5)?;
/// assert_eq!(r.counts, 512);
/// assert_eq!(adc.counts(6.0)?.saturation, Saturation::High);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "AdcData", into = "AdcData"))]
pub struct Adc {
    bits: u32,
    reference_volts: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    Adc as AdcData {
        bits: u32,
        reference_volts: f64,
    }
    load(d) => Self::new(d.bits, d.reference_volts);
    save;
}

/// Whether a conversion hit an end of the ADC range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Saturation {
    /// Inside the range.
    None,
    /// At or below 0 V: code 0.
    Low,
    /// At or above the reference: the largest code.
    High,
}

/// One conversion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct AdcReading {
    /// The code, `0 ..= 2^bits − 1`.
    pub counts: u32,
    /// Whether the input was clipped.
    pub saturation: Saturation,
}

impl Adc {
    /// An ADC of `bits` bits (1..=24) and reference `reference_volts`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for bits outside 1..=24 or a reference
    /// that is not positive and finite.
    pub fn new(bits: u32, reference_volts: f64) -> Result<Self> {
        if !(1..=24).contains(&bits) {
            return Err(Error::InvalidParameter {
                name: "bits",
                value: f64::from(bits),
                reason: "must be between 1 and 24",
            });
        }
        Ok(Self {
            bits,
            reference_volts: check::positive("reference_volts", reference_volts)?,
        })
    }

    /// The 10-bit, 5 V converter of the Arduino Mega 2560
    /// (the extra-fingers paper).
    pub fn arduino_mega() -> Self {
        Self {
            bits: 10,
            reference_volts: 5.0,
        }
    }

    /// Resolution in bits.
    pub fn bits(&self) -> u32 {
        self.bits
    }

    /// Reference voltage.
    pub fn reference_volts(&self) -> f64 {
        self.reference_volts
    }

    /// Largest code, `2^bits − 1`.
    pub fn max_counts(&self) -> u32 {
        (1u32 << self.bits) - 1
    }

    /// Converts a voltage, flagging saturation.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for NaN or infinite volts.
    pub fn counts(&self, volts: f64) -> Result<AdcReading> {
        check::finite("adc input", volts)?;
        // Volts far beyond the reference overflow to +inf here, which the
        // saturation below handles like any large code.
        let code = (volts / self.reference_volts * f64::from(1u32 << self.bits)).floor();
        let max = f64::from(self.max_counts());
        Ok(if code <= 0.0 {
            AdcReading {
                counts: 0,
                saturation: if volts <= 0.0 {
                    Saturation::Low
                } else {
                    Saturation::None
                },
            }
        } else if code >= max {
            AdcReading {
                counts: self.max_counts(),
                saturation: if code > max {
                    Saturation::High
                } else {
                    Saturation::None
                },
            }
        } else {
            // 0 < code < max: exact in u32.
            AdcReading {
                counts: code as u32,
                saturation: Saturation::None,
            }
        })
    }

    /// The lower edge of the voltage bin of a code, `counts · Vref / 2^bits`.
    ///
    /// # Errors
    ///
    /// [`Error::CountsOutOfRange`] above the largest code.
    pub fn volts(&self, counts: u32) -> Result<f64> {
        if counts > self.max_counts() {
            return Err(Error::CountsOutOfRange {
                counts,
                max_counts: self.max_counts(),
            });
        }
        Ok(f64::from(counts) / f64::from(1u32 << self.bits) * self.reference_volts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Table 3.1 of the InMoov thesis: (flat V, bent V, flat kΩ, bent kΩ).
    const TABLE_3_1: [(f64, f64, f64, f64); 5] = [
        (0.651, 0.355, 12.776, 26.000),
        (0.651, 0.421, 12.776, 21.157),
        (0.617, 0.317, 13.632, 29.717),
        (0.634, 0.330, 13.208, 28.378),
        (0.552, 0.252, 15.650, 37.972),
    ];

    #[test]
    fn table_3_1_fits_the_upper_leg() {
        let d = crate::presets::inmoov::divider();
        for (flat_v, bent_v, flat_k, bent_k) in TABLE_3_1 {
            for (v, k) in [(flat_v, flat_k), (bent_v, bent_k)] {
                let ohms = d.sensor_ohms(v).unwrap();
                assert_relative_eq!(ohms, k * 1e3, max_relative = 0.02);
            }
        }
        // Eq. (3.1) as written (5 V, sensor on the lower leg) is far off.
        let eq = crate::presets::inmoov::divider_eq_3_1();
        assert_relative_eq!(eq.volts(12_776.0).unwrap(), 3.974, epsilon = 1e-3);
    }

    #[test]
    fn upper_leg_output_falls_as_sensor_bends() {
        let d = crate::presets::extra_fingers::flex_divider();
        assert!(d.volts(25_000.0).unwrap() < d.volts(10_000.0).unwrap());
        assert_relative_eq!(d.volts(22_000.0).unwrap(), 2.5);
        assert_relative_eq!(d.volts(0.0).unwrap(), 5.0);
    }

    #[test]
    fn divider_rejects_bad_input() {
        assert!(matches!(
            VoltageDivider::new(0.0, 1.0, SensorLeg::Lower),
            Err(Error::InvalidParameter {
                name: "supply_volts",
                ..
            })
        ));
        let d = crate::presets::inmoov::divider_eq_3_1();
        assert!(matches!(d.volts(-1.0), Err(Error::InvalidParameter { .. })));
        assert!(matches!(d.sensor_ohms(5.0), Err(Error::AtRail { .. })));
        assert!(matches!(d.sensor_ohms(0.0), Err(Error::AtRail { .. })));
        assert!(matches!(d.sensor_ohms(f64::NAN), Err(Error::AtRail { .. })));
    }

    #[test]
    fn adc_codes_and_saturation() {
        let adc = Adc::arduino_mega();
        assert_eq!(adc.max_counts(), 1023);
        assert_eq!(adc.counts(0.0).unwrap().saturation, Saturation::Low);
        assert_eq!(adc.counts(-0.1).unwrap().counts, 0);
        assert_eq!(
            adc.counts(5.0).unwrap(),
            AdcReading {
                counts: 1023,
                saturation: Saturation::High
            }
        );
        // 4.996 V is the last bin below the reference: no saturation.
        assert_eq!(adc.counts(4.996).unwrap().saturation, Saturation::None);
        assert_relative_eq!(adc.volts(512).unwrap(), 2.5);
        assert!(matches!(
            adc.volts(1024),
            Err(Error::CountsOutOfRange { .. })
        ));
        assert!(matches!(adc.counts(f64::NAN), Err(Error::NonFinite { .. })));
        assert!(matches!(
            Adc::new(0, 5.0),
            Err(Error::InvalidParameter { name: "bits", .. })
        ));
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loading_checks_like_the_constructors() {
        let d: VoltageDivider =
            serde_json::from_str(r#"{"supply_volts":5,"fixed_ohms":3300,"sensor_leg":"Lower"}"#)
                .unwrap();
        assert_eq!(d, crate::presets::inmoov::divider_eq_3_1());
        let bad = r#"{"supply_volts":-5,"fixed_ohms":3300,"sensor_leg":"Lower"}"#;
        assert!(serde_json::from_str::<VoltageDivider>(bad).is_err());
        // Before, a 40-bit ADC loaded and then overflowed its shift.
        assert!(serde_json::from_str::<Adc>(r#"{"bits":40,"reference_volts":5}"#).is_err());
        let adc: Adc = serde_json::from_str(r#"{"bits":12,"reference_volts":3.3}"#).unwrap();
        assert_eq!(adc.max_counts(), 4095);
    }

    proptest! {
        /// Any divider that builds, any reading: an error or a finite
        /// value in the physical range.
        #[test]
        fn divider_and_adc_are_finite_or_refuse(
            supply in phalanx_testkit::hostile_f64(),
            fixed in phalanx_testkit::hostile_f64(),
            x in phalanx_testkit::hostile_f64(),
            upper in any::<bool>(),
            bits in 0u32..40,
            counts in any::<u32>(),
        ) {
            let leg = if upper { SensorLeg::Upper } else { SensorLeg::Lower };
            if let Ok(d) = VoltageDivider::new(supply, fixed, leg) {
                if let Ok(v) = d.volts(x) {
                    prop_assert!(phalanx_testkit::within(v, (0.0, supply)), "{}", v);
                }
                if let Ok(r) = d.sensor_ohms(x) {
                    prop_assert!(r.is_finite() && r >= 0.0, "{}", r);
                }
            }
            if let Ok(adc) = Adc::new(bits, supply) {
                if let Ok(r) = adc.counts(x) {
                    prop_assert!(r.counts <= adc.max_counts());
                }
                if let Ok(v) = adc.volts(counts) {
                    prop_assert!(phalanx_testkit::within(v, (0.0, supply)), "{}", v);
                }
            }
        }

        #[test]
        fn divider_round_trips(ohms in 1.0..1e6f64, upper in any::<bool>()) {
            let leg = if upper { SensorLeg::Upper } else { SensorLeg::Lower };
            let d = VoltageDivider::new(5.0, 22_000.0, leg).unwrap();
            let back = d.sensor_ohms(d.volts(ohms).unwrap()).unwrap();
            prop_assert!((back - ohms).abs() <= 1e-9 * ohms);
        }

        #[test]
        fn adc_code_brackets_input(volts in 0.0..5.0f64) {
            let adc = Adc::arduino_mega();
            let r = adc.counts(volts).unwrap();
            let lo = adc.volts(r.counts).unwrap();
            prop_assert!(lo <= volts && volts < lo + 5.0 / 1024.0 + 1e-12);
        }
    }
}
