//! `phalanx serve` as its users meet it: a real headless Chromium on the
//! page while a glove streams on a pseudo-terminal, raw WebSocket clients
//! that send what a page must not, and twenty pages at the glove's rate.
//! Screenshots of each state go to `target/console-screenshots/`.
//!
//! Needs Debian's `chromium` and `chromium-driver` (`.ci/run` installs
//! them); run with `cargo test -p phalanx-cli --features console --test
//! console`.

#![cfg(unix)]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[path = "support/board.rs"]
mod board;
#[path = "support/hands.rs"]
mod hands;
#[path = "support/webdriver.rs"]
mod webdriver;

use board::{first_line, simulated_glove};

use serde_json::{Value, json};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::Message;
use webdriver::{ARROW_RIGHT, Browser, END};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("phalanx-console-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn screenshots() -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/console-screenshots");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A running `phalanx serve`; killed when dropped.
struct Server {
    child: Child,
    url: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve(args: &[&str]) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args(["serve", "--listen", "127.0.0.1:0", "--json"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let first = first_line(&mut child);
    let v: Value = serde_json::from_str(&first).unwrap_or_else(|e| panic!("{e}: {first:?}"));
    let url = v["url"].as_str().unwrap().to_string();
    Server { child, url }
}

/// The InMoov glove with flex readings from 0.70 V (flat) to 0.20 V
/// (bent), wider than the preset's Table 3.3 bounds (0.62..0.36), so that a
/// calibration against it changes the mapping measurably.
fn wide_glove_profile(d: &Path) -> PathBuf {
    let path = d.join("wide.toml");
    let mut text = String::from(
        "format = \"phalanx-profile\"\nversion = 1\nname = \"wide glove\"\n\
         [glove]\nencoding = \"delimited\"\nchannels = [\"thumb\", \"index\", \"middle\", \"ring\", \"little\"]\n\
         reset_wait_ms = 0\n[hand]\npreset = \"inmoov\"\n[hand.linear_bounds]\n",
    );
    for f in ["thumb", "index", "middle", "ring", "little"] {
        text.push_str(&format!("\"{f} servo\" = [0.70, 0.20]\n"));
    }
    std::fs::write(&path, text).unwrap();
    path
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect()
}

#[test]
fn the_console_in_a_real_browser() {
    let d = dir("browser");
    let shots = screenshots();
    let link = d.join("glove");
    let profiles = d.join("profiles");
    let mut glove = simulated_glove(wide_glove_profile(&d).to_str().unwrap(), 50, &link, 120.0);
    let server = serve(&[
        "--profile",
        "inmoov",
        "--port",
        link.to_str().unwrap(),
        "--reset-wait-ms",
        "0",
        "--profiles",
        profiles.to_str().unwrap(),
    ]);
    let b = Browser::start(1280, 900);
    b.open(&server.url);
    let long = Duration::from_secs(15);
    b.wait_for("frames", "return window.phalanx.frames > 25", long);
    let hello = b.eval("return window.phalanx.hello");
    let outputs = hello["outputs"].as_array().unwrap().clone();
    assert_eq!(outputs.len(), 5);

    // The plots move with the glove, and the page draws above 30 fps.
    let raw0 = f64s(&b.eval("return window.phalanx.last.raw"));
    std::thread::sleep(Duration::from_millis(500));
    let raw1 = f64s(&b.eval("return window.phalanx.last.raw"));
    assert_ne!(raw0, raw1);
    assert!(raw1.iter().all(|v| (0.19..=0.71).contains(v)), "{raw1:?}");
    std::thread::sleep(Duration::from_millis(1500));
    let fps = b.eval("return window.phalanx.fps").as_f64().unwrap();
    assert!(fps > 30.0, "the page plots at {fps} fps");
    let rate = b
        .eval("return window.phalanx.last.rate_hz")
        .as_f64()
        .unwrap();
    assert!((45.0..=55.0).contains(&rate), "{rate} Hz");
    b.screenshot(&shots.join("1-glove-streaming.png"));

    // Manual: the index slider goes to its end and stops at its limit.
    b.click("#mode-manual");
    b.wait_for(
        "manual mode",
        "const s = window.phalanx.last; return s.mode === 'manual' && !s.handover",
        long,
    );
    let hi = outputs[1]["hi"].as_f64().unwrap();
    let pulse_hi = outputs[1]["pulse_us"][1].as_f64().unwrap();
    b.keys("#slider-1", END);
    b.wait_for(
        "the index at its limit",
        &format!("return window.phalanx.last.values[1] === {hi}"),
        long,
    );
    for _ in 0..5 {
        b.keys("#slider-1", ARROW_RIGHT);
    }
    std::thread::sleep(Duration::from_millis(300));
    let last = b.eval("return window.phalanx.last");
    assert_eq!(last["values"][1].as_f64().unwrap(), hi);
    assert!(last["pulse_us"][1].as_f64().unwrap() <= pulse_hi + 0.5);
    b.screenshot(&shots.join("2-manual-at-limit.png"));

    // To the network mode's grasp: no step of the hand-over faster than a
    // whole range in its second (both ends hold still, so that is all).
    b.click("#object option:nth-child(2)");
    b.wait_for(
        "the object",
        "return window.phalanx.last.object !== null",
        long,
    );
    b.eval("window.phalanx.log = []; return true");
    b.click("#mode-network");
    b.wait_for(
        "the hand-over to end",
        "const l = window.phalanx.log, e = l[l.length - 1]; return l.length > 3 && e.mode === 'network' && !e.handover",
        long,
    );
    let log = b.eval("return window.phalanx.log");
    let log = log.as_array().unwrap();
    let mut handing_over = 0;
    for pair in log.windows(2) {
        if !pair[1]["handover"].as_bool().unwrap() {
            continue;
        }
        handing_over += 1;
        let frames = pair[1]["frames"].as_u64().unwrap() - pair[0]["frames"].as_u64().unwrap();
        // 1 s for a whole range; a frame every 20 ms, one more of slack.
        let share = 0.02 * (frames + 1) as f64;
        for (k, o) in outputs.iter().enumerate() {
            let span = o["hi"].as_f64().unwrap() - o["lo"].as_f64().unwrap();
            let (a, c) = (
                pair[0]["values"][k].as_f64().unwrap(),
                pair[1]["values"][k].as_f64().unwrap(),
            );
            assert!(
                (a - c).abs() <= span * share + 1e-6,
                "output {k} jumped {a} → {c} over {frames} frames"
            );
        }
    }
    assert!(handing_over >= 20, "{handing_over} snapshots handing over");
    b.screenshot(&shots.join("3-network-grasp.png"));

    // The emergency stop in glove mode: one key, and the hand holds while
    // the glove moves.
    b.click("#mode-glove");
    b.wait_for(
        "glove mode",
        "const s = window.phalanx.last; return s.mode === 'glove' && !s.handover",
        long,
    );
    b.keys("body", " ");
    b.wait_for("the stop", "return window.phalanx.last.estop", long);
    let held = f64s(&b.eval("return window.phalanx.last.values"));
    let raw_before = f64s(&b.eval("return window.phalanx.last.raw"));
    std::thread::sleep(Duration::from_millis(1000));
    assert_eq!(f64s(&b.eval("return window.phalanx.last.values")), held);
    assert_ne!(f64s(&b.eval("return window.phalanx.last.raw")), raw_before);
    // Nothing but the release can be clicked while stopped (the buttons
    // once stayed live and only answered with an error).
    b.wait_for(
        "the other controls disabled",
        "return ['mode-manual', 'mode-network', 'object', 'cal-start', 'save', 'load']
           .every((id) => document.getElementById(id).disabled)
           && !document.getElementById('release').disabled",
        long,
    );
    assert_eq!(b.eval("return window.phalanx.last.mode"), json!("glove"));
    b.screenshot(&shots.join("4-emergency-stop.png"));
    b.click("#release");
    b.wait_for("the release", "return !window.phalanx.last.estop", long);

    // Calibration in the page: ranges, confirm, save a profile.
    b.click("#cal-start");
    b.wait_for(
        "recording",
        "const c = window.phalanx.last.calibration; return c !== null && c.step === 'ranges'",
        long,
    );
    // More than one open-close cycle of the simulated glove (2 s).
    std::thread::sleep(Duration::from_millis(2600));
    b.click("#cal-stop");
    b.wait_for(
        "the review",
        "const c = window.phalanx.last.calibration; return c !== null && c.step === 'review'",
        long,
    );
    let ranges = b.eval("return window.phalanx.last.calibration.ranges");
    for r in ranges.as_array().unwrap() {
        let (lo, hi) = (r["min"].as_f64().unwrap(), r["max"].as_f64().unwrap());
        assert!((lo - 0.20).abs() < 0.01 && (hi - 0.70).abs() < 0.01, "{r}");
    }
    assert!(b.text("#cal-ranges").contains("thumb"));
    b.screenshot(&shots.join("5-calibration-review.png"));
    b.click("#cal-confirm");
    // The panel says so (before, it went back to "press Calibrate" at once).
    b.wait_for(
        "the calibration applied",
        "const c = window.phalanx.last.calibration; return c !== null && c.step === 'done'
           && document.getElementById('cal-prompt').textContent.startsWith('calibrated')",
        long,
    );
    b.keys("#profile-name", "browser-hand");
    b.click("#save");
    b.wait_for(
        "the profile saved",
        "return window.phalanx.replies.some(r => r.type === 'saved')",
        long,
    );
    let saved = profiles.join("browser-hand.json");
    assert!(saved.exists());
    b.screenshot(&shots.join("6-profile-saved.png"));

    // `phalanx map` drives the hand with the saved profile: a reading half
    // way between the new bounds commands half of the thumb's range (the
    // preset's bounds would give 65 %).
    let session = d.join("half.csv");
    let names = ["thumb", "index", "middle", "ring", "little"].map(String::from);
    let mut r = phalanx::io::Recorder::create(&session, &names, &[], &[]).unwrap();
    r.record(Duration::ZERO, &[0.45; 5], &[], &[]).unwrap();
    r.sync().unwrap();
    drop(r);
    let out = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args([
            "map",
            "--profile",
            "inmoov",
            "--mapping",
            saved.to_str().unwrap(),
        ])
        .args(["--replay", session.to_str().unwrap(), "--fast", "--dry-run"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line: Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).lines().next().unwrap()).unwrap();
    let thumb_hi = outputs[0]["hi"].as_f64().unwrap();
    let thumb = line["deg"]["thumb servo"].as_f64().unwrap();
    assert!(
        (thumb / thumb_hi - 0.5).abs() < 0.03,
        "thumb {thumb} of {thumb_hi}"
    );

    // The glove unplugged: shown, and the hand holds.
    b.click("#mode-glove");
    b.wait_for(
        "glove mode",
        "const s = window.phalanx.last; return s.mode === 'glove' && !s.handover",
        long,
    );
    glove.kill().unwrap();
    glove.wait().unwrap();
    b.wait_for(
        "the unplugged glove",
        "return window.phalanx.last.glove === 'disconnected'",
        long,
    );
    let held = f64s(&b.eval("return window.phalanx.last.values"));
    std::thread::sleep(Duration::from_millis(800));
    assert_eq!(f64s(&b.eval("return window.phalanx.last.values")), held);
    assert!(b.text("#glove").contains("UNPLUGGED"));
    b.screenshot(&shots.join("7-glove-unplugged.png"));
}

/// A WebSocket client of `url`'s console, with extra request headers.
fn connect(
    url: &str,
    query: &str,
    headers: &[(&str, &str)],
) -> Result<
    tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>,
    tungstenite::Error,
> {
    use tungstenite::client::IntoClientRequest as _;
    let ws = url.replace("http://", "ws://") + "ws" + query;
    let mut request = ws.into_client_request().unwrap();
    for (k, v) in headers {
        request.headers_mut().insert(
            tungstenite::http::HeaderName::from_bytes(k.as_bytes()).unwrap(),
            v.parse().unwrap(),
        );
    }
    let (socket, _) = tungstenite::connect(request)?;
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = socket.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    }
    Ok(socket)
}

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

/// The next JSON message of a given type, skipping others (bounded).
fn next_of(ws: &mut Socket, kind: &str) -> Value {
    for _ in 0..500 {
        if let Message::Text(t) = ws.read().unwrap() {
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            if v["type"] == kind {
                return v;
            }
        }
    }
    panic!("no {kind} message in 500");
}

/// Sends `request` `n` times at once and reads until each has its one
/// answer (bounded); returns the error messages among them.
fn answers_to(ws: &mut Socket, request: &str, n: usize) -> Vec<String> {
    for _ in 0..n {
        ws.send(Message::text(request.to_string())).unwrap();
    }
    let (mut answers, mut errors) = (0, Vec::new());
    for _ in 0..20 * n + 500 {
        if answers == n {
            return errors;
        }
        if let Message::Text(t) = ws.read().unwrap() {
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            match v["type"].as_str() {
                Some("frame" | "hello") => {}
                Some("error") => {
                    errors.push(v["message"].as_str().unwrap().to_string());
                    answers += 1;
                }
                _ => answers += 1,
            }
        }
    }
    panic!("{answers} answers to {n} requests");
}

/// Whether the server ends `ws` within `time` (a close or an error after
/// what was on its way), reading a million messages at most.
fn ends_within<S: Read + Write>(ws: &mut tungstenite::WebSocket<S>, time: Duration) -> bool {
    let until = Instant::now() + time;
    for _ in 0..1_000_000 {
        if Instant::now() >= until {
            return false;
        }
        if let Ok(Message::Close(_)) | Err(_) = ws.read() {
            return true;
        }
    }
    false
}

fn http_status(url: &str, path: &str) -> u16 {
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    let mut s = TcpStream::connect(host).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut answer = String::new();
    s.read_to_string(&mut answer).unwrap();
    answer.split(' ').nth(1).unwrap().parse().unwrap()
}

/// With a retarget config the page's 3-D view draws the Allegro hand as
/// its tree of links (one segment per link below the root), from FK of
/// the joints retargeted from the simulated glove, and it moves with it.
#[test]
fn the_page_draws_a_urdf_hand_retargeted_from_the_glove() {
    let (config, urdf_dir) = hands::allegro();
    let d = dir("robot");
    let profiles = d.join("profiles");
    let server = serve(&[
        "--profile",
        "inmoov",
        "--simulate",
        "--profiles",
        profiles.to_str().unwrap(),
        "--retarget-config",
        config.to_str().unwrap(),
        "--urdf-dir",
        urdf_dir.to_str().unwrap(),
    ]);
    let tree = phalanx::kinematics::KinematicTree::from_urdf_file(
        urdf_dir.join("allegro_hand/allegro_hand_right.urdf"),
    )
    .unwrap();
    let b = Browser::start(1280, 900);
    b.open(&server.url);
    let long = Duration::from_secs(15);
    b.wait_for(
        "the robot drawn",
        "return window.phalanx.robotSegments > 0",
        long,
    );
    let hello = b.eval("return window.phalanx.hello.robot");
    let links: Vec<&str> = hello["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert_eq!(links, tree.link_names().collect::<Vec<_>>());
    let segments = b
        .eval("return window.phalanx.robotSegments")
        .as_u64()
        .unwrap();
    assert_eq!(segments as usize, tree.link_count() - 1);
    let positions =
        |v: &Value| -> Vec<f64> { v.as_array().unwrap().iter().flat_map(f64s).collect() };
    let first = positions(&b.eval("return window.phalanx.last.robot"));
    assert_eq!(first.len(), 3 * tree.link_count());
    assert!(
        first.iter().all(|v| v.is_finite() && v.abs() < 1.0),
        "{first:?}"
    );
    // The simulated glove moves, and the fingertips with it.
    let tip = 3 * tree.link_index("link_3.0_tip").unwrap();
    let mut moved = 0.0f64;
    for _ in 0..30 {
        std::thread::sleep(Duration::from_millis(100));
        let now = positions(&b.eval("return window.phalanx.last.robot"));
        let d = (0..3)
            .map(|k| (now[tip + k] - first[tip + k]).powi(2))
            .sum::<f64>()
            .sqrt();
        moved = moved.max(d);
    }
    assert!(moved > 0.01, "the index tip moved {moved} m");
    b.screenshot(&screenshots().join("7-urdf-hand.png"));
}

#[test]
fn the_server_refuses_what_a_page_must_not_do() {
    let d = dir("security");
    let token = d.join("token");
    std::fs::write(&token, "correct-horse-battery-staple\n").unwrap();
    // A token others may read is refused, as ssh refuses such keys.
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&token, std::fs::Permissions::from_mode(0o644)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args([
            "serve",
            "--profile",
            "inmoov",
            "--simulate",
            "--seconds",
            "1",
        ])
        .args(["--token-file", token.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("chmod 600"));
    std::fs::set_permissions(&token, std::fs::Permissions::from_mode(0o600)).unwrap();
    let server = serve(&[
        "--profile",
        "inmoov",
        "--simulate",
        "--token-file",
        token.to_str().unwrap(),
        "--profiles",
        d.join("p").to_str().unwrap(),
    ]);
    let url = &server.url;
    // Without the token: neither the page nor the socket.
    assert_eq!(http_status(url, "/"), 401);
    assert_eq!(http_status(url, "/?token=wrong"), 401);
    assert_eq!(
        http_status(url, "/?token=correct-horse-battery-staple"),
        200
    );
    assert!(connect(url, "", &[]).is_err());
    assert!(connect(url, "?token=correct-horse-battery-stapl", &[]).is_err());
    // A page of another site, even with the token.
    let q = "?token=correct-horse-battery-staple";
    assert!(connect(url, q, &[("origin", "http://evil.example")]).is_err());

    let mut ws = connect(url, q, &[]).unwrap();
    let hello = next_of(&mut ws, "hello");
    let outputs = hello["outputs"].as_array().unwrap().clone();
    let limits: Vec<(f64, f64)> = outputs
        .iter()
        .map(|o| (o["lo"].as_f64().unwrap(), o["hi"].as_f64().unwrap()))
        .collect();
    let hostile = [
        r#"{"type":"mode","mode":"manual","extra":1}"#.to_string(),
        r#"{"type":"mode","mode":"turbo"}"#.to_string(),
        r#"not json"#.to_string(),
        r#"{"type":"save","name":"../../etc/cron.d/x"}"#.to_string(),
    ];
    for text in &hostile {
        ws.send(Message::text(text.clone())).unwrap();
        let e = next_of(&mut ws, "error");
        assert!(!e["message"].as_str().unwrap().is_empty(), "{text}");
    }
    ws.send(Message::text(r#"{"type":"mode","mode":"manual"}"#))
        .unwrap();
    next_of(&mut ws, "ok");
    for text in [
        format!(
            r#"{{"type":"manual","output":0,"value":{}}}"#,
            limits[0].1 + 1.0
        ),
        r#"{"type":"manual","output":0,"value":1e308}"#.to_string(),
        r#"{"type":"manual","output":0,"value":-1e308}"#.to_string(),
        r#"{"type":"manual","output":7,"value":0}"#.to_string(),
    ] {
        ws.send(Message::text(text.clone())).unwrap();
        let e = next_of(&mut ws, "error");
        assert!(
            e["message"].as_str().unwrap().contains("output")
                || e["message"].as_str().unwrap().contains("thumb"),
            "{e}"
        );
    }
    // Every request gets one answer: a burst of 100 sliders out of range
    // (within the rate) brings 100 errors, each saying why (48 went
    // unanswered when a page's answers could queue up only 16).
    std::thread::sleep(Duration::from_millis(1100));
    let burst = format!(
        r#"{{"type":"manual","output":0,"value":{}}}"#,
        limits[0].1 + 5.0
    );
    let errors = answers_to(&mut ws, &burst, 100);
    assert!(
        errors
            .iter()
            .all(|m| m.contains("thumb") || m.contains("unanswered") || m.contains("busy")),
        "{errors:?}"
    );
    std::thread::sleep(Duration::from_millis(1100));
    // More than 100 requests in a second: the rest are dropped, and said so
    // (some are refused before as "busy": the pipeline's queue holds 64).
    let errors = answers_to(&mut ws, r#"{"type":"estop","engaged":false}"#, 150);
    let limited = errors
        .iter()
        .filter(|m| m.contains("requests a second"))
        .count();
    assert!(
        limited >= 50,
        "{limited} of 150 requests at once were dropped for the rate"
    );
    // No frame ever left the limits.
    for _ in 0..50 {
        let f = next_of(&mut ws, "frame");
        for (v, (lo, hi)) in f64s(&f["values"]).iter().zip(&limits) {
            assert!(v >= lo && v <= hi, "{v} outside [{lo}, {hi}]");
        }
    }
    // A message over 1 KiB is refused with an error the page shows (in a
    // new second: this one's requests are used up).
    std::thread::sleep(Duration::from_millis(1100));
    ws.send(Message::text("x".repeat(4096))).unwrap();
    let e = next_of(&mut ws, "error");
    assert!(
        e["message"].as_str().unwrap().contains("at most 1024"),
        "{e}"
    );
    // A frame over 64 KiB ends the connection.
    ws.send(Message::text("x".repeat(128 * 1024))).unwrap();
    assert!(
        ends_within(&mut ws, Duration::from_secs(10)),
        "an oversized frame was read"
    );
    // A fresh page still works.
    let mut ws = connect(url, q, &[]).unwrap();
    next_of(&mut ws, "hello");
    next_of(&mut ws, "frame");

    // A port in use is refused at once, before the glove or board start.
    let addr = url.trim_start_matches("http://").trim_end_matches('/');
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args([
            "serve",
            "--profile",
            "inmoov",
            "--simulate",
            "--seconds",
            "30",
        ])
        .args([
            "--listen",
            addr,
            "--profiles",
            d.join("p").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("listening on"));
    assert!(start.elapsed() < Duration::from_secs(10));

    // Another address than loopback needs --allow-remote and a token.
    for args in [
        vec!["--listen", "0.0.0.0:0"],
        vec!["--listen", "0.0.0.0:0", "--allow-remote"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_phalanx"))
            .args([
                "serve",
                "--profile",
                "inmoov",
                "--simulate",
                "--seconds",
                "1",
            ])
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains("--token-file"));
    }
}

/// What a page saw during a run: frames, and the server's rate and cost.
#[derive(Debug, Default)]
struct Seen {
    frames: u64,
    rates: Vec<f64>,
    costs: Vec<f64>,
}

fn watch(url: &str, seconds: f64) -> std::thread::JoinHandle<Seen> {
    let url = url.to_string();
    std::thread::spawn(move || {
        let mut ws = connect(&url, "", &[]).unwrap();
        let mut seen = Seen::default();
        let end = Instant::now() + Duration::from_secs_f64(seconds);
        // At most 100 messages a second of the run.
        for _ in 0..(seconds * 100.0) as u64 + 100 {
            if Instant::now() >= end {
                break;
            }
            let Message::Text(t) = ws.read().unwrap() else {
                continue;
            };
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            if v["type"] == "frame" {
                seen.frames += 1;
                seen.rates.push(v["rate_hz"].as_f64().unwrap_or(f64::NAN));
                seen.costs.push(v["cost_us"].as_f64().unwrap_or(f64::NAN));
            }
        }
        seen
    })
}

fn median(v: &[f64]) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

#[test]
fn twenty_pages_at_the_gloves_rate_and_one_that_stops_reading() {
    let seconds: f64 = std::env::var("PHALANX_CONSOLE_LOAD_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let d = dir("load");
    let server = serve(&[
        "--profile",
        "inmoov",
        "--simulate",
        "--rate",
        "50",
        "--profiles",
        d.join("p").to_str().unwrap(),
    ]);
    // One page alone first: the pipeline's rate and cost without load.
    let alone = watch(&server.url, 10.0).join().unwrap();
    // A page that reads nothing, on a small receive buffer so it fills.
    let mut stalled = {
        let addr: std::net::SocketAddr = server
            .url
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .parse()
            .unwrap();
        let socket =
            socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
        socket.set_recv_buffer_size(4096).unwrap();
        socket.connect(&addr.into()).unwrap();
        let stream: TcpStream = socket.into();
        let (ws, _) = tungstenite::client(format!("ws://{addr}/ws"), stream).unwrap();
        ws
    };
    let pages: Vec<_> = (0..20).map(|_| watch(&server.url, seconds)).collect();
    let seen: Vec<Seen> = pages.into_iter().map(|p| p.join().unwrap()).collect();
    // One page alone again: the VM drifts within a minute, so the load is
    // compared with the slower of the two quiet runs around it.
    let after = watch(&server.url, 10.0).join().unwrap();

    let rate0 = median(&alone.rates);
    let cost0 = median(&alone.costs).max(median(&after.costs));
    for (k, s) in seen.iter().enumerate() {
        // Every page got the glove's frames (a few lost to timing at most).
        assert!(
            s.frames as f64 >= 0.9 * 50.0 * seconds,
            "page {k}: {} frames",
            s.frames
        );
        let (rate, cost) = (median(&s.rates), median(&s.costs));
        assert!(
            (rate / rate0 - 1.0).abs() <= 0.10,
            "page {k}: {rate} Hz vs {rate0} alone"
        );
        // The cost is a few µs: 10 %, or 2 µs of timer noise.
        assert!(
            cost <= cost0 * 1.10 + 2.0,
            "page {k}: {cost} µs vs {cost0} alone"
        );
    }
    eprintln!(
        "alone (the slower quiet run): {rate0:.2} Hz, {cost0:.1} µs; with 20 pages: {:.2} Hz, {:.1} µs",
        median(&seen[0].rates),
        median(&seen[0].costs)
    );
    // The stalled page was dropped: after what its buffers held, the
    // connection ends.
    assert!(
        ends_within(&mut stalled, Duration::from_secs(20)),
        "the page that stopped reading is still served"
    );
}
