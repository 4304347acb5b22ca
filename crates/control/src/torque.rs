//! Position-based feed-forward torque limiting, section 3.2 of
//! the TELESAR V paper, and a small finger-and-object contact model
//! to see what it does.
//!
//! TELESAR V had no current feedback at the PC, so each motor's current
//! is set from the position error alone and capped per joint: "when the
//! joint is not moving it will not increase the torque". The first joint
//! of each finger gets the highest cap (so the finger stays fast) and the
//! joints beyond it "much less". The paper reports two effects, which the
//! tests of this module reproduce on [`ContactFinger`]:
//!
//! 1. a fingertip that meets an object "will stop at the same torque which
//!    it contacted until the operator releases his fingers" (an integrating
//!    controller would keep pressing harder while the finger is stalled);
//! 2. pushing the fingertip on the thumb, the strong first joint
//!    back-drives the weak outer joints to their stop, and "the pinch
//!    finger gestures were naturally achieved without modelling the
//!    opposite direction bend".
//!
//! The paper prints no currents, gains or torque constants; the values of
//! [`crate::presets::telesar::finger_torque_limiters`] are ours, chosen in the paper's ratio
//! (a first joint far stronger than the others) for a 100 mm finger.

#[cfg(any(doc, feature = "serde"))]
use crate::error::Error;
use crate::error::Result;
use phalanx_math::check;

/// One joint's torque law: `τ = clamp(gain · (target − position), ±limit)`.
/// No integral term, so a stalled joint's torque stays what its error
/// makes it. Built by [`TorqueLimiter::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "LimiterData", into = "LimiterData")
)]
pub struct TorqueLimiter {
    gain: f64,
    limit: f64,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    TorqueLimiter as LimiterData {
        gain: f64,
        limit: f64,
    }
    load(d) => Self::new(d.gain, d.limit);
    save;
}

/// Largest gain (N·m/rad) and limit (N·m) [`TorqueLimiter::new`] takes:
/// far above any hand motor, and finite in every product with an angle.
const MAX_SETTING: f64 = 1e6;

impl TorqueLimiter {
    /// `gain` in N·m/rad, `limit` in N·m.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a gain or limit that is not
    /// positive, finite and at most 10⁶.
    pub fn new(gain: f64, limit: f64) -> Result<Self> {
        let checked = |name, v| {
            check::in_range(
                name,
                check::positive(name, v)?,
                (0.0, MAX_SETTING),
                "must be at most 1e6",
            )
        };
        Ok(Self {
            gain: checked("gain", gain)?,
            limit: checked("limit", limit)?,
        })
    }

    /// The torque cap, N·m.
    pub fn limit(&self) -> f64 {
        self.limit
    }

    /// The gain, N·m/rad.
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// The torque (N·m) for a target and a measured position (rad),
    /// always within `±limit`; a NaN input gives no torque.
    ///
    /// ```
    /// use phalanx_control::TorqueLimiter;
    /// let [knuckle, middle] = phalanx_control::presets::telesar::finger_torque_limiters();
    /// assert_eq!(knuckle.torque(0.2, 0.1), 0.1 * 1.0);
    /// assert_eq!(middle.torque(1.5, 0.0), 0.03); // capped
    /// assert_eq!(middle.torque(f64::NAN, 0.0), 0.0);
    /// ```
    pub fn torque(&self, target: f64, position: f64) -> f64 {
        let tau = self.gain * (target - position);
        if tau.is_nan() {
            0.0
        } else {
            tau.clamp(-self.limit, self.limit)
        }
    }
}

/// A round object (or the thumb's tip) in the finger's plane. Built by
/// [`Obstacle::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    centre: [f64; 2],
    radius: f64,
    stiffness: f64,
}

