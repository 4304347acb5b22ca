//! Gloves and sensors of the papers, as values the caller can change.

/// The five-flex-sensor glove of the InMoov hand.
///
/// Raw values are divider volts, falling as a finger bends (Table 3.1), so
/// channels are [`Direction::Inverted`](crate::Direction::Inverted) with a
/// full scale of 1: the bend is the fraction of the flat-to-bent span.
/// Eq. (3.5) of the InMoov thesis is this bend times the finger's final servo angle.
///
/// Frames list the fingers in [`inmoov::FRAME_ORDER`], thumb first; each channel
/// is named after its finger.
pub mod inmoov {
    use crate::{
        ChannelCalibration, ChannelSpec, Direction, GloveCalibration, GloveLayout, SensorLeg,
        VoltageDivider,
    };
    use phalanx_math::{Deg, Finger, Hand, Limits, Order};

    /// The flex divider that Table 3.1 implies: its kΩ column equals
    /// `3.3 kΩ · (Vs / V − 1)` with the sensor on the upper leg and an
    /// effective `Vs ≈ 3.17 V` (all ten rows within 2 %), not the 5 V
    /// lower-leg divider of Eq. (3.1) ([`divider_eq_3_1`]), which would
    /// give 3.97 V for the flat thumb's 12.776 kΩ instead of 0.651 V.
    // Constant, valid values.
    #[allow(clippy::expect_used)]
    pub fn divider() -> VoltageDivider {
        VoltageDivider::new(3.17, 3_300.0, SensorLeg::Upper).expect("a valid divider")
    }

    /// The flex divider as Eq. (3.1) states it: 5 V, 3.3 kΩ, sensor on
    /// the lower leg. The volts and kΩ of Table 3.1 fit [`divider`]
    /// instead.
    // Constant, valid values.
    #[allow(clippy::expect_used)]
    pub fn divider_eq_3_1() -> VoltageDivider {
        VoltageDivider::new(5.0, 3_300.0, SensorLeg::Lower).expect("a valid divider")
    }

    /// The order of the five channels in a frame.
    pub const FRAME_ORDER: Order = Order::ThumbToLittle;

    /// The servo angle each finger reaches fully bent, Table 3.1 of the InMoov thesis:
    /// thumb 90°, index 130°, middle 175°, ring 130°, little 90°. Eq. (3.5)
    /// maps the calibrated bend onto `0..final`.
    pub fn final_servo_angles() -> Hand<Deg> {
        Hand::from_order(FRAME_ORDER, [90.0, 130.0, 175.0, 130.0, 90.0]).map(Deg)
    }

    /// The servo limits of the hand: mechanical 0..180° (the servos'
    /// travel), electrical 0 to the final angle of Table 3.1. Glove
    /// mappings and grasp predictions of the InMoov hand clamp to these.
    // The final angles lie inside 0..180°.
    #[allow(clippy::expect_used)]
    pub fn servo_limits() -> Hand<Limits<Deg>> {
        final_servo_angles().map(|f| {
            Limits::new((Deg(0.0), Deg(180.0)), (Deg(0.0), f)).expect("finals inside 0..180°")
        })
    }

