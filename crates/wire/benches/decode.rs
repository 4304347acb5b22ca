//! Decoding OpenGloves alpha lines of five curls and splays: phalanx-wire
//! against the plain loop a user would write (the floor). The Python
//! regex peer is `benches/alpha_regex.py`, run in the same sitting
//! (docs/performance.md).

#![allow(clippy::unwrap_used, clippy::panic, clippy::print_stdout)]

use criterion::{Criterion, criterion_group};
use phalanx_wire::{AnalogMax, Packet, alpha};
use std::hint::black_box;
use std::time::Instant;

/// Lines a LucidGloves-style glove prints: five curls, five splays,
/// changing from line to line.
fn lines() -> Vec<Vec<u8>> {
    (0..64u32)
        .map(|k| {
            let c = |f: u32| (k * 37 + f * 611) % 4096;
            let s = |f: u32| (k * 53 + f * 257 + 1500) % 4096;
            format!(
                "A{}(AB){}B{}(BB){}C{}(CB){}D{}(DB){}E{}(EB){}\n",
                c(0),
                s(0),
                c(1),
                s(1),
                c(2),
                s(2),
                c(3),
                s(3),
                c(4),
                s(4)
            )
            .into_bytes()
        })
        .collect()
}

/// The floor: find each key, `str::parse` its digits, store by key; no
/// checks beyond what parsing does.
fn naive(line: &str) -> ([u32; 5], [u32; 5]) {
    let (mut curl, mut splay) = ([0; 5], [0; 5]);
    let b = line.trim_end().as_bytes();
    let mut i = 0;
    while i < b.len() {
        let (finger, is_splay, key_len) = if b[i] == b'(' {
            (b[i + 1] - b'A', true, 4)
        } else {
            (b[i] - b'A', false, 1)
        };
        i += key_len;
        let end = b[i..]
            .iter()
            .position(|c| !c.is_ascii_digit())
            .map_or(b.len(), |n| i + n);
        let v: u32 = line[i..end].parse().unwrap();
        if is_splay {
            splay[usize::from(finger)] = v;
        } else {
            curl[usize::from(finger)] = v;
        }
        i = end;
    }
    (curl, splay)
}

fn decode(c: &mut Criterion) {
    let lines = lines();
    let text: Vec<String> = lines
        .iter()
        .map(|l| String::from_utf8(l.clone()).unwrap())
        .collect();
    // Both read the same values.
    for (l, t) in lines.iter().zip(&text) {
        let Ok(Packet::Input(i)) = alpha::decode(l, AnalogMax::ESP32) else {
            panic!("not an input line")
        };
        assert_eq!(
            (i.curl.map(Option::unwrap), i.splay.map(Option::unwrap)),
            naive(t)
        );
    }
    let mut g = c.benchmark_group("alpha_decode_64_lines");
    g.bench_function("phalanx_wire", |b| {
        b.iter(|| {
            for l in &lines {
                black_box(alpha::decode(black_box(l), AnalogMax::ESP32).unwrap());
            }
        })
    });
    g.bench_function("phalanx_wire_decode_into", |b| {
        let mut input = phalanx_wire::GloveInput::default();
        b.iter(|| {
            for l in &lines {
                alpha::decode_into(black_box(l), AnalogMax::ESP32, &mut input).unwrap();
                black_box(&input);
            }
        })
    });
    g.bench_function("naive_split_parse_floor", |b| {
        b.iter(|| {
            for t in &text {
                black_box(naive(black_box(t)));
            }
        })
    });
    g.finish();
}

/// The VM drifts by 2-4x within minutes, more than the gaps measured
/// here: so the three decoders also run in alternating rounds, and the
/// median of each round's ratio to the floor is printed.
fn interleaved() {
    let lines = lines();
    let text: Vec<String> = lines
        .iter()
        .map(|l| String::from_utf8(l.clone()).unwrap())
        .collect();
    let mut input = phalanx_wire::GloveInput::default();
    let per_line = |run: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..40 {
            run();
        }
        t.elapsed().as_secs_f64() / (40 * lines.len()) as f64
    };
    let (mut decode, mut into, mut floor) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..301 {
        let f = per_line(&mut || {
            for t in &text {
                black_box(naive(black_box(t)));
            }
        });
        let d = per_line(&mut || {
            for l in &lines {
                black_box(alpha::decode(black_box(l), AnalogMax::ESP32).unwrap());
            }
        });
        let i = per_line(&mut || {
            for l in &lines {
                alpha::decode_into(black_box(l), AnalogMax::ESP32, &mut input).unwrap();
                black_box(&input);
            }
        });
        decode.push(d / f);
        into.push(i / f);
        floor.push(f);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "alternating rounds, medians: floor {:.1} ns per line; decode {:.2}x the floor, decode_into {:.2}x",
        median(&mut floor) * 1e9,
        median(&mut decode),
        median(&mut into)
    );
}

criterion_group!(benches, decode);

fn main() {
    benches();
    interleaved();
    Criterion::default().configure_from_args().final_summary();
}
