//! The robot side's deadman: what the hand is commanded when targets come,
//! stop and come back.
//!
//! - **Engaged**: the command follows the latest target at most at
//!   `track_rate` per joint.
//! - **Holding**: no good target for `timeout`; the command stays where it
//!   is, the last safe command, for `hold`.
//! - **Ramping**: then it moves to the safe pose at `ramp_rate`, and stays.
//! - **Resuming**: after `resume_after` good targets in a row (none more
//!   than `timeout` apart) it follows the latest target with the gap it
//!   had to it, and closes that gap at `ramp_rate` (never moving faster
//!   than `track_rate`); it is engaged again once the gap is closed and
//!   every joint within [`RESUMED`] of the target. That takes the largest
//!   gap over `ramp_rate`, and a little more when the target moves near
//!   `track_rate`, whatever the glove's rate.
//!
//! A target is good when it comes from the current sender, is newer than
//! every one before it (sequence numbers rise), was not long on the way,
//! and holds one finite position per joint. Another sender is taken only
//! once the current one has been silent for `timeout`, so two operators
//! never take turns; so is the same sender counting from the start again
//! after such a silence (a publisher that keeps its id across a restart).
//! The
//! time on the way is judged without a shared clock: the sender's stamps
//! and the receiver's clock differ by an offset plus the delay, and the
//! least difference seen from this sender over the last
//! [`OFFSET_WINDOW`] seconds stands for the offset, so a target is stale
//! when it arrives more than `max_delay` later than the fastest one of
//! that window did. Because the window forgets, two clocks that drift
//! apart stay usable: a drift of `d` (s/s) uses up `d · OFFSET_WINDOW` of
//! `max_delay` (4 ms at 1000 ppm), and what is left bounds the jitter.
//! Without a shared clock a lasting rise of the delay cannot be told from
//! a step of the sender's clock: its targets are stale for one window,
//! then taken. A delay that grows more slowly than `max_delay` per window
//! passes as drift.
//!
//! Whatever arrives and whenever [`Deadman::tick`] is called, the command
//! is finite and inside the joint limits, and moves by at most the larger
//! rate times the time since the last tick (a test checks it for any
//! sequence of events).

use crate::error::{Error, Result};
use phalanx_math::{Limits, Rad};

/// How long the least `received − sent` is remembered, s: the window of
/// the offset between the two clocks.
pub const OFFSET_WINDOW: f64 = 4.0;

/// The window in buckets: the offset is the least of their minima.
const OFFSET_BUCKETS: usize = 8;

/// The least `received − sent` over the last [`OFFSET_WINDOW`], kept as
/// the minima of [`OFFSET_BUCKETS`] stretches of receiver time: constant
/// memory at any rate.
#[derive(Debug, Clone)]
struct OffsetWindow {
    /// Minima of the stretches, the current one at `current`.
    minima: [f64; OFFSET_BUCKETS],
    current: usize,
    /// Receiver time at which the current stretch began.
    began: f64,
}

impl OffsetWindow {
    fn empty() -> Self {
        Self {
            minima: [f64::INFINITY; OFFSET_BUCKETS],
            current: 0,
            began: f64::NEG_INFINITY,
        }
    }