    /// Flat and fully bent divider volts of one finger.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct FlexBounds {
        /// Volts with the finger flat.
        pub flat_volts: f64,
        /// Volts with the finger fully bent.
        pub bent_volts: f64,
    }

    /// "Actual" bounds of Tables 3.1 and 3.3: the volts measured flat and
    /// fully bent.
    pub fn actual_bounds() -> Hand<FlexBounds> {
        bounds([
            (0.651, 0.355),
            (0.651, 0.421),
            (0.617, 0.317),
            (0.634, 0.330),
            (0.552, 0.252),
        ])
    }

    /// "Calibrated" bounds of Table 3.3, narrower than the actual ones so
    /// that a hand that does not open or close fully still reaches both
    /// ends. The middle finger is the exception the table records: its
    /// calibrated bent bound (0.300 V) lies beyond the actual 0.317 V, so a
    /// fully bent middle finger reads 0.94 of full bend.
    pub fn calibrated_bounds() -> Hand<FlexBounds> {
        bounds([
            (0.620, 0.360),
            (0.620, 0.440),
            (0.580, 0.300),
            (0.620, 0.400),
            (0.520, 0.300),
        ])
    }

    /// Bounds listed thumb to little, as the tables list them.
    fn bounds(pairs: [(f64, f64); 5]) -> Hand<FlexBounds> {
        Hand::from_order(Order::ThumbToLittle, pairs).map(|(flat_volts, bent_volts)| FlexBounds {
            flat_volts,
            bent_volts,
        })
    }

    /// The glove layout: five inverted channels of full scale 1, and a
    /// recorded range of at least 0.05 V to count as moved.
    pub fn glove() -> GloveLayout {
        GloveLayout::new(
            FRAME_ORDER
                .fingers()
                .iter()
                .map(|finger| ChannelSpec::preset(finger.name(), 1.0, Direction::Inverted, 0.05))
                .collect(),
        )
    }

    // The tabulated bounds are constants checked by the tests below, so
    // building their calibration cannot fail.
    #[allow(clippy::expect_used)]
    fn calibration(bounds: Hand<FlexBounds>) -> GloveCalibration {
        let channels = FRAME_ORDER
            .fingers()
            .into_iter()
            .map(|finger: Finger| {
                let b = bounds[finger];
                ChannelCalibration::new(
                    finger.name(),
                    b.bent_volts,
                    b.flat_volts,
                    1.0,
                    Direction::Inverted,
                )
            })
            .collect::<crate::Result<Vec<_>>>()
            .expect("tabulated bounds are valid");
        GloveCalibration::from_channels(glove(), channels).expect("one calibration per channel")
    }

    /// Calibration with the actual bounds of Table 3.1.
    pub fn actual_calibration() -> GloveCalibration {
        calibration(actual_bounds())
    }

    /// Calibration with the calibrated bounds of Table 3.3.
    pub fn calibrated_calibration() -> GloveCalibration {
        calibration(calibrated_bounds())
    }
}

/// The three-flex-sensor glove of the extra robotic fingers,
/// the extra-fingers paper.
///
/// Raw values are 10-bit ADC counts from the 22 kΩ divider; they fall as a
/// finger bends, so the channels are inverted. The paper reports maxima of
/// 140 (x1, thumb) and 110 (x2, index) "after processing": those are the
/// full scales. The middle-finger channel x3 only feeds the position-hold
/// threshold of 115 (Table 4); the paper gives no maximum for it, and 140 is
/// assumed, like the thumb's, so that 115 lies near full flexion as the
/// paper describes.
pub mod extra_fingers {
    use crate::{ChannelSpec, Direction, GloveLayout, SensorLeg, VoltageDivider};

    /// The flex divider: 22 kΩ on the 5 V of the Arduino Mega, sensor on
    /// the upper leg so that the ADC reading is highest with the finger
    /// flat, as the paper reports.
    // Constant, valid values.
    #[allow(clippy::expect_used)]
    pub fn flex_divider() -> VoltageDivider {
        VoltageDivider::new(5.0, 22_000.0, SensorLeg::Upper).expect("a valid divider")
    }

    /// The glove layout: x1 thumb, x2 index, x3 middle; a sensor must move
    /// by at least 20 counts during calibration.
    pub fn glove() -> GloveLayout {
        let spec =
            |name, full_scale| ChannelSpec::preset(name, full_scale, Direction::Inverted, 20.0);
        GloveLayout::new(vec![
            spec("x1 thumb", 140.0),
            spec("x2 index", 110.0),
            spec("x3 middle", 140.0),
        ])
    }
}

