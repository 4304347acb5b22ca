//! A soak of the whole link, run on demand (ignored; an hour by default):
//!
//! ```text
//! PHALANX_SOAK_SECONDS=3600 cargo test --release -p phalanx-teleop --features zenoh \
//!     --test soak -- --ignored --nocapture
//! ```
//!
//! A robot with the shared secret behind the tests' TCP proxy, an
//! operator whose clock runs 500 ppm fast sending a moving target at
//! 1 kHz, and every minute the same round of faults: 5 ms of delay
//! (inside the 20 ms allowed), 100 ms of delay, a third of the batches
//! lost, pairs swapped, every batch lost, the link cut, and the operator
//! restarted (a new session). On every tick the command must be finite,
//! inside its limits and no faster than the rates allow; after each fault
//! the hand must be engaged again within 15 s (a lock-out otherwise).

#![cfg(all(feature = "zenoh", unix))]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/proxy.rs"]
mod proxy;
#[path = "support/robot.rs"]
mod robot;

use phalanx_teleop::LinkState;
use phalanx_teleop::link::{LinkConfig, OperatorLink, RobotLink, open};
use phalanx_teleop::zenoh::{Session, Wait};
use proxy::{Control, Fate, proxy};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The operator's clock: 500 ppm fast against the robot's.
const DRIFT_PPM: f64 = 500.0;

/// The longest a fault may keep the hand from its operator once it ends.
const LOCK_OUT: f64 = 15.0;

struct Soak {
    start: Instant,
    wall_at_start: i64,
    robot: RobotLink,
    operator: Option<(Session, OperatorLink)>,
    operator_config: LinkConfig,
    limits: Vec<(f64, f64)>,
    fastest: f64,
    last: Vec<f64>,
    last_t: f64,
    ticks: u64,
    /// When the next tick is due, s.
    next: f64,
    worst_return: f64,
    lock_outs: u32,
}

