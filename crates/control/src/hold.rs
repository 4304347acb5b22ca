//! Position hold of the extra robotic fingers, Table 4 of
//! the extra-fingers paper: the servos freeze while the wearer bends the
//! middle finger fully or either fingertip presses hard enough.

#[cfg(feature = "serde")]
use crate::error::Error;
use crate::error::Result;
use phalanx_math::{Clamp, Deg, Limits, check};

/// Thresholds and optional hysteresis of the position hold.
///
/// | setting | default | unit | source |
/// | --- | --- | --- | --- |
/// | `flex_threshold` | 115 | ADC counts (inverted, processed x3) | section 3.2 of the extra-fingers paper |
/// | `force_threshold` | 9.3 | N, per fingertip FSR | section 3.2 of the extra-fingers paper |
/// | `flex_release`, `force_release` | none | as above | hysteresis; not in the paper |
///
/// Table 4 is an OR of the three comparisons: of its eight rows, only
/// the first (nothing at threshold) leaves the fingers free. The table
/// compares with `≥`; the text says the force must be "more than 9.3 N",
/// and the table's `≥` is followed.
///
/// A NaN or infinite input counts as "at threshold": a broken sensor holds
/// the fingers still rather than letting them move.
///
/// ```
/// use phalanx_control::PositionHold;
/// let mut hold = phalanx_control::presets::extra_fingers::position_hold();
/// assert!(!hold.update(80.0, 2.0, 3.1)); // free to move
/// assert!(hold.update(80.0, 9.5, 0.0)); // robotic thumb presses 9.5 N
/// assert!(hold.update(f64::NAN, 0.0, 0.0)); // sensor fault: hold
/// # Ok::<(), phalanx_control::Error>(())
/// ```
///
/// Saved as its thresholds and loaded through the checks of
/// [`PositionHold::new`] and [`PositionHold::with_hysteresis`]; a loaded
/// hold starts released.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(try_from = "HoldData", into = "HoldData"))]
pub struct PositionHold {
    flex_threshold: f64,
    force_threshold: f64,
    release: Option<(f64, f64)>,
    held: bool,
}

#[cfg(feature = "serde")]
phalanx_math::checked_serde! {
    PositionHold as HoldData {
        flex_threshold: f64,
        force_threshold: f64,
        #[serde(default)]
        release: Option<(f64, f64)>,
    }
    load(d) => {
        let hold = Self::new(d.flex_threshold, d.force_threshold)?;
        match d.release {
            Some((flex, force)) => hold.with_hysteresis(flex, force),
            None => Ok(hold),
        }
    };
    save;
}

impl PositionHold {
    /// Thresholds without hysteresis.
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] for negative or non-finite
    /// thresholds.
    pub fn new(flex_threshold: f64, force_threshold: f64) -> Result<Self> {
        Ok(Self {
            flex_threshold: check::non_negative("flex_threshold", flex_threshold)?,
            force_threshold: check::non_negative("force_threshold", force_threshold)?,
            release: None,
            held: false,
        })
    }

    /// Hysteresis: once held, release only when the flex falls below
    /// `flex_release` and both forces below `force_release`.
    ///
    /// # Errors
    ///
    /// [`crate::Error::InvalidParameter`] unless each release level is
    /// finite and at most its threshold.
    pub fn with_hysteresis(mut self, flex_release: f64, force_release: f64) -> Result<Self> {
        let flex = check::non_negative("flex_release", flex_release)?;
        let force = check::non_negative("force_release", force_release)?;
        if flex > self.flex_threshold || force > self.force_threshold {
            return Err(crate::Error::InvalidParameter {
                name: "release",
                value: flex.max(force),
                reason: "release levels must not exceed the thresholds",
            });
        }
        self.release = Some((flex, force));
        Ok(self)
    }

    /// Whether the fingers are held.
    pub fn is_held(&self) -> bool {
        self.held
    }

    /// Table 4 for one sample: middle-finger flex x3 (counts) and the two
    /// fingertip forces (N); returns whether the servos must hold.
    ///
    /// ```
    /// let mut hold = phalanx_control::presets::extra_fingers::position_hold();
    /// assert!(!hold.update(40.0, 2.0, 1.0)); // a light touch: free
    /// assert!(hold.update(120.0, 2.0, 1.0)); // middle finger bent past 115
    /// assert!(hold.update(40.0, f64::NAN, 1.0)); // a lost sensor holds too
    /// ```
    pub fn update(&mut self, flex_x3: f64, force_rt: f64, force_rf: f64) -> bool {
        // A non-finite reading counts as reached: faults hold.
        let at = |v: f64, t: f64| !v.is_finite() || v >= t;
        let engage = at(flex_x3, self.flex_threshold)
            || at(force_rt, self.force_threshold)
            || at(force_rf, self.force_threshold);
        self.held = match (self.held, self.release) {
            (true, Some((flex, force))) => {
                engage || at(flex_x3, flex) || at(force_rt, force) || at(force_rf, force)
            }
            _ => engage,
        };
        self.held
    }
}