impl Obstacle {
    /// A disc of `radius` (m) at `centre` (m, the finger's base frame) with
    /// contact `stiffness` (N/m).
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for a non-finite centre;
    /// [`Error::InvalidParameter`] for a radius or stiffness that is not
    /// positive and finite, or a centre beyond 1 km.
    pub fn new(centre: [f64; 2], radius: f64, stiffness: f64) -> Result<Self> {
        check::all_finite("centre", centre)?;
        for c in centre {
            check::in_range("centre", c, (-1e3, 1e3), "must lie within 1 km")?;
        }
        Ok(Self {
            centre,
            radius: check::in_range(
                "radius",
                check::positive("radius", radius)?,
                (0.0, 1e3),
                "must be at most 1 km",
            )?,
            stiffness: check::in_range(
                "stiffness",
                check::positive("stiffness", stiffness)?,
                (0.0, 1e9),
                "must be at most 1e9 N/m",
            )?,
        })
    }
}

/// A planar finger of two driven joints and a coupled third (the TELESAR
/// finger of Eq. (2)-(3) of the TELESAR V paper), with joint inertia and viscous friction,
/// mechanical stops, and a frictionless penalty contact at the tip against
/// one [`Obstacle`]. A toy for the tests and the example, not a model of
/// the real hand's dynamics.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactFinger {
    /// Link lengths from the base, metres.
    pub lengths: [f64; 3],
    /// Third joint = `coupling` · second joint.
    pub coupling: f64,
    /// Mechanical stops of the two driven joints, rad.
    pub stops: [(f64, f64); 2],
    /// Joint inertia, kg·m².
    pub inertia: f64,
    /// Joint viscous friction, N·m·s/rad.
    pub damping: f64,
    /// What the tip can touch.
    pub obstacle: Obstacle,
    /// Joint angles, rad.
    pub q: [f64; 2],
    /// Joint rates, rad/s.
    pub rate: [f64; 2],
}

/// What one [`ContactFinger::step`] saw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactState {
    /// Contact force on the tip, N (0 when not touching).
    pub force: f64,
    /// Joint torques from the contact, N·m.
    pub contact_torque: [f64; 2],
    /// The tip, metres.
    pub tip: [f64; 2],
}

/// Longest step [`ContactFinger::step`] takes, s; longer steps are cut
/// into this many-times-smaller ones so the contact stays stable.
const MAX_DT: f64 = 1e-4;
/// Most sub-steps one call runs (a 0.1 s call at most).
const MAX_SUBSTEPS: usize = 1000;

impl ContactFinger {
    /// The tip and its Jacobian with respect to the two driven joints.
    fn kinematics(&self) -> ([f64; 2], [[f64; 2]; 2]) {
        let [l1, l2, l3] = self.lengths;
        let a1 = self.q[0];
        let a2 = a1 + self.q[1];
        let a3 = a2 + self.coupling * self.q[1];
        let (s1, c1) = a1.sin_cos();
        let (s2, c2) = a2.sin_cos();
        let (s3, c3) = a3.sin_cos();
        let tip = [l1 * c1 + l2 * c2 + l3 * c3, l1 * s1 + l2 * s2 + l3 * s3];
        let k = 1.0 + self.coupling;
        // Columns: ∂tip/∂q1, ∂tip/∂q2.
        let j = [
            [-tip[1], -(l2 * s2 + k * l3 * s3)],
            [tip[0], l2 * c2 + k * l3 * c3],
        ];
        (tip, j)
    }

    /// The contact now: penalty force along the obstacle's normal.
    pub fn contact(&self) -> ContactState {
        let (tip, j) = self.kinematics();
        let o = &self.obstacle;
        let d = [tip[0] - o.centre[0], tip[1] - o.centre[1]];
        let dist = d[0].hypot(d[1]);
        let depth = o.radius - dist;
        if !(depth > 0.0 && dist > 0.0) {
            return ContactState {
                tip,
                ..ContactState::default()
            };
        }
        let force = o.stiffness * depth;
        let f = [force * d[0] / dist, force * d[1] / dist];
        ContactState {
            force,
            contact_torque: [
                j[0][0] * f[0] + j[1][0] * f[1],
                j[0][1] * f[0] + j[1][1] * f[1],
            ],
            tip,
        }
    }

