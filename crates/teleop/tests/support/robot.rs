//! A robot of the tests' own on 127.0.0.1: TELESAR V's deadman on a few
//! joints behind a `RobotLink`. Shared by the loopback and memory tests.

#![allow(clippy::unwrap_used, dead_code)]

use phalanx_teleop::Deadman;
use phalanx_teleop::link::{LinkConfig, open};

/// A robot on a free port of 127.0.0.1 with TELESAR V's deadman on
/// `hand`'s joints (name, safe position, limits, rad), started at `now`:
/// its session (keep it open), its link, and an operator's config to
/// reach it.
pub(crate) fn telesar_robot(
    hand: &[(&str, f64, (f64, f64))],
    now: f64,
) -> (
    phalanx_teleop::zenoh::Session,
    phalanx_teleop::link::RobotLink,
    LinkConfig,
) {
    telesar_robot_with_secret(hand, now, None)
}

/// As [`telesar_robot`], the robot proving and checking `secret`.
pub(crate) fn telesar_robot_with_secret(
    hand: &[(&str, f64, (f64, f64))],
    now: f64,
    secret: Option<std::path::PathBuf>,
) -> (
    phalanx_teleop::zenoh::Session,
    phalanx_teleop::link::RobotLink,
    LinkConfig,
) {
    let port = phalanx_testkit::free_port();
    let robot_config = LinkConfig {
        secret_file: secret,
        ..LinkConfig::listening_on("127.0.0.1", port)
    };
    let names = hand.iter().map(|j| j.0.to_string()).collect();
    let safe: Vec<f64> = hand.iter().map(|j| j.1).collect();
    let limits: Vec<(f64, f64)> = hand.iter().map(|j| j.2).collect();
    let config = phalanx_teleop::presets::telesar::deadman_config(safe.clone(), in_rad(&limits));
    let deadman = Deadman::new(config, &safe, now).unwrap();
    let session = open(&robot_config).unwrap();
    let robot =
        phalanx_teleop::link::RobotLink::new(&session, &robot_config, names, deadman).unwrap();
    (session, robot, LinkConfig::connecting_to("127.0.0.1", port))
}

/// Joint limits, rad, as the deadman takes them.
pub(crate) fn in_rad(limits: &[(f64, f64)]) -> Vec<phalanx_math::Limits<phalanx_math::Rad>> {
    use phalanx_math::{Limits, Rad};
    limits
        .iter()
        .map(|&(lo, hi)| Limits::same(Rad(lo), Rad(hi)).unwrap())
        .collect()
}