/// Servo targets (angles) that freeze while a [`PositionHold`] holds, and
/// never leave their servos' limits.
///
/// The gate starts from a safe pose, one angle per servo inside its
/// limits. A target passes clamped to its servo's electrical limits
/// ([`Gated::clamped`] counts those the limits changed); a target that is
/// NaN or infinite never passes: that servo keeps its last target that
/// passed (the safe pose before any), and [`Gated::replaced`] says so.
/// While held, every servo keeps its last target.
///
/// ```
/// use phalanx_control::{HoldGate, PositionHold};
/// use phalanx_math::{Deg, Limits};
/// let servo = Limits::same(Deg(0.0), Deg(180.0))?;
/// let mut gate = HoldGate::new(phalanx_control::presets::extra_fingers::position_hold(), &[Deg(0.0); 6], &[servo; 6])?;
/// let mut targets = [Deg(30.0); 6];
/// gate.apply(50.0, 0.0, 0.0, &mut targets)?; // free: passes through
/// let mut moved = [Deg(90.0); 6];
/// assert!(gate.apply(120.0, 0.0, 0.0, &mut moved)?.held); // middle finger bent
/// assert_eq!(moved, [Deg(30.0); 6]);
/// let mut wild = [Deg(1e9); 6];
/// assert_eq!(gate.apply(50.0, 0.0, 0.0, &mut wild)?.clamped, 6); // free, at the limit
/// assert_eq!(wild, [Deg(180.0); 6]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct HoldGate {
    hold: PositionHold,
    limits: Vec<Limits<Deg>>,
    last: Vec<Deg>,
}

/// What [`HoldGate::apply`] did to a frame of targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Gated {
    /// The hold is engaged: every target is the last one that passed.
    pub held: bool,
    /// Targets that were not finite and were replaced by their last value.
    pub replaced: usize,
    /// Targets that passed changed by their servo's limits.
    pub clamped: usize,
}

