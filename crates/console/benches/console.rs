//! What the console adds to a frame of the live pipeline (issue: at most
//! 5 %). The floor is `phalanx map`'s per-frame work: the glove source
//! decodes the line, the pipeline maps the values, the bridge sends the
//! pulses to a servo board (a sink here). The console runs the same frames
//! through its modes and copies its state into a snapshot as `phalanx
//! serve` does at the screen's rate (every frame of a 50 Hz glove: the
//! worst case). Deriving the page's extras and the JSON happen on the web
//! side, off the pipeline's thread, and are timed apart.
//!
//! Blocks of frames alternate between the paths, and medians of the
//! blocks are compared, so that the VM's drift (2–4× within an hour)
//! falls on both alike. `cargo bench -p phalanx-console --bench console
//! [-- ROUNDS]`.

#![allow(clippy::unwrap_used, clippy::print_stdout)]

use phalanx_console::{Console, Mode, Request, Settings, Snapshot};
use phalanx_glove::presets;
use phalanx_io::wire::Delimited;
use phalanx_io::{GloveFormat, LivePipeline, ServoBridge};
use std::hint::black_box;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// A servo board that takes every byte and never answers.
struct Sink;

impl Read for Sink {
    fn read(&mut self, _: &mut [u8]) -> std::io::Result<usize> {
        Err(std::io::ErrorKind::TimedOut.into())
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        Ok(black_box(buf).len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// 200 InMoov glove lines sweeping Table 3.3's bounds.
fn lines() -> Vec<Vec<u8>> {
    (0..200)
        .map(|k| {
            let s = 0.5 - 0.5 * (f64::from(k) * 0.05).cos();
            let v: Vec<String> = (0..5)
                .map(|c| format!("{:.4}", 0.62 - 0.26 * s + 0.002 * f64::from(c)))
                .collect();
            v.join(",").into_bytes()
        })
        .collect()
}

fn pipeline() -> LivePipeline {
    let format = GloveFormat::delimited(
        Delimited::COMMA,
        &["thumb", "index", "middle", "ring", "little"],
    )
    .unwrap();
    LivePipeline::new(format, presets::inmoov::mapping()).unwrap()
}

fn bridge(p: &LivePipeline) -> ServoBridge<Sink> {
    ServoBridge::new(
        Sink,
        p.pulse_limits_us().to_vec(),
        p.safe_pulses_us().to_vec(),
        Duration::from_millis(100),
    )
    .unwrap()
}

const BLOCK: usize = 20_000;

/// One way of running a frame.
trait Path {
    fn frame(&mut self, line: &[u8]);
}

struct Floor {
    decoder: GloveFormat,
    pipeline: LivePipeline,
    board: ServoBridge<Sink>,
    values: Vec<f64>,
}

impl Path for Floor {
    fn frame(&mut self, line: &[u8]) {
        self.decoder.decode(line, &mut self.values).unwrap();
        self.pipeline.map_values(&self.values).unwrap();
        self.board.send(self.pipeline.pulses_us()).unwrap();
    }
}

struct WithConsole {
    decoder: GloveFormat,
    console: Console,
    board: ServoBridge<Sink>,
    values: Vec<f64>,
    snapshot: Option<Snapshot>,
}

impl Path for WithConsole {
    fn frame(&mut self, line: &[u8]) {
        self.decoder.decode(line, &mut self.values).unwrap();
        self.console.glove_frame(&self.values).unwrap();
        self.console.tick(0.02);
        self.board.send(self.console.pulses_us()).unwrap();
        if let Some(s) = self.snapshot.as_mut() {
            s.update(&self.console);
        }
    }
}

fn floor() -> Floor {
    let p = pipeline();
    Floor {
        decoder: p.format().clone(),
        board: bridge(&p),
        pipeline: p,
        values: vec![0.0; 5],
    }
}

fn with_console(mode: Mode, snapshot: bool) -> WithConsole {
    let p = pipeline();
    let mut console = Console::new(p.clone(), Vec::new(), Settings::default()).unwrap();
    if mode == Mode::Manual {
        console.handle(&Request::Mode { mode }).unwrap();
    }
    WithConsole {
        decoder: p.format().clone(),
        board: bridge(&p),
        console,
        values: vec![0.0; 5],
        snapshot: snapshot.then(Snapshot::default),
    }
}

/// Nanoseconds per frame of one block.
fn block(path: &mut dyn Path, lines: &[Vec<u8>]) -> f64 {
    let start = Instant::now();
    for k in 0..BLOCK {
        path.frame(&lines[k % lines.len()]);
    }
    start.elapsed().as_secs_f64() * 1e9 / BLOCK as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(41);
    let lines = lines();
    let mut paths: Vec<(&str, Box<dyn Path>)> = vec![
        ("map floor", Box::new(floor())),
        (
            "console, glove mode",
            Box::new(with_console(Mode::Glove, false)),
        ),
        (
            "  + snapshot every frame",
            Box::new(with_console(Mode::Glove, true)),
        ),
        (
            "console, manual mode",
            Box::new(with_console(Mode::Manual, false)),
        ),
        (
            "  + snapshot every frame",
            Box::new(with_console(Mode::Manual, true)),
        ),
    ];
    let mut times = vec![Vec::new(); paths.len()];
    for round in 0..=rounds {
        for (k, (_, path)) in paths.iter_mut().enumerate() {
            let t = block(path.as_mut(), &lines);
            // Round 0 warms the caches up.
            if round > 0 {
                times[k].push(t);
            }
        }
    }
    let floor = median(times[0].clone());
    println!("ns per InMoov frame, medians of {rounds} alternated blocks of {BLOCK} frames");
    for ((name, _), t) in paths.iter().zip(times) {
        let t = median(t);
        println!("{name:<28} {t:>8.1} ns  {:>6.3}× the floor", t / floor);
    }

    // Off the pipeline's thread: the page's extras and the JSON.
    let mut console = Console::new(pipeline(), Vec::new(), Settings::default()).unwrap();
    console.glove_frame(&[0.5; 5]).unwrap();
    console.tick(0.02);
    let mut snapshot = Snapshot::default();
    snapshot.update(&console);
    let start = Instant::now();
    let n = 20_000;
    for _ in 0..n {
        let mut s = snapshot.clone();
        s.derive();
        black_box(serde_json::to_string(&s).unwrap());
    }
    let us = start.elapsed().as_secs_f64() * 1e6 / f64::from(n);
    println!("web side, per snapshot: clone + derive + JSON {us:.2} µs");
}
