//! Every subcommand of `phalanx` as a user runs it, with its error paths:
//! status, stdout and stderr. Expected numbers come from the papers (Table 1 of
//! the extra-fingers paper, Eq. (1) and (4) of the TELESAR V paper) or from the
//! data the test writes, not from the code under test.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/hands.rs"]
mod hands;

use assert_cmd::Command;
use phalanx::glove::{BendModel, HandMapping, OutputSource};
use phalanx::io::Recorder;
use phalanx::learn::Regressor;
use phalanx::math::Persist;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn phalanx() -> Command {
    let mut c = Command::cargo_bin("phalanx").unwrap();
    c.timeout(Duration::from_secs(60));
    c
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("phalanx-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs and returns (success, stdout, stderr).
fn run(cmd: &mut Command) -> (bool, String, String) {
    let out = cmd.output().unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text.lines().last().unwrap()).unwrap()
}

const INMOOV: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

/// Writes a session of `frames` frames at 50 Hz, `value(t, channel)`.
fn session(path: &Path, channels: &[&str], frames: usize, value: impl Fn(f64, usize) -> f64) {
    let names: Vec<String> = channels.iter().map(|c| c.to_string()).collect();
    let mut r = Recorder::create(path, &names, &[], &[]).unwrap();
    for k in 0..frames {
        let t = k as f64 / 50.0;
        let v: Vec<f64> = (0..channels.len()).map(|c| value(t, c)).collect();
        r.record(Duration::from_secs_f64(t), &v, &[], &[]).unwrap();
    }
}

/// InMoov readings sweeping each channel between `LO[c]` and `HI[c]`
/// volts once a second.
const LO: [f64; 5] = [0.30, 0.35, 0.31, 0.32, 0.25];
const HI: [f64; 5] = [0.66, 0.64, 0.62, 0.63, 0.56];
fn inmoov_sweep(t: f64, c: usize) -> f64 {
    let s = 0.5 - 0.5 * (std::f64::consts::TAU * t).cos();
    LO[c] + (HI[c] - LO[c]) * s
}

#[test]
fn every_subcommand_shows_an_example_in_its_help() {
    for sub in [
        "ports",
        "simulate-glove",
        "record",
        "calibrate",
        "train",
        "map",
        "kb",
        "fk",
        "ik",
    ] {
        let (ok, out, _) = run(phalanx().args([sub, "--help"]));
        assert!(ok, "{sub}");
        assert!(out.contains("Example"), "{sub} --help: {out}");
        assert!(
            out.contains(&format!("phalanx {sub}")),
            "{sub} --help: {out}"
        );
    }
    let (ok, _, err) = run(phalanx().arg("nonsense"));
    assert!(!ok);
    assert!(err.contains("nonsense"), "{err}");
}

#[test]
fn ports_lists_as_json() {
    let (ok, out, err) = run(phalanx().args(["ports", "--json"]));
    assert!(ok, "{err}");
    assert!(json(&out).is_array(), "{out}");
}

#[test]
fn map_replays_a_session_as_json_lines_inside_the_servo_ranges() {
    let d = dir("map-replay");
    let s = d.join("s.csv");
    session(&s, &INMOOV, 120, inmoov_sweep);
    let (ok, out, err) = run(phalanx().args([
        "map",
        "--profile",
        "inmoov",
        "--replay",
        path(&s),
        "--fast",
        "--dry-run",
        "--json",
    ]));
    assert!(ok, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 121, "a line per frame and the summary");
    assert_eq!(lines[120]["summary"]["frames"], 120);
    // Table 3.1 of the InMoov thesis: 0 to 90° thumb, 130° index; Eq. (3.4):
    // 500 µs + 1500 µs per 180°.
    let mut index_max: f64 = 0.0;
    for l in &lines[..120] {
        let thumb = l["deg"]["thumb servo"].as_f64().unwrap();
        let index = l["deg"]["index servo"].as_f64().unwrap();
        assert!(
            (0.0..=90.0).contains(&thumb) && (0.0..=130.0).contains(&index),
            "{l}"
        );
        let pulse = l["pulse_us"]["index servo"].as_f64().unwrap();
        assert!(
            (pulse - (500.0 + index / 180.0 * 1500.0)).abs() < 1e-6,
            "{l}"
        );
        index_max = index_max.max(index);
    }
    // The sweep passes the bent bound of Table 3.3: the index closes fully.
    assert_eq!(index_max, 130.0);

    // Another glove's session is refused, naming the channels.
    let (ok, _, err) = run(phalanx().args([
        "map",
        "--profile",
        "telesar",
        "--replay",
        path(&s),
        "--dry-run",
    ]));
    assert!(!ok);
    assert!(err.contains("thumb, index, middle, ring, little"), "{err}");
}

#[test]
fn map_says_when_a_glove_sends_other_units() {
    // ADC counts (0-1023) replayed into the InMoov profile, which reads
    // volts: each servo says so once and stays safe, not flat and silent.
    let d = dir("map-units");
    let s = d.join("s.csv");
    session(&s, &INMOOV, 50, |t, c| 300.0 + 100.0 * c as f64 + t);
    let (ok, out, err) = run(phalanx().args([
        "map",
        "--profile",
        "inmoov",
        "--replay",
        path(&s),
        "--fast",
        "--dry-run",
        "--json",
    ]));
    assert!(ok, "{err}");
    assert_eq!(
        err.matches("far outside its calibrated range").count(),
        5,
        "{err}"
    );
    assert!(
        err.contains("thumb servo: its reading lies far outside"),
        "{err}"
    );
    let summary = json(&out);
    assert_eq!(summary["summary"]["faults"], 250);
    assert_eq!(summary["summary"]["held"], 0);
}

#[test]
fn map_takes_the_glove_format_on_the_command_line() {
    // The LucidGloves profile's hand with its glove read as delimited
    // text: the channel names stay the profile's.
    let d = dir("map-format");
    let s = d.join("s.csv");
    session(&s, &INMOOV, 10, |_, _| 2047.5);
    let (ok, out, err) = run(phalanx().args([
        "map",
        "--profile",
        "lucidgloves",
        "--format",
        "delimited",
        "--replay",
        path(&s),
        "--fast",
        "--dry-run",
        "--json",
    ]));
    assert!(ok, "{err}");
    let first: serde_json::Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    // Half of 0-4095 is half of the index's 130° (Table 3.1 of the InMoov thesis).
    assert!(
        (first["deg"]["index servo"].as_f64().unwrap() - 65.0).abs() < 1e-9,
        "{first}"
    );
    let (ok, _, err) = run(phalanx().args([
        "map",
        "--profile",
        "lucidgloves",
        "--format",
        "legacy",
        "--analog-max",
        "0",
        "--replay",
        path(&s),
        "--dry-run",
    ]));
    assert!(!ok);
    assert!(err.contains("glove.analog_max: 0"), "{err}");
}

#[test]
fn a_profile_may_be_json() {
    let d = dir("json-profile");
    let (p, s) = (d.join("hand.json"), d.join("s.csv"));
    std::fs::write(
        &p,
        r#"{"format": "phalanx-profile", "version": 1, "name": "InMoov from JSON",
            "glove": {"encoding": "delimited", "channels": ["thumb", "index", "middle", "ring", "little"]},
            "hand": {"preset": "inmoov"}}"#,
    )
    .unwrap();
    session(&s, &INMOOV, 10, inmoov_sweep);
    let (ok, out, err) = run(phalanx().args([
        "map",
        "--profile",
        path(&p),
        "--replay",
        path(&s),
        "--fast",
        "--dry-run",
    ]));
    assert!(ok, "{err}");
    assert_eq!(out.lines().count(), 10);
    assert!(err.contains("InMoov from JSON"), "{err}");
}