    /// Takes `lag` seen at `now` and returns the offset: the least lag of
    /// the window, this one included.
    fn update(&mut self, now: f64, lag: f64) -> f64 {
        let stretch = OFFSET_WINDOW / OFFSET_BUCKETS as f64;
        if now - self.began >= stretch {
            // Stretches passed without a target are empty; after a whole
            // window of them, nothing old is left. A count, not the gap,
            // bounds the loop.
            let passed = ((now - self.began) / stretch).min(OFFSET_BUCKETS as f64) as usize;
            for _ in 0..passed.max(1) {
                self.current = (self.current + 1) % OFFSET_BUCKETS;
                self.minima[self.current] = f64::INFINITY;
            }
            self.began = now;
        }
        let m = &mut self.minima[self.current];
        *m = m.min(lag);
        self.minima.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// How near every joint's target Resuming ends, rad: from there Engaged
/// tracking takes over.
pub const RESUMED: f64 = 1e-3;

/// Deadman settings. Times in seconds, angles in radians.
#[derive(Debug, Clone, PartialEq)]
pub struct DeadmanConfig {
    /// Longest wait for a good target before holding, s.
    pub timeout: f64,
    /// How long the last command is held before ramping, s.
    pub hold: f64,
    /// Where the hand goes when targets stop, one value per joint.
    pub safe_pose: Vec<f64>,
    /// Per-joint limits: the commands stay inside their electrical range.
    pub limits: Vec<Limits<Rad>>,
    /// Fastest following of targets while engaged, rad/s.
    pub track_rate: f64,
    /// Speed of the ramp to the safe pose and of re-engagement, rad/s.
    pub ramp_rate: f64,
    /// Good targets in a row before re-engaging.
    pub resume_after: u32,
    /// Largest extra delay of a target over the fastest seen, s.
    pub max_delay: f64,
}

/// A joint's electrical range, rad.
fn span(limits: &Limits<Rad>) -> (f64, f64) {
    let (lo, hi) = limits.electrical();
    (lo.0, hi.0)
}

impl DeadmanConfig {
    fn check(&self) -> Result<()> {
        use phalanx_math::check;
        check::positive("timeout", self.timeout)?;
        check::non_negative("hold", self.hold)?;
        check::positive("track_rate", self.track_rate)?;
        check::positive("ramp_rate", self.ramp_rate)?;
        check::positive("max_delay", self.max_delay)?;
        check::same_len("safe_pose", self.limits.len(), self.safe_pose.len())?;
        if self.limits.is_empty() {
            return Err(Error::InvalidParameter {
                name: "limits",
                value: 0.0,
                reason: "needs at least one joint",
            });
        }
        // `Limits` are finite and ordered by construction.
        for (k, (limits, &safe)) in self.limits.iter().zip(&self.safe_pose).enumerate() {
            let (lo, hi) = span(limits);
            if !(lo..=hi).contains(&safe) {
                return Err(Error::InvalidParameter {
                    name: "safe_pose",
                    value: k as f64,
                    reason: "a joint's safe position lies outside its limits",
                });
            }
        }
        Ok(())
    }
}

/// Where the deadman is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkState {
    /// Following targets.
    Engaged,
    /// Targets stopped: holding the last command.
    Holding,
    /// Targets stopped: on the way to (or at) the safe pose.
    Ramping,
    /// Targets back: on the way to the latest one.
    Resuming,
}

/// What became of one target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Taken.
    Accepted,
    /// Not newer than one already taken: dropped.
    OutOfOrder,
    /// From another sender while the current one is still talking: dropped.
    OtherSender,
    /// Too long on the way: dropped.
    Stale,
    /// The wrong number of positions, or one not finite: dropped.
    Malformed,
}

/// Counts of what arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// Targets taken.
    pub accepted: u64,
    /// Dropped as out of order or repeated.
    pub out_of_order: u64,
    /// Dropped as from a second sender.
    pub other_sender: u64,
    /// Dropped as stale.
    pub stale: u64,
    /// Dropped as malformed.
    pub malformed: u64,
    /// Times the link was declared lost.
    pub timeouts: u64,
}

/// The deadman. Built by [`Deadman::new`].
#[derive(Debug, Clone)]
pub struct Deadman {
    config: DeadmanConfig,
    state: LinkState,
    command: Vec<f64>,
    target: Vec<f64>,
    /// Resuming: what is left of the gap between command and target, rad.
    gap: Vec<f64>,
    /// The current sender and its last sequence number.
    sender: Option<[u8; 16]>,
    last_sequence: u64,
    /// Receiver time of the last good target, and of the state change.
    last_good: f64,
    since: f64,
    /// Good targets in a row while not engaged.
    streak: u32,
    /// Least `received − sent` of the last [`OFFSET_WINDOW`], s.
    offset: OffsetWindow,
    now: f64,
    stats: LinkStats,
}

impl Deadman {
    /// A deadman holding `initial` (clamped into the limits) at time
    /// `now`, waiting for targets: it starts as if the link had just been
    /// lost, so the first targets re-engage it gently.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`], [`Error::NonFinite`] or
    /// [`Error::LengthMismatch`] for bad settings, an `initial` of another
    /// length or a non-finite `now`.
    pub fn new(config: DeadmanConfig, initial: &[f64], now: f64) -> Result<Self> {
        config.check()?;
        phalanx_math::check::same_len("initial", config.limits.len(), initial.len())?;
        phalanx_math::check::finite("now", now)?;
        let command: Vec<f64> = initial
            .iter()
            .zip(&config.limits)
            .zip(&config.safe_pose)
            .map(|((&v, limits), &safe)| {
                let (lo, hi) = span(limits);
                if v.is_finite() { v.clamp(lo, hi) } else { safe }
            })
            .collect();
        Ok(Self {
            state: LinkState::Holding,
            target: command.clone(),
            gap: vec![0.0; command.len()],
            command,
            sender: None,
            last_sequence: 0,
            last_good: now,
            since: now,
            streak: 0,
            offset: OffsetWindow::empty(),
            now,
            stats: LinkStats::default(),
            config,
        })
    }

