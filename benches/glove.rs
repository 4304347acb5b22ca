//! One glove frame mapped end to end: the 14 channels of the TELESAR V
//! glove (the TELESAR V paper) through min/max calibration, the arcsin
//! model, coupling and the electrical limits of Table 1 into 20 joint
//! commands; and the five-channel InMoov glove into servo pulses.
//! The floor is the same arithmetic written out for the 14 channels.
//!
//! Run: `cargo bench --bench glove`.

#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx::prelude::*;
use std::hint::black_box;

fn frames(channels: usize, lo: f64, hi: f64) -> Vec<Vec<f64>> {
    (0..64)
        .map(|i| {
            (0..channels)
                .map(|c| lo + (hi - lo) * (((i * 7 + c * 3) % 64) as f64 / 63.0))
                .collect()
        })
        .collect()
}

fn frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("glove_frame");
    let mut telesar = presets::telesar::mapping();
    let inputs = frames(14, 0.9, 2.5);
    let mut out = [Command::default(); 20];
    let mut i = 0;
    group.bench_function("telesar 14 channels → 20 joints", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            black_box(telesar.apply(black_box(&inputs[i]), &mut out).unwrap())
        })
    });

    // Floor: normalise, asin model and clamp, written out per channel.
    let bounds: Vec<(f64, f64, f64)> = presets::telesar::joint_limits()
        .iter()
        .map(|(_, l)| {
            let (Rad(lo), Rad(hi)) = l.electrical();
            (
                lo,
                hi,
                if hi > 0.0 { hi } else { lo } / std::f64::consts::FRAC_PI_2,
            )
        })
        .collect();
    let mut floor = [0.0; 20];
    group.bench_function("floor: the same arithmetic inline", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            let f = black_box(&inputs[i]);
            for (k, &(lo, hi, gain)) in bounds.iter().take(14).enumerate() {
                let n = ((f[k] - 1.0) / 1.4).clamp(0.0, 1.0);
                floor[k] = (n.asin() * gain).clamp(lo, hi);
            }
            black_box(floor[13])
        })
    });

    let mut inmoov = presets::inmoov::mapping();
    let volts = frames(5, 0.25, 0.66);
    let mut servo = [Command::default(); 5];
    group.bench_function("inmoov 5 channels → 5 servo pulses", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            black_box(inmoov.apply(black_box(&volts[i]), &mut servo).unwrap())
        })
    });
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
