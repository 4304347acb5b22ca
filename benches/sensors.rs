//! Benchmark of phalanx-sensors: one 14-channel frame of the 5DT-14 glove of
//! the TELESAR V paper through low-pass, normalisation and fault
//! checks, against the bare arithmetic of the first two (the floor).
//!
//! Run: `cargo bench --bench sensors`.

#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx::sensors::{ChannelReading, FaultSettings, GloveProcessor, presets};
use std::hint::black_box;

const FRAMES: usize = 64;

fn frames() -> Vec<[f64; 14]> {
    (0..FRAMES)
        .map(|k| std::array::from_fn(|c| 1.7 + 0.6 * ((k * 7 + c * 3) as f64 * 0.37).sin()))
        .collect()
}

fn glove(c: &mut Criterion) {
    let mut session = presets::telesar::glove().start_calibration();
    session.record(&[1.0; 14]).unwrap();
    session.record(&[2.4; 14]).unwrap();
    let calibration = session.confirm().unwrap();
    let faults = FaultSettings {
        rail_low: Some(0.05),
        rail_high: Some(3.2),
        stuck_samples: 100,
        stuck_tolerance: 1e-3,
        range_margin: 0.25,
        ..FaultSettings::default()
    };
    let mut processor = GloveProcessor::new(calibration, Some((5.0, 50.0)), faults).unwrap();
    let input = frames();
    let mut out = [ChannelReading::default(); 14];

    let mut group = c.benchmark_group("glove_frame_14ch");
    let mut i = 0;
    group.bench_function("phalanx GloveProcessor::process", |b| {
        b.iter(|| {
            i = (i + 1) % FRAMES;
            processor.process(black_box(&input[i]), &mut out).unwrap();
            black_box(&out);
        })
    });

    // Floor: the same low-pass and clamped min-max arithmetic, no checks.
    let alpha = 1.0 - (-2.0 * std::f64::consts::PI * 5.0 / 50.0f64).exp();
    let mut state = [1.7f64; 14];
    let mut bends = [0.0f64; 14];
    group.bench_function("plain loop: low-pass + clamp (floor)", |b| {
        b.iter(|| {
            i = (i + 1) % FRAMES;
            let frame = black_box(&input[i]);
            for c in 0..14 {
                state[c] += alpha * (frame[c] - state[c]);
                bends[c] = ((state[c] - 1.0) / 1.4).clamp(0.0, 1.0);
            }
            black_box(&bends);
        })
    });
    group.finish();
}

criterion_group!(benches, glove);
criterion_main!(benches);
