//! The whole path on pseudo-terminals, with no hardware: the test plays a
//! glove on one pair and a servo board on another, and runs `phalanx map`
//! between them as a user would. The board checks every frame it receives
//! against its servos' limits, worked out here from Table 3.1 and
//! Eq. (3.4) of the InMoov thesis rather than from the code under
//! test.

#![cfg(unix)]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/board.rs"]
mod board;
#[path = "support/hands.rs"]
mod hands;

use board::{BoardLog, Cable, FINAL_DEG, board, inmoov_limits, plug, simulated_glove};
use serialport::SerialPort;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("phalanx-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A running `phalanx map`, its glove port open.
struct Running {
    child: Child,
    stderr: BufReader<std::process::ChildStderr>,
    banner: String,
}

/// Starts `phalanx map` between the two links until `limit` (its
/// `--seconds` or `--frames` arguments), and waits until it has opened
/// the glove (its first line on stderr), so that no line written after
/// this is lost.
fn map(profile: &str, glove: &Path, servo: Option<&Path>, limit: &[&str]) -> Running {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_phalanx"));
    cmd.args([
        "map",
        "--profile",
        profile,
        "--reset-wait-ms",
        "0",
        "--json",
    ])
    .args(["--port", glove.to_str().unwrap()])
    .args(limit);
    match servo {
        Some(s) => cmd.args(["--servo-port", s.to_str().unwrap()]),
        None => cmd.arg("--dry-run"),
    };
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut banner = String::new();
    stderr.read_line(&mut banner).unwrap();
    assert!(banner.contains("glove channels"), "{banner}");
    Running {
        child,
        stderr,
        banner,
    }
}

/// Waits for the run at most 30 s; its status, stdout and stderr.
fn finish(run: Running) -> (bool, String, String) {
    let Running {
        mut child,
        mut stderr,
        banner,
    } = run;
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("phalanx map did not stop within 30 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut out = String::new();
    let mut err = banner;
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    stderr.read_to_string(&mut err).unwrap();
    (status.success(), out, err)
}

/// The summary object of `map --json` (its last line).
fn summary(stdout: &str) -> serde_json::Value {
    let last = stdout.lines().last().expect("a summary line");
    serde_json::from_str::<serde_json::Value>(last).unwrap()["summary"].clone()
}

/// Writes glove lines at about 200 Hz until `stop` or `count` lines,
/// calling `line(k)` for the k-th; returns the cable (still plugged in).
fn play(
    mut cable: Cable,
    count: usize,
    stop: Arc<AtomicBool>,
    line: impl Fn(usize) -> Vec<u8> + Send + 'static,
) -> JoinHandle<Cable> {
    std::thread::spawn(move || {
        cable.device.set_timeout(Duration::from_millis(20)).unwrap();
        for k in 0..count {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            let _ = cable.device.write_all(&line(k));
            std::thread::sleep(Duration::from_millis(5));
        }
        cable
    })
}

/// Five InMoov voltages sweeping past both ends of Table 3.3's bounds, so
/// that the mapping has to clamp.
fn inmoov_line(k: usize) -> Vec<u8> {
    let s = (k as f64 * 0.05).sin();
    let v: Vec<String> = (0..5)
        .map(|f| format!("{:.3}", 0.45 + 0.4 * s + 0.01 * f as f64))
        .collect();
    format!("{}\r\n", v.join(",")).into_bytes()
}

/// One run through a board: the glove plays `lines` lines of `line(k)`
/// (or until `map` stops), `map --profile profile` runs until `limit`,
/// the board answers or not.
struct Through {
    ok: bool,
    summary: serde_json::Value,
    stderr: String,
    board: BoardLog,
}

fn through_board(
    name: &str,
    profile: &str,
    limit: &[&str],
    answer: bool,
    lines: usize,
    line: impl Fn(usize) -> Vec<u8> + Send + 'static,
) -> Through {
    let d = dir(name);
    let (glove_link, board_link) = (d.join("glove"), d.join("board"));
    let stop = Arc::new(AtomicBool::new(false));
    let cable = plug(&glove_link);
    let b = board(plug(&board_link), inmoov_limits(), answer, stop.clone());
    let run = map(profile, &glove_link, Some(&board_link), limit);
    let glove = play(cable, lines, stop.clone(), line);
    let (ok, out, stderr) = finish(run);
    stop.store(true, Ordering::SeqCst);
    let board = b.join().unwrap();
    drop(glove.join().unwrap());
    Through {
        ok,
        summary: summary(&out),
        stderr,
        board,
    }
}

#[test]
fn a_streaming_glove_moves_the_board_inside_its_limits() {
    let run = through_board(
        "stream",
        "inmoov",
        &["--seconds", "2"],
        true,
        100_000,
        inmoov_line,
    );
    assert!(run.ok, "{}", run.stderr);
    let (s, log) = (run.summary, run.board);
    let frames = s["frames"].as_u64().unwrap();
    assert!(frames > 50, "{s}");
    assert_eq!(s["malformed"], 0, "{s}");
    // Every frame reached the board, inside the limits, with rising
    // sequence numbers, and was acknowledged.
    assert_eq!(log.outside, 0);
    assert_eq!(log.bad_lines, 0);
    assert_eq!(log.frames.len() as u64, frames);
    assert_eq!(s["board"]["sent"], frames);
    assert_eq!(s["board"]["acknowledged"], frames, "{s}");
    assert!(
        log.frames
            .windows(2)
            .all(|w| w[1].seq() == w[0].seq().wrapping_add(1))
    );
    // The hand moved: the sweep passes both bounds of Table 3.3, so the
    // index servo went from open (0°) to its final 130°.
    let index: Vec<u16> = log.frames.iter().map(|f| f.pulses()[1]).collect();
    let (lo, hi) = (index.iter().min().unwrap(), index.iter().max().unwrap());
    assert_eq!((*lo, *hi), inmoov_limits()[1]);
}

#[test]
fn garbage_truncated_and_overlong_lines_are_counted_and_skipped() {
    // Every tenth line is bad, in one of four ways, from the first; 400
    // lines, the last good: `map` stops at the 360th frame, after them all.
    let bad = |k: usize| k.is_multiple_of(10);
    let limit = ["--frames", "360", "--seconds", "60"];
    let run = through_board("garbage", "inmoov", &limit, true, 400, move |k| {
        if !bad(k) {
            return inmoov_line(k);
        }
        match (k / 10) % 4 {
            0 if k.is_multiple_of(20) => b"\x00\xff\xfe garbage \x07\n".to_vec(),
            0 => b"hello world\n".to_vec(),
            1 => b"0.45,0.47\n".to_vec(),
            2 => format!("{}\n", "0.5,".repeat(300)).into_bytes(),
            _ => b"0.4,0.5,nope,0.5,0.5\n".to_vec(),
        }
    });
    let (s, log, err) = (run.summary, run.board, run.stderr);
    assert!(run.ok, "{err}");
    assert_eq!(s["frames"], 360, "{s}\n{err}");
    assert_eq!(s["malformed"], 40, "{s}");
    assert_eq!(s["too_long"], 10, "{s}");
    assert!(err.contains("malformed line"), "{err}");
    assert_eq!(log.frames.len(), 360);
    assert_eq!(log.outside, 0);
}

#[test]
fn a_wrong_analog_maximum_is_refused_with_a_hint() {
    let d = dir("analog-max");
    let profile = d.join("avr.toml");
    // A LucidGloves profile for an AVR (1023) while the glove is an ESP32.
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../io/profiles/lucidgloves.toml"
    ))
    .unwrap()
    .replace("analog_max = 4095", "analog_max = 1023")
    .replace("[0, 4095]", "[0, 1023]");
    std::fs::write(&profile, text).unwrap();
    let glove_link = d.join("glove");
    let stop = Arc::new(AtomicBool::new(false));
    // Curls sweep 0..4095 over 300 lines: those above 1023 are refused.
    // Then lines of zeros, until `map` has had every line in range and
    // one zero line.
    let sweep = |k: usize| (k * 41) % 4096;
    let within = (0..300).filter(|&k| sweep(k) <= 1023).count() as u64;
    let frames = (within + 1).to_string();
    let cable = plug(&glove_link);
    let limit = ["--frames", frames.as_str(), "--seconds", "60"];
    let run = map(profile.to_str().unwrap(), &glove_link, None, &limit);
    let glove = play(cable, 100_000, stop.clone(), move |k| {
        let c = if k < 300 { sweep(k) } else { 0 };
        format!("A{c}B{c}C{c}D{c}E{c}\n").into_bytes()
    });
    let (ok, out, err) = finish(run);
    stop.store(true, Ordering::SeqCst);
    drop(glove.join().unwrap());
    assert!(ok, "{err}");
    let s = summary(&out);
    let frames = s["frames"].as_u64().unwrap();
    let above = s["above_analog_max"].as_u64().unwrap();
    assert_eq!((frames, above), (within + 1, 300 - within), "{s}");
    assert!(err.contains("analog maximum"), "{err}");
    // Every command printed is inside the InMoov servo ranges.
    for line in out.lines().filter(|l| l.starts_with("{\"t\"")) {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        for (k, name) in ["thumb", "index", "middle", "ring", "little"]
            .iter()
            .enumerate()
        {
            let deg = v["deg"][format!("{name} servo")].as_f64().unwrap();
            assert!((0.0..=FINAL_DEG[k]).contains(&deg), "{line}");
        }
    }
}