impl Soak {
    fn clock(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The operator's stamp: its wall clock, drifting.
    fn stamp(&self) -> i64 {
        let elapsed = self.start.elapsed().as_nanos() as f64 * (1.0 + DRIFT_PPM * 1e-6);
        self.wall_at_start + elapsed as i64
    }

    fn connect(&mut self) {
        let session = open(&self.operator_config).unwrap();
        let names = vec!["a".into(), "b".into()];
        let link = OperatorLink::new(&session, &self.operator_config, names).unwrap();
        self.operator = Some((session, link));
    }

    /// One 1 kHz tick: a target (a slow sine inside the limits), the
    /// robot's step, and the checks.
    fn tick(&mut self) {
        let t = self.clock();
        let target = [0.5 * (t * 1.3).sin(), 0.75 + 0.5 * (t * 0.9).cos()];
        let stamp = self.stamp();
        if let Some((_, op)) = &mut self.operator {
            // A cut link makes a send fail or vanish: either is fine.
            let _ = op.send(&target, stamp);
        }
        let now = self.clock();
        let command = self.robot.step(now).to_vec();
        for (k, (v, (lo, hi))) in command.iter().zip(&self.limits).enumerate() {
            assert!(
                v.is_finite() && lo <= v && v <= hi,
                "tick {}: {v}",
                self.ticks
            );
            let moved = (v - self.last[k]).abs();
            let allowed = self.fastest * (now - self.last_t) + 1e-9;
            assert!(
                moved <= allowed,
                "tick {}: moved {moved} > {allowed}",
                self.ticks
            );
        }
        self.last = command;
        self.last_t = now;
        self.ticks += 1;
        // Paced at 1 kHz: a late tick is not made up for.
        self.next = (self.next + 1e-3).max(self.clock());
        if let Ok(wait) = Duration::try_from_secs_f64(self.next - self.clock()) {
            std::thread::sleep(wait);
        }
    }

    fn run_for(&mut self, seconds: f64) {
        let until = self.clock() + seconds;
        while self.clock() < until {
            self.tick();
        }
    }

    /// Ticks until the hand is engaged again, counting a lock-out past
    /// [`LOCK_OUT`].
    fn back(&mut self, fault: &str) {
        let began = self.clock();
        while self.robot.deadman().state() != LinkState::Engaged {
            if self.clock() - began > LOCK_OUT {
                self.lock_outs += 1;
                eprintln!("lock-out after {fault} at {:.0} s", self.clock());
                return;
            }
            self.tick();
        }
        self.worst_return = self.worst_return.max(self.clock() - began);
    }
}

#[test]
#[ignore = "an hour; run on demand (see the file's doc)"]
fn an_hour_of_faults_never_breaks_a_limit_or_locks_the_operator_out() {
    let seconds: f64 = std::env::var("PHALANX_SOAK_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3600.0);
    let dir = std::env::temp_dir().join(format!("phalanx-soak-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let secret = dir.join("secret");
    phalanx_testkit::private_file(&secret, "operator:soak secret\n");
    let hand = [("a", 0.0, (-1.0, 1.0)), ("b", 0.5, (0.0, 1.5))];
    let start = Instant::now();
    let (_robot_session, robot, direct) =
        robot::telesar_robot_with_secret(&hand, 0.0, Some(secret.clone()));
    let robot_port: u16 = direct.connect[0]
        .rsplit(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let control = Control::default();
    let proxy_port = proxy(robot_port, control.clone());
    let config = robot.deadman().config().clone();
    let mut soak = Soak {
        start,
        wall_at_start: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap()
            .as_nanos() as i64,
        robot,
        operator: None,
        operator_config: LinkConfig {
            secret_file: Some(secret),
            ..LinkConfig::connecting_to("127.0.0.1", proxy_port)
        },
        limits: hand.iter().map(|j| j.2).collect(),
        fastest: config.track_rate.max(config.ramp_rate),
        last: vec![0.0, 0.5],
        last_t: 0.0,
        ticks: 0,
        next: 0.0,
        worst_return: 0.0,
        lock_outs: 0,
    };
    soak.connect();
    soak.back("start");
    let (mut rounds, mut restarts) = (0u32, 0u32);
    while soak.clock() < seconds {
        soak.run_for(20.0);
        control.delay(Duration::from_millis(5));
        soak.run_for(5.0);
        control.delay(Duration::ZERO);
        soak.back("5 ms of delay");
        control.delay(Duration::from_millis(100));
        soak.run_for(3.0);
        control.delay(Duration::ZERO);
        soak.back("100 ms of delay");
        for (fate, name) in [
            (Fate::DropEveryThird, "a third lost"),
            (Fate::SwapPairs, "pairs swapped"),
            (Fate::DropAll, "every batch lost"),
        ] {
            control.set_fate(fate);
            soak.run_for(3.0);
            control.set_fate(Fate::Pass);
            soak.back(name);
        }
        control.cut();
        soak.run_for(2.0);
        control.restore();
        soak.back("the link cut");
        // The operator restarted: its session closed, a new one opened.
        if let Some((session, link)) = soak.operator.take() {
            drop(link);
            session.close().wait().unwrap();
        }
        soak.run_for(0.5);
        soak.connect();
        restarts += 1;
        soak.back("a restart");
        rounds += 1;
    }
    let s = soak.robot.deadman().stats();
    eprintln!(
        "soak: {:.0} s, {rounds} rounds, {restarts} restarts, {} ticks; longest return to \
         Engaged {:.2} s; lock-outs {}; {s:?}; forged {}, replayed {}, malformed {}",
        soak.clock(),
        soak.ticks,
        soak.worst_return,
        soak.lock_outs,
        soak.robot.forged(),
        soak.robot.replayed(),
        soak.robot.malformed()
    );
    std::fs::remove_dir_all(dir).unwrap();
    assert_eq!(soak.lock_outs, 0);
    assert!(rounds >= 1);
}
