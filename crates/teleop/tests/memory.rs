//! Hostile sizes on 127.0.0.1, in a process of its own so that its
//! memory is this test's alone: three rounds of twenty 24 MB samples (a
//! JointState of a million names) on the targets' key while the operator
//! drives the hand. Zenoh drops each before it is put together, the hand
//! stays with the operator, and the process's memory returns to its
//! level after each round.

#![cfg(all(feature = "zenoh", target_os = "linux"))]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/robot.rs"]
mod robot;

use phalanx_teleop::LinkState;
use phalanx_teleop::keys::{qualified, topic_key};
use phalanx_teleop::link::{OperatorLink, TARGETS, open};
use phalanx_teleop::msg::JointState;
use phalanx_teleop::zenoh::Wait;
use phalanx_teleop::zenoh::qos::CongestionControl;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

/// This process's resident memory, bytes (`VmRSS` of /proc/self/status).
fn resident() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    let kb: u64 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    kb * 1024
}

#[test]
fn twenty_huge_samples_cost_no_memory_and_never_take_the_hand() {
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let hand = [("a", 0.0, (-1.0, 1.0)), ("b", 0.5, (0.0, 1.5))];
    let (_robot_session, mut robot, reach) = robot::telesar_robot(&hand, clock());
    let operator_session = open(&reach).unwrap();
    let mut operator =
        OperatorLink::new(&operator_session, &reach, vec!["a".into(), "b".into()]).unwrap();
    let target = [0.3, 0.7];
    let mut tick = |robot: &mut phalanx_teleop::link::RobotLink| {
        operator.send(&target, wall_ns()).unwrap();
        robot.step(clock());
        std::thread::sleep(Duration::from_millis(1));
    };
    let deadline = clock() + 5.0;
    while clock() < deadline && robot.deadman().command() != target {
        tick(&mut robot);
    }
    assert_eq!(robot.deadman().state(), LinkState::Engaged);

    // Three rounds of twenty, each from a flooder session of its own.
    let key = topic_key::<JointState>(0, &qualified("/phalanx", TARGETS).unwrap()).unwrap();
    let before = resident();
    // Timeouts while a flood runs (opening a session pauses the loop).
    let mut timeouts = 0;
    let (mut peak, mut worst_state, mut levels, mut took) =
        (before, LinkState::Engaged, Vec::new(), 0f64);
    for _ in 0..3 {
        let flooder = open(&reach).unwrap();
        let publisher = flooder
            .declare_publisher(key.clone())
            .congestion_control(CongestionControl::Block)
            .wait()
            .unwrap();
        let settle = clock() + 0.5;
        while clock() < settle {
            tick(&mut robot);
        }
        let timeouts_before = robot.deadman().stats().timeouts;
        let flood = std::thread::spawn(move || {
            for _ in 0..20 {
                // A million names of 16 bytes and their lengths.
                publisher.put(vec![b'n'; 24_000_000]).wait().unwrap();
            }
            publisher
        });
        while !flood.is_finished() {
            tick(&mut robot);
            if robot.deadman().state() != LinkState::Engaged {
                worst_state = robot.deadman().state();
            }
            peak = peak.max(resident());
        }
        timeouts += robot.deadman().stats().timeouts - timeouts_before;
        drop(flood.join().unwrap());
        flooder.close().wait().unwrap();
        // The next good targets are taken at once.
        let accepted = robot.deadman().stats().accepted;
        let after_flood = clock();
        while clock() < after_flood + 1.0 && robot.deadman().stats().accepted == accepted {
            tick(&mut robot);
        }
        took = took.max(clock() - after_flood);
        let settle = clock() + 0.5;
        while clock() < settle {
            tick(&mut robot);
        }
        levels.push(resident() >> 20);
    }
    let s = robot.deadman().stats();
    eprintln!(
        "resident before {} MB, peak {} MB, after each round {levels:?} MB; next target \
         taken within {:.1} ms; {s:?}",
        before >> 20,
        peak >> 20,
        took * 1e3
    );
    // Not one of the twenty reached the robot's subscriber.
    assert_eq!((robot.oversized(), robot.malformed()), (0, 0));
    assert_eq!(worst_state, LinkState::Engaged, "{s:?}");
    assert_eq!(timeouts, 0, "{s:?}");
    assert!(took < 0.1, "{took} s");
    // The first round raises the allocator's level (the flooder's own
    // 24 MB buffers); the rounds after it add nothing: no sample stays.
    assert!(levels[2] <= levels[0] + 8, "{levels:?} MB");
    assert!(peak - before < 200 << 20, "peak {} MB", peak >> 20);
}
