//! Force feedback to the operator's glove: what each robot finger touches
//! ([`Contact`]), and the law that turns it into the glove's brake or
//! servo command ([`HapticLaw`]).
//!
//! A contact is what the hand can tell: a force in newtons (an FSR through
//! its calibration, as the extra fingers carry; the soft hand's fingertip
//! force from its motor torques, Eq. (19) of the soft-hand paper), or a
//! 0–1 share of the finger's limit where no force exists (the TELESAR
//! torque limiter's torque over its cap, section 3.2 of the TELESAR V
//! paper; a servo's position error when its board reports positions), or
//! absent (a servo board that reports none).
//!
//! The glove's force-feedback servos are actuators too: whatever comes in,
//! every command [`HapticLaw::update`] returns lies in `0..=max_command`
//! and under each finger's ceiling, moves by at most its rates, and falls
//! to 0 when contact ends or no contact has arrived for `stale_after`.

use crate::error::{Error, Result};
use crate::torque::TorqueLimiter;
use phalanx_math::check;
use phalanx_math::{Finger, Hand};

/// What one finger of the robot hand touches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Contact {
    /// A force, N.
    Force(f64),
    /// A share of the finger's limit, 0 (free) to 1 (at its limit).
    Share(f64),
    /// No reading: the hand does not report one for this finger.
    Absent,
}

impl Contact {
    /// The TELESAR torque limiter's contact: its torque for `target` and
    /// the measured `position` (rad) over its cap. A finger stalled on an
    /// object presses at the torque its position error makes (section 3.2
    /// of the TELESAR V paper), so the share says how hard.
    ///
    /// ```
    /// use phalanx_control::{Contact, presets};
    /// let [knuckle, _] = presets::telesar::finger_torque_limiters();
    /// // 1 N·m/rad, capped at 0.3 N·m: 0.15 rad of error is half the cap.
    /// assert_eq!(Contact::from_torque(&knuckle, 0.3, 0.15), Contact::Share(0.5));
    /// ```
    pub fn from_torque(limiter: &TorqueLimiter, target: f64, position: f64) -> Self {
        Self::Share(limiter.torque(target, position).abs() / limiter.limit())
    }

    /// A position servo's contact: how far it stays from its command,
    /// `|commanded − reached|` over `full` (the error, rad, at which the
    /// finger counts as fully pushed); [`Contact::Absent`] when the board
    /// reports no position (`reached` is `None`) or `full` is not positive
    /// and finite.
    pub fn from_servo(commanded: f64, reached: Option<f64>, full: f64) -> Self {
        match reached {
            Some(reached) if full.is_finite() && full > 0.0 => {
                Self::Share((commanded - reached).abs() / full)
            }
            _ => Self::Absent,
        }
    }

    /// This contact as a share of the finger's limit, with `full_force`
    /// (N) the force that counts as 1; 0 for an absent, non-finite or
    /// negative one (garbage never squeezes), at most [`MAX_SHARE`].
    pub fn share(self, full_force: f64) -> f64 {
        let share = match self {
            Self::Force(newtons) => newtons / full_force,
            Self::Share(share) => share,
            Self::Absent => 0.0,
        };
        if share.is_finite() && share > 0.0 {
            share.min(MAX_SHARE)
        } else {
            0.0
        }
    }
}

/// The largest share a contact counts as: a force many times the
/// finger's full force is still bounded before the gain.
pub const MAX_SHARE: f64 = 10.0;

/// The largest gain, rate (1/s) or force (N) a [`FingerFeedback`] takes.
const MAX_SETTING: f64 = 1e6;

/// One finger's feedback law, all shares of the glove's full command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerFeedback {
    /// The force (N) that counts as a share of 1 when the contact is a
    /// force.
    pub full_force: f64,
    /// The command share for a contact at the finger's limit (a share of
    /// 1); in between, the command rises in proportion from the dead band.
    pub gain: f64,
    /// Contact shares up to this give no feedback, and end a contact.
    pub dead_band: f64,
    /// The largest command share, at most 1.
    pub ceiling: f64,
    /// How fast the command may rise, shares per second.
    pub rise_rate: f64,
    /// How fast it falls when the contact eases or ends, shares per second.
    pub release_rate: f64,
}