    /// Advances by `dt` seconds (cut into steps of at most 0.1 ms, at most
    /// 1000 of them) under motor `torques` (N·m, non-finite read as 0).
    /// Returns the contact at the end.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a `dt` that is not positive, finite
    /// and at most 0.1 s.
    pub fn step(&mut self, torques: [f64; 2], dt: f64) -> Result<ContactState> {
        let dt = check::in_range(
            "dt",
            check::positive("dt", dt)?,
            (0.0, MAX_DT * MAX_SUBSTEPS as f64),
            "must be at most 0.1 s",
        )?;
        let torques = torques.map(|t| if t.is_finite() { t } else { 0.0 });
        let n = (dt / MAX_DT).ceil().clamp(1.0, MAX_SUBSTEPS as f64) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            let c = self.contact();
            let joints = self.q.iter_mut().zip(&mut self.rate).zip(self.stops);
            for (k, ((q, rate), (lo, hi))) in joints.enumerate() {
                let acc = (torques[k] + c.contact_torque[k] - self.damping * *rate) / self.inertia;
                *rate += h * acc;
                *q += h * *rate;
                // A stop (or a blown-up state) ends the motion there.
                if !(*q >= lo && *q <= hi) {
                    *q = if q.is_nan() {
                        lo.max(0.0).min(hi)
                    } else {
                        q.clamp(lo, hi)
                    };
                    *rate = 0.0;
                }
            }
        }
        Ok(self.contact())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::{Pid, PidGains};
    use proptest::prelude::*;

    /// Per millisecond over 1.6 s: the operator closes the finger towards
    /// 50°/70° in 0.3 s onto a 70 mm ball, holds until 1.0 s, opens by
    /// 1.3 s. Returns (time, q, contact force, motor torques) per step.
    type Trace = Vec<(f64, [f64; 2], f64, [f64; 2])>;

    fn squeeze(mut torque: impl FnMut([f64; 2], [f64; 2]) -> [f64; 2]) -> Trace {
        let ball = Obstacle::new([0.05, 0.075], 0.035, 3000.0).unwrap();
        let mut finger = crate::presets::telesar::contact_finger(ball);
        let dt = 1e-3;
        (0..1600)
            .map(|k| {
                let t = f64::from(k) * dt;
                let s = if t < 0.3 {
                    t / 0.3
                } else if t < 1.0 {
                    1.0
                } else {
                    ((1.3 - t) / 0.3).max(0.0)
                };
                let target = [50f64.to_radians() * s, 70f64.to_radians() * s];
                let tau = torque(target, finger.q);
                let c = finger.step(tau, dt).unwrap();
                (t, finger.q, c.force, tau)
            })
            .collect()
    }

    fn limited(limits: [TorqueLimiter; 2]) -> Trace {
        squeeze(|target, q| [0, 1].map(|j| limits[j].torque(target[j], q[j])))
    }

    fn at(trace: &Trace, t: f64) -> (f64, [f64; 2], f64, [f64; 2]) {
        *trace.iter().find(|s| s.0 >= t - 1e-9).unwrap()
    }

    #[test]
    fn a_stalled_fingertip_keeps_its_contact_torque() {
        let caps = crate::presets::telesar::finger_torque_limiters();
        let ff = limited(caps);
        let (_, _, f0, tau0) = at(&ff, 0.4);
        assert!(f0 > 1.0, "the finger presses on the ball: {f0} N");
        // Stalled on the ball, the fingertip joint sits at its cap and the
        // contact force does not grow while the operator holds.
        assert_eq!(tau0[1], caps[1].limit());
        for s in ff.iter().filter(|s| (0.4..1.0).contains(&s.0)) {
            assert!((s.2 - f0).abs() < 0.01 * f0, "{} N at {} s", s.2, s.0);
        }
        // Released: no contact.
        assert_eq!(at(&ff, 1.5).2, 0.0);
        // An integrating controller with the same caps keeps pressing harder.
        let mut pid = [0, 1].map(|j| {
            Pid::new(PidGains {
                kp: 1.0,
                ki: 3.0,
                kd: 0.0,
                output: (-caps[j].limit(), caps[j].limit()),
                derivative_tau: 0.0,
            })
            .unwrap()
        });
        let pi = squeeze(|target, q| [0, 1].map(|j| pid[j].update(target[j], q[j], 1e-3)));
        assert!(at(&pi, 0.95).2 > 1.3 * at(&pi, 0.3).2);
        assert!(at(&pi, 0.95).2 > 1.3 * f0);
    }