#[test]
fn the_session_survives_an_unplugged_and_replugged_glove() {
    let d = dir("replug");
    let (glove_link, board_link) = (d.join("glove"), d.join("board"));
    let stop = Arc::new(AtomicBool::new(false));
    let b = board(plug(&board_link), inmoov_limits(), true, stop.clone());
    // First cable: 1.5 s, then unplugged; 0.7 s later, plugged in again
    // under the same name until after `map` stops.
    let mut first = simulated_glove("inmoov", 100, &glove_link, 1.5);
    let run = map(
        "inmoov",
        &glove_link,
        Some(&board_link),
        &["--seconds", "5"],
    );
    assert!(first.wait().unwrap().success());
    std::thread::sleep(Duration::from_millis(700));
    let mut second = simulated_glove("inmoov", 100, &glove_link, 3.5);
    let (ok, out, err) = finish(run);
    assert!(second.wait().unwrap().success());
    stop.store(true, Ordering::SeqCst);
    let log = b.join().unwrap();
    assert!(ok, "{err}");
    let s = summary(&out);
    assert_eq!(s["disconnects"], 1, "{s}");
    assert_eq!(s["reconnects"], 1, "{s}");
    assert!(
        err.contains("glove disconnected") && err.contains("reconnected"),
        "{err}"
    );
    // Frames of both cables (100 a second) reached the board, in limits.
    let frames = s["frames"].as_u64().unwrap();
    assert!(frames > 200 && frames <= 500, "{s}");
    assert!(s["longest_gap_s"].as_f64().unwrap() >= 0.7, "{s}");
    assert_eq!(log.frames.len() as u64, frames);
    assert_eq!(log.outside, 0);
}

