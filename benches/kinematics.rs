//! Benchmarks of the soft finger: one pose of
//! fingertip + `J_P` + manipulability (target under 200 ns), against a
//! literal nalgebra transcription of Eq. (1)-(4) (the floor for the
//! fingertip), and the five-finger workspace map at 0.5° (target under
//! 50 ms on 2 cores; build with `--features rayon` for the parallel map).
//!
//! Run: `cargo bench --bench kinematics [--features rayon]`.

#![allow(clippy::unwrap_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx::kinematics::SoftFinger;
use phalanx::kinematics::presets::soft_hand;
use phalanx::na::{Matrix2, Vector2, Vector3};
use std::hint::black_box;

const RING: usize = 64;

fn poses(f: &SoftFinger) -> Vec<[f64; 4]> {
    (0..RING)
        .map(|i| {
            let u = i as f64 / RING as f64;
            f.constrained(u * f.max_bending, (2.0 * u - 1.0) * f.max_abduction)
                .unwrap()
        })
        .collect()
}

/// Eq. (1)-(4) written out with nalgebra 2×2 rotations: the floor.
fn literal_fingertip(f: &SoftFinger, q: &[f64; 4]) -> Vector3<f64> {
    let rot = |t: f64| {
        let (s, c) = t.sin_cos();
        Matrix2::new(c, s, -s, c)
    };
    let s = &f.segments;
    let o = &f.flexion_offset;
    let off = |qj: f64| Vector2::new(o.x.at(qj), o.z.at(qj));
    let (oa, ob, oc) = (off(q[0]), off(q[1]), off(q[2]));
    let v = Vector2::new(oc.x, s.l_d + oc.y)
        + rot(q[2]) * Vector2::new(ob.x, s.l_c + ob.y)
        + rot(q[1] + q[2]) * Vector2::new(oa.x, s.l_b + oa.y)
        + rot(q[0] + q[1] + q[2]) * Vector2::new(0.0, s.l_a);
    let d = &f.abduction_offset;
    let (sd, cd) = q[3].sin_cos();
    Vector3::new(
        v.x,
        d.y.at(q[3]) + v.y * sd,
        s.l_e + d.z.at(q[3]) + v.y * cd,
    )
}

fn single_pose(c: &mut Criterion) {
    let f = soft_hand::finger();
    let q = poses(&f);
    let mut group = c.benchmark_group("soft_finger_pose");
    let mut i = 0;
    group.bench_function("phalanx fingertip", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            black_box(f.fingertip(black_box(&q[i])).unwrap())
        })
    });
    group.bench_function("literal Eq. (1)-(4) fingertip (floor)", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            black_box(literal_fingertip(&f, black_box(&q[i])))
        })
    });
    group.bench_function("phalanx fingertip + J_P + manipulability", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            let (tip, j) = f.fingertip_and_jacobian(black_box(&q[i])).unwrap();
            black_box((tip, phalanx::math::manipulability(&j)))
        })
    });
    group.finish();
}

fn workspace(c: &mut Criterion) {
    let hand = soft_hand::hand();
    let step = 0.5f64.to_radians();
    let mut group = c.benchmark_group("soft_hand_workspace");
    group.sample_size(20);
    group.bench_function("five fingers, 0.5° grid", |b| {
        b.iter(|| black_box(hand.manipulability_map(black_box(step)).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, single_pose, workspace);
criterion_main!(benches);
