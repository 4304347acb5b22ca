//! PID with anti-windup, a filtered derivative and output limits; a rate
//! limiter; and a two-rate loop.

#[cfg(any(doc, feature = "serde"))]
use crate::error::Error;
use crate::error::Result;
use phalanx_math::check;
use phalanx_sensors::RateDivider;

/// Gains and limits of a [`Pid`].
///
/// | setting | unit | meaning |
/// | --- | --- | --- |
/// | `kp`, `ki`, `kd` | output per error, per error·s, per error/s | gains |
/// | `output` | output unit | the command is clamped here |
/// | `derivative_tau` | s | time constant of the first-order filter on the derivative (0: unfiltered) |
///
/// The derivative acts on the measurement, so a setpoint step does not
/// kick the output. Anti-windup by conditional integration: the integral
/// does not grow while the output is saturated in the direction the error
/// pushes it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PidGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain.
    pub ki: f64,
    /// Derivative gain.
    pub kd: f64,
    /// Output limits `(lower, upper)`.
    pub output: (f64, f64),
    /// Derivative filter time constant, s.
    pub derivative_tau: f64,
}

impl PidGains {}

/// A discrete PID controller.
///
/// ```
/// use phalanx_control::{Pid, PidGains};
/// let mut pid = Pid::new(PidGains { kp: 2.0, ki: 0.0, kd: 0.0, output: (-1.0, 1.0), derivative_tau: 0.0 })?;
/// assert_eq!(pid.update(0.3, 0.0, 0.01), 0.6);
/// assert_eq!(pid.update(5.0, 0.0, 0.01), 1.0); // clamped
/// assert_eq!(pid.update(f64::NAN, 0.0, 0.01), 1.0); // bad input: last output, state kept
/// # Ok::<(), phalanx_control::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "PidData"))]
pub struct Pid {
    gains: PidGains,
    #[cfg_attr(feature = "serde", serde(skip))]
    state: PidState,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    Pid as PidData {
        gains: PidGains,
    }
    load(d) => Self::new(d.gains);
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct PidState {
    integral: f64,
    derivative: f64,
    last_measurement: Option<f64>,
    output: f64,
}

impl Pid {
    /// A controller at rest.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for non-finite or negative gains, bad
    /// output limits or a negative filter constant.
    pub fn new(gains: PidGains) -> Result<Self> {
        check::non_negative("kp", gains.kp)?;
        check::non_negative("ki", gains.ki)?;
        check::non_negative("kd", gains.kd)?;
        check::non_negative("derivative_tau", gains.derivative_tau)?;
        let (lo, hi) = check::ordered("output", gains.output)?;
        Ok(Self {
            gains,
            state: PidState {
                output: 0.0f64.clamp(lo, hi),
                ..PidState::default()
            },
        })
    }

    /// The gains.
    pub fn gains(&self) -> &PidGains {
        &self.gains
    }

    /// Forgets the integral, the derivative and the last output.
    pub fn reset(&mut self) {
        let (lo, hi) = self.gains.output;
        self.state = PidState {
            output: 0.0f64.clamp(lo, hi),
            ..PidState::default()
        };
    }

