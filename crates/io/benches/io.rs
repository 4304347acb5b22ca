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

/// Frame in → command line out: decode a glove line, map it, encode the
/// hand's line (servo pulses for InMoov, joint angles as delimited text
/// for TELESAR V, whose joints have their own controllers).
fn frame_to_line(c: &mut Criterion) {
    use phalanx_io::wire::Delimited;
    use phalanx_io::wire::servo::MAX_FRAME_LINE;
    use phalanx_io::{GloveFormat, LivePipeline};
    let mut g = c.benchmark_group("frame_to_command_line");
    let lines: Vec<Vec<u8>> = (0..64)
        .map(|k| {
            let v = |f: usize| 0.40 + 0.25 * (((k * 7 + f * 13) % 64) as f64 / 64.0);
            format!(
                "{:.3},{:.3},{:.3},{:.3},{:.3}\r\n",
                v(0),
                v(1),
                v(2),
                v(3),
                v(4)
            )
            .into_bytes()
        })
        .collect();
    let format = GloveFormat::delimited(
        Delimited::COMMA,
        &["thumb", "index", "middle", "ring", "little"],
    )
    .unwrap();
    let mut inmoov = LivePipeline::new(format, phalanx_glove::presets::inmoov::mapping()).unwrap();
    g.throughput(Throughput::Elements(lines.len() as u64));
    g.bench_function("inmoov_volts_to_servo_line", |b| {
        let mut out = [0u8; MAX_FRAME_LINE];
        b.iter(|| {
            for (k, l) in lines.iter().enumerate() {
                inmoov.map_line(black_box(l)).unwrap();
                black_box(inmoov.encode_servo_line(k as u16, &mut out).unwrap());
            }
        })
    });
    let channels = phalanx_sensors::presets::telesar::CHANNELS;
    let lines: Vec<Vec<u8>> = (0..64)
        .map(|k| {
            let v: Vec<String> = (0..14)
                .map(|f| format!("{:.3}", 1.0 + 1.4 * (((k * 5 + f * 11) % 64) as f64 / 64.0)))
                .collect();
            format!("{}\r\n", v.join(",")).into_bytes()
        })
        .collect();
    let format = GloveFormat::delimited(Delimited::COMMA, &channels).unwrap();
    let mut telesar =
        LivePipeline::new(format, phalanx_glove::presets::telesar::mapping()).unwrap();
    let mut joints = vec![0.0; telesar.commands().len()];
    g.bench_function("telesar_volts_to_joint_line", |b| {
        let mut out = vec![0u8; 25 * joints.len()];
        b.iter(|| {
            for l in &lines {
                telesar.map_line(black_box(l)).unwrap();
                for (j, c) in joints.iter_mut().zip(telesar.commands()) {
                    *j = c.rad().0;
                }
                black_box(Delimited::COMMA.encode(&joints, &mut out).unwrap());
            }
        })
    });
    g.finish();
}

criterion_group!(benches, record, frame_to_line);
criterion_main!(benches);
