//! What a session's lines say about how the glove is set up: a board
//! whose ADC counts less far than the profile says, or one that counts
//! farther. Kept frame by frame in constant memory, said once at the end.

use crate::format::GloveFormat;
use crate::source::Malformed;
use phalanx_wire::ErrorKind;

/// Lines above the analog maximum that are more than noise: at least this
/// many, and [`ABOVE_MAX_SHARE`] of the lines.
const ABOVE_MAX_LINES: u64 = 10;
const ABOVE_MAX_SHARE: f64 = 0.05;

/// Frames before a glove that never reads above a quarter of its
/// maximum is said to be a smaller ADC (two seconds at 50 Hz).
const LOW_READING_FRAMES: u64 = 100;

/// The set-up check of one session.
///
/// ```
/// use phalanx_io::{GloveFormat, SetupCheck};
/// use phalanx_io::wire::AnalogMax;
/// // A 10-bit board on a profile that says 12 bits: curls up to 1023.
/// let format = GloveFormat::opengloves(AnalogMax::ESP32, &["thumb", "index"])?;
/// let mut check = SetupCheck::new(2);
/// for k in 0..200 {
///     check.frame(&[f64::from(k % 1024), 1000.0]);
/// }
/// let advice = check.advice(&format);
/// assert!(advice[0].contains("analog_max = 1023"), "{advice:?}");
/// # Ok::<(), phalanx_io::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SetupCheck {
    max: Vec<f64>,
    frames: u64,
    malformed: u64,
    above_max: u64,
}

impl SetupCheck {
    /// A check of a glove of `channels` channels.
    pub fn new(channels: usize) -> Self {
        Self {
            max: vec![f64::NEG_INFINITY; channels],
            frames: 0,
            malformed: 0,
            above_max: 0,
        }
    }

    /// Counts a frame; NaN values (a value the line lacked) are skipped.
    pub fn frame(&mut self, values: &[f64]) {
        for (m, &v) in self.max.iter_mut().zip(values) {
            if v.is_finite() {
                *m = m.max(v);
            }
        }
        self.frames += 1;
    }

    /// Counts a line that did not decode.
    pub fn malformed(&mut self, m: &Malformed) {
        self.malformed += 1;
        if let Malformed::Decode(e) = m
            && matches!(e.kind, ErrorKind::AboveMaximum { .. })
        {
            self.above_max += 1;
        }
    }

    /// Lines refused for a value above the analog maximum.
    pub fn above_max(&self) -> u64 {
        self.above_max
    }

    /// What the counts say, a sentence each; empty when all looks right.
    pub fn advice(&self, format: &GloveFormat) -> Vec<String> {
        let mut advice = Vec::new();
        let Some(max) = format.analog_max() else {
            return advice;
        };
        let lines = self.frames + self.malformed;
        if self.above_max >= ABOVE_MAX_LINES
            && self.above_max as f64 >= ABOVE_MAX_SHARE * lines as f64
        {
            advice.push(format!(
                "{} of {lines} lines held values above the profile's analog maximum ({max}): \
                 an ESP32 counts to 4095, an AVR to 1023; set glove.analog_max to the glove's board",
                self.above_max
            ));
        } else if self.above_max > 0 {
            advice.push(format!(
                "{} of {lines} lines held a value above the analog maximum ({max}) and were \
                 dropped: noise on the line, or a glove that counts farther now and then",
                self.above_max
            ));
        }
        let highest = self.max.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let quarter = f64::from(max) / 4.0;
        if max >= 4095
            && self.frames >= LOW_READING_FRAMES
            && highest <= quarter
            && highest > quarter / 4.0
        {
            advice.push(format!(
                "no reading in {} frames went above {highest} of the profile's analog maximum {max}: \
                 a 10-bit (AVR) board? set glove.analog_max = 1023 and linear bounds of [0, 1023], \
                 or the hand closes only a quarter of the way",
                self.frames
            ));
        }
        advice
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use phalanx_wire::AnalogMax;

    fn esp32() -> GloveFormat {
        GloveFormat::opengloves(AnalogMax::ESP32, &["thumb"]).unwrap()
    }

    fn above() -> Malformed {
        let mut v = [0.0];
        Malformed::Decode(esp32().decode(b"A5000\n", &mut v).unwrap_err())
    }

    #[test]
    fn one_stray_line_is_noise_many_are_the_wrong_maximum() {
        let mut check = SetupCheck::new(1);
        for _ in 0..500 {
            check.frame(&[3000.0]);
        }
        assert!(check.advice(&esp32()).is_empty());
        check.malformed(&above());
        let advice = check.advice(&esp32());
        assert_eq!(advice.len(), 1);
        assert!(advice[0].contains("noise"), "{advice:?}");
        for _ in 0..40 {
            check.malformed(&above());
        }
        assert_eq!(check.above_max(), 41);
        let advice = check.advice(&esp32());
        assert!(
            advice[0].contains("41 of 541 lines") && advice[0].contains("set glove.analog_max"),
            "{advice:?}"
        );
        // Many such lines, but a small share of a long session: noise.
        let mut long = SetupCheck::new(1);
        for _ in 0..990 {
            long.frame(&[3000.0]);
        }
        for _ in 0..10 {
            long.malformed(&above());
        }
        assert!(long.advice(&esp32())[0].contains("noise"));
        // A large share of a short one, but fewer than ten lines: noise too.
        let mut short = SetupCheck::new(1);
        for _ in 0..5 {
            short.frame(&[3000.0]);
            short.malformed(&above());
        }
        assert!(short.advice(&esp32())[0].contains("noise"));
    }

    #[test]
    fn a_glove_that_never_reads_above_a_quarter_is_a_smaller_adc() {
        let mut check = SetupCheck::new(1);
        for k in 0..99 {
            check.frame(&[f64::from(k * 10)]);
        }
        // Too few frames to say.
        assert!(check.advice(&esp32()).is_empty());
        check.frame(&[1023.0]);
        assert_eq!(check.advice(&esp32()).len(), 1);
        // A glove that reaches half way is not one.
        check.frame(&[2000.0]);
        assert!(check.advice(&esp32()).is_empty());
        // Nor one that never moved past a sixteenth of the range (255.9
        // of 4095, or 100), nor delimited text.
        for top in [3.0, 100.0, 4095.0 / 16.0] {
            let mut still = SetupCheck::new(1);
            for _ in 0..200 {
                still.frame(&[top]);
            }
            assert!(still.advice(&esp32()).is_empty(), "{top}");
        }
        let text = GloveFormat::delimited(phalanx_wire::Delimited::COMMA, &["a"]).unwrap();
        assert!(check.advice(&text).is_empty());
    }
}
