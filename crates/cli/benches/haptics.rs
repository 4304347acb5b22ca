//! Force feedback's latency through `phalanx map --haptics`, over
//! pseudo-terminals: a LucidGloves glove line in, the servo board's frame
//! out, and the force line back on the glove's port. The glove alternates
//! open and closed past a 45° object (`--touch-at 45`) so that the force
//! lines change; each line waits for its force line before the next, at
//! most 200 a second. The board answers every frame, as the InMoov board
//! does.
//!
//! Run: `cargo bench -p phalanx-cli --bench haptics -- 3000` (lines; 2000
//! by default). Prints the median, 99th percentile and largest of both.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::print_stdout,
    missing_docs
)]

#[path = "../tests/support/board.rs"]
mod board;

use serialport::SerialPort as _;
use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn percentiles(name: &str, mut v: Vec<Duration>) {
    v.sort();
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    println!(
        "{name}: {} lines, median {:.0} µs, 99th percentile {:.0} µs, max {:.0} µs",
        v.len(),
        at(0.5).as_secs_f64() * 1e6,
        at(0.99).as_secs_f64() * 1e6,
        at(1.0).as_secs_f64() * 1e6
    );
}

fn main() {
    let lines: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(2000);
    let d = std::env::temp_dir().join(format!("phalanx-bench-haptics-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let (glove_link, board_link) = (d.join("glove"), d.join("board"));
    let mut glove = board::plug(&glove_link);
    let stop = Arc::new(AtomicBool::new(false));
    let b = board::board(
        board::plug(&board_link),
        board::inmoov_limits(),
        true,
        stop.clone(),
    );
    let mut map = Command::new(env!("CARGO_BIN_EXE_phalanx"))
        .args([
            "map",
            "--profile",
            "lucidgloves",
            "--haptics",
            "--touch-at",
            "45",
        ])
        .args([
            "--port",
            glove_link.to_str().unwrap(),
            "--reset-wait-ms",
            "0",
        ])
        .args([
            "--servo-port",
            board_link.to_str().unwrap(),
            "--seconds",
            "600",
        ])
        .args(["--frames", &lines.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Its first line on stderr: the glove's port is open.
    let mut banner = String::new();
    BufReader::new(map.stderr.take().unwrap())
        .read_line(&mut banner)
        .unwrap();
    glove.device.set_timeout(Duration::from_millis(1)).unwrap();
    let (mut written, mut back) = (Vec::with_capacity(lines), Vec::with_capacity(lines));
    let (mut pending, mut buf) = (Vec::new(), [0u8; 256]);
    for k in 0..lines {
        let c = if (k / 50) % 2 == 1 { 4095 } else { 0 };
        let t0 = Instant::now();
        glove
            .device
            .write_all(format!("A{c}B{c}C{c}D{c}E{c}\n").as_bytes())
            .unwrap();
        written.push(t0);
        // Its force line, within 100 ms.
        let deadline = t0 + Duration::from_millis(100);
        while !pending.contains(&b'\n') && Instant::now() < deadline {
            if let Ok(n) = glove.device.read(&mut buf) {
                pending.extend_from_slice(&buf[..n]);
            }
        }
        if let Some(end) = pending.iter().position(|&b| b == b'\n') {
            back.push(Instant::now() - t0);
            pending.drain(..=end);
        }
        if let Some(rest) = (t0 + Duration::from_millis(5)).checked_duration_since(Instant::now()) {
            std::thread::sleep(rest);
        }
    }
    let _ = map.wait();
    stop.store(true, Ordering::SeqCst);
    let log = b.join().unwrap();
    let servo: Vec<Duration> = log
        .arrived
        .iter()
        .zip(&written)
        .map(|(a, w)| a.saturating_duration_since(*w))
        .collect();
    println!("{lines} glove lines through phalanx map --haptics over pseudo-terminals");
    percentiles("glove line → servo frame", servo);
    percentiles("glove line → force line", back);
    std::fs::remove_dir_all(d).unwrap();
}