    #[test]
    fn a_pinch_posture_emerges_from_weak_outer_joints() {
        let stop = -5f64.to_radians();
        // TELESAR's caps: the knuckle flexes, the middle joint is pushed
        // back to its stop, bent the opposite way: a pinch.
        let (_, q, ..) = at(
            &limited(crate::presets::telesar::finger_torque_limiters()),
            0.9,
        );
        assert!(q[0] > 30f64.to_radians());
        assert!((q[1] - stop).abs() < 1e-9);
        // The same cap on every joint curls the finger round the ball.
        let uniform = [TorqueLimiter::new(1.0, 0.3).unwrap(); 2];
        let (_, q, ..) = at(&limited(uniform), 0.9);
        assert!(q[1] > 45f64.to_radians(), "{}", q[1].to_degrees());
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loaded_limiters_pass_the_constructors_checks() {
        let ok: TorqueLimiter = serde_json::from_str(r#"{"gain":1.0,"limit":0.3}"#).unwrap();
        assert_eq!(ok, TorqueLimiter::new(1.0, 0.3).unwrap());
        for bad in [
            r#"{"gain":1.0,"limit":-0.3}"#,
            r#"{"gain":0.0,"limit":0.3}"#,
            r#"{"gain":1.0,"limit":1e9}"#,
        ] {
            assert!(serde_json::from_str::<TorqueLimiter>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn settings_are_checked() {
        assert!(TorqueLimiter::new(0.0, 1.0).is_err());
        assert!(TorqueLimiter::new(1.0, f64::INFINITY).is_err());
        assert!(Obstacle::new([f64::NAN, 0.0], 0.01, 1.0).is_err());
        assert!(Obstacle::new([0.0, 0.0], -0.01, 1.0).is_err());
        let mut f =
            crate::presets::telesar::contact_finger(Obstacle::new([0.0, 1.0], 0.01, 1.0).unwrap());
        assert!(f.step([0.0; 2], 0.0).is_err());
        assert!(f.step([0.0; 2], 1.0).is_err());
        assert!(f.step([0.0; 2], f64::NAN).is_err());
    }

    proptest! {
        #[test]
        fn torques_stay_within_their_caps(
            target in phalanx_testkit::hostile_f64(),
            position in phalanx_testkit::hostile_f64(),
        ) {
            for cap in crate::presets::telesar::finger_torque_limiters() {
                let tau = cap.torque(target, position);
                prop_assert!(tau.abs() <= cap.limit());
                if (target - position).is_finite() {
                    prop_assert!(tau * (target - position) >= 0.0);
                }
            }
        }

        #[test]
        fn the_finger_stays_within_its_stops(
            a in phalanx_testkit::hostile_f64(),
            b in phalanx_testkit::hostile_f64(),
        ) {
            let ball = Obstacle::new([0.05, 0.075], 0.035, 3000.0).unwrap();
            let mut f = crate::presets::telesar::contact_finger(ball);
            for _ in 0..20 {
                let c = f.step([a, b], 1e-3).unwrap();
                prop_assert!(c.force.is_finite() && c.tip.iter().all(|v| v.is_finite()));
            }
            for (q, (lo, hi)) in f.q.iter().zip(f.stops) {
                prop_assert!(*q >= lo && *q <= hi);
            }
        }
    }
}