#[test]
fn a_board_that_never_answers_fails_the_run_and_still_gets_safe_frames() {
    let run = through_board(
        "silent",
        "inmoov",
        &["--seconds", "1.5"],
        false,
        100_000,
        inmoov_line,
    );
    let (s, log, err) = (run.summary, run.board, run.stderr);
    assert!(!run.ok, "a silent board is a failed run");
    assert!(err.contains("acknowledged none"), "{err}");
    assert_eq!(s["board"]["acknowledged"], 0, "{s}");
    assert!(s["board"]["unanswered"].as_u64().unwrap() > 0, "{s}");
    assert!(!log.frames.is_empty());
    assert_eq!(log.outside, 0);
}

#[test]
fn opengloves_alpha_and_legacy_gloves_drive_the_inmoov_hand_inside_its_limits() {
    // LucidGloves on an ESP32: alpha curls sweeping 0..4095 and back.
    let sweep = |k: usize| ((k as f64 * 0.05).sin() * 0.5 + 0.5) * 4095.0;
    let run = through_board(
        "alpha",
        "lucidgloves",
        &["--seconds", "1.5"],
        true,
        100_000,
        move |k| {
            let c = sweep(k).round() as u32;
            format!("A{c}B{c}C{c}D{c}E{c}F2048G2048\n").into_bytes()
        },
    );
    assert!(run.ok, "{}", run.stderr);
    let (s, log) = (run.summary, run.board);
    assert_eq!(s["malformed"], 0, "{s}");
    assert!(s["frames"].as_u64().unwrap() > 50, "{s}");
    assert_eq!(log.outside, 0);
    assert_eq!(log.frames.len() as u64, s["frames"].as_u64().unwrap());
    // A full sweep: every servo went from open to its final angle.
    for (servo, limits) in inmoov_limits().into_iter().enumerate() {
        let p: Vec<u16> = log.frames.iter().map(|f| f.pulses()[servo]).collect();
        assert_eq!((*p.iter().min().unwrap(), *p.iter().max().unwrap()), limits);
    }

    // The same glove on an AVR, in the legacy encoding (13 fields).
    let d = dir("legacy");
    let profile = d.join("legacy.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../io/profiles/lucidgloves.toml"
    ))
    .unwrap()
    .replace("encoding = \"opengloves\"", "encoding = \"legacy\"")
    .replace("analog_max = 4095", "analog_max = 1023")
    .replace("[0, 4095]", "[0, 1023]");
    std::fs::write(&profile, text).unwrap();
    let run = through_board(
        "legacy-run",
        profile.to_str().unwrap(),
        &["--seconds", "1.5"],
        true,
        100_000,
        move |k| {
            let c = (sweep(k) * 1023.0 / 4095.0).round() as u32;
            format!("{c}&{c}&{c}&{c}&{c}&512&512&0&0&0&0&0&0\n").into_bytes()
        },
    );
    assert!(run.ok, "{}", run.stderr);
    let (s, log) = (run.summary, run.board);
    assert_eq!(s["malformed"], 0, "{s}");
    assert!(s["frames"].as_u64().unwrap() > 50, "{s}");
    assert_eq!(log.outside, 0);
    let thumb: Vec<u16> = log.frames.iter().map(|f| f.pulses()[0]).collect();
    assert_eq!(*thumb.iter().max().unwrap(), inmoov_limits()[0].1);
}

