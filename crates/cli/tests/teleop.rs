//! `phalanx teleop` as two processes over 127.0.0.1: a robot printing its
//! commands, or driving a servo board played on a pseudo-terminal, and an
//! operator replaying an InMoov session. The operator is killed mid-run;
//! the robot's printed commands and the frames the board receives show it
//! following the glove, then holding and ramping to the safe pose, always
//! inside the servo limits. Bounded: both processes have deadlines.

#![cfg(all(unix, feature = "teleop"))]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/board.rs"]
mod board;
#[path = "support/hands.rs"]
mod hands;

use phalanx::io::Recorder;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A directory of the test's own, with ten seconds of a half-bent hand
/// (every channel at mid range) recorded as a session, and a shared
/// secret; returns the directory, the session and the secret.
fn setup(name: &str) -> (PathBuf, PathBuf, String) {
    let d = std::env::temp_dir().join(format!("phalanx-teleop-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let s = d.join("s.csv");
    let names: Vec<String> = ["thumb", "index", "middle", "ring", "little"]
        .iter()
        .map(|c| c.to_string())
        .collect();
    let mut r = Recorder::create(&s, &names, &[], &[]).unwrap();
    for k in 0..500 {
        r.record(
            Duration::from_millis(20 * k),
            &[0.48, 0.5, 0.47, 0.48, 0.4],
            &[],
            &[],
        )
        .unwrap();
    }
    drop(r);
    // Both sides prove the same shared secret (the CLI's --secret-file).
    let secret = d.join("secret");
    phalanx_testkit::private_file(&secret, "hand:a shared secret\n");
    let secret = secret.to_str().unwrap().to_string();
    (d, s, secret)
}

/// The operator replaying `session` to `port` for up to 20 s.
fn operator(session: &Path, port: u16, secret: &str) -> Child {
    operator_with(session, port, secret, &[])
}

/// [`operator`] with more arguments.
fn operator_with(session: &Path, port: u16, secret: &str, more: &[&str]) -> Child {
    Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args([
            "teleop",
            "operator",
            "--profile",
            "inmoov",
            "--seconds",
            "20",
        ])
        .args(["--replay", session.to_str().unwrap()])
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .args(["--secret-file", secret])
        .args(more)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// The robot of the InMoov profile printing its commands on stdout
/// (piped) for `seconds`, listening on `port` with `secret`.
fn dry_robot(port: u16, secret: &str, seconds: u32) -> Command {
    let mut robot = Command::new(assert_cmd::cargo::cargo_bin("phalanx"));
    robot
        .args(["teleop", "robot", "--profile", "inmoov", "--dry-run"])
        .args(["--seconds", &seconds.to_string()])
        .args(["--listen", &format!("tcp/127.0.0.1:{port}")])
        .args(["--secret-file", secret])
        .stdout(Stdio::piped());
    robot
}

#[test]
fn the_robot_follows_the_operator_then_goes_safe_when_it_is_killed() {
    let (_d, s, secret) = setup("dry");
    let secret = secret.as_str();
    let port = phalanx_testkit::free_port();
    let robot = dry_robot(port, secret, 7)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut operator = operator(&s, port, secret);
    std::thread::sleep(Duration::from_secs(3));
    operator.kill().unwrap();
    let _ = operator.wait();
    let out = robot.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(lines.len() > 100, "{err}");
    let states: Vec<&str> = lines.iter().map(|l| l["state"].as_str().unwrap()).collect();
    let engaged = states
        .iter()
        .position(|s| *s == "Engaged")
        .expect("never engaged");
    let ramping = states[engaged..]
        .iter()
        .position(|s| *s == "Ramping")
        .expect("never went safe after the kill");
    assert!(states[engaged..engaged + ramping].contains(&"Holding"));
    // Table 3.1 of the InMoov thesis: every servo between 0 and 130°; the safe pose 0°.
    for l in &lines {
        for v in l["rad"].as_array().unwrap() {
            let v = v.as_f64().unwrap();
            assert!((0.0..=130f64.to_radians() + 1e-9).contains(&v), "{l}");
        }
    }
    let last = lines.last().unwrap()["rad"].as_array().unwrap();
    assert!(last.iter().all(|v| v.as_f64().unwrap() == 0.0), "{last:?}");
}

#[test]
fn a_robot_open_beyond_loopback_needs_a_secret() {
    let out = Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args(["teleop", "robot", "--profile", "inmoov", "--dry-run"])
        .args(["--listen", "tcp/0.0.0.0:7447", "--seconds", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--secret-file"), "{err}");
}

#[test]
fn the_servo_board_sees_only_pulses_inside_its_limits_and_ends_at_the_safe_pose() {
    let (d, s, secret) = setup("board");
    let link = d.join("board");
    let stop = Arc::new(AtomicBool::new(false));
    let b = board::board(
        board::plug(&link),
        board::inmoov_limits(),
        true,
        stop.clone(),
    );
    let port = phalanx_testkit::free_port();
    let robot = Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args(["teleop", "robot", "--profile", "inmoov", "--seconds", "7"])
        .args(["--listen", &format!("tcp/127.0.0.1:{port}")])
        .args([
            "--servo-port",
            link.to_str().unwrap(),
            "--reset-wait-ms",
            "0",
        ])
        .args(["--secret-file", &secret])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut operator = operator(&s, port, &secret);
    std::thread::sleep(Duration::from_secs(3));
    operator.kill().unwrap();
    let _ = operator.wait();
    let out = robot.wait_with_output().unwrap();
    stop.store(true, Ordering::SeqCst);
    let log = b.join().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    // 50 frames a second for 7 s, every one inside Table 3.1's limits.
    assert!(log.frames.len() > 200, "{} frames; {err}", log.frames.len());
    assert_eq!((log.outside, log.bad_lines), (0, 0));
    // The hand followed the glove (every servo off its 0° pulse), then
    // went to the safe pose: every servo at 0°, the 0.5 ms pulse.
    let safe: Vec<u16> = board::inmoov_limits().iter().map(|l| l.0).collect();
    let followed = log
        .frames
        .iter()
        .position(|f| f.pulses().iter().zip(&safe).all(|(p, s)| p > s))
        .expect("never followed the glove");
    assert!(log.frames[followed..].iter().any(|f| f.pulses() == safe));
    assert_eq!(log.frames.last().unwrap().pulses(), safe);
    // The board's serial timeouts run on their own thread: the deadman's
    // loop keeps near its 1 kHz (7 000 ticks in 7 s here; 3 029 when the
    // loop itself waited on the board's 2 ms read timeout).
    let summary: serde_json::Value = serde_json::from_str(err.lines().last().unwrap()).unwrap();
    let ticks = summary["summary"]["ticks"].as_u64().unwrap();
    assert!(ticks > 4_000, "{summary}");
    assert_eq!(
        summary["summary"]["board"]["sent"].as_u64(),
        Some(log.frames.len() as u64)
    );
    // The operator's targets were sealed under the secret's user, and the
    // robot names it as the last holder.
    assert_eq!(summary["summary"]["holder"]["user"], "hand", "{summary}");
    assert_eq!(summary["summary"]["forged"], 0, "{summary}");
}

/// The operator retargets the glove onto the Allegro hand and publishes
/// its 16 URDF joints as the JointState targets; a subscriber in this
/// test receives them, named as the URDF names them, inside its limits.
#[test]
fn a_retargeting_operator_publishes_the_urdf_hands_joints() {
    use phalanx::teleop::link::{LinkConfig, LinkNode, TARGETS, TopicSubscriber, open};
    use phalanx::teleop::msg::JointState;
    let (_d, s, secret) = setup("retarget");
    let port = phalanx_testkit::free_port();
    let mut link = LinkConfig::listening_on("127.0.0.1", port);
    link.secret_file = Some(PathBuf::from(&secret));
    let session = open(&link).unwrap();
    let mut node = LinkNode::new(&session, &link, "listener").unwrap();
    let mut targets: TopicSubscriber<JointState> =
        TopicSubscriber::new(&session, &link, &mut node, TARGETS, &Default::default()).unwrap();
    let (config, urdf_dir) = hands::allegro();
    let mut operator = operator_with(
        &s,
        port,
        &secret,
        &[
            "--retarget-config",
            config.to_str().unwrap(),
            "--urdf-dir",
            urdf_dir.to_str().unwrap(),
        ],
    );
    let mut received = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(15);
    while received.len() < 20 && std::time::Instant::now() < deadline {
        match targets.try_next(10) {
            Some(r) => received.push(r.message),
            None => std::thread::sleep(Duration::from_millis(5)),
        }
    }
    operator.kill().unwrap();
    let _ = operator.wait();
    assert!(received.len() >= 20, "{} targets received", received.len());
    let tree = phalanx::kinematics::KinematicTree::from_urdf_file(
        urdf_dir.join("allegro_hand/allegro_hand_right.urdf"),
    )
    .unwrap();
    let names: Vec<&str> = tree.joint_names().collect();
    for m in &received {
        assert_eq!(m.name, names);
        for (p, j) in m.position.iter().zip(tree.joints()) {
            let (lo, hi) = j.limits.unwrap().electrical();
            assert!(lo <= *p && *p <= hi, "{} = {p}", j.name);
        }
    }
    // The half-bent glove bends the Allegro fingers.
    let last = received.last().unwrap();
    assert!(
        last.position.iter().sum::<f64>() > 2.0,
        "{:?}",
        last.position
    );
}

/// The operator's clock runs 2500 ppm slow: in ten seconds of targets its
/// stamps fall 25 ms behind the robot's, more than the 20 ms a target may
/// be late. The robot follows, and drops a target or two at most as stale
/// (jitter on a loaded machine). Judging lateness against the least delay ever seen locked it
/// out after 8 s: 71 stale of the last 100 here.
#[test]
fn the_robot_follows_an_operator_whose_clock_drifts() {
    let (_d, s, secret) = setup("skew");
    let secret = secret.as_str();
    let port = phalanx_testkit::free_port();
    let robot = dry_robot(port, secret, 14)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut operator = operator_with(&s, port, secret, &["--clock-skew-ppm", "-2500"]);
    let out = robot.wait_with_output().unwrap();
    let _ = operator.kill();
    let _ = operator.wait();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let summary: serde_json::Value = err
        .lines()
        .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .expect("no summary");
    let s = &summary["summary"];
    // Every target that arrived was taken but for a few, however late the
    // operator connected on a loaded machine (2.5 s once).
    assert!(s["stale"].as_u64().unwrap() <= 5, "{s}");
    assert!(s["accepted"].as_u64().unwrap() > 250, "{s}");
    let engaged = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter(|l| l.contains("\"Engaged\""))
        .count();
    // Status lines come every 20 ms: engaged for most of what arrived.
    assert!(engaged > 200, "{engaged} lines engaged");
}

/// Kill the operator and start it again: the restarted operator (a new
/// Zenoh session, so a new sender id) takes the hand back through the
/// paced re-engage once the robot has gone safe. Each step waits for the
/// robot's printed state, so a slow start on a loaded machine only takes
/// longer.
#[test]
fn a_restarted_operator_takes_the_hand_back() {
    let (_d, s, secret) = setup("restart");
    let secret = secret.as_str();
    let port = phalanx_testkit::free_port();
    let mut robot = dry_robot(port, secret, 60)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let reach = watch_states(&mut robot);
    let mut first = operator(&s, port, secret);
    assert!(reach("Engaged"), "the first operator never engaged");
    first.kill().unwrap();
    let _ = first.wait();
    assert!(reach("Ramping"), "never went safe after the kill");
    let mut second = operator(&s, port, secret);
    let back = reach("Engaged");
    let _ = second.kill();
    let _ = second.wait();
    let _ = robot.kill();
    let _ = robot.wait();
    assert!(back, "the restarted operator never took the hand back");
}

/// The states a dry-run robot prints, as they come: the returned closure
/// waits up to 20 s for the robot to print `state` (true) or gives up.
fn watch_states(robot: &mut Child) -> impl Fn(&str) -> bool + use<> {
    use std::io::BufRead;
    let (tx, states) = std::sync::mpsc::channel();
    let stdout = robot.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
        {
            let v: serde_json::Value = serde_json::from_str(&line).unwrap();
            if tx.send(v["state"].as_str().unwrap().to_string()).is_err() {
                break;
            }
        }
    });
    move |state: &str| {
        let deadline = std::time::Instant::now() + Duration::from_secs(20);
        while let Some(left) = deadline.checked_duration_since(std::time::Instant::now()) {
            match states.recv_timeout(left) {
                Ok(s) if s == state => return true,
                Ok(_) => {}
                Err(_) => return false,
            }
        }
        false
    }
}

/// The operator holds an enable, the glove's `a` button (a LucidGloves
/// profile with the button among its channels): pressed for 6 s,
/// released for 2 s, pressed again for 4 s. On the release the operator stops
/// its targets, and the robot holds and goes safe; on the press it
/// re-engages. Each step waits on the robot's printed states.
#[test]
fn releasing_the_enable_holds_the_hand_and_pressing_it_re_engages() {
    let (d, _, secret) = setup("enable");
    let profile = d.join("lucidgloves-a.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../io/profiles/lucidgloves.toml"
    ))
    .unwrap()
    .replace(r#""little"]"#, r#""little", "a"]"#);
    std::fs::write(&profile, text).unwrap();
    let session = d.join("enable.csv");
    let names: Vec<String> = ["thumb", "index", "middle", "ring", "little", "a"]
        .map(String::from)
        .to_vec();
    let mut r = Recorder::create(&session, &names, &[], &[]).unwrap();
    for k in 0..600u64 {
        let a = if (300..400).contains(&k) { 0.0 } else { 1.0 };
        let values = [2000.0, 2100.0, 1900.0, 2000.0, 1800.0, a];
        r.record(Duration::from_millis(20 * k), &values, &[], &[])
            .unwrap();
    }
    drop(r);
    let port = phalanx_testkit::free_port();
    let mut robot = dry_robot(port, &secret, 60)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let reach = watch_states(&mut robot);
    let operator = Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args(["--json", "teleop", "operator", "--enable", "a"])
        .args(["--profile", profile.to_str().unwrap()])
        .args(["--replay", session.to_str().unwrap(), "--seconds", "30"])
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .args(["--secret-file", &secret])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let engaged = reach("Engaged");
    let held = engaged && reach("Holding");
    let safe = held && reach("Ramping");
    let back = safe && reach("Engaged");
    let out = operator.wait_with_output().unwrap();
    let _ = robot.kill();
    let _ = robot.wait();
    assert!(
        engaged && held && safe && back,
        "{engaged} {held} {safe} {back}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().last().unwrap()).unwrap();
    let s = &summary["summary"];
    assert_eq!(s["enable_releases"], 1, "{s}");
    assert_eq!(s["frames"], 600, "{s}");
    assert_eq!(s["targets_sent"], 500, "{s}");
}

#[test]
fn an_enable_that_is_not_a_glove_channel_is_refused_naming_the_channels() {
    let (_d, s, secret) = setup("enable-unknown");
    let out = Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args(["teleop", "operator", "--profile", "inmoov", "--enable", "a"])
        .args(["--replay", s.to_str().unwrap()])
        .args(["--connect", "tcp/127.0.0.1:9", "--secret-file", &secret])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--enable a: not a channel") && err.contains("thumb, index"),
        "{err}"
    );
}

/// Both processes on Zenoh's TLS transport with mutual TLS and the shared
/// secret (certificates made by the test): the robot engages on the
/// operator's targets.
#[test]
fn robot_and_operator_link_over_mutual_tls_with_the_secret() {
    let (d, s, secret) = setup("tls");
    let site = phalanx_testkit::tls::Authority::new(&d, "site");
    let ca = site.ca();
    let tls_args = |(cert, key): &(PathBuf, PathBuf)| {
        [
            "--tls-ca".to_string(),
            ca.display().to_string(),
            "--tls-cert".into(),
            cert.display().to_string(),
            "--tls-key".into(),
            key.display().to_string(),
            "--tls-mutual".into(),
        ]
    };
    let port = phalanx_testkit::free_port();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let mut robot = Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args(["teleop", "robot", "--profile", "inmoov", "--dry-run"])
        .args([
            "--seconds",
            "30",
            "--listen",
            &endpoint,
            "--secret-file",
            &secret,
        ])
        .args(tls_args(&site.identity("robot")))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let reach = watch_states(&mut robot);
    let mut operator = Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args([
            "teleop",
            "operator",
            "--profile",
            "inmoov",
            "--seconds",
            "20",
        ])
        .args(["--replay", s.to_str().unwrap(), "--connect", &endpoint])
        .args(["--secret-file", &secret])
        .args(tls_args(&site.identity("operator")))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let engaged = reach("Engaged");
    let _ = operator.kill();
    let _ = operator.wait();
    let _ = robot.kill();
    let _ = robot.wait();
    assert!(engaged, "never engaged over TLS");
}

/// Force feedback across the link: a LucidGloves glove on a
/// pseudo-terminal closes its hand; the robot (`--touch-at 45`, a
/// simulated object) sends each finger's contact back, and the operator
/// (`--haptics`) writes one force line per frame to the glove. The
/// fingers are held once the hand has closed past the object; when the
/// robot is killed the glove is freed within a few frames.
#[test]
fn the_robots_contact_comes_back_to_the_operators_glove() {
    use phalanx::io::wire::alpha::Feedback;
    use serialport::SerialPort as _;
    use std::io::{Read, Write};
    let (d, _, secret) = setup("haptics");
    let glove_link = d.join("glove");
    let mut cable = board::plug(&glove_link);
    let port = phalanx_testkit::free_port();
    let mut robot = dry_robot(port, &secret, 60)
        .args(["--touch-at", "45"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let reach = watch_states(&mut robot);
    let mut operator = Command::new(assert_cmd::cargo::cargo_bin("phalanx"))
        .args([
            "teleop",
            "operator",
            "--profile",
            "lucidgloves",
            "--haptics",
        ])
        .args([
            "--port",
            glove_link.to_str().unwrap(),
            "--reset-wait-ms",
            "0",
        ])
        .args([
            "--seconds",
            "40",
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
        ])
        .args(["--secret-file", &secret])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The glove: closed curls every 5 ms; the force lines it gets back.
    let stop = Arc::new(AtomicBool::new(false));
    let glove_stop = stop.clone();
    let glove = std::thread::spawn(move || {
        cable.device.set_timeout(Duration::from_millis(1)).unwrap();
        let (mut back, mut buf) = (Vec::new(), [0u8; 4096]);
        let mut sent = 0usize;
        while !glove_stop.load(Ordering::SeqCst) && sent < 8_000 {
            let _ = cable.device.write_all(b"A4095B4095C4095D4095E4095\n");
            sent += 1;
            let until = std::time::Instant::now() + Duration::from_millis(5);
            while std::time::Instant::now() < until {
                if let Ok(n) = cable.device.read(&mut buf) {
                    back.extend_from_slice(&buf[..n]);
                }
            }
        }
        back
    });
    let engaged = reach("Engaged");
    // Held for a second, then the robot goes.
    std::thread::sleep(Duration::from_secs(1));
    let _ = robot.kill();
    let _ = robot.wait();
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, Ordering::SeqCst);
    let back = glove.join().unwrap();
    let _ = operator.kill();
    let _ = operator.wait();
    assert!(engaged, "never engaged");
    let forces: Vec<[u16; 5]> = back
        .split(|&b| b == b'\n')
        .filter(|l| !l.is_empty())
        .filter_map(|l| match Feedback::decode(l) {
            Ok(Feedback::Force(f)) => Some(f),
            _ => None,
        })
        .collect();
    assert!(forces.len() > 100, "{} force lines", forces.len());
    assert!(forces.iter().flatten().all(|&f| f <= 1000));
    // Closed past the object: every finger held at once.
    let held = forces.iter().position(|f| *f == [1000; 5]);
    let held = held.expect("the glove was never held");
    // After the kill, free again, and free at the end.
    let freed = forces[held..].iter().position(|f| *f == [0; 5]);
    assert!(freed.is_some(), "never freed after the robot went");
    assert_eq!(*forces.last().unwrap(), [0; 5]);
}