impl FingerFeedback {
    /// Checks the settings: every one finite and at most 10⁶; `full_force`,
    /// `gain` and both rates positive; `dead_band` in `0..1`; `ceiling` in
    /// `0..=1`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] naming the first that is not.
    pub fn check(&self) -> Result<()> {
        let bounded = |name, v| check::in_range(name, v, (0.0, MAX_SETTING), "must be at most 1e6");
        for (name, v) in [
            ("full_force", self.full_force),
            ("gain", self.gain),
            ("rise_rate", self.rise_rate),
            ("release_rate", self.release_rate),
        ] {
            bounded(name, check::positive(name, v)?)?;
        }
        let dead_band = check::finite("dead_band", self.dead_band)?;
        if !(0.0..1.0).contains(&dead_band) {
            return Err(Error::InvalidParameter {
                name: "dead_band",
                value: dead_band,
                reason: "must lie in 0..1",
            });
        }
        check::in_range("ceiling", self.ceiling, (0.0, 1.0), "must lie in 0..=1")?;
        Ok(())
    }

    /// The command share this finger aims for at `contact`: 0 up to the
    /// dead band, `gain` at a share of 1, in proportion between.
    fn aim(&self, contact: Contact) -> f64 {
        let above = contact.share(self.full_force) - self.dead_band;
        if above > 0.0 {
            // dead_band < 1 (checked): the span is positive.
            (self.gain * above / (1.0 - self.dead_band)).min(self.ceiling)
        } else {
            0.0
        }
    }
}

/// Contact per finger to the glove's force-feedback commands. Built by
/// [`HapticLaw::new`]; fed by [`HapticLaw::update`].
#[derive(Debug, Clone, PartialEq)]
pub struct HapticLaw {
    fingers: Hand<FingerFeedback>,
    max_command: u16,
    stale_after: f64,
    /// Command shares, 0..=ceiling.
    shares: Hand<f64>,
    /// What each finger aims for: the last contact's, 0 once stale.
    aims: Hand<f64>,
    /// Clock of the last update and of the last contact, s.
    now: f64,
    last_contact: f64,
}

impl HapticLaw {
    /// A law with `fingers`' settings for a glove whose commands run
    /// `0..=max_command` (OpenGloves: 1000), releasing every finger once no
    /// contact has come for `stale_after` seconds; the clock starts at
    /// `now` (s), the commands at 0.
    ///
    /// # Errors
    ///
    /// As [`FingerFeedback::check`], naming the finger; for a
    /// `max_command` of 0, a `stale_after` that is not positive and at
    /// most 10 s, or a non-finite `now`.
    pub fn new(
        fingers: Hand<FingerFeedback>,
        max_command: u16,
        stale_after: f64,
        now: f64,
    ) -> Result<Self> {
        for (_, f) in fingers.iter() {
            f.check()?;
        }
        if max_command == 0 {
            return Err(Error::InvalidParameter {
                name: "max_command",
                value: 0.0,
                reason: "must be positive",
            });
        }
        check::in_range(
            "stale_after",
            check::positive("stale_after", stale_after)?,
            (0.0, 10.0),
            "must be at most 10 s",
        )?;
        check::finite("now", now)?;
        Ok(Self {
            fingers,
            max_command,
            stale_after,
            shares: Hand::splat(0.0),
            aims: Hand::splat(0.0),
            now,
            last_contact: now,
        })
    }

    /// Advances to `now` (s, monotonic) with the hand's latest `contacts`
    /// (`None` when none came since the last call) and returns the glove's
    /// commands, thumb to little. A clock that is not finite or goes back
    /// leaves the commands as they were.
    pub fn update(&mut self, now: f64, contacts: Option<&Hand<Contact>>) -> Hand<u16> {
        if now.is_finite() && now >= self.now {
            let dt = now - self.now;
            self.now = now;
            if let Some(contacts) = contacts {
                self.last_contact = now;
                self.aims = Hand::from_fn(|f| self.fingers[f].aim(contacts[f]));
            } else if now - self.last_contact > self.stale_after {
                self.aims = Hand::splat(0.0);
            }
            for f in Finger::ALL {
                let (s, law) = (self.shares[f], &self.fingers[f]);
                let step = (self.aims[f] - s).clamp(-law.release_rate * dt, law.rise_rate * dt);
                // NaN-free: every term is finite and bounded.
                self.shares[f] = (s + step).clamp(0.0, law.ceiling);
            }
        }
        self.commands()
    }

    /// The commands of the last update, thumb to little.
    pub fn commands(&self) -> Hand<u16> {
        let max = f64::from(self.max_command);
        Hand::from_fn(|f| (self.shares[f] * max).round().clamp(0.0, max) as u16)
    }

    /// The commands' upper end.
    pub fn max_command(&self) -> u16 {
        self.max_command
    }