/// `phalanx retarget` live: the simulated InMoov glove on a
/// pseudo-terminal drives the Allegro hand through the skeleton; every
/// line holds all 16 joints inside their URDF limits, and the hand moves
/// as the glove does.
#[test]
fn a_live_glove_retargets_onto_the_allegro_hand() {
    let d = dir("retarget-live");
    let link = d.join("glove");
    let mut glove = simulated_glove("inmoov", 100, &link, 4.0);
    let (config, urdf_dir) = hands::allegro();
    let out = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args([
            "retarget",
            "--profile",
            "inmoov",
            "--reset-wait-ms",
            "0",
            "--dry-run",
        ])
        .args(["--config", config.to_str().unwrap()])
        .args(["--urdf-dir", urdf_dir.to_str().unwrap()])
        .args(["--port", link.to_str().unwrap(), "--frames", "150"])
        .output()
        .unwrap();
    let _ = glove.kill();
    let _ = glove.wait();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("150 frames"), "{stderr}");
    let urdf =
        std::fs::read_to_string(urdf_dir.join("allegro_hand/allegro_hand_right.urdf")).unwrap();
    let mut bend = Vec::new();
    for line in stdout.lines() {
        let row: serde_json::Value = serde_json::from_str(line).unwrap();
        let names = row["names"].as_array().unwrap();
        let positions = row["positions"].as_array().unwrap();
        assert_eq!((names.len(), positions.len()), (16, 16));
        let mut sum = 0.0;
        for (n, p) in names.iter().zip(positions) {
            let (n, p) = (n.as_str().unwrap(), p.as_f64().unwrap());
            // The limits, read from the URDF text.
            let at = urdf.find(&format!("<joint name=\"{n}\"")).unwrap();
            let l = &urdf[at..][urdf[at..].find("<limit").unwrap()..];
            let value = |key: &str| -> f64 {
                let s = &l[l.find(&format!("{key}=\"")).unwrap() + key.len() + 2..];
                s[..s.find('"').unwrap()].parse().unwrap()
            };
            assert!(value("lower") <= p && p <= value("upper"), "{n} = {p}");
            sum += p;
        }
        bend.push(sum);
    }
    assert_eq!(bend.len(), 150);
    let (lo, hi) = bend
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    assert!(hi - lo > 0.5, "the hand hardly moved: {lo} to {hi} rad");
}