#[test]
fn map_ends_quietly_when_its_reader_goes_away() {
    // `phalanx map --dry-run | head -1`: the pipe closes after one line.
    let d = dir("broken-pipe");
    let s = d.join("s.csv");
    session(&s, &INMOOV, 20_000, inmoov_sweep);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args([
            "map",
            "--profile",
            "inmoov",
            "--replay",
            path(&s),
            "--fast",
            "--dry-run",
            "--json",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.take().unwrap()),
        &mut first,
    )
    .unwrap();
    assert!(first.starts_with("{\"t\""), "{first}");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn map_errors_are_clear() {
    let (ok, _, err) = run(phalanx().args(["map", "--profile", "inmoov", "--replay", "x.csv"]));
    assert!(!ok);
    assert!(
        err.contains("--servo-port") && err.contains("--dry-run"),
        "{err}"
    );
    let (ok, _, err) = run(phalanx().args(["map", "--profile", "nosuch", "--dry-run"]));
    assert!(!ok);
    assert!(
        err.contains("nosuch") && err.contains("inmoov, telesar"),
        "{err}"
    );
    let (ok, _, err) = run(phalanx().args([
        "map",
        "--profile",
        "inmoov",
        "--replay",
        "/nonexistent/s.csv",
        "--dry-run",
    ]));
    assert!(!ok);
    assert!(err.contains("/nonexistent/s.csv"), "{err}");
    let (ok, _, err) = run(phalanx().args([
        "map",
        "--profile",
        "inmoov",
        "--port",
        "/nonexistent/tty",
        "--dry-run",
        "--reset-wait-ms",
        "0",
    ]));
    assert!(!ok);
    assert!(err.contains("/nonexistent/tty"), "{err}");
    let (ok, _, err) = run(phalanx().args(["map", "--profile", "extra-fingers", "--dry-run"]));
    assert!(!ok);
    assert!(err.contains("hand.regressor"), "{err}");
    // A profile file with a typo in a key.
    let d = dir("bad-profile");
    let p = d.join("p.toml");
    std::fs::write(
        &p,
        "format = \"phalanx-profile\"\nversion = 1\n[glove]\nencodng = \"legacy\"\n",
    )
    .unwrap();
    let (ok, _, err) = run(phalanx().args(["map", "--profile", path(&p), "--dry-run"]));
    assert!(!ok);
    assert!(err.contains("encodng"), "{err}");
}

#[test]
fn record_copies_a_replayed_session() {
    let d = dir("record");
    let (s, copy) = (d.join("s.csv"), d.join("copy.csv"));
    session(&s, &INMOOV, 80, inmoov_sweep);
    let (ok, out, err) = run(phalanx().args([
        "record",
        "--profile",
        "inmoov",
        "--replay",
        path(&s),
        "--fast",
        "--out",
        path(&copy),
        "--json",
    ]));
    assert!(ok, "{err}");
    assert_eq!(json(&out)["frames"], 80);
    let (a, b) = (
        std::fs::read_to_string(&s).unwrap(),
        std::fs::read_to_string(&copy).unwrap(),
    );
    assert_eq!(a, b, "the same header, times and values");
    // A frame limit stops early.
    let (ok, out, _) = run(phalanx().args([
        "record",
        "--profile",
        "inmoov",
        "--replay",
        path(&s),
        "--fast",
        "--out",
        path(&copy),
        "--frames",
        "10",
        "--json",
    ]));
    assert!(ok);
    assert_eq!(json(&out)["frames"], 10);
    let (ok, _, err) = run(phalanx().args(["record", "--profile", "inmoov", "--out", path(&copy)]));
    assert!(!ok);
    assert!(err.contains("--port"), "{err}");
    // Without a profile: the format and channels on the command line.
    let (ok, out, err) = run(phalanx().args([
        "record",
        "--format",
        "csv",
        "--channels",
        "thumb,index,middle,ring,little",
        "--replay",
        path(&s),
        "--fast",
        "--out",
        path(&copy),
        "--json",
    ]));
    assert!(ok, "{err}");
    assert_eq!(json(&out)["frames"], 80);
    assert_eq!(std::fs::read_to_string(&copy).unwrap(), a);
    for (args, needle) in [
        (vec!["--format", "csv"], "--channels"),
        (vec!["--format", "opengloves"], "analog_max"),
        (
            vec!["--format", "opengloves", "--analog-max", "0"],
            "glove.analog_max: 0: the largest count must be at least 1",
        ),
        (
            vec!["--format", "legacy", "--analog-max", "1023", "--baud", "0"],
            "--baud",
        ),
        (
            vec!["--profile", "inmoov", "--format", "csv"],
            "cannot be used",
        ),
    ] {
        let (ok, _, err) = run(phalanx()
            .args(["record", "--replay", path(&s), "--out", path(&copy)])
            .args(&args));
        assert!(!ok, "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn calibrate_sets_the_inmoov_bounds_to_the_recorded_range() {
    let d = dir("calibrate-inmoov");
    let (s, out_file) = (d.join("s.csv"), d.join("hand.json"));
    session(&s, &INMOOV, 500, inmoov_sweep);
    let (ok, out, err) = run(phalanx().args([
        "calibrate",
        "--profile",
        "inmoov",
        "--replay",
        path(&s),
        "--fast",
        "--yes",
        "--seconds",
        "2",
        "--out",
        path(&out_file),
        "--json",
    ]));
    assert!(ok, "{err}");
    let v = json(&out);
    for (c, ch) in v["channels"].as_array().unwrap().iter().enumerate() {
        assert!((ch["min"].as_f64().unwrap() - LO[c]).abs() < 1e-12, "{ch}");
        assert!((ch["max"].as_f64().unwrap() - HI[c]).abs() < 1e-12, "{ch}");
    }
    // Volts fall as a finger bends (Table 3.1): flat is the high reading.
    let m = HandMapping::load(&out_file).unwrap();
    for (c, o) in m.outputs().iter().enumerate() {
        let OutputSource::Channel {
            model: BendModel::Linear(l),
            ..
        } = o.source()
        else {
            panic!()
        };
        let (flat, bent) = l.bounds();
        assert!(
            (flat - HI[c]).abs() < 1e-12 && (bent - LO[c]).abs() < 1e-12,
            "{:?}",
            l.bounds()
        );
    }
    // The calibrated mapping drives `map`.
    let (ok, out, err) = run(phalanx().args([
        "map",
        "--profile",
        "inmoov",
        "--mapping",
        path(&out_file),
        "--replay",
        path(&s),
        "--fast",
        "--dry-run",
        "--frames",
        "3",
    ]));
    assert!(ok, "{err}");
    assert_eq!(out.lines().count(), 3);
}

#[test]
fn calibrate_asks_to_confirm_and_can_redo_or_quit() {
    let d = dir("calibrate-ask");
    let (s, out_file) = (d.join("s.csv"), d.join("hand.json"));
    session(&s, &INMOOV, 500, inmoov_sweep);
    let args = [
        "calibrate",
        "--profile",
        "inmoov",
        "--replay",
        path(&s),
        "--fast",
        "--seconds",
        "1.5",
        "--out",
        path(&out_file),
    ];
    // Enter, redo, Enter, yes.
    let (ok, _, err) = run(phalanx().args(args).write_stdin("\nr\n\ny\n"));
    assert!(ok, "{err}");
    assert_eq!(err.matches("keep this calibration?").count(), 2, "{err}");
    assert!(err.contains("round 2"), "{err}");
    assert!(out_file.exists());
    std::fs::remove_file(&out_file).unwrap();
    let (ok, _, err) = run(phalanx().args(args).write_stdin("\nq\n"));
    assert!(!ok);
    assert!(err.contains("abandoned"), "{err}");
    assert!(!out_file.exists(), "nothing written on quit");
    let (ok, _, err) = run(phalanx().args(args).write_stdin(""));
    assert!(!ok);
    assert!(err.contains("--yes"), "{err}");
    // A glove whose thumb never moves: every round is refused.
    let still = d.join("still.csv");
    session(&still, &INMOOV, 500, |t, c| {
        if c == 0 { 0.5 } else { inmoov_sweep(t, c) }
    });
    let (ok, _, err) = run(phalanx().args([
        "calibrate",
        "--profile",
        "inmoov",
        "--replay",
        path(&still),
        "--fast",
        "--yes",
        "--seconds",
        "1",
        "--out",
        path(&out_file),
    ]));
    assert!(!ok);
    assert!(err.contains("\"thumb\" moved over 0"), "{err}");
}

#[test]
fn calibrate_fits_the_telesar_ok_sign() {
    const CHANNELS: [&str; 14] = phalanx::sensors::presets::telesar::CHANNELS;
    let d = dir("calibrate-telesar");
    let (s, out_file) = (d.join("s.csv"), d.join("telesar.json"));
    // 0-5.3 s: every sensor sweeps 1.0-2.4 V (section 2.1 of the TELESAR V paper); then
    // 1.5 s open hand (1.0 V), then 1.5 s OK sign, the index middle
    // sensor at 1.7 V: a normalised 0.5 by Eq. (1).
    session(&s, &CHANNELS, 415, |t, c| {
        if t < 5.3 {
            1.0 + 1.4 * (0.5 - 0.5 * (std::f64::consts::PI * t).cos())
        } else if t < 6.8 || c != 4 {
            1.0
        } else {
            1.7
        }
    });
    let (ok, out, err) = run(phalanx().args([
        "calibrate",
        "--profile",
        "telesar",
        "--replay",
        path(&s),
        "--fast",
        "--yes",
        "--seconds",
        "5",
        "--settle-seconds",
        "0.25",
        "--out",
        path(&out_file),
        "--json",
    ]));
    assert!(ok, "{err}");
    let v = json(&out);
    assert_eq!(v["channels"].as_array().unwrap().len(), 14);
    assert_eq!(
        (
            v["channels"][4]["min"].as_f64(),
            v["channels"][4]["max"].as_f64()
        ),
        (Some(1.0), Some(2.4))
    );
    // Eq. (4): θ = A + B·asin(n); open (n = 0) at 0 and the OK sign
    // (n = 0.5) at 65° give A = 0, B = 65° / 30° (radians per radian).
    let fit = &v["ok_sign"][0];
    assert_eq!(fit["output"], "J7");
    assert!(fit["a"].as_f64().unwrap().abs() < 1e-9, "{fit}");
    assert!(
        (fit["b"].as_f64().unwrap() - 65.0 / 30.0).abs() < 1e-9,
        "{fit}"
    );
    let m = HandMapping::load(&out_file).unwrap();
    assert!(m.calibration().is_some());
    // An OK-sign angle for an output without an arcsin model is refused.
    let (ok, _, err) = run(phalanx().args([
        "calibrate",
        "--profile",
        "telesar",
        "--replay",
        path(&s),
        "--fast",
        "--yes",
        "--ok-sign",
        "index distal=40",
        "--out",
        path(&out_file),
    ]));
    assert!(!ok);
    assert!(err.contains("index distal"), "{err}");
}

#[test]
fn train_fits_a_network_and_saves_it() {
    let d = dir("train");
    let (data, net) = (d.join("data.csv"), d.join("net.json"));
    let mut text = String::from("x,noise,y\n");
    for k in 0..40 {
        let x = f64::from(k) / 39.0;
        text.push_str(&format!("{x},{},{}\n", (k % 3) as f64, (3.0 * x).sin()));
    }
    std::fs::write(&data, text).unwrap();
    let (ok, out, err) = run(phalanx().args([
        "train",
        "--data",
        path(&data),
        "--inputs",
        "x",
        "--outputs",
        "y",
        "--hidden",
        "6",
        "--split",
        "all",
        "--epochs",
        "300",
        "--out",
        path(&net),
        "--json",
    ]));
    assert!(ok, "{err}");
    let v = json(&out);
    assert!(v["all"]["r"].as_f64().unwrap() > 0.999, "{v}");
    assert!(v["epochs"].as_u64().unwrap() <= 300);
    let r = Regressor::load(&net).unwrap();
    let y = r.predict(&[0.5]).unwrap()[0];
    assert!((y - 1.5f64.sin()).abs() < 0.02, "{y}");
    // A validation split and the backprop trainer run too.
    let (ok, out, err) = run(phalanx().args([
        "train",
        "--data",
        path(&data),
        "--inputs",
        "x",
        "--outputs",
        "y",
        "--trainer",
        "backprop",
        "--epochs",
        "50",
        "--out",
        path(&net),
    ]));
    assert!(ok, "{err}");
    assert!(out.contains("validation") && out.contains("test"), "{out}");
    // Errors name what is wrong.
    let (ok, _, err) = run(phalanx().args([
        "train",
        "--data",
        path(&data),
        "--inputs",
        "nope",
        "--outputs",
        "y",
        "--out",
        path(&net),
    ]));
    assert!(!ok);
    assert!(err.contains("nope"), "{err}");
    let (ok, _, err) = run(phalanx().args([
        "train",
        "--data",
        path(&data),
        "--inputs",
        "x",
        "--outputs",
        "y",
        "--trainer",
        "sgd",
        "--out",
        path(&net),
    ]));
    assert!(!ok);
    assert!(err.contains("sgd"), "{err}");
}

#[test]
fn kb_exports_adds_predicts_and_reports_leave_one_out() {
    let d = dir("kb");
    let kb = d.join("kb.csv");
    let (ok, _, err) = run(phalanx().args(["kb", "export", "--out", path(&kb)]));
    assert!(ok, "{err}");
    let (ok, out, err) = run(phalanx().args([
        "kb",
        "add",
        "--kb",
        path(&kb),
        "--label",
        "drum",
        "--shape",
        "cylinder",
        "--diameter",
        "300",
        "--height",
        "300",
        "--location",
        "20",
        "--pattern",
        "10,20,30,40,50",
        "--json",
    ]));
    assert!(ok, "{err}");
    assert_eq!(json(&out)["records"], 29, "Appendix C's 28 and one more");
    // A 300 mm drum does not fit the InMoov grasp space: said, not refused.
    assert!(err.contains("outside the grasp space"), "{err}");
    let (ok, out, err) = run(phalanx().args([
        "kb",
        "predict",
        "--kb",
        path(&kb),
        "--k",
        "1",
        "--diameter",
        "300",
        "--height",
        "300",
        "--location",
        "20",
        "--json",
    ]));
    assert!(ok, "{err}");
    let v = json(&out);
    for (f, want) in [
        ("thumb", 10.0),
        ("index", 20.0),
        ("middle", 30.0),
        ("ring", 40.0),
        ("little", 50.0),
    ] {
        assert_eq!(v["deg"][f].as_f64(), Some(want), "{v}");
    }
    assert_eq!(v["extrapolated"], false);
    // Far outside the sizes of the base: flagged.
    let (ok, out, _) = run(phalanx().args([
        "kb",
        "predict",
        "--diameter",
        "900",
        "--height",
        "10",
        "--location",
        "1",
    ]));
    assert!(ok);
    assert!(out.contains("outside the sizes"), "{out}");
    let (ok, out, err) = run(phalanx().args(["kb", "loo", "--json"]));
    assert!(ok, "{err}");
    let v = json(&out);
    assert_eq!(v["records"], 28);
    for f in v["fingers"].as_array().unwrap() {
        assert!(f["within"].as_u64().unwrap() <= 28 && f["mean_abs_deg"].as_f64().unwrap() >= 0.0);
    }
    // Bad patterns are refused and leave the file as it was.
    let before = std::fs::read_to_string(&kb).unwrap();
    for pattern in ["10,20,30,40", "10,20,30,40,500", "10,20,nan,40,50"] {
        let (ok, _, err) = run(phalanx().args([
            "kb",
            "add",
            "--kb",
            path(&kb),
            "--label",
            "bad",
            "--diameter",
            "1",
            "--height",
            "1",
            "--location",
            "1",
            "--pattern",
            pattern,
        ]));
        assert!(!ok, "{pattern}");
        assert!(
            err.contains("pattern") || err.contains("servo"),
            "{pattern}: {err}"
        );
    }
    assert_eq!(std::fs::read_to_string(&kb).unwrap(), before);
}

#[test]
fn fk_names_the_presets_it_knows() {
    let (ok, _, err) = run(phalanx().args(["fk", "--preset", "thumb", "--q", "0,0,0"]));
    assert!(!ok);
    assert!(
        err.contains("--preset \"thumb\": one of robotic-thumb, robotic-finger, ur5"),
        "{err}"
    );
}

#[test]
fn fk_and_ik_of_the_robotic_thumb() {
    // Table 1 of the extra-fingers paper: links of 25, 75 and 116 mm; stretched out, the tip
    // is 0.216 m along x.
    let (ok, out, err) =
        run(phalanx().args(["fk", "--preset", "robotic-thumb", "--q", "0,0,0", "--json"]));
    assert!(ok, "{err}");
    let p = json(&out)["position_m"].clone();
    assert!((p[0].as_f64().unwrap() - 0.216).abs() < 1e-12, "{p}");
    let (ok, out, _) = run(phalanx().args([
        "fk",
        "--preset",
        "robotic-thumb",
        "--q",
        "0.2,0.6,0.9",
        "--json",
    ]));
    assert!(ok);
    let target = json(&out)["position_m"].clone();
    let t: Vec<String> = (0..3)
        .map(|i| target[i].as_f64().unwrap().to_string())
        .collect();
    let (ok, out, err) = run(phalanx().args([
        "ik",
        "--preset",
        "robotic-thumb",
        "--target",
        &t.join(","),
        "--start",
        "0.1,0.5,0.5",
        "--json",
    ]));
    assert!(ok, "{err}");
    let v = json(&out);
    assert_eq!(v["status"], "Converged");
    // The joints found reach the target.
    let q: Vec<String> = v["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().to_string())
        .collect();
    let (_, out, _) = run(phalanx().args([
        "fk",
        "--preset",
        "robotic-thumb",
        "--q",
        &q.join(","),
        "--json",
    ]));
    let reached = json(&out)["position_m"].clone();
    for i in 0..3 {
        assert!((reached[i].as_f64().unwrap() - target[i].as_f64().unwrap()).abs() < 1e-4);
    }
    // Out of reach: the closest joints, and a failing status.
    let (ok, out, err) =
        run(phalanx().args(["ik", "--preset", "robotic-thumb", "--target", "1,1,1"]));
    assert!(!ok);
    assert!(
        out.contains("q = ") && err.contains("not reached"),
        "{out}{err}"
    );
    // The same chain from a URDF file, root to tool.
    let d = dir("urdf");
    let urdf = d.join("thumb.urdf");
    phalanx::presets::extra_fingers::robotic_thumb()
        .save_urdf(&urdf, "thumb")
        .unwrap();
    let (ok, out, err) = run(phalanx().args([
        "fk",
        "--urdf",
        path(&urdf),
        "--root",
        "world",
        "--tip",
        "tool",
        "--q",
        "0,0,0",
        "--json",
    ]));
    assert!(ok, "{err}");
    let p = json(&out)["position_m"].clone();
    assert!((p[0].as_f64().unwrap() - 0.216).abs() < 1e-12, "{p}");
    let (ok, _, err) = run(phalanx().args([
        "fk",
        "--urdf",
        path(&urdf),
        "--root",
        "world",
        "--tip",
        "nowhere",
        "--q",
        "0,0,0",
    ]));
    assert!(!ok);
    assert!(err.contains("nowhere"), "{err}");
    // Degrees in and out.
    let (ok, out, _) =
        run(phalanx().args(["fk", "--preset", "robotic-thumb", "--deg", "--q", "0,0,0"]));
    assert!(ok && out.contains("0.216000"), "{out}");
    // Errors.
    for (args, needle) in [
        (
            vec!["fk", "--preset", "robotic-thumb", "--q", "0,0"],
            "length",
        ),
        (
            vec!["fk", "--preset", "robotic-thumb", "--q", "0,nan,0"],
            "not finite",
        ),
        (vec!["fk", "--preset", "hand", "--q", "0"], "robotic-thumb"),
        (vec!["fk", "--q", "0"], "--preset"),
        (
            vec!["ik", "--preset", "robotic-thumb", "--target", "1,1"],
            "three",
        ),
        (
            vec!["ik", "--preset", "robotic-thumb", "--target", "1e300,0,0"],
            "target",
        ),
    ] {
        let (ok, _, err) = run(phalanx().args(&args));
        assert!(!ok, "{args:?}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn simulate_glove_rejects_bad_rates() {
    for rate in ["0", "-5", "nan", "1e9"] {
        let rate = format!("--rate={rate}");
        let (ok, _, err) = run(phalanx().args(["simulate-glove", "--profile", "inmoov", &rate]));
        assert!(!ok, "{rate}");
        assert!(err.contains("--rate"), "{rate}: {err}");
    }
}

/// `phalanx retarget` on dex-retargeting's Allegro config and 30 frames of
/// the shared sequence, two of them made unreadable: one JSON line per
/// frame with all 16 joints, inside the limits the URDF states.
#[test]
fn retarget_prints_one_line_of_joints_per_frame() {
    let root = hands::crates();
    let (config, urdf_dir) = hands::allegro();
    let text =
        std::fs::read_to_string(root.join("retarget/tests/data/human_hand_right_a.csv")).unwrap();
    // The header and the first 30 frames.
    let mut lines: Vec<String> = text.lines().take(31).map(str::to_string).collect();
    lines[10] = "not,a,frame".into();
    // One number too many is as lost as one too few.
    lines[12].push_str(",0.5");
    let d = dir("retarget");
    let keypoints = d.join("keypoints.csv");
    std::fs::write(&keypoints, lines.join("\n")).unwrap();
    let (ok, out, err) = run(phalanx().args([
        "retarget",
        "--config",
        path(&config),
        "--urdf-dir",
        path(&urdf_dir),
        "--keypoints",
        path(&keypoints),
    ]));
    assert!(ok, "{err}");
    assert!(err.contains("30 frames") && err.contains("2 held"), "{err}");
    // The limits, read from the URDF text.
    let urdf =
        std::fs::read_to_string(urdf_dir.join("allegro_hand/allegro_hand_right.urdf")).unwrap();
    let limit = |joint: &str| -> (f64, f64) {
        let at = urdf.find(&format!("<joint name=\"{joint}\"")).unwrap();
        let l = &urdf[at..][urdf[at..].find("<limit").unwrap()..];
        let value = |key: &str| -> f64 {
            let s = &l[l.find(&format!("{key}=\"")).unwrap() + key.len() + 2..];
            s[..s.find('"').unwrap()].parse().unwrap()
        };
        (value("lower"), value("upper"))
    };
    let rows: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 30);
    for row in &rows {
        let names = row["names"].as_array().unwrap();
        let positions = row["positions"].as_array().unwrap();
        assert_eq!((names.len(), positions.len()), (16, 16));
        for (n, p) in names.iter().zip(positions) {
            let (lo, hi) = limit(n.as_str().unwrap());
            let p = p.as_f64().unwrap();
            assert!(lo <= p && p <= hi, "{n} = {p} outside [{lo}, {hi}]");
        }
    }
    // The held frame repeats the one before it; the hand moves over the run.
    assert_eq!(rows[9]["positions"], rows[8]["positions"]);
    assert_ne!(rows[0]["positions"], rows[29]["positions"]);
    let (ok, _, err) = run(phalanx().args([
        "retarget",
        "--config",
        path(&d.join("missing.yml")),
        "--urdf-dir",
        path(&urdf_dir),
        "--keypoints",
        path(&keypoints),
    ]));
    assert!(!ok && err.contains("missing.yml"), "{err}");
}

/// Live retargeting reads a calibrated mapping when given one (here one
/// that does not exist, named in the error), and asks for --servo-port or
/// --dry-run.
#[test]
fn live_retargeting_reads_the_mapping_it_is_given() {
    let (config, urdf_dir) = hands::allegro();
    let d = dir("retarget-mapping");
    let common = [
        "retarget",
        "--config",
        path(&config),
        "--urdf-dir",
        path(&urdf_dir),
        "--profile",
        "inmoov",
        "--replay",
        "no-session.csv",
    ];
    let missing = d.join("no-such-mapping.json");
    let (ok, _, err) = run(phalanx()
        .args(common)
        .args(["--dry-run", "--mapping", path(&missing)]));
    assert!(!ok && err.contains("no-such-mapping.json"), "{err}");
    let (ok, _, err) = run(phalanx().args(common));
    assert!(!ok && err.contains("--dry-run"), "{err}");
}

#[test]
fn retarget_smooths_the_joints_with_a_one_euro_filter() {
    let root = hands::crates();
    let (config, urdf_dir) = hands::allegro();
    let text =
        std::fs::read_to_string(root.join("retarget/tests/data/human_hand_right_a.csv")).unwrap();
    let d = dir("retarget-filter");
    let keypoints = d.join("keypoints.csv");
    std::fs::write(
        &keypoints,
        text.lines().take(31).collect::<Vec<_>>().join("\n"),
    )
    .unwrap();
    let common = [
        "retarget",
        "--config",
        path(&config),
        "--urdf-dir",
        path(&urdf_dir),
        "--keypoints",
        path(&keypoints),
        // No wall-clock budget: both runs solve each frame alike.
        "--budget-ms",
        "0",
    ];
    let rows = |extra: &[&str]| -> Vec<Vec<f64>> {
        let (ok, out, err) = run(phalanx().args(common).args(extra));
        assert!(ok, "{err}");
        out.lines()
            .map(|l| {
                let row: serde_json::Value = serde_json::from_str(l).unwrap();
                let p = row["positions"].as_array().unwrap();
                p.iter().map(|v| v.as_f64().unwrap()).collect()
            })
            .collect()
    };
    let plain = rows(&[]);
    let smooth = rows(&["--one-euro", "0.5,0", "--frame-rate", "30"]);
    assert_eq!((plain.len(), smooth.len()), (30, 30));
    // With no speed gain the filter is a first-order low-pass at 0.5 Hz:
    // at 30 frames a second each output moves 1 / (1 + 30 / π) of the
    // way to the frame's own answer.
    let alpha = 1.0 / (1.0 + 30.0 / std::f64::consts::PI);
    let mut y = plain[0].clone();
    for (k, (x, got)) in plain.iter().zip(&smooth).enumerate() {
        if k > 0 {
            for (y, x) in y.iter_mut().zip(x) {
                *y += alpha * (x - *y);
            }
        }
        for (a, b) in y.iter().zip(got) {
            assert!((a - b).abs() < 1e-9, "frame {k}: {b}, not {a}");
        }
    }
    assert_ne!(plain[29], smooth[29]);
    let (ok, _, err) = run(phalanx().args(common).args(["--one-euro", "0,0.5"]));
    assert!(!ok && err.contains("min_cutoff_hz"), "{err}");
}

/// `phalanx fk --json` of `q` on the Panda: the pose as a rotation and a
/// translation.
fn panda_fk(q: &str) -> phalanx::na::Isometry3<f64> {
    let urdf = panda_urdf();
    let (ok, out, err) = run(phalanx().args([
        "fk",
        "--urdf",
        path(&urdf),
        "--base",
        "panda_link0",
        "--tip",
        "panda_hand_tcp",
        "--q",
        q,
        "--json",
    ]));
    assert!(ok, "{err}");
    let v = json(&out);
    let n = |key: &str, i: usize| v[key][i].as_f64().unwrap();
    phalanx::na::Isometry3::from_parts(
        phalanx::na::Translation3::new(n("position_m", 0), n("position_m", 1), n("position_m", 2)),
        phalanx::na::UnitQuaternion::from_euler_angles(
            n("rpy_rad", 0),
            n("rpy_rad", 1),
            n("rpy_rad", 2),
        ),
    )
}

fn panda_urdf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../kinematics/tests/data/arms/panda/panda.urdf")
}

fn pose_text(p: &phalanx::na::Isometry3<f64>) -> String {
    let (t, q) = (p.translation.vector, p.rotation.quaternion());
    format!("{},{},{},{},{},{},{}", t.x, t.y, t.z, q.i, q.j, q.k, q.w)
}

#[test]
fn ik_reaches_a_panda_pose_and_a_batch_of_them() {
    let urdf = panda_urdf();
    let chain = [
        "--urdf",
        path(&urdf),
        "--base",
        "panda_link0",
        "--tip",
        "panda_hand_tcp",
    ];
    let goal = panda_fk("0.3,-0.5,0.2,-2,0.4,1.9,0.5");
    let (ok, out, err) = run(phalanx().arg("ik").args(chain).args([
        "--pose",
        &pose_text(&goal),
        "--budget-ms",
        "2000",
        "--json",
    ]));
    assert!(ok, "{err}");
    let v = json(&out);
    assert_eq!(v["status"], "Converged", "{v}");
    let names: Vec<&str> = v["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        (1..=7)
            .map(|k| format!("panda_joint{k}"))
            .collect::<Vec<_>>()
    );
    assert!(v["micros"].as_f64().unwrap() > 0.0);
    let q: Vec<String> = v["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.to_string())
        .collect();
    let got = panda_fk(&q.join(","));
    let d = got.translation.vector - goal.translation.vector;
    assert!(d.iter().all(|e| e.abs() <= 1e-5), "{d}");
    assert!((got.rotation.inverse() * goal.rotation).angle() <= 1e-5);
    assert!(v["position_error_m"].as_f64().unwrap() <= 1e-5);
    assert!(v["rotation_error_rad"].as_f64().unwrap() <= 1e-5);
    // A batch: that pose, one out of reach, one whose quaternion is not
    // a rotation and one that is not numbers. Every row has its line and
    // the command fails, saying how many were missed.
    let d = dir("ik-batch");
    let file = d.join("poses.csv");
    std::fs::write(
        &file,
        format!(
            "x,y,z,qx,qy,qz,qw\n{}\n3,3,3,0,0,0,1\n0.4,0.1,0.5,1,1,0,0\nnope\n",
            pose_text(&goal)
        ),
    )
    .unwrap();
    let (ok, out, err) = run(phalanx().arg("ik").args(chain).args([
        "--poses",
        path(&file),
        "--budget-ms",
        "100",
        "--json",
    ]));
    assert!(!ok);
    let rows: Vec<serde_json::Value> = out.lines().map(json).collect();
    let statuses: Vec<&str> = rows.iter().map(|r| r["status"].as_str().unwrap()).collect();
    // Out of reach, the restarts end by time or by count, as the machine
    // allows (a release build runs all 10 000 attempts, the best of which
    // stalled); never as reached.
    assert!(
        matches!(statuses[1], "MaxTime" | "Unreachable" | "Stalled"),
        "{out}"
    );
    assert_eq!(
        [statuses[0], statuses[2], statuses[3]],
        ["Converged", "InvalidTarget", "InvalidTarget"],
        "{out}"
    );
    assert!(
        rows[1]["position_error_m"].as_f64().unwrap() > 2.0,
        "{}",
        rows[1]
    );
    assert!(
        rows[2]["error"].as_str().unwrap().contains("line 4"),
        "{}",
        rows[2]
    );
    assert!(
        err.contains("1 of 4 targets reached") && err.contains("3 targets not reached"),
        "{err}"
    );
    let (ok, _, err) = run(phalanx().arg("ik").args(chain).args(["--pose", "1,2,3"]));
    assert!(!ok && err.contains("seven numbers"), "{err}");
}

#[test]
fn ik_prefers_the_solution_nearest_its_seed_when_asked() {
    let urdf = panda_urdf();
    let goal = panda_fk("0.3,-0.5,0.2,-2,0.4,1.9,0.5");
    let seed = "-1,0.5,1,-1,1,2,-1";
    let answer = |prefer: &str| -> Vec<f64> {
        let (ok, out, err) = run(phalanx().args([
            "ik",
            "--urdf",
            path(&urdf),
            "--base",
            "panda_link0",
            "--tip",
            "panda_hand_tcp",
            "--pose",
            &pose_text(&goal),
            "--seed",
            seed,
            "--budget-ms",
            "200",
            "--prefer",
            prefer,
            "--json",
        ]));
        assert!(ok, "{prefer}: {err}");
        let v = json(&out);
        assert_eq!(v["status"], "Converged", "{prefer}: {v}");
        v["positions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let seed: Vec<f64> = seed.split(',').map(|v| v.parse().unwrap()).collect();
    let distance = |q: &[f64]| {
        q.iter()
            .zip(&seed)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
    };
    // The search of `closest` starts with the first answer and keeps
    // looking, so it is never farther.
    let (first, closest) = (answer("first"), answer("closest"));
    assert!(
        distance(&closest) <= distance(&first) + 1e-9,
        "{first:?} {closest:?}"
    );
    answer("manipulability");
    let (ok, _, err) = run(phalanx().args([
        "ik",
        "--preset",
        "ur5",
        "--target",
        "0.4,0.1,0.3",
        "--prefer",
        "nearest",
    ]));
    assert!(!ok && err.contains("closest"), "{err}");
}

/// An arm the tool has not seen, with continuous joints: the UR5 with
/// every joint unlimited, through the batch form, as an independent check
/// runs it. Its answers reach every target, and a chain to a link the URDF
/// lacks is refused by name.
#[test]
fn ik_batches_reach_an_arm_with_continuous_joints() {
    use phalanx::kinematics::SerialChain;
    let ur5 = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../kinematics/tests/data/arms/ur5/ur5_robot.urdf");
    let d = dir("ik-continuous");
    let urdf = d.join("ur5_continuous.urdf");
    let text = std::fs::read_to_string(&ur5).unwrap();
    assert_eq!(text.matches("type=\"revolute\"").count(), 6);
    std::fs::write(
        &urdf,
        text.replace("type=\"revolute\"", "type=\"continuous\""),
    )
    .unwrap();
    let chain = SerialChain::from_urdf_file(&ur5, "base_link", "tool0").unwrap();
    let mut rows = String::from("x,y,z,qx,qy,qz,qw\n");
    let mut rng = phalanx::math::SplitMix64::new(3);
    for _ in 0..20 {
        let q: Vec<f64> = (0..6).map(|_| 6.0 * rng.uniform() - 3.0).collect();
        rows += &pose_text(&chain.fk(&q).unwrap());
        rows.push('\n');
    }
    let poses = d.join("poses.csv");
    std::fs::write(&poses, rows).unwrap();
    let args = |tip: &str| {
        [
            "ik".to_string(),
            "--urdf".into(),
            urdf.to_str().unwrap().into(),
            "--base".into(),
            "base_link".into(),
            "--tip".into(),
            tip.into(),
            "--poses".into(),
            poses.to_str().unwrap().into(),
            // A debug build on a loaded machine: the answer, not the time,
            // is what this checks.
            "--budget-ms".into(),
            "2000".into(),
            "--json".into(),
        ]
    };
    let (ok, out, err) = run(phalanx().args(args("tool0")));
    assert!(ok, "{err}");
    assert!(err.contains("20 of 20 targets reached"), "{err}");
    for line in out.lines() {
        let v = json(line);
        assert_eq!(v["status"], "Converged", "{v}");
        assert!(v["position_error_m"].as_f64().unwrap() <= 1e-5);
    }
    let (ok, _, err) = run(phalanx().args(args("tool9")));
    assert!(!ok && err.contains("tool9"), "{err}");
}

/// Prismatic and mimic joints through the same batch form: the Panda to
/// its left finger (seven revolute joints and the finger's slide), and
/// the Panda with its seventh joint made to follow the fifth (six values
/// move seven joints). Targets come from FK of random joints within the
/// limits; every answer reaches its target, and the names are the
/// chain's independent joints. The right finger mimics the left, which
/// is not on its chain: refused, naming both.
#[test]
fn ik_batches_reach_arms_with_prismatic_and_mimic_joints() {
    use phalanx::kinematics::SerialChain;
    let text = std::fs::read_to_string(panda_urdf()).unwrap();
    let d = dir("ik-prismatic-mimic");
    let seventh = "<child link=\"panda_link7\"/>";
    assert_eq!(text.matches(seventh).count(), 1);
    let mimic = d.join("panda_mimic.urdf");
    std::fs::write(
        &mimic,
        text.replace(
            seventh,
            &format!("{seventh}<mimic joint=\"panda_joint5\" multiplier=\"0.5\" offset=\"0.2\"/>"),
        ),
    )
    .unwrap();
    let cases = [
        (panda_urdf(), "panda_leftfinger", 8, "panda_finger_joint1"),
        (mimic, "panda_hand_tcp", 6, "panda_joint6"),
    ];
    for (n, (urdf, tip, dof, last)) in cases.iter().enumerate() {
        let chain = SerialChain::from_urdf_file(urdf, "panda_link0", tip).unwrap();
        assert_eq!(chain.dof(), *dof);
        let mut rows = String::from("x,y,z,qx,qy,qz,qw\n");
        let mut rng = phalanx::math::SplitMix64::new(n as u64 + 1);
        for _ in 0..10 {
            let q: Vec<f64> = chain
                .variable_limits()
                .iter()
                .map(|(lo, hi)| lo + rng.uniform() * (hi - lo))
                .collect();
            rows += &pose_text(&chain.fk(&q).unwrap());
            rows.push('\n');
        }
        let poses = d.join(format!("poses{n}.csv"));
        std::fs::write(&poses, rows).unwrap();
        let (ok, out, err) = run(phalanx().args([
            "ik",
            "--urdf",
            path(urdf),
            "--base",
            "panda_link0",
            "--tip",
            tip,
            "--poses",
            path(&poses),
            "--budget-ms",
            "2000",
            "--json",
        ]));
        assert!(
            ok && err.contains("10 of 10 targets reached"),
            "{tip}: {err}"
        );
        for line in out.lines() {
            let v = json(line);
            assert_eq!(v["status"], "Converged", "{v}");
            let names = v["names"].as_array().unwrap();
            assert_eq!((names.len(), names[dof - 1].as_str()), (*dof, Some(*last)));
            assert!(v["position_error_m"].as_f64().unwrap() <= 1e-5);
            assert!(v["rotation_error_rad"].as_f64().unwrap() <= 1e-5);
        }
    }
    let (ok, _, err) = run(phalanx().args([
        "ik",
        "--urdf",
        path(&panda_urdf()),
        "--base",
        "panda_link0",
        "--tip",
        "panda_rightfinger",
        "--pose",
        "0.3,0,0.5,1,0,0,0",
    ]));
    assert!(
        !ok && err.contains("panda_finger_joint2") && err.contains("panda_finger_joint1"),
        "{err}"
    );
}

#[test]
fn haptics_need_an_opengloves_glove_and_a_sane_object() {
    let d = dir("haptics");
    let s = d.join("s.csv");
    session(
        &s,
        &["thumb", "index", "middle", "ring", "little"],
        5,
        inmoov_sweep,
    );
    let (ok, _, err) = run(phalanx()
        .args(["map", "--profile", "inmoov", "--dry-run", "--haptics"])
        .args(["--replay", path(&s)]));
    assert!(!ok);
    assert!(
        err.contains("OpenGloves alpha") && err.contains("delimited"),
        "{err}"
    );
    let (ok, _, err) = run(phalanx()
        .args(["map", "--profile", "lucidgloves", "--dry-run", "--haptics"])
        .args(["--touch-at", "NaN", "--replay", path(&s)]));
    assert!(!ok);
    assert!(err.contains("--touch-at NaN"), "{err}");
    let (ok, _, err) = run(phalanx()
        .args([
            "map",
            "--profile",
            "inmoov",
            "--dry-run",
            "--touch-at",
            "40",
        ])
        .args(["--replay", path(&s)]));
    assert!(!ok);
    assert!(err.contains("--haptics"), "{err}");
}
