//! Filters for sensor streams: a first-order low-pass, the One Euro filter,
//! and a rate divider for multi-rate loops.

use crate::error::{Error, Result};
use phalanx_math::check;
use std::f64::consts::PI;

/// Cutoff frequency `1 / (2π R C)` of an RC low-pass, Eq. (3.3) of
/// 002_e7a614811c84d710.txt.
///
/// With the thesis's 20 kΩ and 40 µF this is 0.199 Hz, not the 0.17 Hz it
/// states; 0.17 Hz would need `RC` = 0.936 s (for example 23.4 kΩ with
/// 40 µF).
///
/// ```
/// let fc = phalanx_sensors::rc_cutoff_hz(20e3, 40e-6)?;
/// assert!((fc - 0.1989).abs() < 1e-4);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::InvalidParameter`] unless both values are positive and finite.
pub fn rc_cutoff_hz(ohms: f64, farads: f64) -> Result<f64> {
    Ok(1.0 / (2.0 * PI * check::positive("ohms", ohms)? * check::positive("farads", farads)?))
}

/// First-order low-pass filter `y += α (x − y)`, the discrete form of an RC
/// stage sampled at a fixed rate.
///
/// `α = 1 − exp(−2π f_c / f_s)`, the exact response of the continuous
/// filter to a sample held over one period. The first sample initialises
/// the state, so the output starts at the input instead of rising from
/// zero.
///
/// ```
/// use phalanx_sensors::LowPass;
/// let mut f = LowPass::new(5.0, 50.0)?; // 5 Hz cutoff at 50 Hz sampling
/// assert_eq!(f.update(300.0), 300.0);   // no start-up lag
/// let y = f.update(400.0);
/// assert!(y > 300.0 && y < 400.0);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LowPass {
    alpha: f64,
    state: Option<f64>,
}

impl LowPass {
    /// A filter of cutoff `cutoff_hz` for samples at `sample_hz`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless both are positive and finite.
    pub fn new(cutoff_hz: f64, sample_hz: f64) -> Result<Self> {
        let ratio =
            check::positive("cutoff_hz", cutoff_hz)? / check::positive("sample_hz", sample_hz)?;
        Ok(Self {
            alpha: 1.0 - (-2.0 * PI * ratio).exp(),
            state: None,
        })
    }

    /// The filter of an RC stage (Eq. (3.3) of 002_e7a614811c84d710.txt)
    /// sampled at `sample_hz`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless all values are positive and finite.
    pub fn from_rc(ohms: f64, farads: f64, sample_hz: f64) -> Result<Self> {
        Self::new(rc_cutoff_hz(ohms, farads)?, sample_hz)
    }

    /// The smoothing factor `α` in (0, 1].
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The last output, if any sample has been seen.
    pub fn state(&self) -> Option<f64> {
        self.state
    }

    /// Forgets the state; the next sample initialises it again.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Filters one sample. A non-finite sample leaves the state unchanged
    /// and returns the last output (NaN only before the first finite
    /// sample); callers flag such samples with [`crate::FaultDetector`].
    #[inline]
    pub fn update(&mut self, x: f64) -> f64 {
        if !x.is_finite() {
            return self.state.unwrap_or(f64::NAN);
        }
        let y = match self.state {
            None => x,
            Some(y) => y + self.alpha * (x - y),
        };
        self.state = Some(y);
        y
    }
}

/// The One Euro filter (Casiez, Roussel and Vogel, CHI 2012): a low-pass
/// whose cutoff rises with the speed of the signal, so that a glove reading
/// is smooth at rest and responsive in motion.
///
/// | setting | meaning | unit |
/// | --- | --- | --- |
/// | `min_cutoff_hz` | cutoff at rest; lower is smoother | Hz |
/// | `beta` | cutoff increase per unit of speed; higher lags less | Hz per (unit/s) |
/// | `derivative_cutoff_hz` | cutoff of the speed estimate (1 Hz is usual) | Hz |
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct OneEuro {
    sample_hz: f64,
    min_cutoff_hz: f64,
    beta: f64,
    derivative_cutoff_hz: f64,
    state: Option<(f64, f64)>,
}

impl OneEuro {
    /// A filter for samples at `sample_hz`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless the rates and cutoffs are positive
    /// and finite and `beta` is finite and non-negative.
    pub fn new(
        sample_hz: f64,
        min_cutoff_hz: f64,
        beta: f64,
        derivative_cutoff_hz: f64,
    ) -> Result<Self> {
        check::non_negative("beta", beta)?;
        Ok(Self {
            sample_hz: check::positive("sample_hz", sample_hz)?,
            min_cutoff_hz: check::positive("min_cutoff_hz", min_cutoff_hz)?,
            beta,
            derivative_cutoff_hz: check::positive("derivative_cutoff_hz", derivative_cutoff_hz)?,
            state: None,
        })
    }