    /// One step of `dt` seconds; the output is always finite and inside the
    /// limits.
    ///
    /// A sample is taken whole or not at all: a NaN or infinite setpoint or
    /// measurement, a non-positive `dt`, or a sample whose error, derivative
    /// or output overflows `f64` (a `dt` of 1e-310, a reading of 1e308)
    /// returns the last output and leaves the state as it was, so that one
    /// bad sample cannot poison the samples after it.
    pub fn update(&mut self, setpoint: f64, measurement: f64, dt: f64) -> f64 {
        if !(setpoint.is_finite() && measurement.is_finite() && dt.is_finite() && dt > 0.0) {
            return self.state.output;
        }
        let g = &self.gains;
        let s = self.state;
        let error = setpoint - measurement;
        let rate = s
            .last_measurement
            .map_or(0.0, |last| -(measurement - last) / dt);
        let alpha = dt / (g.derivative_tau + dt);
        let derivative = (1.0 - alpha) * s.derivative + alpha * rate;
        let (lo, hi) = g.output;
        let unclamped = |integral: f64| g.kp * error + integral + g.kd * derivative;
        let trial = s.integral + g.ki * error * dt;
        let pushes_out =
            (unclamped(trial) > hi && error > 0.0) || (unclamped(trial) < lo && error < 0.0);
        let integral = if !pushes_out && trial.is_finite() {
            trial
        } else {
            s.integral
        };
        let out = unclamped(integral);
        if !(error.is_finite() && derivative.is_finite() && out.is_finite()) {
            return s.output;
        }
        self.state = PidState {
            integral,
            derivative,
            last_measurement: Some(measurement),
            output: out.clamp(lo, hi),
        };
        self.state.output
    }
}

/// Limits how fast a value may change, at most `max_rate` units per
/// second, and keeps it inside `range`: an actuator's target never leaves
/// its limits, whatever it is asked for.
///
/// ```
/// use phalanx_control::RateLimiter;
/// let mut r = RateLimiter::new(90.0, 0.0, (0.0, 180.0))?; // 90 °/s, from 0°
/// assert_eq!(r.update(45.0, 0.1), 9.0);
/// assert_eq!(r.update(45.0, 0.1), 18.0);
/// assert_eq!(r.update(1e9, 10.0), 180.0); // at its upper limit
/// # Ok::<(), phalanx_control::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "LimiterData"))]
pub struct RateLimiter {
    max_rate: f64,
    value: f64,
    range: (f64, f64),
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    RateLimiter as LimiterData {
        max_rate: f64,
        value: f64,
        range: (f64, f64),
    }
    load(d) => Self::new(d.max_rate, d.value, d.range);
}

impl RateLimiter {
    /// A limiter starting at `initial`, kept within `range` (lower,
    /// upper).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `max_rate > 0`, the range is
    /// ordered and bounded ([`check::ordered`]) and `initial` lies in it.
    pub fn new(max_rate: f64, initial: f64, range: (f64, f64)) -> Result<Self> {
        let range = check::ordered("range", range)?;
        Ok(Self {
            max_rate: check::positive("max_rate", max_rate)?,
            value: check::in_range("initial", initial, range, "must lie inside the range")?,
            range,
        })
    }

    /// The current value.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// The range the value stays in.
    pub fn range(&self) -> (f64, f64) {
        self.range
    }

    /// Moves toward `target` (clamped to the range) by at most
    /// `max_rate · dt`; a NaN or infinite target or a bad `dt` leaves the
    /// value where it is, so the value is always finite and in range.
    pub fn update(&mut self, target: f64, dt: f64) -> f64 {
        if !(target.is_finite() && dt.is_finite() && dt > 0.0) {
            return self.value;
        }
        // Inside a range of finite span, the difference cannot overflow.
        let target = target.clamp(self.range.0, self.range.1);
        let step = self.max_rate * dt;
        // Clamped again: value + (target − value) can round past target.
        self.value = (self.value + (target - self.value).clamp(-step, step))
            .clamp(self.range.0, self.range.1);
        self.value
    }
}

/// A loop with a fast and a slow stage: sensing every tick, the slow stage
/// (a network, in the extra-fingers paper) on the ticks a [`RateDivider`] picks, its last
/// result held in between.
///
/// ```
/// use phalanx_control::MultiRate;
/// let mut lp = MultiRate::new(50, 20)?; // 50 Hz sensing, 20 Hz network
/// let ran: Vec<bool> = (0..5).map(|_| lp.tick()).collect();
/// assert_eq!(ran, [true, false, true, false, false]);
/// # Ok::<(), phalanx_control::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultiRate {
    divider: RateDivider,
    fast_hz: u32,
}

impl MultiRate {
    /// Fast and slow rates, Hz.
    ///
    /// # Errors
    ///
    /// [`Error::Sensors`] unless `0 < slow_hz <= fast_hz`.
    pub fn new(fast_hz: u32, slow_hz: u32) -> Result<Self> {
        Ok(Self {
            divider: RateDivider::new(fast_hz, slow_hz)?,
            fast_hz,
        })
    }

    /// Period of the fast stage, s.
    pub fn fast_period(&self) -> f64 {
        1.0 / f64::from(self.fast_hz)
    }