    /// The settings of each finger.
    pub fn fingers(&self) -> &Hand<FingerFeedback> {
        &self.fingers
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;
    use proptest::prelude::*;

    fn finger() -> FingerFeedback {
        FingerFeedback {
            full_force: 5.0,
            gain: 2.0,
            dead_band: 0.1,
            ceiling: 0.8,
            rise_rate: 10.0,
            release_rate: 100.0,
        }
    }

    fn law() -> HapticLaw {
        HapticLaw::new(Hand::splat(finger()), 1000, 0.03, 0.0).unwrap()
    }

    #[test]
    fn contacts_read_as_shares_of_the_fingers_limit() {
        let [knuckle, middle] = presets::telesar::finger_torque_limiters();
        // Gain 1 N·m/rad, cap 0.3 N·m (the preset): 0.15 rad of error is half.
        assert_eq!(knuckle.limit(), 0.3);
        assert_eq!(
            Contact::from_torque(&knuckle, 0.3, 0.15),
            Contact::Share(0.5)
        );
        // Stalled far from the target: at the cap, a share of 1.
        assert_eq!(Contact::from_torque(&middle, 1.5, 0.0), Contact::Share(1.0));
        assert_eq!(
            Contact::from_torque(&knuckle, f64::NAN, 0.0),
            Contact::Share(0.0)
        );
        assert_eq!(
            Contact::from_servo(1.0, Some(0.75), 0.5),
            Contact::Share(0.5)
        );
        assert_eq!(Contact::from_servo(1.0, None, 0.4), Contact::Absent);
        assert_eq!(Contact::from_servo(1.0, Some(0.8), 0.0), Contact::Absent);
        assert_eq!(Contact::Force(2.5).share(5.0), 0.5);
        for garbage in [f64::NAN, f64::INFINITY, -1.0, f64::NEG_INFINITY] {
            assert_eq!(Contact::Force(garbage).share(5.0), 0.0);
            assert_eq!(Contact::Share(garbage).share(5.0), 0.0);
        }
        assert_eq!(Contact::Force(1e308).share(5.0), MAX_SHARE);
        assert_eq!(Contact::Absent.share(5.0), 0.0);
    }

    #[test]
    fn the_command_rises_at_its_rate_to_the_gain_and_releases_fast() {
        let mut law = law();
        // 3 N of 5: share 0.6, 0.5 of the 0.9 above the dead band, gain 2:
        // 1.11, over the ceiling of 0.8.
        let pressing = Hand::splat(Contact::Force(3.0));
        let mut last = 0u16;
        for k in 1..=100 {
            let c = law.update(k as f64 * 1e-3, Some(&pressing)).thumb;
            // 10 shares a second: 10 commands a millisecond at most.
            assert!(c - last <= 10, "{c} after {last}");
            last = c;
        }
        assert_eq!(last, 800, "the ceiling");
        // 1.5 N: share 0.3, 2 · (0.3 − 0.1) / 0.9 = 0.444 → 444 once it
        // has fallen.
        let lighter = Hand::splat(Contact::Force(1.5));
        for k in 101..=110 {
            law.update(k as f64 * 1e-3, Some(&lighter));
        }
        assert_eq!(law.commands().index, 444);
        // Inside the dead band: contact ended, released at 100/s.
        let touching = Hand::splat(Contact::Force(0.4));
        law.update(0.111, Some(&touching));
        assert_eq!(law.commands().ring, 344);
        law.update(0.115, Some(&touching));
        assert_eq!(law.commands().ring, 0);
    }

    #[test]
    fn a_lost_contact_stream_releases_every_finger_within_50_ms() {
        let mut law = law();
        let full = Hand::splat(Contact::Share(1.0));
        for k in 1..=200 {
            law.update(k as f64 * 1e-3, Some(&full));
        }
        assert_eq!(law.commands().middle, 800);
        // Nothing more comes: held while fresh, then released.
        law.update(0.225, None);
        assert_eq!(law.commands().middle, 800, "still fresh at 25 ms");
        // Steps of 0.7 ms, so that no update lands on the 30 ms exactly.
        let mut released = None;
        for k in 1..=110 {
            let t = 0.225 + k as f64 * 7e-4;
            if law.update(t, None) == Hand::splat(0) && released.is_none() {
                released = Some(t - 0.2);
            }
        }
        // 30 ms stale, then 0.8 at 100 shares a second: 8 ms more.
        let after = released.unwrap();
        assert!((0.037..=0.040).contains(&after), "{after}");
    }

    #[test]
    fn fingers_follow_their_own_contacts() {
        let mut law = law();
        let mut contacts = Hand::splat(Contact::Absent);
        contacts.index = Contact::Share(0.5);
        contacts.thumb = Contact::Force(5.0);
        for k in 1..=300 {
            law.update(k as f64 * 1e-3, Some(&contacts));
        }
        let c = law.commands();
        assert_eq!((c.thumb, c.index, c.middle), (800, 800, 0));
        contacts.index = Contact::Share(0.3);
        for k in 301..=400 {
            law.update(k as f64 * 1e-3, Some(&contacts));
        }
        assert_eq!(law.commands().index, 444);
    }

    #[test]
    fn the_law_reports_its_settings() {
        let law = law();
        assert_eq!(law.max_command(), 1000);
        assert_eq!(law.fingers().ring, finger());
        let small = HapticLaw::new(Hand::splat(finger()), 255, 0.03, 0.0).unwrap();
        assert_eq!(small.max_command(), 255);
    }

    #[test]
    fn settings_are_checked_by_name() {
        let bad = |f: FingerFeedback| HapticLaw::new(Hand::splat(f), 1000, 0.03, 0.0);
        for (f, name) in [
            (
                FingerFeedback {
                    gain: 0.0,
                    ..finger()
                },
                "gain",
            ),
            (
                FingerFeedback {
                    full_force: f64::NAN,
                    ..finger()
                },
                "full_force",
            ),
            (
                FingerFeedback {
                    dead_band: 1.0,
                    ..finger()
                },
                "dead_band",
            ),
            (
                FingerFeedback {
                    ceiling: 1.5,
                    ..finger()
                },
                "ceiling",
            ),
            (
                FingerFeedback {
                    release_rate: 1e7,
                    ..finger()
                },
                "release_rate",
            ),
        ] {
            let e = bad(f).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
        assert!(HapticLaw::new(Hand::splat(finger()), 0, 0.03, 0.0).is_err());
        assert!(HapticLaw::new(Hand::splat(finger()), 1000, 0.0, 0.0).is_err());
        assert!(HapticLaw::new(Hand::splat(finger()), 1000, 0.03, f64::NAN).is_err());
    }

    /// The TELESAR finger closes on an object: stalled there, its torque
    /// limiter presses at the cap and the glove's command rises; the
    /// operator opens the hand and the command falls to zero.
    #[test]
    fn a_finger_that_meets_an_object_squeezes_the_glove_until_it_opens() {
        let obstacle = crate::Obstacle::new([0.06, 0.06], 0.02, 2e4).unwrap();
        let mut finger_model = presets::telesar::contact_finger(obstacle);
        let [knuckle, middle] = presets::telesar::finger_torque_limiters();
        let mut law = law();
        let (dt, mut touched, mut peak) = (1e-3, None, 0u16);
        let mut drive = |law: &mut HapticLaw, target: [f64; 2], t: f64| {
            let q = finger_model.q;
            let torques = [
                knuckle.torque(target[0], q[0]),
                middle.torque(target[1], q[1]),
            ];
            let state = finger_model.step(torques, dt).unwrap();
            let contact = Contact::from_torque(&knuckle, target[0], finger_model.q[0]);
            let out = law.update(t, Some(&Hand::splat(contact)));
            (state.force, out.index)
        };
        for k in 1..=1500 {
            let t = k as f64 * dt;
            let (force, command) = drive(&mut law, [1.2, 1.2], t);
            if force > 0.0 && touched.is_none() {
                touched = Some(t);
            }
            peak = peak.max(command);
        }
        assert!(touched.is_some(), "the finger never reached the object");
        assert_eq!(peak, 800, "stalled at the cap: the ceiling");
        // Open: targets back to 0; the fingertip leaves, the error and the
        // command go.
        for k in 1501..=2500 {
            drive(&mut law, [0.0, 0.0], k as f64 * dt);
        }
        assert_eq!(law.commands().index, 0);
    }

    proptest! {
        #[test]
        fn commands_stay_in_their_limits_and_rates_whatever_comes(
            steps in prop::collection::vec(
                (
                    phalanx_testkit::hostile_f64(),
                    0usize..3,
                    prop::collection::vec(phalanx_testkit::hostile_f64(), 5),
                ),
                1..60,
            ),
        ) {
            let mut law = law();
            let mut last = law.commands();
            let mut clock = 0.0f64;
            for (dt, kind, values) in steps {
                let now = clock + dt;
                let contacts = Hand::from_fn(|f| match kind {
                    0 => Contact::Force(values[f as usize]),
                    1 => Contact::Share(values[f as usize]),
                    _ => Contact::Absent,
                });
                let out = law.update(now, (kind != 2).then_some(&contacts));
                let took = if now.is_finite() && now >= clock { now - clock } else { 0.0 };
                for f in Finger::ALL {
                    prop_assert!(out[f] <= 800, "{out:?}");
                    let moved = f64::from(out[f].abs_diff(last[f]));
                    // Rates in commands: 10 000/s up, 100 000/s down, and
                    // one for rounding.
                    prop_assert!(moved <= 1e5 * took + 1.0, "{moved} in {took}");
                }
                if now.is_finite() && now >= clock {
                    clock = now;
                }
                last = out;
            }
        }
    }
}
