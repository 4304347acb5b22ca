//! Recording: frames per second written to a session file, one write per
//! frame as the recorder does it, against writing the same bytes in one
//! buffered stream (the floor, which a crash would lose).

#![allow(clippy::unwrap_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use phalanx_io::Recorder;
use std::hint::black_box;
use std::io::Write;
use std::time::Duration;

const FRAMES: usize = 10_000;

fn record(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("phalanx-io-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let names = |p: &str| (0..5).map(|k| format!("{p}{k}")).collect::<Vec<_>>();
    let (raw, bends, cmds) = (names("ch"), names("bend"), names("servo"));
    let frame = |k: usize| {
        let x = k as f64;
        (
            [612.0 - x % 400.0, 580.0, 0.5 * x % 1023.0, 300.0, 401.0],
            [0.25, 0.5, x % 1.0, 0.125, 0.75],
            [45.0, 90.0, 12.5 + x % 100.0, 0.0, 180.0],
        )
    };
    let mut g = c.benchmark_group("record_10k_frames_of_15_values");
    g.throughput(Throughput::Elements(FRAMES as u64));
    g.sample_size(20);
    g.bench_function("recorder_one_write_per_frame", |b| {
        b.iter(|| {
            let mut r = Recorder::create(dir.join("r.csv"), &raw, &bends, &cmds).unwrap();
            for k in 0..FRAMES {
                let (a, bb, cc) = frame(k);
                r.record(Duration::from_micros(k as u64 * 1000), &a, &bb, &cc)
                    .unwrap();
            }
            black_box(r.frames())
        })
    });
    g.bench_function("buffered_stream_floor", |b| {
        b.iter(|| {
            let f = std::fs::File::create(dir.join("f.csv")).unwrap();
            let mut w = std::io::BufWriter::new(f);
            for k in 0..FRAMES {
                let (a, bb, cc) = frame(k);
                write!(w, "{}", (k as f64) * 1e-3).unwrap();
                for v in a.iter().chain(&bb).chain(&cc) {
                    write!(w, ",{v}").unwrap();
                }
                w.write_all(b"\n").unwrap();
            }
            w.flush().unwrap();
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, record);
criterion_main!(benches);
