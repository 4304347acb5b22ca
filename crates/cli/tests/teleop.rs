//! `phalanx teleop` as two processes over 127.0.0.1: a robot printing its
//! commands, an operator replaying an InMoov session. The operator is
//! killed mid-run; the robot's printed commands show it following the
//! glove, then holding and ramping to the safe pose, always inside the
//! servo limits. Bounded: both processes have deadlines.

#![cfg(feature = "teleop")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use phalanx::io::Recorder;
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn the_robot_follows_the_operator_then_goes_safe_when_it_is_killed() {
    let d = std::env::temp_dir().join(format!("phalanx-teleop-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let s = d.join("s.csv");
    // Ten seconds of a half-bent hand, every channel at mid range.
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
    {
        use std::io::Write;
        use std::os::unix::fs::OpenOptionsExt;
        let _ = std::fs::remove_file(&secret);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&secret)
            .unwrap();
        f.write_all(b"hand:a shared secret\n").unwrap();
    }
    let secret = secret.to_str().unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let bin = assert_cmd::cargo::cargo_bin("phalanx");
    let robot = Command::new(&bin)
        .args([
            "teleop",
            "robot",
            "--profile",
            "inmoov",
            "--dry-run",
            "--seconds",
            "7",
        ])
        .args(["--listen", &format!("tcp/127.0.0.1:{port}")])
        .args(["--secret-file", secret])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut operator = Command::new(&bin)
        .args([
            "teleop",
            "operator",
            "--profile",
            "inmoov",
            "--seconds",
            "20",
        ])
        .args(["--replay", s.to_str().unwrap()])
        .args(["--connect", &format!("tcp/127.0.0.1:{port}")])
        .args(["--secret-file", secret])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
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
    // Table 3.1 of 002: every servo between 0 and 130°; the safe pose 0°.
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
