//! Two Zenoh sessions on 127.0.0.1 (multicast off): the operator's targets
//! reach the robot's deadman, and when the operator goes the hand holds
//! and ramps to its safe pose. Bounded: every wait has a deadline.

#![cfg(feature = "zenoh")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/robot.rs"]
mod robot;

use phalanx_teleop::link::{LinkConfig, TargetPublisher, TargetSubscriber, open};
use phalanx_teleop::{Deadman, DeadmanConfig, LinkState};
use robot::{in_rad, telesar_robot, telesar_robot_with_secret};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

#[test]
fn targets_flow_and_the_hand_goes_safe_when_the_operator_leaves() {
    let port = phalanx_testkit::free_port();
    let robot_config = LinkConfig::listening_on("127.0.0.1", port);
    let operator_config = LinkConfig::connecting_to("127.0.0.1", port);
    let robot_session = open(&robot_config).unwrap();
    let (_robot, mut targets) = TargetSubscriber::targets(&robot_session, &robot_config).unwrap();
    let operator_session = open(&operator_config).unwrap();
    let mut operator = TargetPublisher::new(
        &operator_session,
        &operator_config,
        vec!["a".into(), "b".into()],
    )
    .unwrap();

    let limits = vec![(-1.0, 1.0), (0.0, 1.5)];
    let config = DeadmanConfig {
        hold: 0.1,
        resume_after: 5,
        ..phalanx_teleop::presets::telesar::deadman_config(vec![0.0, 0.5], in_rad(&limits))
    };
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let mut deadman = Deadman::new(config, &[0.0, 0.5], clock()).unwrap();
    let target = [0.8, 1.2];
    let check = |d: &Deadman| {
        for (v, (lo, hi)) in d.command().iter().zip(&limits) {
            assert!(v.is_finite() && lo <= v && v <= hi, "{v}");
        }
    };

    // Targets at about 1 kHz for up to 4 s: connected, re-engaged (five
    // good targets, then 0.8 rad at 1 rad/s) and following.
    let deadline = clock() + 4.0;
    while clock() < deadline
        && !(deadman.state() == LinkState::Engaged && deadman.command() == target)
    {
        operator.send(&target, wall_ns()).unwrap();
        while let Some(t) = targets.try_next(100) {
            let sent = t.attachment.source_time_ns as f64 * 1e-9;
            let now = clock();
            // The sender's wall clock against our monotonic one: only the
            // differences matter to the deadman.
            deadman.on_target(
                now,
                t.sender,
                t.attachment.sequence as u64,
                sent,
                &t.message.position,
            );
        }
        deadman.tick(clock());
        check(&deadman);
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(deadman.state(), LinkState::Engaged, "{:?}", deadman.stats());
    assert_eq!(deadman.command(), target);
    assert!(deadman.stats().accepted > 100, "{:?}", deadman.stats());
    assert_eq!(targets.malformed, 0);

    // The operator goes: held, then ramped to the safe pose at 1 rad/s.
    let operator_sent = operator.sent();
    drop(operator);
    operator_session.close().wait().unwrap();
    let gone = clock();
    let deadline = gone + 3.0;
    let (mut held, mut last_received) = (false, gone);
    while clock() < deadline && deadman.command() != [0.0, 0.5] {
        // Targets sent before the close may still be on their way.
        while let Some(t) = targets.try_next(100) {
            let sent = t.attachment.source_time_ns as f64 * 1e-9;
            last_received = clock();
            deadman.on_target(
                last_received,
                t.sender,
                t.attachment.sequence as u64,
                sent,
                &t.message.position,
            );
            assert!(t.attachment.sequence <= operator_sent);
        }
        deadman.tick(clock());
        check(&deadman);
        held |= deadman.state() == LinkState::Holding;
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(held);
    assert_eq!(deadman.state(), LinkState::Ramping);
    assert_eq!(deadman.command(), [0.0, 0.5]);
    // 0.05 s timeout, 0.1 s hold, 0.8 rad at 1 rad/s: about 0.95 s.
    let took = clock() - last_received.max(gone);
    assert!((0.9..2.0).contains(&took), "{took}");
    assert_eq!(deadman.stats().timeouts, 1);
    // Nothing more comes: a bounded wait ends empty.
    let waited = Instant::now();
    assert!(
        targets
            .next_timeout(Duration::from_millis(30), 10)
            .is_none()
    );
    assert!(waited.elapsed() >= Duration::from_millis(30));
}

use zenoh::Wait;

#[test]
fn the_operator_sees_the_hand_and_the_link_go_safe_when_targets_stop() {
    use phalanx_teleop::link::{OperatorLink, RobotLink};
    use phalanx_teleop::msg::Level;
    let port = phalanx_testkit::free_port();
    let robot_config = LinkConfig::listening_on("127.0.0.1", port);
    let operator_config = LinkConfig::connecting_to("127.0.0.1", port);
    let names: Vec<String> = vec!["a".into(), "b".into()];
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let config = DeadmanConfig {
        hold: 0.1,
        resume_after: 5,
        ramp_rate: 2.0,
        ..phalanx_teleop::presets::telesar::deadman_config(
            vec![0.0, 0.5],
            in_rad(&[(-1.0, 1.0), (0.0, 1.5)]),
        )
    };
    let deadman = Deadman::new(config, &[0.0, 0.5], clock()).unwrap();
    let robot_session = open(&robot_config).unwrap();
    let mut robot = RobotLink::new(&robot_session, &robot_config, names.clone(), deadman).unwrap();
    let operator_session = open(&operator_config).unwrap();
    let mut operator = OperatorLink::new(&operator_session, &operator_config, names).unwrap();
    let target = [0.8, 1.2];

    // Targets flow (the glove streams); every 10 ms the robot reports.
    let run = |robot: &mut RobotLink,
               operator: &mut OperatorLink,
               send: bool,
               done: &dyn Fn(&OperatorLink) -> bool| {
        let deadline = clock() + 5.0;
        let mut tick = 0u64;
        while clock() < deadline && !done(operator) {
            if send {
                operator.send(&target, wall_ns()).unwrap();
            }
            robot.step(clock());
            tick += 1;
            if tick.is_multiple_of(10) {
                robot.report(wall_ns()).unwrap();
            }
            operator.poll(100);
            std::thread::sleep(Duration::from_millis(1));
        }
        done(operator)
    };
    let engaged = |o: &OperatorLink| {
        o.hand.as_ref().is_some_and(|h| h.position == target)
            && o.link.as_ref().is_some_and(|l| l.level == Level::Ok)
    };
    assert!(
        run(&mut robot, &mut operator, true, &engaged),
        "{:?}",
        robot.deadman().stats()
    );
    let link = operator.link.clone().unwrap();
    assert_eq!(link.message, "Engaged");
    assert!(
        link.values
            .iter()
            .any(|(k, v)| k == "accepted" && v.parse::<u64>().unwrap() > 5)
    );
    // Who holds the hand: the operator's id, 16 bytes in hex.
    let holder = link.values.iter().find(|(k, _)| k == "sender").unwrap();
    assert!(
        holder.1.len() == 32 && holder.1.chars().all(|c| c.is_ascii_hexdigit()),
        "{holder:?}"
    );

    // The glove goes quiet: the operator sees the link fail and the hand
    // reach its safe pose.
    let safe = |o: &OperatorLink| {
        o.hand.as_ref().is_some_and(|h| h.position == [0.0, 0.5])
            && o.link
                .as_ref()
                .is_some_and(|l| l.level == Level::Error && l.message == "Ramping")
    };
    assert!(
        run(&mut robot, &mut operator, false, &safe),
        "{:?}",
        robot.deadman().stats()
    );
    assert_eq!(robot.malformed(), 0);
    assert!(operator.hardware.is_empty());

    // A servo board's status rides along after the link's.
    let board = phalanx_teleop::msg::DiagnosticStatus {
        level: Level::Error,
        name: "phalanx/servo_board".into(),
        message: "not answering".into(),
        hardware_id: String::new(),
        values: vec![("unanswered".into(), "50".into())],
    };
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline && operator.hardware.is_empty() {
        robot.report_with(wall_ns(), vec![board.clone()]).unwrap();
        operator.poll(100);
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(operator.hardware, [board]);
    assert_eq!(operator.link.as_ref().unwrap().name, "phalanx/link");
}

#[cfg(unix)]
/// A secret file of the test's own, readable by its owner only.
fn secret_file(name: &str, text: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("phalanx-{}-{name}", std::process::id()));
    phalanx_testkit::private_file(&path, text);
    path
}

#[cfg(unix)]
/// Whether a target from `operator_config` reaches a robot listening with
/// `robot_config` within `wait`.
fn delivered(robot_config: &LinkConfig, operator_config: &LinkConfig, wait: Duration) -> bool {
    let robot_session = open(robot_config).unwrap();
    let (_robot, mut targets) = TargetSubscriber::targets(&robot_session, robot_config).unwrap();
    let operator_session = open(operator_config).unwrap();
    let mut operator =
        TargetPublisher::new(&operator_session, operator_config, vec!["a".into()]).unwrap();
    let deadline = Instant::now() + wait;
    let mut got = false;
    while Instant::now() < deadline && !got {
        operator.send(&[0.1], wall_ns()).unwrap();
        got = targets
            .next_timeout(Duration::from_millis(20), 10)
            .is_some();
    }
    drop(operator);
    operator_session.close().wait().unwrap();
    robot_session.close().wait().unwrap();
    got
}

#[cfg(unix)]
#[test]
fn only_an_operator_with_the_shared_secret_reaches_the_robot() {
    let right = secret_file("right", "operator:correct horse battery\n");
    let wrong = secret_file("wrong", "operator:incorrect horse\n");
    let link = |secret: Option<&std::path::PathBuf>| {
        let port = phalanx_testkit::free_port();
        let robot = LinkConfig {
            secret_file: Some(right.clone()),
            ..LinkConfig::listening_on("127.0.0.1", port)
        };
        let operator = LinkConfig {
            secret_file: secret.cloned(),
            ..LinkConfig::connecting_to("127.0.0.1", port)
        };
        (robot, operator)
    };
    let (robot, operator) = link(Some(&right));
    assert!(delivered(&robot, &operator, Duration::from_secs(5)));
    for secret in [Some(&wrong), None] {
        let (robot, operator) = link(secret);
        assert!(
            !delivered(&robot, &operator, Duration::from_millis(1500)),
            "{secret:?}"
        );
    }

    // Files that cannot be a secret are refused by name, never quoted.
    let open_to_all = secret_file("open", "operator:correct horse battery\n");
    std::fs::set_permissions(
        &open_to_all,
        std::os::unix::fs::PermissionsExt::from_mode(0o644),
    )
    .unwrap();
    let no_colon = secret_file("nocolon", "just-a-password\n");
    let empty_password = secret_file("nopassword", "operator:  \n");
    for (path, why) in [
        (&open_to_all, "chmod 600"),
        (&no_colon, "user:password"),
        (&empty_password, "user:password"),
    ] {
        let config = LinkConfig {
            secret_file: Some(path.clone()),
            ..LinkConfig::default()
        };
        let message = open(&config).err().unwrap().to_string();
        assert!(message.contains(why), "{message}");
        assert!(!message.contains("horse"), "{message}");
    }
    for path in [right, wrong, open_to_all, no_colon, empty_password] {
        std::fs::remove_file(path).unwrap();
    }
}

/// Targets go to joints by name: an operator naming two of the hand's
/// three joints in another order moves those two and holds the third; one
/// naming joints the hand lacks moves nothing and is counted.
#[test]
fn targets_are_matched_to_the_hands_joints_by_name() {
    use phalanx_teleop::link::{OperatorLink, RobotLink};
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let hand = [
        ("a", 0.0, (-1.0, 1.0)),
        ("b", 0.5, (0.0, 1.5)),
        ("c", 0.0, (-1.0, 1.0)),
    ];
    let (_robot_session, mut robot, operator_config) = telesar_robot(&hand, clock());
    let operator_session = open(&operator_config).unwrap();
    // Sends `positions` under `names` until `done` or 5 s.
    let send = |robot: &mut RobotLink,
                names: &[&str],
                positions: &[f64],
                done: &dyn Fn(&RobotLink) -> bool| {
        let names = names.iter().map(|n| n.to_string()).collect();
        let mut operator = OperatorLink::new(&operator_session, &operator_config, names).unwrap();
        let deadline = clock() + 5.0;
        while clock() < deadline && !done(robot) {
            operator.send(positions, wall_ns()).unwrap();
            robot.step(clock());
            std::thread::sleep(Duration::from_millis(1));
        }
        done(robot)
    };
    let strangers = send(&mut robot, &["x", "y"], &[0.9, 0.9], &|r| {
        r.misnamed() >= 20
    });
    assert!(strangers, "{}", robot.misnamed());
    assert_eq!(robot.deadman().target(), &[0.0, 0.5, 0.0]);
    assert_eq!(robot.deadman().stats().accepted, 0);
    let reordered = |r: &RobotLink| r.deadman().target() == [0.1, 0.5, 0.3];
    assert!(send(&mut robot, &["c", "a"], &[0.3, 0.1], &reordered));
    assert!(robot.deadman().stats().accepted > 0);
}

/// A flood on the targets' topic from a publisher of its own: 5 000
/// samples of junk and three of 200 kB (far more than a two-joint
/// JointState needs). The robot drains them at 64 kB a tick, drops
/// the large ones undecoded, and takes the operator's targets that follow
/// at once; 20 000 more junk samples while the operator drives cost it at
/// most one hold.
#[test]
fn a_flood_of_junk_is_drained_and_large_samples_are_never_decoded() {
    use phalanx_teleop::keys::{qualified, topic_key};
    use phalanx_teleop::link::{OperatorLink, TARGETS};
    use phalanx_teleop::msg::JointState;
    use phalanx_teleop::zenoh::Wait;
    use phalanx_teleop::zenoh::qos::CongestionControl;
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let hand = [("a", 0.0, (-1.0, 1.0)), ("b", 0.5, (0.0, 1.5))];
    let (_robot_session, mut robot, operator_config) = telesar_robot(&hand, clock());
    let names: Vec<String> = vec!["a".into(), "b".into()];
    let flooder = open(&operator_config).unwrap();
    let key = topic_key::<JointState>(0, &qualified("/phalanx", TARGETS).unwrap()).unwrap();
    let publisher = flooder
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .wait()
        .unwrap();
    // Let the two sessions find each other before the flood.
    std::thread::sleep(Duration::from_millis(500));
    let flood = std::thread::spawn(move || {
        for k in 0..5_003 {
            let payload = if k % 2_000 == 1_000 {
                vec![0u8; 200_000]
            } else {
                vec![7u8; 10]
            };
            publisher.put(payload).wait().unwrap();
        }
        publisher
    });
    // 1 kHz ticks until every sample has been looked at.
    let (mut ticks, deadline) = (0u32, clock() + 10.0);
    while clock() < deadline && robot.malformed() + robot.oversized() < 5_003 {
        robot.step(clock());
        ticks += 1;
        std::thread::sleep(Duration::from_millis(1));
    }
    let publisher = flood.join().unwrap();
    assert_eq!((robot.malformed(), robot.oversized()), (5_000, 3));
    // A tick takes 64 kB of samples, each charged its bytes and 256 more:
    // about 250 of these, so 20 ticks at least (38 here, as fast as the
    // flood came); a tick that stopped at the first bad sample would need
    // 5 003.
    assert!((20..2_500).contains(&ticks), "{ticks}");
    let operator_session = open(&operator_config).unwrap();
    let mut operator = OperatorLink::new(&operator_session, &operator_config, names).unwrap();
    let began = clock();
    while clock() < began + 5.0 && robot.deadman().state() != LinkState::Engaged {
        operator.send(&[0.3, 0.7], wall_ns()).unwrap();
        robot.step(clock());
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(robot.deadman().state(), LinkState::Engaged);
    // Twenty targets and the re-engage ramp (0.3 rad at 1 rad/s), with a
    // margin for the operator's discovery.
    assert!(clock() - began < 2.0, "{} s", clock() - began);

    // 20 000 junk samples while the operator drives: at most one hold,
    // and engaged again within 2 s of the flood's end.
    let timeouts = robot.deadman().stats().timeouts;
    let flood = std::thread::spawn(move || {
        for _ in 0..20_000 {
            publisher.put(vec![7u8; 10]).wait().unwrap();
        }
    });
    let drained = |r: &phalanx_teleop::link::RobotLink| r.malformed() >= 25_000;
    let deadline = clock() + 20.0;
    while clock() < deadline && !(flood.is_finished() && drained(&robot)) {
        operator.send(&[0.3, 0.7], wall_ns()).unwrap();
        robot.step(clock());
        std::thread::sleep(Duration::from_millis(1));
    }
    flood.join().unwrap();
    assert!(drained(&robot), "{}", robot.malformed());
    let ended = clock();
    while clock() < ended + 2.0 && robot.deadman().state() != LinkState::Engaged {
        operator.send(&[0.3, 0.7], wall_ns()).unwrap();
        robot.step(clock());
        std::thread::sleep(Duration::from_millis(1));
    }
    let s = robot.deadman().stats();
    assert_eq!(robot.deadman().state(), LinkState::Engaged, "{s:?}");
    eprintln!(
        "20 000 junk while driving: {} timeouts; {s:?}",
        s.timeouts - timeouts
    );
    assert!(s.timeouts - timeouts <= 1, "{s:?}");
}

/// With a secret, a publisher holding another line of it (a monitoring
/// laptop's), given one of the operator's samples as recorded on the
/// path, sends its own under the operator's publisher id: unsealed, replayed with other positions,
/// with the sequence raised to 2⁶³−1, sealed under another user's
/// password, and sealed under its own with a send time a minute ahead.
/// None moves or stops the hand: it stays engaged on the operator's
/// target. When the operator goes and the hand is safe, thirty recorded
/// samples of the operator played back are refused as replayed; the
/// monitor's own sealed targets take the hand over through the paced
/// re-engage, and the diagnostics name it.
#[cfg(unix)]
#[test]
fn forged_attachments_neither_move_nor_stop_the_hand() {
    use phalanx_teleop::keys::{Attachment, qualified, topic_key};
    use phalanx_teleop::link::{OperatorLink, TARGETS};
    use phalanx_teleop::msg::{JointState, RosMessage};
    use phalanx_teleop::seal::Seal;
    let robot_secret = secret_file("robot-2", "operator:pw-op\nmonitor:pw-mon\n");
    let operator_secret = secret_file("operator-2", "operator:pw-op\n");
    let monitor_secret = secret_file("monitor-2", "monitor:pw-mon\n");
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let hand = [("a", 0.0, (-1.0, 1.0)), ("b", 0.5, (0.0, 1.5))];
    let (robot_session, mut robot, reach) =
        telesar_robot_with_secret(&hand, clock(), Some(robot_secret.clone()));
    let names: Vec<String> = vec!["a".into(), "b".into()];
    let as_user = |secret: &std::path::PathBuf| LinkConfig {
        secret_file: Some(secret.clone()),
        ..reach.clone()
    };
    let operator_session = open(&as_user(&operator_secret)).unwrap();
    let mut operator =
        OperatorLink::new(&operator_session, &as_user(&operator_secret), names.clone()).unwrap();
    let target = [0.3, 0.7];
    let tick = |robot: &mut phalanx_teleop::link::RobotLink| {
        robot.step(clock());
        std::thread::sleep(Duration::from_millis(1));
    };
    let deadline = clock() + 5.0;
    while clock() < deadline && robot.deadman().command() != target {
        operator.send(&target, wall_ns()).unwrap();
        tick(&mut robot);
    }
    assert_eq!(robot.deadman().state(), LinkState::Engaged);
    assert_eq!(robot.holder().unwrap().1, Some("operator"));

    // What a recorder on the path has: 30 of the operator's samples as
    // they crossed (heard here by a second subscriber in the robot's
    // process).
    let key = topic_key::<JointState>(0, &qualified("/phalanx", TARGETS).unwrap()).unwrap();
    let recorder = robot_session
        .declare_subscriber(key.clone())
        .wait()
        .unwrap();
    let (mut recording, deadline) = (Vec::new(), clock() + 5.0);
    while clock() < deadline && recording.len() < 30 {
        operator.send(&target, wall_ns()).unwrap();
        tick(&mut robot);
        recording.extend(recorder.try_recv().ok().flatten());
    }
    assert_eq!(recording.len(), 30, "the recorder hears the operator");
    drop(recorder);
    let heard = &recording[0];
    // The monitor joins: it proves its own line of the robot's file.
    let monitor_session = open(&as_user(&monitor_secret)).unwrap();
    let publisher = monitor_session
        .declare_publisher(key.clone())
        .wait()
        .unwrap();
    let joined = clock() + 0.3;
    while clock() < joined {
        operator.send(&target, wall_ns()).unwrap();
        tick(&mut robot);
    }
    assert_eq!(robot.deadman().state(), LinkState::Engaged);
    let sealed = heard.attachment().unwrap().to_bytes().to_vec();
    let plain = Attachment::from_bytes(&sealed[..Attachment::LEN]).unwrap();
    let moved = JointState {
        name: names.clone(),
        position: vec![-0.9, 0.0],
        ..JointState::default()
    }
    .to_cdr()
    .unwrap();
    let ahead = Attachment {
        sequence: i64::MAX,
        source_time_ns: wall_ns() + 60_000_000_000,
        ..plain
    };
    let mut raised = sealed.clone();
    raised[..8].copy_from_slice(&i64::MAX.to_le_bytes());
    let as_operator_with_wrong_password = Seal::new("operator:pw-mon\n").unwrap();
    let monitor_seal = Seal::new("monitor:pw-mon\n").unwrap();
    let forgeries: [(&str, Vec<u8>); 5] = [
        ("unsealed", ahead.to_bytes().to_vec()),
        ("replayed with other positions", sealed.clone()),
        ("sequence raised", raised),
        (
            "another user's password",
            as_operator_with_wrong_password.seal(&key, &ahead, &moved),
        ),
        (
            "the monitor's own seal",
            monitor_seal.seal(&key, &ahead, &moved),
        ),
    ];
    // Opening the monitor's session paused the loop: counts from here.
    let before = robot.deadman().stats();
    for (what, attachment) in &forgeries {
        for _ in 0..50 {
            publisher
                .put(moved.clone())
                .attachment(attachment.clone())
                .wait()
                .unwrap();
            operator.send(&target, wall_ns()).unwrap();
            tick(&mut robot);
            assert_eq!(robot.deadman().state(), LinkState::Engaged, "{what}");
            assert_eq!(robot.deadman().command(), target, "{what}");
        }
    }
    for _ in 0..100 {
        operator.send(&target, wall_ns()).unwrap();
        tick(&mut robot);
    }
    let s = robot.deadman().stats();
    // Four kinds of forgery refused by their seal, the fifth (sealed, but
    // under the monitor's user) is another sender while the operator holds.
    assert_eq!(robot.forged(), 200, "{s:?}");
    assert_eq!(s.other_sender - before.other_sender, 50, "{s:?}");
    assert_eq!(
        (s.stale, s.out_of_order, s.timeouts),
        (before.stale, before.out_of_order, before.timeouts),
        "{s:?}"
    );
    assert!(s.accepted - before.accepted > 300, "{s:?}");
    assert_eq!(robot.holder().unwrap().1, Some("operator"));

    // The operator goes; once the hand is safe, the monitor takes over.
    drop(operator);
    operator_session.close().wait().unwrap();
    let deadline = clock() + 5.0;
    while clock() < deadline
        && !(robot.deadman().state() == LinkState::Ramping
            && robot.deadman().command() == [0.0, 0.5])
    {
        tick(&mut robot);
    }
    assert_eq!(robot.deadman().command(), [0.0, 0.5]);
    // The recording played back: each sample's seal checks, but none is
    // newer than the operator's last target taken.
    let accepted = robot.deadman().stats().accepted;
    for sample in &recording {
        publisher
            .put(sample.payload().clone())
            .attachment(sample.attachment().unwrap().clone())
            .wait()
            .unwrap();
        tick(&mut robot);
    }
    let deadline = clock() + 2.0;
    while clock() < deadline && robot.replayed() < 30 {
        tick(&mut robot);
    }
    assert_eq!(robot.replayed(), 30);
    assert_eq!(robot.deadman().stats().accepted, accepted);
    assert_eq!(robot.deadman().state(), LinkState::Ramping);
    let mut monitor =
        OperatorLink::new(&monitor_session, &as_user(&monitor_secret), names).unwrap();
    let (began, mut resumed) = (clock(), false);
    while clock() < began + 5.0 && robot.deadman().state() != LinkState::Engaged {
        monitor.send(&[-0.2, 0.4], wall_ns()).unwrap();
        tick(&mut robot);
        resumed |= robot.deadman().state() == LinkState::Resuming;
    }
    assert!(resumed, "paced re-engage");
    assert_eq!(robot.deadman().state(), LinkState::Engaged);
    assert_eq!(robot.holder().unwrap().1, Some("monitor"));
    // Twenty targets, then 0.2 rad at 1 rad/s.
    assert!(clock() - began < 2.0, "{} s", clock() - began);
    for path in [robot_secret, operator_secret, monitor_secret] {
        std::fs::remove_file(path).unwrap();
    }
}

/// The return path: the robot sends each finger's contact at 100 Hz, the
/// operator takes the latest and feeds the glove's force-feedback law.
/// The index finger pressed at its limit holds the glove's index finger;
/// a finger without a reading (NaN) stays free; when the robot's session
/// ends, the law frees every finger within 50 ms of the last contact.
#[test]
fn contact_comes_back_to_the_operator_and_a_lost_stream_frees_the_glove() {
    use phalanx_control::{Contact, presets::glove_feedback};
    use phalanx_math::{Hand, Order};
    use phalanx_teleop::link::OperatorLink;
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let hand = [("a", 0.0, (-1.0, 1.0))];
    let (robot_session, mut robot, operator_config) = telesar_robot(&hand, clock());
    let operator_session = open(&operator_config).unwrap();
    let mut operator =
        OperatorLink::new(&operator_session, &operator_config, vec!["a".into()]).unwrap();
    let mut law = glove_feedback::haptic_law(1000, clock()).unwrap();
    let shares = [0.0, 1.0, 0.3, f64::NAN, 7.0];
    let feel = |operator: &mut OperatorLink, law: &mut phalanx_control::HapticLaw| {
        operator.poll(10);
        let contact = operator
            .take_contact()
            .map(|s| Hand::from_order(Order::ThumbToLittle, s.map(Contact::Share)));
        let got = contact.is_some();
        (got, law.update(clock(), contact.as_ref()))
    };
    let (mut last_contact, mut received, deadline) = (clock(), 0, clock() + 5.0);
    let (mut forces, mut ticks) = (Hand::splat(0), 0u32);
    while clock() < deadline && forces.index < 1000 {
        // The robot's 100 Hz: every tenth 1 ms tick.
        if ticks.is_multiple_of(10) {
            robot.report_contact(&shares, wall_ns()).unwrap();
        }
        ticks += 1;
        let (got, out) = feel(&mut operator, &mut law);
        if got {
            (last_contact, received) = (clock(), received + 1);
        }
        forces = out;
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(received > 5, "{received}");
    // Index at its limit: fully held. Middle 0.3: 0.25 of the 0.95 above
    // the dead band. No reading: free. 7 was clamped to 1 by the robot.
    assert_eq!(forces.index, 1000);
    assert_eq!((forces.thumb, forces.ring, forces.little), (0, 0, 1000));
    assert_eq!(forces.middle, 263);
    assert_eq!(operator.bad_contacts, 0);
    // The robot goes: no more contact; every finger free within 50 ms.
    drop(robot);
    robot_session.close().wait().unwrap();
    let gone = clock();
    let mut freed = None;
    while clock() < gone + 1.0 && freed.is_none() {
        let (got, out) = feel(&mut operator, &mut law);
        if got {
            last_contact = clock();
        }
        if out == Hand::splat(0) {
            freed = Some(clock() - last_contact);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let freed = freed.expect("the glove was never freed");
    assert!(freed <= 0.05, "{freed} s after the last contact");
}