#[test]
fn a_live_glove_drives_the_servos_of_a_urdf_hand() {
    let d = dir("retarget-board");
    let (glove_link, board_link) = (d.join("glove"), d.join("board"));
    let root = hands::crates();
    let (config, urdf_dir) = hands::allegro();
    // Three servos on the Allegro index and thumb, one mounted the other
    // way: (joint, joint range rad, pulses µs) as a user would write them.
    let servos = [
        ("joint_1.0", [0.0, 1.6], [1000u16, 2000u16]),
        ("joint_2.0", [0.0, 1.7], [2100, 900]),
        ("joint_13.0", [-0.1, 1.1], [700, 2300]),
    ];
    let mut profile = std::fs::read_to_string(root.join("io/profiles/inmoov.toml")).unwrap();
    profile += &format!(
        "\n[retarget]\nconfig = {:?}\nurdf_dir = {:?}\n",
        config.to_str().unwrap(),
        urdf_dir.to_str().unwrap()
    );
    for (joint, range, pulses) in &servos {
        profile += &format!(
            "\n[[retarget.servos]]\njoint = {joint:?}\njoint_range = {range:?}\npulse_us = {pulses:?}\n"
        );
    }
    let profile_path = d.join("allegro-servos.toml");
    std::fs::write(&profile_path, profile).unwrap();
    let limits: Vec<(u16, u16)> = servos
        .iter()
        .map(|(_, _, [p, q])| (*p.min(q), *p.max(q)))
        .collect();
    let stop = Arc::new(AtomicBool::new(false));
    let b = board(plug(&board_link), limits.clone(), true, stop.clone());
    let mut glove = simulated_glove("inmoov", 100, &glove_link, 6.0);
    let out = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args(["retarget", "--profile", profile_path.to_str().unwrap()])
        .args(["--reset-wait-ms", "0", "--frames", "120"])
        .args(["--port", glove_link.to_str().unwrap()])
        .args(["--servo-port", board_link.to_str().unwrap()])
        .output()
        .unwrap();
    let _ = glove.kill();
    let _ = glove.wait();
    stop.store(true, Ordering::SeqCst);
    let log = b.join().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("120 sent, 120 acknowledged, 0 refused"),
        "{stderr}"
    );
    assert_eq!((log.frames.len(), log.outside, log.bad_lines), (120, 0, 0));
    // Each frame's pulses are the servos' lines through the joint
    // positions printed for it, rounded to whole µs.
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 120);
    for (row, frame) in lines.iter().zip(&log.frames) {
        let names = row["names"].as_array().unwrap();
        let positions = row["positions"].as_array().unwrap();
        for (k, (joint, [a, b], [p, q])) in servos.iter().enumerate() {
            let at = names.iter().position(|n| n == joint).unwrap();
            let x = positions[at].as_f64().unwrap();
            let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
            let want = f64::from(*p) + t * (f64::from(*q) - f64::from(*p));
            let got = f64::from(frame.pulses()[k]);
            assert!(
                (got - want).abs() <= 0.5,
                "{joint} at {x} rad: {got} µs, not {want}"
            );
        }
    }
    // The fingers moved the servos: the index knuckle's pulse swept.
    let knuckle: Vec<u16> = log.frames.iter().map(|f| f.pulses()[0]).collect();
    let (lo, hi) = (knuckle.iter().min().unwrap(), knuckle.iter().max().unwrap());
    assert!(
        hi - lo > 200,
        "the index knuckle servo hardly moved: {lo} to {hi} µs"
    );
}