/// The 5DT-14 data glove of TELESAR V.
///
/// Fourteen optical bend sensors whose signal spans about 1 V to 2.4 V
/// (section 2.1). The names follow 5DT's numbering: two sensors per finger
/// (knuckle and middle joint) and four between fingers, numbered 1..14 in
/// the order of `CHANNELS`. TELESAR V moved sensor 10,
/// the ring finger's knuckle sensor, to detect the thumb's opposition
/// (section 2.1, "not commonly used in manipulation"), so channel 10 is
/// named `thumb opposition` here. Channels are normalised to 0..1, rising
/// with flexion, and must move by 0.1 V during calibration.
pub mod telesar {
    use crate::{ChannelSpec, Direction, GloveLayout};

    /// Channel names in frame order.
    pub const CHANNELS: [&str; 14] = [
        "thumb knuckle",
        "thumb middle",
        "thumb-index",
        "index knuckle",
        "index middle",
        "index-middle",
        "middle knuckle",
        "middle middle",
        "middle-ring",
        "thumb opposition",
        "ring middle",
        "ring-little",
        "little knuckle",
        "little middle",
    ];

    /// The glove layout.
    pub fn glove() -> GloveLayout {
        GloveLayout::new(
            CHANNELS
                .iter()
                .map(|name| ChannelSpec::preset(name, 1.0, Direction::Rising, 0.1))
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn inmoov_tables_are_fixtures() {
        let actual = inmoov::actual_calibration();
        let calibrated = inmoov::calibrated_calibration();
        assert_eq!(actual.channels().len(), 5);
        // Table 3.1: thumb 0.651 V flat → 0, 0.355 V bent → full bend.
        let thumb = &actual.channels()[0];
        assert_relative_eq!(thumb.normalise(0.651).unwrap().value, 0.0);
        assert_relative_eq!(thumb.normalise(0.355).unwrap().value, 1.0);
        // Table 3.3: calibrated flat bounds sit below the actual ones and,
        // except for the middle finger, calibrated bent bounds above them.
        let pairs = inmoov::actual_bounds().zip(inmoov::calibrated_bounds());
        for (finger, (a, c)) in pairs.iter() {
            assert!(c.flat_volts <= a.flat_volts);
            assert_eq!(
                c.bent_volts >= a.bent_volts,
                finger != phalanx_math::Finger::Middle,
                "{finger}"
            );
        }
        assert_eq!(actual.channels()[4].channel(), "little");
        assert_eq!(
            inmoov::final_servo_angles().middle,
            phalanx_math::Deg(175.0)
        );
        let middle = &calibrated.channels()[2];
        let flat = middle.normalise(0.617).unwrap();
        assert_eq!((flat.value, flat.range), (0.0, crate::RangeStatus::Above));
        // Middle calibrated 0.58..0.30 V: 0.44 V is half way, and its actual
        // full bend (0.317 V) reaches only (0.58 − 0.317) / (0.58 − 0.30).
        let full_bend = middle.normalise(0.317).unwrap().value;
        assert_relative_eq!(full_bend, 0.263 / 0.28, epsilon = 1e-12);
        assert_relative_eq!(middle.normalise(0.44).unwrap().value, 0.5, epsilon = 1e-12);
    }

    #[test]
    fn glove_sizes() {
        assert_eq!(extra_fingers::glove().len(), 3);
        assert_eq!(inmoov::glove().len(), 5);
        assert_eq!(telesar::glove().len(), 14);
        let full: Vec<f64> = extra_fingers::glove()
            .channels()
            .iter()
            .map(crate::ChannelSpec::full_scale)
            .collect();
        // Every preset channel passes the checks of ChannelSpec::new.
        for layout in [extra_fingers::glove(), inmoov::glove(), telesar::glove()] {
            for c in layout.channels() {
                let checked =
                    crate::ChannelSpec::new(c.name(), c.full_scale(), c.direction(), c.min_range());
                assert_eq!(checked.as_ref(), Ok(c));
            }
        }
        assert_eq!(full, [140.0, 110.0, 140.0]);
    }
}
