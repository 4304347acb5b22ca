//! Filters for sensor streams: a first-order low-pass, the One Euro filter,
//! and a rate divider for multi-rate loops.

use crate::error::{Error, Result};
use phalanx_math::check;
use std::f64::consts::PI;

/// Cutoff frequency `1 / (2π R C)` of an RC low-pass, Eq. (3.3) of
/// the InMoov thesis.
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

/// Gain `|V_out / V_in|` of an RC low-pass at `hz`:
/// `X_C / sqrt(R² + X_C²)` with `X_C = 1 / (2π f C)`, that is
/// `1 / sqrt(1 + (f / f_c)²)`: 1 at DC, `1/√2` at the cutoff.
///
/// Eq. (3.2) of the InMoov thesis prints the reciprocal,
/// `V_out = V_FS · sqrt(R² + X_C²) / X_C`, with `X_C` taken at the cutoff
/// of Eq. (3.3), where `X_C = R`: as printed it gives `√2 · V_FS` for any
/// R and C, a gain that an RC stage behind a unity follower cannot have.
/// This is the stage's magnitude instead. The glove's volts change far
/// below 0.2 Hz when a finger is held, where the gain is 1, which is why
/// Tables 3.1–3.3 tabulate `V_FS` itself.
///
/// ```
/// use phalanx_sensors::{rc_cutoff_hz, rc_gain};
/// let (r, c) = (20e3, 40e-6); // the thesis's filter
/// let fc = rc_cutoff_hz(r, c)?;
/// assert_eq!(rc_gain(r, c, 0.0)?, 1.0);
/// assert!((rc_gain(r, c, fc)? - 0.5f64.sqrt()).abs() < 1e-12);
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
///
/// # Errors
///
/// [`Error::InvalidParameter`] unless `ohms` and `farads` are positive
/// and finite and `hz` is finite and not negative.
pub fn rc_gain(ohms: f64, farads: f64, hz: f64) -> Result<f64> {
    let ratio = check::non_negative("hz", hz)? / rc_cutoff_hz(ohms, farads)?;
    // An overflowing ratio is a gain of 0, not NaN.
    Ok(1.0 / ratio.mul_add(ratio, 1.0).sqrt())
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
/// assert_eq!(f.update(f64::NAN), None);     // nothing good seen yet
/// assert_eq!(f.update(300.0), Some(300.0)); // no start-up lag
/// let y = f.update(400.0).unwrap();
/// assert!(y > 300.0 && y < 400.0);
/// assert_eq!(f.update(f64::INFINITY), Some(y)); // a glitch holds the output
/// # Ok::<(), phalanx_sensors::Error>(())
/// ```
///
/// Saved and loaded as its smoothing factor (`{"alpha": …}`, checked on
/// load); the state starts empty after loading.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "LowPassData", into = "LowPassData")
)]
pub struct LowPass {
    alpha: f64,
    /// `τ = 1 / (2π f_c)`, seconds, when the filter was built from a cutoff.
    time_constant_s: Option<f64>,
    state: Option<f64>,
    /// Time of the last finite sample given to [`LowPass::update_at`].
    last_time_s: Option<f64>,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    LowPass as LowPassData {
        alpha: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        time_constant_s: Option<f64>,
    }
    load(d) => {
        let mut f = Self::from_alpha(d.alpha)?;
        if let Some(tau) = d.time_constant_s {
            f.time_constant_s = Some(check::positive("time_constant_s", tau)?);
        }
        Ok(f)
    };
    save;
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
            time_constant_s: Some(1.0 / (2.0 * PI * cutoff_hz))
                .filter(|t| t.is_finite() && *t > 0.0),
            state: None,
            last_time_s: None,
        })
    }

    /// A filter of smoothing factor `alpha`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `0 < alpha <= 1`.
    pub fn from_alpha(alpha: f64) -> Result<Self> {
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(Error::InvalidParameter {
                name: "alpha",
                value: alpha,
                reason: "must be in (0, 1]",
            });
        }
        Ok(Self {
            alpha,
            time_constant_s: None,
            state: None,
            last_time_s: None,
        })
    }

    /// The filter of an RC stage (Eq. (3.3) of the InMoov thesis)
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

    /// The time constant `τ = 1 / (2π f_c)`, seconds, of a filter built
    /// from a cutoff ([`LowPass::new`], [`LowPass::from_rc`]); `None` for
    /// one built from `α` alone.
    pub fn time_constant_s(&self) -> Option<f64> {
        self.time_constant_s
    }

    /// Forgets the state; the next sample initialises it again.
    pub fn reset(&mut self) {
        self.state = None;
        self.last_time_s = None;
    }

    /// Filters one sample. A non-finite sample leaves the state unchanged
    /// and returns the last output; `None` only until the first finite
    /// sample. Callers flag such samples with [`crate::FaultDetector`].
    ///
    /// ```
    /// use phalanx_sensors::LowPass;
    /// let mut f = LowPass::new(5.0, 50.0)?; // 5 Hz on a 50 Hz glove
    /// assert_eq!(f.update(f64::NAN), None);
    /// assert_eq!(f.update(1.0), Some(1.0)); // starts at the first sample
    /// let step = f.update(2.0).unwrap();
    /// assert!(step > 1.0 && step < 2.0);
    /// assert_eq!(f.update(f64::INFINITY), Some(step)); // held
    /// # Ok::<(), phalanx_sensors::Error>(())
    /// ```
    #[inline]
    pub fn update(&mut self, x: f64) -> Option<f64> {
        self.blend(x, self.alpha)
    }

    /// Filters one sample taken at `time_s` seconds (any origin, rising),
    /// for streams whose samples arrive with jitter: the smoothing factor
    /// is that of the time since the last sample, `α = 1 − exp(−Δt/τ)`,
    /// which is [`LowPass::new`]'s `α` when `Δt` is one sample period. A
    /// gap longer than a few `τ` brings the output to the sample.
    ///
    /// A time that is not finite or does not advance, and a filter built
    /// from `α` alone, use the fixed `α`, so a stalled clock cannot freeze
    /// the output. Non-finite samples are treated as by
    /// [`LowPass::update`].
    ///
    /// ```
    /// use phalanx_sensors::LowPass;
    /// let mut jittered = LowPass::new(2.0, 50.0)?;
    /// let mut regular = LowPass::new(2.0, 50.0)?;
    /// jittered.update_at(0.0, 0.0);
    /// regular.update(0.0);
    /// // One sample period later: the same output as the fixed-rate filter.
    /// let a = jittered.update_at(0.02, 1.0).unwrap();
    /// assert!((a - regular.update(1.0).unwrap()).abs() < 1e-12);
    /// // A frame that comes a whole second late moves almost all the way.
    /// assert!(jittered.update_at(1.02, 1.0).unwrap() > 0.999);
    /// # Ok::<(), phalanx_sensors::Error>(())
    /// ```
    pub fn update_at(&mut self, time_s: f64, x: f64) -> Option<f64> {
        let alpha = match (self.time_constant_s, self.last_time_s) {
            (Some(tau), Some(last)) if time_s.is_finite() && time_s > last => {
                -(-(time_s - last) / tau).exp_m1()
            }
            _ => self.alpha,
        };
        if x.is_finite() && time_s.is_finite() {
            self.last_time_s = Some(time_s);
        }
        // α in (0, 1]: a Δt below round-off of τ would give 0 and ignore
        // the sample; the smallest positive α keeps it counted.
        self.blend(x, alpha.clamp(f64::MIN_POSITIVE, 1.0))
    }

    #[inline]
    fn blend(&mut self, x: f64, alpha: f64) -> Option<f64> {
        if x.is_finite() {
            // A convex combination of two finite values cannot overflow the
            // way `y + α (x − y)` does for x and y of opposite signs near
            // f64::MAX; the fallback only covers the last rounding.
            let y = self.state.map_or(x, |y| (1.0 - alpha) * y + alpha * x);
            self.state = Some(if y.is_finite() { y } else { x });
        }
        self.state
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
///
/// Saved and loaded as its four settings (checked on load by
/// [`OneEuro::new`]); the state starts empty after loading.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "OneEuroData", into = "OneEuroData")
)]
pub struct OneEuro {
    sample_hz: f64,
    min_cutoff_hz: f64,
    beta: f64,
    derivative_cutoff_hz: f64,
    state: Option<(f64, f64)>,
    /// Time of the last finite sample given to [`OneEuro::update_at`].
    last_time_s: Option<f64>,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    OneEuro as OneEuroData {
        sample_hz: f64,
        min_cutoff_hz: f64,
        beta: f64,
        derivative_cutoff_hz: f64,
    }
    load(d) => Self::new(d.sample_hz, d.min_cutoff_hz, d.beta, d.derivative_cutoff_hz);
    save;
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
            last_time_s: None,
        })
    }

    /// The smoothing factor of `cutoff_hz` over one step at `rate_hz`.
    fn alpha(cutoff_hz: f64, rate_hz: f64) -> f64 {
        let tau = 1.0 / (2.0 * PI * cutoff_hz);
        1.0 / (1.0 + tau * rate_hz)
    }

    /// Forgets the state.
    pub fn reset(&mut self) {
        self.state = None;
        self.last_time_s = None;
    }

    /// Filters one sample; non-finite samples are treated as by
    /// [`LowPass::update`].
    pub fn update(&mut self, x: f64) -> Option<f64> {
        self.step(x, self.sample_hz)
    }

    /// Filters one sample taken at `time_s` seconds (any origin, rising):
    /// the speed and both smoothing factors use the time since the last
    /// sample instead of the nominal rate, as the filter's authors define
    /// it for irregular samples. A time that is not finite or does not
    /// advance uses the nominal rate; non-finite samples are treated as by
    /// [`LowPass::update`].
    pub fn update_at(&mut self, time_s: f64, x: f64) -> Option<f64> {
        let rate_hz = match self.last_time_s {
            Some(last) if time_s.is_finite() && time_s > last => 1.0 / (time_s - last),
            _ => self.sample_hz,
        };
        if x.is_finite() && time_s.is_finite() {
            self.last_time_s = Some(time_s);
        }
        // A step below round-off gives an infinite rate; the nominal rate
        // stands in for it.
        self.step(
            x,
            if rate_hz.is_finite() {
                rate_hz
            } else {
                self.sample_hz
            },
        )
    }

    fn step(&mut self, x: f64, rate_hz: f64) -> Option<f64> {
        if x.is_finite() {
            let next = self.state.map(|(y_prev, dy_prev)| {
                let speed = (x - y_prev) * rate_hz;
                let a = Self::alpha(self.derivative_cutoff_hz, rate_hz);
                let dy = (1.0 - a) * dy_prev + a * speed;
                let b = Self::alpha(self.min_cutoff_hz + self.beta * dy.abs(), rate_hz);
                ((1.0 - b) * y_prev + b * x, dy)
            });
            // A jump too large for the speed estimate (it overflowed) starts
            // the filter again at the sample instead of poisoning it.
            self.state = match next {
                Some((y, dy)) if y.is_finite() && dy.is_finite() => Some((y, dy)),
                _ => Some((x, 0.0)),
            };
        }
        self.state.map(|(y, _)| y)
    }
}