impl HoldGate {
    /// A gate over one servo per entry of `safe`, with its `limits`,
    /// starting from the safe pose.
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] unless there is one limit per
    /// servo; [`crate::Error::InvalidParameter`] for a safe angle outside
    /// its servo's electrical limits (NaN included).
    pub fn new(hold: PositionHold, safe: &[Deg], limits: &[Limits<Deg>]) -> Result<Self> {
        check::same_len("servo limits", safe.len(), limits.len())?;
        for (s, l) in safe.iter().zip(limits) {
            if !l.contains(*s) {
                return Err(crate::Error::InvalidParameter {
                    name: "safe pose",
                    value: s.0,
                    reason: "each safe angle must lie inside its servo's electrical limits",
                });
            }
        }
        Ok(Self {
            hold,
            limits: limits.to_vec(),
            last: safe.to_vec(),
        })
    }

    /// The hold logic.
    pub fn hold(&self) -> &PositionHold {
        &self.hold
    }

    /// The servos' limits.
    pub fn limits(&self) -> &[Limits<Deg>] {
        &self.limits
    }

    /// Updates the hold from the sensors and, while held, overwrites
    /// `targets` with the last targets that passed; when free, lets the
    /// finite targets pass inside their limits and replaces the others by
    /// their last value.
    ///
    /// # Errors
    ///
    /// [`crate::Error::LengthMismatch`] for the wrong number of targets.
    pub fn apply(
        &mut self,
        flex_x3: f64,
        force_rt: f64,
        force_rf: f64,
        targets: &mut [Deg],
    ) -> Result<Gated> {
        check::same_len("servo targets", self.last.len(), targets.len())?;
        let held = self.hold.update(flex_x3, force_rt, force_rf);
        let mut gated = Gated {
            held,
            ..Gated::default()
        };
        for ((target, last), limits) in targets.iter_mut().zip(&mut self.last).zip(&self.limits) {
            if !target.0.is_finite() {
                gated.replaced += 1;
                *target = *last;
            } else if held {
                *target = *last;
            } else {
                let (inside, clamp) = limits.clamp(*target);
                gated.clamped += usize::from(clamp != Clamp::None);
                *target = inside;
                *last = inside;
            }
        }
        Ok(gated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_eight_rows_of_table_4() {
        // Table 4 as printed: x3 ≥ 115, F1 ≥ 9.3 N, F2 ≥ 9.3 N → active.
        const TABLE_4: [(u8, u8, u8, bool); 8] = [
            (0, 0, 0, false),
            (0, 0, 1, true),
            (0, 1, 0, true),
            (0, 1, 1, true),
            (1, 0, 0, true),
            (1, 0, 1, true),
            (1, 1, 0, true),
            (1, 1, 1, true),
        ];
        for (x3, f1, f2, active) in TABLE_4 {
            let mut h = crate::presets::extra_fingers::position_hold();
            let held = h.update(
                if x3 == 1 { 115.0 } else { 114.9 },
                if f1 == 1 { 9.3 } else { 9.29 },
                if f2 == 1 { 20.0 } else { 0.0 },
            );
            assert_eq!(held, active, "row {x3} {f1} {f2}");
        }
    }

    #[test]
    fn hysteresis_keeps_the_hold_until_release() {
        let mut h = crate::presets::extra_fingers::position_hold()
            .with_hysteresis(100.0, 5.0)
            .unwrap();
        assert!(h.update(116.0, 0.0, 0.0));
        assert!(h.is_held());
        assert!(h.update(110.0, 0.0, 0.0)); // below threshold, above release
        // Either fingertip above its release level keeps the hold.
        assert!(h.update(99.0, 0.0, 6.0));
        assert!(h.update(99.0, 6.0, 0.0));
        assert!(!h.update(99.0, 4.0, 4.9));
        assert!(!h.is_held());
        assert!(!h.update(110.0, 0.0, 0.0)); // not held: threshold applies again
        let hold = crate::presets::extra_fingers::position_hold();
        assert!(hold.with_hysteresis(120.0, 5.0).is_err());
        assert!(hold.with_hysteresis(100.0, 10.0).is_err());
        // Release levels equal to the thresholds are no hysteresis, but
        // allowed.
        assert!(hold.with_hysteresis(115.0, 9.3).is_ok());
        assert!(PositionHold::new(-1.0, 9.3).is_err());
    }

    #[test]
    fn faults_hold() {
        let mut h = crate::presets::extra_fingers::position_hold();
        assert!(h.update(0.0, f64::NAN, 0.0));
        assert!(h.update(0.0, 0.0, f64::INFINITY));
        assert!(h.update(f64::NEG_INFINITY, 0.0, 0.0));
        assert!(!h.update(0.0, 0.0, 0.0));
    }

    #[test]
    fn gate_freezes_the_last_free_targets() {
        let mut g = HoldGate::new(
            crate::presets::extra_fingers::position_hold(),
            &[Deg(0.0); 2],
            &[servo(); 2],
        )
        .unwrap();
        let mut t = [Deg(10.0), Deg(20.0)];
        assert!(!g.apply(0.0, 0.0, 0.0, &mut t).unwrap().held);
        let mut t = [Deg(50.0), Deg(60.0)];
        assert!(g.apply(0.0, 10.0, 0.0, &mut t).unwrap().held);
        assert_eq!(t, [Deg(10.0), Deg(20.0)]);
        let mut t = [Deg(50.0), Deg(60.0)];
        assert!(!g.apply(0.0, 0.0, 0.0, &mut t).unwrap().held);
        assert_eq!(t, [Deg(50.0), Deg(60.0)]);
        assert!(g.apply(0.0, 0.0, 0.0, &mut [Deg(0.0); 3]).is_err());
    }

    #[test]
    fn non_finite_targets_never_pass() {
        // Before, a NaN target passed through the free gate to the servo.
        let mut g = HoldGate::new(
            crate::presets::extra_fingers::position_hold(),
            &[Deg(5.0); 2],
            &[servo(); 2],
        )
        .unwrap();
        let mut t = [Deg(f64::NAN), Deg(20.0)];
        let gated = g.apply(0.0, 0.0, 0.0, &mut t).unwrap();
        assert_eq!(
            gated,
            Gated {
                held: false,
                replaced: 1,
                clamped: 0
            }
        );
        assert_eq!(t, [Deg(5.0), Deg(20.0)]);
        // Held at once with an infinite target: the safe pose, not the value.
        let mut g = HoldGate::new(
            crate::presets::extra_fingers::position_hold(),
            &[Deg(5.0); 2],
            &[servo(); 2],
        )
        .unwrap();
        let mut t = [Deg(f64::INFINITY), Deg(1e9)];
        assert!(g.apply(f64::NAN, 0.0, 0.0, &mut t).unwrap().held);
        assert_eq!(t, [Deg(5.0); 2]);
        let hold = crate::presets::extra_fingers::position_hold();
        assert!(HoldGate::new(hold, &[Deg(f64::NAN)], &[servo()]).is_err());
        assert!(HoldGate::new(hold, &[Deg(190.0)], &[servo()]).is_err());
        assert!(HoldGate::new(hold, &[Deg(0.0)], &[]).is_err());
    }

    #[test]
    fn targets_beyond_the_limits_pass_at_the_limit_and_are_held_there() {
        // Before, a 1e9° target passed the free gate and was then held.
        let mut g = HoldGate::new(
            crate::presets::extra_fingers::position_hold(),
            &[Deg(5.0); 3],
            &[servo(); 3],
        )
        .unwrap();
        let mut t = [Deg(1e9), Deg(-40.0), Deg(90.0)];
        let gated = g.apply(0.0, 0.0, 0.0, &mut t).unwrap();
        assert_eq!((gated.held, gated.clamped, gated.replaced), (false, 2, 0));
        assert_eq!(t, [Deg(180.0), Deg(0.0), Deg(90.0)]);
        let mut t = [Deg(3.0); 3];
        assert!(g.apply(120.0, 0.0, 0.0, &mut t).unwrap().held);
        assert_eq!(t, [Deg(180.0), Deg(0.0), Deg(90.0)]);
        assert_eq!(g.limits(), [servo(); 3]);
    }

    fn servo() -> Limits<Deg> {
        Limits::same(Deg(0.0), Deg(180.0)).unwrap()
    }

    #[cfg(feature = "serde")]
    #[test]
    fn loading_checks_the_thresholds() {
        let h = crate::presets::extra_fingers::position_hold()
            .with_hysteresis(100.0, 5.0)
            .unwrap();
        let back: PositionHold = serde_json::from_str(&serde_json::to_string(&h).unwrap()).unwrap();
        assert_eq!(back, h);
        for bad in [
            r#"{"flex_threshold":-1,"force_threshold":9.3}"#,
            r#"{"flex_threshold":115,"force_threshold":9.3,"release":[200,5]}"#,
            r#"{"flex_threshold":115,"force_threshold":9.3,"held":true}"#,
        ] {
            assert!(serde_json::from_str::<PositionHold>(bad).is_err(), "{bad}");
        }
    }

    proptest::proptest! {
        /// Any sensor readings and targets: every target out of the gate is
        /// inside its limits, and is either the one given, clamped, or the
        /// last one that passed.
        #[test]
        fn gate_outputs_stay_inside_the_limits(frames in proptest::collection::vec(
            (phalanx_testkit::hostile_f64(), phalanx_testkit::hostile_f64(), phalanx_testkit::hostile_vec(3)),
            1..20,
        )) {
            let mut g = HoldGate::new(crate::presets::extra_fingers::position_hold(), &[Deg(0.0); 3], &[servo(); 3]).unwrap();
            for (flex, force, targets) in frames {
                let mut t: Vec<Deg> = targets.iter().map(|&x| Deg(x)).collect();
                let gated = g.apply(flex, force, 0.0, &mut t).unwrap();
                proptest::prop_assert!(t.iter().all(|d| phalanx_testkit::within(d.0, (0.0, 180.0))));
                if !gated.held {
                    for (out, given) in t.iter().zip(&targets) {
                        proptest::prop_assert!(!given.is_finite() || out.0 == given.clamp(0.0, 180.0));
                    }
                }
            }
        }
    }
}