    /// Call once per fast tick; true when the slow stage runs on it.
    pub fn tick(&mut self) -> bool {
        self.divider.tick()
    }

    /// Runs one fast tick: `fast` always, then `slow` with `fast`'s result
    /// when the slow stage is due; returns the slow result or `None`.
    pub fn step<A, B>(&mut self, fast: impl FnOnce() -> A, slow: impl FnOnce(A) -> B) -> Option<B> {
        let a = fast();
        self.tick().then(|| slow(a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn pid(kp: f64, ki: f64, kd: f64) -> Pid {
        Pid::new(PidGains {
            kp,
            ki,
            kd,
            output: (-1.0, 1.0),
            derivative_tau: 0.0,
        })
        .unwrap()
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loaded_controllers_pass_their_constructors() {
        let pid = crate::presets::soft_hand::visual_servo_pid();
        let json = serde_json::to_string(&pid).unwrap();
        assert_eq!(serde_json::from_str::<Pid>(&json).unwrap(), pid);
        let reversed = json.replace("[-1.0,1.0]", "[1.0,-1.0]");
        assert_ne!(reversed, json);
        assert!(serde_json::from_str::<Pid>(&reversed).is_err());
        let limiter = RateLimiter::new(2.0, 0.5, (0.0, 1.0)).unwrap();
        let json = serde_json::to_string(&limiter).unwrap();
        assert_eq!(serde_json::from_str::<RateLimiter>(&json).unwrap(), limiter);
        let stuck = json.replace("\"max_rate\":2.0", "\"max_rate\":0.0");
        assert!(serde_json::from_str::<RateLimiter>(&stuck).is_err());
    }

    #[test]
    fn reset_forgets_everything() {
        let gains = PidGains {
            output: (0.2, 5.0),
            ..crate::presets::soft_hand::visual_servo_gains()
        };
        let mut used = Pid::new(gains).unwrap();
        for i in 0..50 {
            used.update(1.0, 0.01 * f64::from(i), 0.01);
        }
        used.reset();
        // The output at rest is 0 clamped into the limits.
        assert_eq!(used.update(1.0, f64::NAN, 0.01), 0.2);
        let mut fresh = Pid::new(gains).unwrap();
        for i in 0..20 {
            let y = 0.3 + 0.01 * f64::from(i);
            assert_eq!(used.update(1.0, y, 0.01), fresh.update(1.0, y, 0.01));
        }
    }

    #[test]
    fn a_tiny_dt_does_not_freeze_the_output() {
        // Before, dt = 1e-310 made the derivative inf, then NaN, and the
        // output stayed where it was for good.
        let gains = PidGains {
            kd: 0.5,
            derivative_tau: 0.1,
            ..crate::presets::soft_hand::visual_servo_gains()
        };
        let mut glitched = Pid::new(gains).unwrap();
        let mut fresh = Pid::new(gains).unwrap();
        glitched.update(0.0, 0.0, 0.01);
        fresh.update(0.0, 0.0, 0.01);
        let before = glitched.update(0.0, 0.0, 0.01);
        fresh.update(0.0, 0.0, 0.01);
        assert_eq!(glitched.update(0.0, 0.5, 1e-310), before);
        let (mut a, mut b) = (0.0, 0.0);
        for i in 0..200 {
            let y = (i as f64 * 0.05).sin() * 0.2;
            a = glitched.update(0.1, y, 0.01);
            b = fresh.update(0.1, y, 0.01);
        }
        assert_eq!(a, b);
    }

    #[test]
    fn integral_removes_steady_state_error_on_a_first_order_plant() {
        // Plant y' = (u − y) / 0.5 with a constant disturbance −0.2.
        let mut c = Pid::new(PidGains {
            kp: 1.0,
            ki: 2.0,
            kd: 0.0,
            output: (-5.0, 5.0),
            derivative_tau: 0.0,
        })
        .unwrap();
        let (mut y, dt) = (0.0, 0.01);
        for _ in 0..3000 {
            let u = c.update(1.0, y, dt);
            y += dt * ((u - 0.2) - y) / 0.5;
        }
        assert_relative_eq!(y, 1.0, epsilon = 1e-3);
        // And below zero, against a disturbance the other way.
        c.reset();
        let mut y = 0.0;
        for _ in 0..3000 {
            let u = c.update(-1.0, y, dt);
            y += dt * ((u + 0.2) - y) / 0.5;
        }
        assert_relative_eq!(y, -1.0, epsilon = 1e-3);
    }

    #[test]
    fn anti_windup_at_the_lower_limit_too() {
        let mut c = pid(0.5, 10.0, 0.0);
        for _ in 0..1000 {
            c.update(-10.0, 0.0, 0.01);
        }
        assert_eq!(c.update(-10.0, 0.0, 0.01), -1.0);
        assert!(c.update(0.0, -0.5, 0.01) > -1.0);
    }

    #[test]
    fn a_sample_of_no_time_is_not_taken() {
        // Even the first, whose derivative needs no earlier sample.
        let mut c = Pid::new(PidGains {
            derivative_tau: 0.05,
            ..crate::presets::soft_hand::visual_servo_gains()
        })
        .unwrap();
        assert_eq!(c.update(1.0, 0.0, 0.0), 0.0);
        assert_eq!(c.update(1.0, 0.0, -0.01), 0.0);
        assert!(c.update(1.0, 0.0, 0.01) > 0.0);
    }

    #[test]
    fn an_output_that_overflows_keeps_the_last() {
        let mut c = Pid::new(PidGains {
            kp: 1e300,
            ki: 0.0,
            kd: 0.0,
            output: (-1.0, 1.0),
            derivative_tau: 0.0,
        })
        .unwrap();
        assert_eq!(c.update(0.0, 1e-300, 0.01), -1.0);
        // kp · 1e10 overflows: the sample is not taken.
        assert_eq!(c.update(1e10, 0.0, 0.01), -1.0);
    }

    #[test]
    fn anti_windup_stops_the_integral_while_saturated() {
        let mut c = pid(0.5, 10.0, 0.0);
        for _ in 0..1000 {
            c.update(10.0, 0.0, 0.01); // far beyond what ±1 can reach
        }
        assert_eq!(c.update(10.0, 0.0, 0.01), 1.0);
        // Without windup the output leaves saturation as soon as the error
        // changes sign.
        assert!(c.update(0.0, 0.5, 0.01) < 1.0);
    }

    #[test]
    fn derivative_on_measurement_ignores_setpoint_steps() {
        let mut c = pid(0.0, 0.0, 1.0);
        c.update(0.0, 0.0, 0.01);
        assert_eq!(c.update(5.0, 0.0, 0.01), 0.0);
        // A measurement rising at 10/s gives −10·kd, clamped to −1.
        assert_eq!(c.update(5.0, 0.1, 0.01), -1.0);
        let mut filtered = Pid::new(PidGains {
            derivative_tau: 0.09,
            ..*c.gains()
        })
        .unwrap();
        filtered.update(0.0, 0.0, 0.01);
        assert_relative_eq!(
            filtered.update(0.0, 0.001, 0.01),
            -0.1 * 0.01 / 0.1,
            epsilon = 1e-12
        );
    }

    #[test]
    fn rate_limiter_and_settings() {
        let mut r = RateLimiter::new(10.0, 0.0, (-8.0, 8.0)).unwrap();
        assert_eq!(r.range(), (-8.0, 8.0));
        assert_eq!(r.update(-100.0, 0.5), -5.0);
        assert_eq!(r.update(f64::NAN, 0.5), -5.0);
        assert_eq!(r.update(-6.0, 0.5), -6.0);
        assert_eq!(r.update(-1e9, 0.5), -8.0); // the lower limit, not beyond
        assert_eq!(r.update(1e308, 1e308), 8.0);
        assert!(RateLimiter::new(0.0, 0.0, (-1.0, 1.0)).is_err());
        assert!(RateLimiter::new(1.0, 2.0, (-1.0, 1.0)).is_err());
        assert!(RateLimiter::new(1.0, 0.0, (1.0, -1.0)).is_err());
        assert!(RateLimiter::new(1.0, 0.0, (-1e308, 1e308)).is_err());
        assert!(
            Pid::new(PidGains {
                kp: -1.0,
                ..crate::presets::soft_hand::visual_servo_gains()
            })
            .is_err()
        );
        assert!(
            Pid::new(PidGains {
                output: (1.0, -1.0),
                ..crate::presets::soft_hand::visual_servo_gains()
            })
            .is_err()
        );
        let mut lp = MultiRate::new(50, 20).unwrap();
        assert_eq!(lp.fast_period(), 0.02);
        let slow: Vec<Option<usize>> = (0..8).map(|k| lp.step(|| k, |k| k * 10)).collect();
        assert_eq!(
            slow,
            [
                Some(0),
                None,
                Some(20),
                None,
                None,
                Some(50),
                None,
                Some(70)
            ]
        );
        assert!(MultiRate::new(20, 50).is_err());
    }

    proptest! {
        /// Any stream of samples keeps the output finite and inside the
        /// limits; a bad sample (non-finite, dt not positive or so small
        /// that the derivative overflows) changes nothing, so the samples
        /// after it give exactly what a controller that never saw it gives.
        #[test]
        fn pid_recovers_from_any_glitch(
            stream in proptest::collection::vec((phalanx_testkit::hostile_f64(), phalanx_testkit::hostile_f64(), phalanx_testkit::hostile_f64()), 1..20),
            bad in proptest::collection::vec((phalanx_testkit::hostile_f64(), proptest::sample::select(vec![0.0, -0.01, 1e-310, 5e-324, f64::NAN, f64::INFINITY])), 1..5),
        ) {
            let gains = PidGains { kd: 0.2, derivative_tau: 0.05, ..crate::presets::soft_hand::visual_servo_gains() };
            let mut glitched = Pid::new(gains).unwrap();
            for &(sp, m, dt) in &stream {
                prop_assert!(phalanx_testkit::within(glitched.update(sp, m, dt), gains.output));
            }
            let mut never_saw = glitched;
            glitched.update(0.0, 0.1, 0.01);
            never_saw.update(0.0, 0.1, 0.01);
            for (m, dt) in bad {
                // A measurement jump of 0.4 in a subnormal dt overflows the rate.
                let m = if m.is_finite() { 0.5 } else { m };
                glitched.update(0.0, m, dt);
            }
            for i in 0..50 {
                let y = 0.1 + 0.001 * f64::from(i);
                prop_assert_eq!(glitched.update(0.05, y, 0.01), never_saw.update(0.05, y, 0.01));
            }
        }

        #[test]
        fn limiter_stays_finite(targets in phalanx_testkit::hostile_vec(1..20), dts in phalanx_testkit::hostile_vec(20), rate in phalanx_testkit::hostile_f64()) {
            if let Ok(mut r) = RateLimiter::new(rate, 0.0, (-1e3, 1e3)) {
                for (t, dt) in targets.iter().zip(&dts) {
                    let before = r.value();
                    let v = r.update(*t, *dt);
                    prop_assert!(phalanx_testkit::within(v, (-1e3, 1e3)));
                    prop_assert!(v == before || (v - before).abs() <= rate * dt + 1e-9 * before.abs().max(v.abs()));
                }
            }
        }

        #[test]
        fn pid_output_stays_in_its_limits(steps in proptest::collection::vec((proptest::num::f64::ANY, proptest::num::f64::ANY, proptest::num::f64::ANY), 1..50)) {
            let mut c = Pid::new(crate::presets::soft_hand::visual_servo_gains()).unwrap();
            for (s, m, dt) in steps {
                let u = c.update(s, m, dt);
                prop_assert!((-1.0..=1.0).contains(&u));
            }
        }

        #[test]
        fn rate_limiter_never_moves_faster(targets in proptest::collection::vec(-1e6f64..1e6, 1..50), dt in 1e-4f64..1.0) {
            let mut r = RateLimiter::new(3.0, 0.0, (-1e6, 1e6)).unwrap();
            let mut last = 0.0;
            for t in targets {
                let v = r.update(t, dt);
                prop_assert!((v - last).abs() <= 3.0 * dt * (1.0 + 1e-12));
                last = v;
            }
        }
    }
}