    /// The state.
    pub fn state(&self) -> LinkState {
        self.state
    }

    /// The command of the last tick, one value per joint, rad.
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// The id of the sender whose targets are taken (the last one taken
    /// from), if any yet.
    pub fn sender(&self) -> Option<[u8; 16]> {
        self.sender
    }

    /// The last target taken (the initial command before any), rad.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// What has arrived so far.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The settings.
    pub fn config(&self) -> &DeadmanConfig {
        &self.config
    }

    /// Takes a target that arrived at `now` (receiver's clock, s) from
    /// `sender` (its publisher id), sent at `sent` (sender's clock, s) with
    /// sequence number `sequence`.
    pub fn on_target(
        &mut self,
        now: f64,
        sender: [u8; 16],
        sequence: u64,
        sent: f64,
        positions: &[f64],
    ) -> Verdict {
        let verdict = self.judge(now, sender, sequence, sent, positions);
        match verdict {
            Verdict::Accepted => {
                self.stats.accepted += 1;
                self.last_sequence = sequence;
                self.target.copy_from_slice(positions);
                let now = if now.is_finite() {
                    now.max(self.now)
                } else {
                    self.now
                };
                if self.state != LinkState::Engaged {
                    // A streak counts only targets close enough together.
                    self.streak = if now - self.last_good <= self.config.timeout {
                        self.streak.saturating_add(1)
                    } else {
                        1
                    };
                }
                self.last_good = now;
            }
            Verdict::OutOfOrder => self.stats.out_of_order += 1,
            Verdict::OtherSender => self.stats.other_sender += 1,
            Verdict::Stale => self.stats.stale += 1,
            Verdict::Malformed => self.stats.malformed += 1,
        }
        verdict
    }

    fn judge(
        &mut self,
        now: f64,
        sender: [u8; 16],
        sequence: u64,
        sent: f64,
        positions: &[f64],
    ) -> Verdict {
        if positions.len() != self.command.len()
            || !positions.iter().all(|p| p.is_finite())
            || !(now.is_finite() && sent.is_finite())
        {
            return Verdict::Malformed;
        }
        if self.sender != Some(sender) {
            if self.sender.is_some() && now - self.last_good <= self.config.timeout {
                return Verdict::OtherSender;
            }
            // A new sender: its numbers and its clock are its own.
            self.sender = Some(sender);
            self.last_sequence = 0;
            self.offset = OffsetWindow::empty();
        } else if sequence <= self.last_sequence {
            if now - self.last_good <= self.config.timeout {
                return Verdict::OutOfOrder;
            }
            // The same sender after a silence, counting from the start
            // again: restarted under the same id, so its numbers and its
            // clock are new.
            self.last_sequence = 0;
            self.offset = OffsetWindow::empty();
        }
        let lag = now - sent;
        let offset = self.offset.update(now, lag);
        if lag - offset > self.config.max_delay {
            return Verdict::Stale;
        }
        Verdict::Accepted
    }

