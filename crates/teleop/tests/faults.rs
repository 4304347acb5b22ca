//! The link through a TCP proxy of this test's own on 127.0.0.1 that
//! passes, delays, drops, reorders or cuts the operator's batches: the
//! deadman drops late targets and holds, rides through lost and reordered
//! ones, ramps to the safe pose when none arrive or the link is cut, and
//! re-engages without a jump when they come back. Every phase has a
//! deadline; the commands stay inside the limits throughout.

#![cfg(feature = "zenoh")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/proxy.rs"]
mod proxy;

use phalanx_teleop::link::{LinkConfig, TargetPublisher, TargetSubscriber, open};
use phalanx_teleop::{Deadman, DeadmanConfig, LinkState};
use proxy::{Control, Fate, proxy};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

struct Rig {
    start: Instant,
    operator: TargetPublisher,
    targets: TargetSubscriber,
    deadman: Deadman,
    last: Vec<f64>,
    last_t: f64,
    limits: Vec<(f64, f64)>,
    fastest: f64,
}

impl Rig {
    fn clock(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Runs the 1 kHz loop until `done` holds or `seconds` pass; checks
    /// limits and rate on every tick. Returns whether `done` held.
    fn run(&mut self, seconds: f64, target: &[f64], done: impl Fn(&Deadman) -> bool) -> bool {
        let deadline = self.clock() + seconds;
        while self.clock() < deadline {
            if done(&self.deadman) {
                return true;
            }
            // A cut link makes the send fail or vanish: either is fine.
            let _ = self.operator.send(target, wall_ns());
            while let Some(t) = self.targets.try_next(100) {
                let sent = t.attachment.source_time_ns as f64 * 1e-9;
                let now = self.clock();
                self.deadman.on_target(
                    now,
                    t.sender,
                    t.attachment.sequence as u64,
                    sent,
                    &t.message.position,
                );
            }
            let now = self.clock();
            let cmd = self.deadman.tick(now).to_vec();
            for (k, (v, (lo, hi))) in cmd.iter().zip(&self.limits).enumerate() {
                assert!(v.is_finite() && lo <= v && v <= hi, "{v}");
                let moved = (v - self.last[k]).abs();
                assert!(
                    moved <= self.fastest * (now - self.last_t) + 1e-9,
                    "jumped {moved}"
                );
            }
            self.last = cmd;
            self.last_t = now;
            std::thread::sleep(Duration::from_millis(1));
        }
        done(&self.deadman)
    }
}

#[test]
fn late_cut_and_restored_links_leave_the_hand_safe() {
    let robot_port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let control = Control::default();
    let proxy_port = proxy(robot_port, control.clone());
    let robot_config = LinkConfig::listening_on("127.0.0.1", robot_port);
    let operator_config = LinkConfig::connecting_to("127.0.0.1", proxy_port);
    let robot_session = open(&robot_config).unwrap();
    let (_robot, targets) = TargetSubscriber::targets(&robot_session, &robot_config).unwrap();
    let operator_session = open(&operator_config).unwrap();
    let operator = TargetPublisher::new(
        &operator_session,
        &operator_config,
        vec!["a".into(), "b".into()],
    )
    .unwrap();
    let limits = vec![(-1.0, 1.0), (0.0, 1.5)];
    let config = DeadmanConfig {
        hold: 0.1,
        resume_after: 5,
        ramp_rate: 2.0,
        ..phalanx_teleop::presets::telesar::deadman_config(vec![0.0, 0.5], in_rad(&limits))
    };
    let start = Instant::now();
    let deadman = Deadman::new(config.clone(), &[0.0, 0.5], 0.0).unwrap();
    let mut rig = Rig {
        start,
        operator,
        targets,
        deadman,
        last: vec![0.0, 0.5],
        last_t: 0.0,
        limits,
        fastest: config.track_rate.max(config.ramp_rate),
    };
    let target = [0.8, 1.2];
    let engaged = |d: &Deadman| d.state() == LinkState::Engaged && d.command() == target;
    let safe = |d: &Deadman| d.state() == LinkState::Ramping && d.command() == [0.0, 0.5];

    // 1. Through the proxy: engaged.
    assert!(rig.run(5.0, &target, engaged), "{:?}", rig.deadman.stats());

    // 2. 100 ms of extra delay, five times the 20 ms allowed: the late
    // targets are dropped, the hand holds and goes safe.
    control.delay(Duration::from_millis(100));
    assert!(rig.run(5.0, &target, safe), "{:?}", rig.deadman.stats());
    assert!(rig.deadman.stats().stale > 0);

    // 3. On time again: re-engaged, at the ramp rate (checked each tick).
    control.delay(Duration::ZERO);
    assert!(rig.run(5.0, &target, engaged), "{:?}", rig.deadman.stats());

    // 4. Lost and reordered batches: a third lost, or pairs swapped (Zenoh
    // drops a frame that comes after a later one, so the deadman sees the
    // survivors in order). Targets still come every few ms: engaged
    // throughout, with two in three or one in two accepted (as measured).
    let left_engaged = |d: &Deadman| d.state() != LinkState::Engaged;
    for (fate, fewest, most) in [
        (Fate::DropEveryThird, 0.6, 0.75),
        (Fate::SwapPairs, 0.4, 0.6),
    ] {
        let (sent, accepted) = (rig.operator.sent(), rig.deadman.stats().accepted);
        control.set_fate(fate);
        assert!(!rig.run(1.0, &target, left_engaged), "{fate:?}");
        let share =
            (rig.deadman.stats().accepted - accepted) as f64 / (rig.operator.sent() - sent) as f64;
        assert!((fewest..most).contains(&share), "{fate:?}: {share}");
    }

    // 5. Every batch lost, the connection open: hold, safe pose; then they
    // pass again and the hand re-engages on the same connection.
    control.set_fate(Fate::DropAll);
    assert!(rig.run(5.0, &target, safe), "{:?}", rig.deadman.stats());
    control.set_fate(Fate::Pass);
    assert!(rig.run(5.0, &target, engaged), "{:?}", rig.deadman.stats());

    // 6. The link cut: no targets, hold, safe pose.
    let timeouts = rig.deadman.stats().timeouts;
    control.cut();
    assert!(rig.run(5.0, &target, safe), "{:?}", rig.deadman.stats());
    assert!(rig.deadman.stats().timeouts > timeouts);

    // 7. The proxy takes connections again: Zenoh reconnects and the
    // hand re-engages without a jump.
    control.restore();
    assert!(rig.run(15.0, &target, engaged), "{:?}", rig.deadman.stats());
}

/// Joint limits, rad, as the deadman takes them.
fn in_rad(limits: &[(f64, f64)]) -> Vec<phalanx_math::Limits<phalanx_math::Rad>> {
    use phalanx_math::{Limits, Rad};
    limits
        .iter()
        .map(|&(lo, hi)| Limits::same(Rad(lo), Rad(hi)).unwrap())
        .collect()
}