/// Passes on the samples of a fast stream that a slower loop should use:
/// a rate transition from `input_hz` to `output_hz` by sample and hold.
///
/// Output tick `k` (at `k / output_hz` s) takes the newest input sample at
/// or before that time, input `floor(k · input_hz / output_hz)`. For the
/// 50 Hz sensing and 20 Hz network of the extra-fingers paper the ratio is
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
///
/// Saved and loaded as its two rates (checked on load); the counters start
/// at sample 0 after loading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "DividerData", into = "DividerData")
)]
pub struct RateDivider {
    input_hz: u32,
    output_hz: u32,
    next_input: u64,
    next_output: u64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    RateDivider as DividerData {
        input_hz: u32,
        output_hz: u32,
    }
    load(d) => Self::new(d.input_hz, d.output_hz);
    save;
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
        // Output k (at k / output_hz s) uses input i when i is the newest
        // sample by then: i / input_hz <= k / output_hz < (i + 1) / input_hz.
        // Both counters stay below one second's worth (they restart at each
        // whole second, when exactly `output_hz` outputs have been due), so
        // the products stay below 2^64 however long the stream runs.
        let due = self.next_output * u64::from(self.input_hz) < (i + 1) * u64::from(self.output_hz);
        if due {
            self.next_output += 1;
        }
        self.next_input += 1;
        if self.next_input == u64::from(self.input_hz) {
            self.next_input = 0;
            self.next_output = 0;
        }
        due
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
        let mut y = None;
        for _ in 0..10 {
            y = f.update(1.0);
        }
        let y = y.unwrap();
        assert_relative_eq!(
            y,
            1.0 - (-2.0 * PI * 2.0 * 10.0 / 50.0f64).exp(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn timed_low_pass_follows_the_time_between_samples() {
        // A unit step: after samples at irregular times the output is
        // 1 − exp(−(t − t0)/τ), whatever the steps were.
        let mut f = LowPass::new(2.0, 50.0).unwrap();
        let tau = f.time_constant_s().unwrap();
        assert_relative_eq!(tau, 1.0 / (4.0 * PI));
        f.update_at(1.0, 0.0);
        let mut y = None;
        for t in [1.013, 1.031, 1.04, 1.09, 1.1] {
            y = f.update_at(t, 1.0);
        }
        assert_relative_eq!(y.unwrap(), 1.0 - (-0.1 / tau).exp(), epsilon = 1e-12);
        // A time that does not advance uses the fixed α; so does a filter
        // built from α alone.
        let before = f.state().unwrap();
        let after = f.update_at(1.1, 0.0).unwrap();
        assert_relative_eq!(after, (1.0 - f.alpha()) * before, epsilon = 1e-12);
        let mut g = LowPass::from_alpha(0.5).unwrap();
        g.update_at(0.0, 0.0);
        assert_eq!(g.update_at(100.0, 1.0), Some(0.5));
    }

    #[test]
    fn timed_one_euro_matches_the_fixed_rate_on_a_regular_clock() {
        let mut timed = OneEuro::new(50.0, 1.0, 0.2, 1.0).unwrap();
        let mut fixed = timed;
        for k in 0..100 {
            let x = (f64::from(k) * 0.1).sin() * 100.0;
            let a = timed.update_at(f64::from(k) / 50.0, x).unwrap();
            let b = fixed.update(x).unwrap();
            assert_relative_eq!(a, b, epsilon = 1e-9);
        }
        // A late frame moves further towards the sample than a punctual one.
        let (mut late, mut punctual) = (timed, timed);
        let far = late.update_at(2.0 + 0.5, 500.0).unwrap();
        let near = punctual.update_at(2.0, 500.0).unwrap();
        assert!(far > near);
    }

    #[test]
    fn rc_stage_of_the_inmoov_thesis() {
        assert_relative_eq!(rc_cutoff_hz(20e3, 40e-6).unwrap(), 1.0 / (2.0 * PI * 0.8));
        // Eq. (3.2) as printed, at the cutoff, is the reciprocal of the
        // stage's gain there: √2 for any R and C.
        for (r, c) in [(20e3, 40e-6), (3.3e3, 1e-6), (1.0, 1.0)] {
            let fc = rc_cutoff_hz(r, c).unwrap();
            let xc = 1.0 / (2.0 * PI * fc * c);
            let printed = (r * r + xc * xc).sqrt() / xc;
            assert_relative_eq!(printed, 2f64.sqrt(), epsilon = 1e-12);
            assert_relative_eq!(rc_gain(r, c, fc).unwrap(), 1.0 / printed, epsilon = 1e-12);
            // A decade above the cutoff: 1 / sqrt(101).
            assert_relative_eq!(
                rc_gain(r, c, 10.0 * fc).unwrap(),
                1.0 / 101f64.sqrt(),
                epsilon = 1e-12
            );
        }
        assert_eq!(rc_gain(20e3, 40e-6, 1e300).unwrap(), 0.0);
        for bad in [f64::NAN, -1.0, f64::INFINITY] {
            assert!(rc_gain(20e3, 40e-6, bad).is_err());
        }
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
        assert_eq!(f.update(f64::NAN), None);
        assert_eq!(f.update(2.0), Some(2.0));
        assert_eq!(f.update(f64::INFINITY), Some(2.0));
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
            ys = slow.update(x).unwrap();
            yf = fast.update(x).unwrap();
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

    #[test]
    fn divider_counts_never_overflow() {
        // Before the counters restarted each second, the product of the
        // output count and 4e9 Hz overflowed u64 after about 4.6e9 outputs.
        let mut d = RateDivider::new(u32::MAX, u32::MAX - 1).unwrap();
        d.next_input = u64::from(u32::MAX) - 2;
        d.next_output = u64::from(u32::MAX) - 2;
        assert!(d.tick());
        assert!(!d.tick());
        assert_eq!((d.next_input, d.next_output), (0, 0));
        assert!(d.tick());
    }

    #[test]
    #[cfg(feature = "serde")]
    fn filters_load_through_their_checks() {
        let f: LowPass = serde_json::from_str(r#"{"alpha":0.25}"#).unwrap();
        assert_eq!(f.alpha(), 0.25);
        let timed = LowPass::new(2.0, 50.0).unwrap();
        let back: LowPass = serde_json::from_str(&serde_json::to_string(&timed).unwrap()).unwrap();
        assert_eq!(back, timed);
        assert!(serde_json::from_str::<LowPass>(r#"{"alpha":0.5,"time_constant_s":-1}"#).is_err());
        for bad in [
            r#"{"alpha":0}"#,
            r#"{"alpha":1.5}"#,
            r#"{"alpha":0.5,"state":3}"#,
        ] {
            assert!(serde_json::from_str::<LowPass>(bad).is_err(), "{bad}");
        }
        let e = OneEuro::new(50.0, 1.0, 0.1, 1.0).unwrap();
        let back: OneEuro = serde_json::from_str(&serde_json::to_string(&e).unwrap()).unwrap();
        assert_eq!(back, e);
        let bad = r#"{"sample_hz":-50,"min_cutoff_hz":1,"beta":0,"derivative_cutoff_hz":1}"#;
        assert!(serde_json::from_str::<OneEuro>(bad).is_err());
        assert!(serde_json::from_str::<RateDivider>(r#"{"input_hz":20,"output_hz":50}"#).is_err());
    }

    proptest! {
        /// Any sample sequence: the output is finite once a finite sample
        /// came, and after the glitch a steady signal brings both filters
        /// back at least as fast as their slowest rate.
        #[test]
        fn filters_survive_hostile_samples(
            xs in phalanx_testkit::hostile_vec(1..40),
            level in -1e3..1e3f64,
            n in 60..80i32,
        ) {
            let mut lp = LowPass::new(5.0, 50.0).unwrap();
            let mut euro = OneEuro::new(50.0, 1.0, 0.5, 1.0).unwrap();
            let (mut lp_t, mut euro_t) = (lp, euro);
            for (k, &x) in xs.iter().enumerate() {
                // The timed copies see hostile times too: the same values
                // as times, and regular ones.
                let t = if k % 2 == 0 { x } else { k as f64 * 0.02 };
                for y in [lp.update(x), euro.update(x), lp_t.update_at(t, x), euro_t.update_at(t, x)].into_iter().flatten() {
                    prop_assert!(y.is_finite());
                }
            }
            let (mut a, mut c) = (0.0, 0.0);
            for _ in 0..n {
                a = lp.update(level).unwrap();
                c = euro.update(level).unwrap();
            }
            // The distance to the level shrinks by (1 − α) per sample, with
            // α at its smallest (the rest cutoff) for the One Euro filter.
            let start = xs.iter().filter(|x| x.is_finite()).fold(level.abs(), |m, x| m.max(x.abs()));
            let left = |alpha: f64| 2.0 * start * (1.0 - alpha).powi(n) + 1e-9 * (1.0 + level.abs());
            let rest_alpha = 1.0 / (1.0 + 50.0 / (2.0 * PI));
            prop_assert!((a - level).abs() <= left(lp.alpha()), "{} vs {}", a, level);
            prop_assert!((c - level).abs() <= left(rest_alpha), "{} vs {}", c, level);
        }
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