    /// Advances to `now` (receiver's clock, s) and returns the command to
    /// send. A `now` that is not finite or goes back leaves everything as
    /// it was.
    pub fn tick(&mut self, now: f64) -> &[f64] {
        if !(now.is_finite() && now > self.now) {
            return &self.command;
        }
        let dt = now - self.now;
        self.now = now;
        let silent = now - self.last_good > self.config.timeout;
        let was = self.state;
        self.state = match self.state {
            LinkState::Engaged if silent => {
                self.stats.timeouts += 1;
                self.streak = 0;
                self.since = now;
                LinkState::Holding
            }
            LinkState::Holding | LinkState::Ramping | LinkState::Resuming
                if !silent && self.streak >= self.config.resume_after =>
            {
                LinkState::Resuming
            }
            LinkState::Resuming if silent => {
                self.stats.timeouts += 1;
                self.streak = 0;
                self.since = now;
                LinkState::Holding
            }
            LinkState::Holding if now - self.since >= self.config.hold => LinkState::Ramping,
            s => s,
        };
        if self.state == LinkState::Resuming && was != LinkState::Resuming {
            // Resuming keeps the gap to the target, which closes at
            // `ramp_rate`, and moves with the target's own motion.
            for ((gap, &c), (&g, limits)) in self
                .gap
                .iter_mut()
                .zip(&self.command)
                .zip(self.target.iter().zip(&self.config.limits))
            {
                let (lo, hi) = span(limits);
                *gap = c - g.clamp(lo, hi);
            }
        }
        let resuming = self.state == LinkState::Resuming;
        let (goal, rate) = match self.state {
            LinkState::Engaged => (&self.target, self.config.track_rate),
            LinkState::Resuming => (&self.target, self.config.ramp_rate),
            LinkState::Ramping => (&self.config.safe_pose, self.config.ramp_rate),
            LinkState::Holding => return &self.command,
        };
        let (step, fastest) = (rate * dt, self.config.track_rate.max(rate) * dt);
        let mut caught_up = true;
        for (((c, &g), gap), limits) in self
            .command
            .iter_mut()
            .zip(goal)
            .zip(&mut self.gap)
            .zip(&self.config.limits)
        {
            let (lo, hi) = span(limits);
            let g = g.clamp(lo, hi);
            let aim = if resuming {
                *gap -= gap.clamp(-step, step);
                g + *gap
            } else {
                *c + (g - *c).clamp(-step, step)
            };
            let next = *c + (aim - *c).clamp(-fastest, fastest);
            caught_up &= *gap == 0.0 && (next - g).abs() <= RESUMED;
            // Finite by construction; the clamp keeps it so at any rate.
            *c = if next.is_finite() {
                next.clamp(lo, hi)
            } else {
                *c
            };
        }
        if resuming && caught_up {
            self.state = LinkState::Engaged;
        }
        &self.command
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const ME: [u8; 16] = [1; 16];
    const OTHER: [u8; 16] = [2; 16];

    fn rad(lo: f64, hi: f64) -> Limits<Rad> {
        Limits::same(Rad(lo), Rad(hi)).unwrap()
    }

    fn config() -> DeadmanConfig {
        DeadmanConfig {
            timeout: 0.05,
            hold: 0.1,
            safe_pose: vec![0.0, 0.5],
            limits: vec![rad(-1.0, 1.0), rad(0.0, 1.5)],
            track_rate: 5.0,
            ramp_rate: 1.0,
            resume_after: 5,
            max_delay: 0.02,
        }
    }

    /// Runs at 1 kHz for `seconds` from `t`, sending `target` when `send`
    /// says so; returns the time reached and the next sequence number.
    fn run(
        d: &mut Deadman,
        (mut t, mut seq): (f64, u64),
        seconds: f64,
        target: &[f64],
        send: impl Fn(f64) -> bool,
    ) -> (f64, u64) {
        let ticks = (seconds * 1000.0).round() as usize;
        for _ in 0..ticks {
            t += 0.001;
            if send(t) {
                seq += 1;
                d.on_target(t, ME, seq, t - 0.0005, target);
            }
            d.tick(t);
        }
        (t, seq)
    }

    #[test]
    fn engages_holds_ramps_and_resumes_without_a_jump() {
        let mut d = Deadman::new(config(), &[0.0, 0.5], 0.0).unwrap();
        assert_eq!(d.state(), LinkState::Holding);
        let target = [0.8, 1.2];
        // Targets flow: re-engaged after five, 0.8 s of ramp, then following.
        let at = run(&mut d, (0.0, 0), 1.0, &target, |_| true);
        assert_eq!(d.state(), LinkState::Engaged);
        assert_eq!(d.command(), &target);
        // Silence: held for 0.1 s after the 50 ms timeout...
        let at = run(&mut d, at, 0.12, &target, |_| false);
        assert_eq!(d.state(), LinkState::Holding);
        assert_eq!(d.command(), &target);
        assert_eq!(d.stats().timeouts, 1);
        // ... then ramping to the safe pose at 1 rad/s: 0.8 rad in 0.8 s.
        let at = run(&mut d, at, 0.5, &target, |_| false);
        assert_eq!(d.state(), LinkState::Ramping);
        assert!(d.command()[0] < 0.8 && d.command()[0] > 0.0);
        let at = run(&mut d, at, 1.0, &target, |_| false);
        assert_eq!(d.command(), &[0.0, 0.5]);
        // Targets back: no jump, 1 rad/s back to them, then engaged.
        let before = d.command().to_vec();
        let (t, mut seq) = (at.0, at.1);
        let mut last = before.clone();
        let mut time = t;
        for _ in 0..1500 {
            time += 0.001;
            seq += 1;
            d.on_target(time, ME, seq, time - 0.0005, &target);
            let now = d.tick(time).to_vec();
            for (a, b) in now.iter().zip(&last) {
                assert!((a - b).abs() <= 1.0 * 0.001 + 1e-12);
            }
            last = now;
        }
        assert_eq!(d.state(), LinkState::Engaged);
        assert_eq!(d.command(), &target);
    }

    #[test]
    fn a_trickle_of_targets_does_not_re_engage() {
        // One target every 80 ms: never five within the timeout of each other.
        let mut d = Deadman::new(config(), &[0.0, 0.5], 0.0).unwrap();
        run(&mut d, (0.0, 0), 2.0, &[0.8, 1.2], |t| {
            ((t * 1000.0).round() as u64).is_multiple_of(80)
        });
        assert_ne!(d.state(), LinkState::Engaged);
        assert_ne!(d.state(), LinkState::Resuming);
        assert_eq!(d.command(), &[0.0, 0.5]);
    }

    /// An hour of targets at 50 Hz from a sender whose clock runs 1000 ppm
    /// fast or slow, with up to 8 ms of jitter on the way: never stale,
    /// never a timeout. (Keeping the least lag ever seen locked the hand
    /// out after 21 s at 1000 ppm fast.)
    #[test]
    fn an_hour_of_drifting_clocks_stays_engaged() {
        for ppm in [1000.0, -1000.0, 100.0] {
            let mut d = Deadman::new(config(), &[0.0, 0.5], 0.0).unwrap();
            let mut rng = phalanx_math::SplitMix64::new(7);
            let (mut t, mut engaged_at) = (0.0, None);
            for k in 1..=50 * 3600u64 {
                t = k as f64 * 0.02;
                let delay = 0.002 + 0.008 * rng.uniform();
                let sent = (t - delay) * (1.0 + ppm * 1e-6) + 37.0;
                let verdict = d.on_target(t, ME, k, sent, &[0.3, 0.7]);
                assert_eq!(verdict, Verdict::Accepted, "{ppm} ppm at {t} s");
                d.tick(t + 0.001);
                if d.state() == LinkState::Engaged {
                    engaged_at.get_or_insert(t);
                }
            }
            assert!(engaged_at.is_some_and(|s| s < 2.0), "{ppm}: {engaged_at:?}");
            assert_eq!(d.state(), LinkState::Engaged, "{ppm} ppm, {t} s");
            assert_eq!((d.stats().stale, d.stats().timeouts), (0, 0), "{ppm}");
        }
    }

    /// A glove that keeps moving, up to 2 rad/s (twice the ramp rate), at
    /// 50 Hz and at 1 kHz: re-engaging ends within the largest gap over
    /// the ramp rate, plus a little, never moving faster than the track
    /// rate. (Waiting for every joint to sit exactly on a moving target in
    /// one tick never ended.)
    #[test]
    fn re_engaging_a_moving_glove_ends() {
        let wave = |t: f64| {
            [
                0.5 + 0.4 * (std::f64::consts::TAU * 0.8 * t).sin(),
                0.75 + 0.5 * (std::f64::consts::TAU * 0.5 * t).sin(),
            ]
        };
        for every_ms in [20u64, 1] {
            let mut d = Deadman::new(config(), &[-1.0, 0.0], 0.0).unwrap();
            let (mut seq, mut resumed_at, mut engaged_at) = (0, None, None);
            let mut last = d.command().to_vec();
            for ms in 1..=4000u64 {
                let t = ms as f64 * 1e-3;
                if ms.is_multiple_of(every_ms) {
                    seq += 1;
                    d.on_target(t, ME, seq, t - 0.001, &wave(t));
                }
                let now = d.tick(t).to_vec();
                for (a, b) in now.iter().zip(&last) {
                    assert!((a - b).abs() <= 5.0 * 1e-3 + 1e-12, "{every_ms} ms at {t}");
                }
                last = now;
                match d.state() {
                    LinkState::Resuming => {
                        resumed_at.get_or_insert(t);
                    }
                    LinkState::Engaged => {
                        engaged_at.get_or_insert(t);
                    }
                    _ => {}
                }
            }
            let (resumed, engaged) = (resumed_at.unwrap(), engaged_at.unwrap());
            // The gap at the start: under 1.9 rad (the first joint from −1
            // to at most 0.9), closed at 1 rad/s.
            assert!(
                engaged - resumed <= 1.9 + 0.1,
                "{every_ms} ms: {resumed} to {engaged}"
            );
            assert_eq!(d.state(), LinkState::Engaged, "{every_ms} ms");
            assert_eq!(d.stats().timeouts, 0);
        }
    }

    /// A sender that counts from 1 again under the same id (a publisher
    /// that keeps its id across a restart): while the link is live, lower
    /// numbers are out of order; after a silence of `timeout` they are a
    /// new run, and the hand re-engages.
    #[test]
    fn a_restarted_operator_is_taken_back() {
        let mut d = Deadman::new(config(), &[0.0, 0.5], 0.0).unwrap();
        let (t, seq) = run(&mut d, (0.0, 0), 1.0, &[0.3, 0.7], |_| true);
        assert_eq!(d.state(), LinkState::Engaged);
        assert_eq!(d.on_target(t, ME, 1, t, &[0.3, 0.7]), Verdict::OutOfOrder);
        // Killed: silent for 0.3 s, the hand goes safe.
        let (t, _) = run(&mut d, (t, seq), 0.3, &[0.3, 0.7], |_| false);
        assert_ne!(d.state(), LinkState::Engaged);
        // Started again: taken from its first target on.
        let t = t + 0.001;
        let first = d.on_target(t, ME, 1, t - 0.0005, &[0.3, 0.7]);
        assert_eq!(first, Verdict::Accepted);
        run(&mut d, (t, 1), 1.0, &[0.3, 0.7], |_| true);
        assert_eq!(d.state(), LinkState::Engaged);
        assert_eq!(d.stats().out_of_order, 1);
    }

    /// A delay that jumps by 50 ms is caught: those targets are stale and
    /// the hand holds. Back to the usual delay, it re-engages.
    #[test]
    fn a_jump_in_the_delay_is_stale() {
        let mut d = Deadman::new(config(), &[0.0, 0.5], 0.0).unwrap();
        let (mut seq, mut t) = (0, 0.0);
        // `ms` targets a millisecond apart, each `delay` on the way.
        let mut send = |d: &mut Deadman, ms: u64, delay: f64| {
            let mut verdicts = Vec::new();
            for _ in 0..ms {
                seq += 1;
                t = seq as f64 * 0.001;
                verdicts.push(d.on_target(t, ME, seq, t - delay + 5.0, &[0.3, 0.7]));
                d.tick(t);
            }
            verdicts
        };
        send(&mut d, 2000, 0.001);
        assert_eq!(d.state(), LinkState::Engaged);
        let late = send(&mut d, 500, 0.051);
        assert!(late.iter().all(|v| *v == Verdict::Stale), "{late:?}");
        assert_eq!(d.state(), LinkState::Ramping);
        send(&mut d, 1500, 0.001);
        assert_eq!(d.state(), LinkState::Engaged);
        assert_eq!(d.stats().stale, 500);
    }

    #[test]
    fn old_repeated_late_and_bad_targets_are_dropped() {
        let mut d = Deadman::new(config(), &[0.0, 0.5], 0.0).unwrap();
        // The sender's clock is 100 s ahead: only the differences count.
        assert_eq!(
            d.on_target(1.0, ME, 5, 101.0, &[0.1, 0.6]),
            Verdict::Accepted
        );
        assert_eq!(
            d.on_target(1.001, ME, 5, 101.001, &[0.1, 0.6]),
            Verdict::OutOfOrder
        );
        assert_eq!(
            d.on_target(1.002, ME, 4, 101.002, &[0.1, 0.6]),
            Verdict::OutOfOrder
        );
        assert_eq!(d.on_target(1.1, ME, 6, 101.05, &[0.1, 0.6]), Verdict::Stale);
        assert_eq!(
            d.on_target(1.1, ME, 7, 101.1, &[f64::NAN, 0.6]),
            Verdict::Malformed
        );
        assert_eq!(d.on_target(1.1, ME, 8, 101.1, &[0.1]), Verdict::Malformed);
        assert_eq!(
            d.on_target(1.1, ME, 9, 101.1, &[0.2, 0.6]),
            Verdict::Accepted
        );
        // A second operator is refused while the first talks, taken once
        // it has been silent for the timeout, its numbers its own.
        assert_eq!(
            d.on_target(1.12, OTHER, 1, 5.0, &[0.3, 0.6]),
            Verdict::OtherSender
        );
        assert_eq!(
            d.on_target(1.2, OTHER, 1, 5.0, &[0.3, 0.6]),
            Verdict::Accepted
        );
        assert_eq!(
            d.on_target(1.201, ME, 10, 101.2, &[0.3, 0.6]),
            Verdict::OtherSender
        );
        let s = d.stats();
        assert_eq!(
            (s.accepted, s.out_of_order, s.stale, s.malformed),
            (3, 2, 1, 2)
        );
        assert_eq!(s.other_sender, 2);
    }

    #[test]
    fn bad_settings_are_refused() {
        let bad = [
            DeadmanConfig {
                timeout: 0.0,
                ..config()
            },
            DeadmanConfig {
                safe_pose: vec![0.0, 2.0],
                ..config()
            },
            DeadmanConfig {
                safe_pose: vec![0.0],
                ..config()
            },
            DeadmanConfig {
                ramp_rate: f64::NAN,
                ..config()
            },
            DeadmanConfig {
                limits: vec![],
                safe_pose: vec![],
                ..config()
            },
        ];
        for c in bad {
            assert!(
                Deadman::new(c.clone(), &vec![0.0; c.limits.len()], 0.0).is_err(),
                "{c:?}"
            );
        }
        assert!(Deadman::new(config(), &[0.0], 0.0).is_err());
        assert!(Deadman::new(config(), &[0.0, 0.5], f64::NAN).is_err());
        // A non-finite start falls back to the safe pose, one past the
        // limits is clamped.
        let d = Deadman::new(config(), &[f64::NAN, 9.0], 0.0).unwrap();
        assert_eq!(d.command(), &[0.0, 1.5]);
    }

    #[derive(Debug, Clone)]
    enum Event {
        Target {
            dt: f64,
            seq: u64,
            lag: f64,
            p: [f64; 2],
        },
        Tick {
            dt: f64,
        },
    }

    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            -3.0..3.0f64,
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(1e308),
            Just(-1e308),
        ]
    }

    fn event() -> impl Strategy<Value = Event> {
        prop_oneof![
            (
                prop_oneof![0.0..0.01f64, Just(-1.0), Just(f64::NAN)],
                0u64..50,
                0.0..0.05f64,
                [value(), value()]
            )
                .prop_map(|(dt, seq, lag, p)| Event::Target { dt, seq, lag, p }),
            prop_oneof![
                0.0..0.2f64,
                Just(-0.5),
                Just(f64::NAN),
                Just(f64::INFINITY),
                Just(1e308)
            ]
            .prop_map(|dt| Event::Tick { dt }),
        ]
    }

    proptest! {
        #[test]
        fn the_command_stays_in_its_limits_and_moves_by_the_rate(
            events in proptest::collection::vec(event(), 0..300),
        ) {
            let c = config();
            let mut d = Deadman::new(c.clone(), &[0.0, 0.5], 0.0).unwrap();
            let mut t = 0.0f64;
            let mut last = d.command().to_vec();
            let mut last_t = 0.0f64;
            for e in events {
                match e {
                    Event::Target { dt, seq, lag, p } => {
                        let at = t + dt;
                        d.on_target(at, if seq % 7 == 0 { OTHER } else { ME }, seq, at - lag, &p);
                    }
                    Event::Tick { dt } => {
                        let next = t + dt;
                        let cmd = d.tick(next).to_vec();
                        if next.is_finite() && next > last_t {
                            for (k, (&v, limits)) in cmd.iter().zip(&c.limits).enumerate() {
                                let (lo, hi) = span(limits);
                                prop_assert!(v.is_finite() && (lo..=hi).contains(&v));
                                let moved = (v - last[k]).abs();
                                prop_assert!(moved <= c.track_rate * (next - last_t) + 1e-9);
                            }
                            last_t = next;
                        } else {
                            prop_assert_eq!(&cmd, &last);
                        }
                        last = cmd;
                        if next.is_finite() {
                            t = t.max(next);
                        }
                    }
                }
            }
        }
    }
}
