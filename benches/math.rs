//! Benchmarks of phalanx-math against the plain nalgebra expression for the
//! same result (the floor a hand-written version would reach).
//!
//! Every iteration takes the next input from a small ring of different
//! inputs, so branch predictors and caches see varying data. Link
//! parameters pass through `black_box` on both sides, as they are run-time
//! data in a chain; otherwise the compiler folds the floor's `sin_cos(α)`.
//!
//! Run: `cargo bench --bench math`.

#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx::math::{self, Convention, DhLink, JointType};
use phalanx::na::{Matrix3, Matrix3x4, Matrix6x3, Vector6};
use std::hint::black_box;

const RING: usize = 64;

/// Deterministic pseudo-random numbers in [-1, 1).
fn ring(seed: u64, n: usize) -> Vec<f64> {
    let mut rng = phalanx::math::SplitMix64::new(seed);
    (0..n).map(|_| rng.symmetric()).collect()
}

fn dh(c: &mut Criterion) {
    let link = DhLink::new(
        Convention::Standard,
        JointType::Revolute,
        0.075,
        1.2,
        0.01,
        0.0,
    )
    .unwrap();
    let q = ring(1, RING);
    let mut group = c.benchmark_group("dh_transform");
    let mut i = 0;
    group.bench_function("phalanx DhLink::transform", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            black_box(black_box(&link).transform(black_box(q[i])))
        })
    });
    group.bench_function("nalgebra Matrix4 (floor)", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            let (a, alpha, d) = black_box((0.075, 1.2, 0.01));
            black_box(phalanx_testkit::dh_eq1_matrix(a, alpha, d, black_box(q[i])))
        })
    });
    group.finish();
}

fn pinv(c: &mut Criterion) {
    let entries = ring(2, RING * 12);
    let jacobians: Vec<Matrix3x4<f64>> = entries
        .chunks(12)
        .map(Matrix3x4::from_column_slice)
        .collect();
    let mut group = c.benchmark_group("pinv_3x4");
    let mut i = 0;
    group.bench_function("phalanx pseudo_inverse (Jacobi SVD)", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            black_box(math::pseudo_inverse(black_box(&jacobians[i])).unwrap())
        })
    });
    group.bench_function("nalgebra SVD::pseudo_inverse", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            black_box(black_box(jacobians[i]).pseudo_inverse(1e-12).unwrap())
        })
    });
    group.bench_function("nalgebra Jᵀ(JJᵀ)⁻¹ (full rank only, floor)", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            let j = black_box(jacobians[i]);
            black_box(
                j.transpose()
                    * (j * j.transpose())
                        .try_inverse()
                        .unwrap_or_else(Matrix3::zeros),
            )
        })
    });
    group.finish();
}

fn dls(c: &mut Criterion) {
    let entries = ring(3, RING * 18);
    let rhs = ring(4, RING * 6);
    let a: Vec<Matrix6x3<f64>> = entries
        .chunks(18)
        .map(Matrix6x3::from_column_slice)
        .collect();
    let b: Vec<Vector6<f64>> = rhs.chunks(6).map(Vector6::from_column_slice).collect();
    let lambda = 0.05;
    let mut group = c.benchmark_group("dls_6x3");
    let mut i = 0;
    group.bench_function("phalanx damped_least_squares", |bench| {
        bench.iter(|| {
            i = (i + 1) % RING;
            black_box(
                math::damped_least_squares(black_box(&a[i]), black_box(&b[i]), lambda).unwrap(),
            )
        })
    });
    group.bench_function("nalgebra cholesky of AᵀA + λ²I", |bench| {
        bench.iter(|| {
            i = (i + 1) % RING;
            let (a, b) = (black_box(&a[i]), black_box(&b[i]));
            let normal = a.tr_mul(a) + Matrix3::identity() * (lambda * lambda);
            black_box(normal.cholesky().unwrap().solve(&a.tr_mul(b)))
        })
    });
    group.bench_function("nalgebra (AᵀA + λ²I)⁻¹Aᵀb (floor)", |bench| {
        bench.iter(|| {
            i = (i + 1) % RING;
            let (a, b) = (black_box(&a[i]), black_box(&b[i]));
            let normal = a.tr_mul(a) + Matrix3::identity() * (lambda * lambda);
            black_box(normal.try_inverse().unwrap_or_else(Matrix3::zeros) * a.tr_mul(b))
        })
    });
    group.finish();
}

criterion_group!(benches, dh, pinv, dls);
criterion_main!(benches);
