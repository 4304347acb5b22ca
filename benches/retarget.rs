//! Retargeting the 300-frame human hand sequence onto the Allegro, LEAP
//! and Shadow hands with dex-retargeting's own configs, vector and
//! DexPilot: the time of each whole sequence, warm start carried from
//! frame to frame as in use. Its peer is dex-retargeting's `retarget()`,
//! run in the same sitting by `dex_peer.py peer` (docs/performance.md).
//!
//! Run: `cargo bench --bench retarget`.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use phalanx::retarget::{HandKeypoints, RetargetConfig, RetargetStatus, Retargeter};
use std::hint::black_box;
use std::path::Path;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/crates/retarget/tests/data");
const HANDS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/crates/kinematics/tests/data/hands"
);
const CONFIGS: [&str; 6] = [
    "allegro_hand_right",
    "allegro_hand_right_dexpilot",
    "leap_hand_right",
    "leap_hand_right_dexpilot",
    "shadow_hand_right",
    "shadow_hand_right_dexpilot",
];

fn frames() -> Vec<HandKeypoints> {
    std::fs::read_to_string(format!("{DATA}/human_hand_right_a.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            HandKeypoints::from_slice(&v).unwrap()
        })
        .collect()
}

fn sequence(c: &mut Criterion) {
    let frames = frames();
    let mut group = c.benchmark_group("retarget");
    group.throughput(Throughput::Elements(frames.len() as u64));
    group.sample_size(20);
    for name in CONFIGS {
        let config =
            RetargetConfig::from_file(format!("{DATA}/configs/{name}.yml"), Path::new(HANDS))
                .unwrap();
        let fresh = Retargeter::new(&config).unwrap();
        // Say how the solver ended on each frame: a benchmark of a solver
        // that gave up early would flatter it.
        let mut r = fresh.clone();
        let mut iterations = 0;
        let mut unconverged = 0;
        for f in &frames {
            let report = r.retarget(f).unwrap();
            iterations += report.iterations;
            unconverged += usize::from(report.status != RetargetStatus::Converged);
        }
        println!(
            "{name}: {:.1} iterations a frame, {unconverged} of {} frames not converged",
            iterations as f64 / frames.len() as f64,
            frames.len()
        );
        group.bench_function(name, |b| {
            b.iter_batched(
                || fresh.clone(),
                |mut r| {
                    for f in &frames {
                        black_box(r.retarget(f).unwrap());
                    }
                    r
                },
                BatchSize::LargeInput,
            );
        });
    }
    group.finish();
}

criterion_group!(benches, sequence);
criterion_main!(benches);