    fn alpha(&self, cutoff_hz: f64) -> f64 {
        let tau = 1.0 / (2.0 * PI * cutoff_hz);
        1.0 / (1.0 + tau * self.sample_hz)
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Filters one sample; non-finite samples are treated as by
    /// [`LowPass::update`].
    pub fn update(&mut self, x: f64) -> f64 {
        if !x.is_finite() {
            return self.state.map_or(f64::NAN, |(y, _)| y);
        }
        let (y, dy) = match self.state {
            None => (x, 0.0),
            Some((y_prev, dy_prev)) => {
                let speed = (x - y_prev) * self.sample_hz;
                let dy = dy_prev + self.alpha(self.derivative_cutoff_hz) * (speed - dy_prev);
                let cutoff = self.min_cutoff_hz + self.beta * dy.abs();
                (y_prev + self.alpha(cutoff) * (x - y_prev), dy)
            }
        };
        self.state = Some((y, dy));
        y
    }
}

/// Passes on the samples of a fast stream that a slower loop should use:
/// a rate transition from `input_hz` to `output_hz` by sample and hold.
///
/// Output tick `k` (at `k / output_hz` s) takes the newest input sample at
/// or before that time, input `floor(k · input_hz / output_hz)`. For the
/// 50 Hz sensing and 20 Hz network of 000_fb375101f8a70ec3.txt the ratio is
/// 2.5, so inputs 0, 2, 5, 7, 10, ... are used: gaps of 2 and 3 samples in
/// turn, 20 outputs in every second, and never a sample from the future.
///
/// ```
/// use phalanx_sensors::RateDivider;
/// let mut d = RateDivider::new(50, 20)?;
/// let used: Vec<usize> = (0..11).filter(|_| d.tick()).collect();
/// assert_eq!(used, vec![0, 2, 5, 7, 10]);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RateDivider {
    input_hz: u32,
    output_hz: u32,
    next_input: u64,
    next_output: u64,
}

impl RateDivider {
    /// A divider from `input_hz` down to `output_hz`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 < output_hz <= input_hz`.
    pub fn new(input_hz: u32, output_hz: u32) -> Result<Self> {
        if output_hz == 0 || output_hz > input_hz {
            return Err(Error::InvalidParameter {
                name: "output_hz",
                value: f64::from(output_hz),
                reason: "must be positive and at most the input rate",
            });
        }
        Ok(Self {
            input_hz,
            output_hz,
            next_input: 0,
            next_output: 0,
        })
    }

    /// Call once per input sample; true when the slow loop should run on
    /// this sample.
    pub fn tick(&mut self) -> bool {
        let i = self.next_input;
        self.next_input += 1;
        // Output k (at k / output_hz s) uses input i when i is the newest
        // sample by then: i / input_hz <= k / output_hz < (i + 1) / input_hz.
        if self.next_output * u64::from(self.input_hz) < (i + 1) * u64::from(self.output_hz) {
            self.next_output += 1;
            true
        } else {
            false
        }
    }

    /// Starts again from sample 0.
    pub fn reset(&mut self) {
        self.next_input = 0;
        self.next_output = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn low_pass_step_response_matches_rc() {
        // After n samples of a unit step, y = 1 − exp(−2π fc n / fs).
        let mut f = LowPass::new(2.0, 50.0).unwrap();
        f.update(0.0);
        let mut y = 0.0;
        for _ in 0..10 {
            y = f.update(1.0);
        }
        assert_relative_eq!(
            y,
            1.0 - (-2.0 * PI * 2.0 * 10.0 / 50.0f64).exp(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn rc_stage_of_002() {
        assert_relative_eq!(rc_cutoff_hz(20e3, 40e-6).unwrap(), 1.0 / (2.0 * PI * 0.8));
        let f = LowPass::from_rc(20e3, 40e-6, 50.0).unwrap();
        assert_relative_eq!(
            f.alpha(),
            1.0 - (-1.0 / (0.8 * 50.0f64)).exp(),
            epsilon = 1e-15
        );
        assert!(matches!(
            rc_cutoff_hz(0.0, 1.0),
            Err(Error::InvalidParameter { name: "ohms", .. })
        ));
    }

    #[test]
    fn low_pass_ignores_non_finite() {
        let mut f = LowPass::new(1.0, 50.0).unwrap();
        assert!(f.update(f64::NAN).is_nan());
        assert_eq!(f.update(2.0), 2.0);
        assert_eq!(f.update(f64::INFINITY), 2.0);
        assert_eq!(f.state(), Some(2.0));
    }

    #[test]
    fn one_euro_smooths_at_rest_and_follows_motion() {
        let mut slow = OneEuro::new(50.0, 1.0, 0.0, 1.0).unwrap();
        let mut fast = OneEuro::new(50.0, 1.0, 0.5, 1.0).unwrap();
        slow.update(0.0);
        fast.update(0.0);
        let (mut ys, mut yf) = (0.0, 0.0);
        for i in 1..=25 {
            let x = 10.0 * i as f64; // a ramp of 500 units/s
            ys = slow.update(x);
            yf = fast.update(x);
        }
        // With beta > 0 the filter lags the ramp far less.
        assert!(250.0 - yf < 0.2 * (250.0 - ys), "fast {yf}, slow {ys}");
        assert!(matches!(
            OneEuro::new(50.0, 1.0, -1.0, 1.0),
            Err(Error::InvalidParameter { name: "beta", .. })
        ));
    }

    #[test]
    fn divider_rejects_bad_rates() {
        assert!(RateDivider::new(20, 50).is_err());
        assert!(RateDivider::new(50, 0).is_err());
    }

    proptest! {
        #[test]
        fn divider_keeps_the_output_rate(input in 1u32..500, output_frac in 0.01..1.0f64, seconds in 1u64..4) {
            let output = ((f64::from(input) * output_frac).ceil() as u32).clamp(1, input);
            let mut d = RateDivider::new(input, output).unwrap();
            let n = u64::from(input) * seconds;
            let mut count = 0u64;
            for i in 0..n {
                if d.tick() {
                    // Output number `count` uses the newest input at or before its time.
                    let due = count * u64::from(input);
                    prop_assert!(i * u64::from(output) <= due && due < (i + 1) * u64::from(output));
                    count += 1;
                }
            }
            prop_assert_eq!(count, u64::from(output) * seconds);
        }
    }
}
