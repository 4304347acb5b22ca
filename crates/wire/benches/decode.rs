//! Decoding OpenGloves alpha lines of five curls and splays: phalanx-wire
//! against the plain loop a user would write (the floor). The Python
//! regex peer is `benches/alpha_regex.py`, run in the same sitting
//! (docs/performance.md).

#![allow(clippy::unwrap_used, clippy::panic)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx_wire::{AnalogMax, Packet, alpha};
use std::hint::black_box;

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
    g.bench_function("naive_split_parse_floor", |b| {
        b.iter(|| {
            for t in &text {
                black_box(naive(black_box(t)));
            }
        })
    });
    g.finish();
}

criterion_group!(benches, decode);
criterion_main!(benches);