#[test]
fn a_urdf_hand_without_servos_refuses_the_servo_port() {
    let (config, urdf_dir) = hands::allegro();
    let out = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args(["retarget", "--profile", "inmoov"])
        .args(["--config", config.to_str().unwrap()])
        .args(["--urdf-dir", urdf_dir.to_str().unwrap()])
        .args(["--port", "/dev/phalanx-no-glove"])
        .args(["--servo-port", "/dev/phalanx-no-board"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("[[retarget.servos]]"), "{stderr}");
}

/// `phalanx map --haptics`: a LucidGloves glove on a pseudo-terminal
/// opens, closes and opens again, and a simulated object stops every
/// finger at 45°. The glove receives one force line per frame: free while
/// open, rising to fully held (1000) no faster than the law's 10 shares a
/// second once the fingers pass the object, and free again when the hand
/// opens.
#[test]
fn the_glove_feels_a_simulated_object_and_is_freed_when_the_hand_opens() {
    use phalanx::io::wire::alpha::Feedback;
    let d = dir("haptics");
    let (glove_link, board_link) = (d.join("glove"), d.join("board"));
    let mut cable = plug(&glove_link);
    let stop = Arc::new(AtomicBool::new(false));
    let b = board(plug(&board_link), inmoov_limits(), true, stop.clone());
    let run = map(
        "lucidgloves",
        &glove_link,
        Some(&board_link),
        &[
            "--frames",
            "600",
            "--seconds",
            "25",
            "--haptics",
            "--touch-at",
            "45",
        ],
    );
    // 600 lines, 5 ms apart: open, closed, open; what comes back is kept.
    let glove = std::thread::spawn(move || {
        cable.device.set_timeout(Duration::from_millis(1)).unwrap();
        let mut back = Vec::new();
        let mut buf = [0u8; 4096];
        for k in 0..600 {
            let c = if (200..400).contains(&k) { 4095 } else { 0 };
            cable
                .device
                .write_all(format!("A{c}B{c}C{c}D{c}E{c}\n").as_bytes())
                .unwrap();
            let until = Instant::now() + Duration::from_millis(5);
            while Instant::now() < until {
                if let Ok(n) = cable.device.read(&mut buf) {
                    back.extend_from_slice(&buf[..n]);
                }
            }
        }
        // The last lines' answers.
        let until = Instant::now() + Duration::from_millis(300);
        while Instant::now() < until {
            if let Ok(n) = cable.device.read(&mut buf) {
                back.extend_from_slice(&buf[..n]);
            }
        }
        back
    });
    let (ok, out, err) = finish(run);
    stop.store(true, Ordering::SeqCst);
    let log = b.join().unwrap();
    let back = glove.join().unwrap();
    assert!(ok, "{err}");
    assert_eq!(log.outside, 0);
    let s = summary(&out);
    let forces: Vec<[u16; 5]> = back
        .split(|&b| b == b'\n')
        .filter(|l| !l.is_empty())
        .map(|l| match Feedback::decode(l).unwrap() {
            Feedback::Force(f) => f,
            other => panic!("{other:?}"),
        })
        .collect();
    // One force line a frame, at the glove's rate.
    assert_eq!(s["frames"], 600, "{s}");
    assert_eq!(s["feedback"]["lines"], 600, "{s}");
    assert_eq!(forces.len(), 600);
    assert_eq!(
        s["feedback"]["peak"],
        serde_json::json!([1000, 1000, 1000, 1000, 1000]),
        "{s}"
    );
    // Free while open (the first 200 frames, the last 50).
    assert!(
        forces[..200].iter().all(|f| *f == [0; 5]),
        "{:?}",
        &forces[..200]
    );
    assert!(forces[550..].iter().all(|f| *f == [0; 5]));
    // Freed within a few frames of the hand opening (100 shares a second:
    // 10 ms from fully held).
    let freed = forces[400..].iter().position(|f| *f == [0; 5]).unwrap();
    assert!(freed <= 20, "{freed} frames");
    // Rising at 10 shares a second: from the first force to 1000 takes
    // 0.1 s of frames (20 at 5 ms; at least 10 however they bunch).
    let first = forces.iter().position(|f| f[1] > 0).unwrap();
    let full = forces.iter().position(|f| f[1] == 1000).unwrap();
    assert!(full - first >= 10, "{first} → {full}");
    assert!(forces.iter().flatten().all(|&f| f <= 1000));
}
