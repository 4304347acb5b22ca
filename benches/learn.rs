//! Benchmarks of phalanx-learn on the peer workloads (`data/flex_to_servo.csv`
//! and `data/peers/`, copied from the shared peers directory: same data and the same ten
//! initial weight vectors that `nn_peers.py` gives MINPACK, scipy and
//! numpy):
//!
//! - Levenberg–Marquardt to net A's target (2-5-6 tanh/linear, 30 samples,
//!   MSE 0.01 deg²; target under 3 ms) and to 1.01× net B's floor (3-24-5,
//!   the 28 knowledge rows; target under 10 ms), one bench per start;
//! - 100 000 batch backprop epochs on net B at rate 0.5 (target 700 ms);
//! - one 2-5-6 inference in f64 and f32 (target 50 ns), against the same
//!   network written as a plain nalgebra expression.
//!
//! Run: `cargo bench --bench learn`.

#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use phalanx::learn::Trainer;
use phalanx::learn::{
    Activation, Backprop, Dataset, FixedRegressor, Init, LevenbergMarquardt, Regressor, Split,
};
use phalanx::na::{SMatrix, SVector};
use std::hint::black_box;
use std::time::Duration;

const NET_B: &str = include_str!("../data/peers/netB.csv");
const INIT_A: &str = include_str!("../data/peers/initA.csv");
const INIT_B: &str = include_str!("../data/peers/initB.csv");

/// The header row of `netB.csv`: inputs, then targets.
const NET_B_COLUMNS: [&str; 8] = [
    "dia_mm",
    "height_mm",
    "loc_in",
    "index_deg",
    "middle_deg",
    "ring_deg",
    "pinky_deg",
    "thumb_deg",
];

struct Net {
    data: Dataset,
    inits: Vec<Vec<f64>>,
    hidden: usize,
    goal: f64,
}

impl Net {
    fn load(data: Dataset, inits: &str, hidden: usize) -> Self {
        let inits = inits
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
            .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
            .collect();
        Self {
            data,
            inits,
            hidden,
            goal: 0.0,
        }
    }

    fn a() -> Self {
        Self {
            goal: 0.01,
            // data/flex_to_servo.csv, the peers' net A.
            ..Self::load(
                phalanx::presets::extra_fingers::flex_to_servo_set(),
                INIT_A,
                5,
            )
        }
    }

    fn b() -> Self {
        let data = Dataset::from_csv(NET_B, &NET_B_COLUMNS[..3], &NET_B_COLUMNS[3..]).unwrap();
        let mut net = Self::load(data, INIT_B, 24);
        net.goal = 1.01 * net.data.irreducible_mse();
        net
    }

    /// The regressor with start `r` (scalers fitted to all data, as the peers do).
    fn model(&self, r: usize) -> Regressor {
        let mut m = Regressor::new(
            &self.data,
            &[self.hidden],
            &[Activation::Tansig, Activation::Purelin],
            Init::NguyenWidrow { seed: 0 },
        )
        .unwrap();
        m.net_mut().set_parameters(&self.inits[r]).unwrap();
        m
    }
}

fn lm_to_target(c: &mut Criterion) {
    let mut group = c.benchmark_group("lm_to_target");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for (name, net) in [("netA", Net::a()), ("netB", Net::b())] {
        let split = Split::all(net.data.len()).unwrap();
        let lm = LevenbergMarquardt::default().with_goal(net.goal).unwrap();
        for r in 0..net.inits.len() {
            let start = net.model(r);
            group.bench_with_input(BenchmarkId::new(name, r), &r, |b, _| {
                b.iter(|| {
                    let mut m = start.clone();
                    let rec = lm.train(&mut m, &net.data, &split).unwrap();
                    black_box(rec.best().train)
                })
            });
        }
    }
    group.finish();
}

fn backprop_epochs(c: &mut Criterion) {
    let net = Net::b();
    let split = Split::all(net.data.len()).unwrap();
    let bp = Backprop::default()
        .with_epochs(100_000)
        .unwrap()
        .with_min_grad(0.0)
        .unwrap();
    let start = net.model(0);
    let mut group = c.benchmark_group("backprop");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(8));
    group.bench_function("netB 100k epochs", |b| {
        b.iter(|| {
            let mut m = start.clone();
            black_box(bp.train(&mut m, &net.data, &split).unwrap().best().train)
        })
    });
    group.finish();
}

fn inference(c: &mut Criterion) {
    let net = Net::a();
    let model = net.model(3);
    let mlp = model.net().clone();
    let f32_model = model.to_f32().unwrap();
    let inputs: Vec<[f64; 2]> = (0..64)
        .map(|i| [-1.0 + i as f64 / 32.0, 0.7 - i as f64 / 50.0])
        .collect();
    let raw: Vec<[f64; 2]> = (0..64)
        .map(|i| [300.0 + 2.0 * i as f64, 500.0 - 3.0 * i as f64])
        .collect();

    // The same 2-5-6 network as a literal nalgebra expression: the floor.
    let l = mlp.layers();
    let w1 = SMatrix::<f64, 5, 2>::from_row_slice(l[0].weights());
    let b1 = SVector::<f64, 5>::from_column_slice(l[0].bias());
    let w2 = SMatrix::<f64, 6, 5>::from_row_slice(l[1].weights());
    let b2 = SVector::<f64, 6>::from_column_slice(l[1].bias());

    let mut group = c.benchmark_group("inference_2_5_6");
    let mut i = 0;
    let mut work = mlp.scratch();
    let mut y = [0.0; 6];
    group.bench_function("phalanx Mlp f64", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            mlp.predict_into(black_box(&inputs[i]), &mut y, &mut work)
                .unwrap();
            black_box(y[5])
        })
    });
    group.bench_function("nalgebra expression f64 (libm tanh)", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            let x = SVector::<f64, 2>::from_column_slice(black_box(&inputs[i]));
            black_box(w2 * (w1 * x + b1).map(f64::tanh) + b2)
        })
    });
    let mut rwork = model.scratch();
    group.bench_function("phalanx Regressor f64 (with scalers)", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            model
                .predict_into(black_box(&raw[i]), &mut y, &mut rwork)
                .unwrap();
            black_box(y[5])
        })
    });
    let raw32: Vec<[f32; 2]> = raw.iter().map(|r| [r[0] as f32, r[1] as f32]).collect();
    let mut fwork = f32_model.scratch();
    let mut y32 = [0.0f32; 6];
    group.bench_function("phalanx RegressorF32 (with scalers)", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            f32_model
                .predict_into(black_box(&raw32[i]), &mut y32, &mut fwork)
                .unwrap();
            black_box(y32[5])
        })
    });
    let fixed64: FixedRegressor<f64, 2, 5, 6> = model.to_fixed().unwrap();
    group.bench_function("phalanx FixedRegressor f64 (with scalers)", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            black_box(fixed64.predict(black_box(&raw[i])).unwrap())
        })
    });
    let fixed32: FixedRegressor<f32, 2, 5, 6> = model.to_fixed().unwrap();
    group.bench_function("phalanx FixedRegressor f32 (with scalers)", |b| {
        b.iter(|| {
            i = (i + 1) % 64;
            black_box(fixed32.predict(black_box(&raw32[i])).unwrap())
        })
    });
    group.finish();
}

criterion_group!(benches, lm_to_target, backprop_epochs, inference);
criterion_main!(benches);
