//! Serial-chain kinematics against the `k` crate (the peer users pick
//! today) and against a hand-written nalgebra DH product (the floor), on
//! the peer fixtures `finger3.urdf` (Table 1 links 1-3 of
//! the extra-fingers paper) and `ur5_dh.urdf`, loaded by both libraries.
//!
//! Criterion times FK, all frames and the Jacobian; the IK part measures
//! success rate and median time per solve over 1000 seeded reachable
//! targets, the way TRAC-IK's tables report them, and prints a table.
//!
//! Run: `cargo bench --bench chains`.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx::kinematics::{DlsIk, IkSolver, IkStatus, IkTarget, Restarts, SerialChain};
use phalanx::na::{Isometry3, Matrix4, Matrix6xX, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

const RING: usize = 64;
const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/crates/kinematics/tests/data");

/// A robot loaded by both libraries, with its DH table for the floor.
struct Robot {
    name: &'static str,
    phalanx: SerialChain,
    k: k::SerialChain<f64>,
    /// Standard DH rows (a, alpha, d) of the same robot.
    dh: Vec<(f64, f64, f64)>,
    limits: Vec<(f64, f64)>,
}

fn robot(name: &'static str, file: &str, dh: Vec<(f64, f64, f64)>) -> Robot {
    let path = format!("{FIXTURES}/{file}");
    let phalanx = SerialChain::from_urdf_file(&path, "base", "tool").unwrap();
    let chain = k::Chain::<f64>::from_urdf_file(&path).unwrap();
    let end = chain.find("tool_joint").unwrap();
    let k = k::SerialChain::from_end(end);
    let limits = phalanx.variable_limits();
    Robot {
        name,
        phalanx,
        k,
        dh,
        limits,
    }
}

fn robots() -> Vec<Robot> {
    use std::f64::consts::FRAC_PI_2;
    vec![
        robot(
            "finger3",
            "finger3.urdf",
            vec![
                (0.025, FRAC_PI_2, 0.0),
                (0.075, FRAC_PI_2, 0.0),
                (0.116, 0.0, 0.0),
            ],
        ),
        robot(
            "ur5",
            "ur5_dh.urdf",
            vec![
                (0.0, FRAC_PI_2, 0.089159),
                (-0.425, 0.0, 0.0),
                (-0.39225, 0.0, 0.0),
                (0.0, FRAC_PI_2, 0.10915),
                (0.0, -FRAC_PI_2, 0.09465),
                (0.0, 0.0, 0.0823),
            ],
        ),
    ]
}

fn random_q(rng: &mut ChaCha8Rng, limits: &[(f64, f64)]) -> Vec<f64> {
    limits
        .iter()
        .map(|&(lo, hi)| rng.random_range(lo..hi))
        .collect()
}

fn floor_fk(dh: &[(f64, f64, f64)], q: &[f64]) -> Matrix4<f64> {
    dh.iter()
        .zip(q)
        .fold(Matrix4::identity(), |t, (&(a, alpha, d), &qi)| {
            t * phalanx_testkit::dh_eq1_matrix(a, alpha, d, qi)
        })
}

fn floor_frames(dh: &[(f64, f64, f64)], q: &[f64], frames: &mut [Matrix4<f64>]) {
    let mut t = Matrix4::identity();
    for ((&(a, alpha, d), &qi), f) in dh.iter().zip(q).zip(frames.iter_mut()) {
        t *= phalanx_testkit::dh_eq1_matrix(a, alpha, d, qi);
        *f = t;
    }
}

/// Hand-written geometric Jacobian: z_{i-1} × (p − p_{i-1}) and z_{i-1}.
fn floor_jacobian(
    dh: &[(f64, f64, f64)],
    q: &[f64],
    frames: &mut [Matrix4<f64>],
    j: &mut Matrix6xX<f64>,
) {
    floor_frames(dh, q, frames);
    let p = frames[dh.len() - 1].fixed_view::<3, 1>(0, 3).into_owned();
    let mut z = Vector3::z();
    let mut o = Vector3::zeros();
    for i in 0..dh.len() {
        let linear = z.cross(&(p - o));
        for r in 0..3 {
            j[(r, i)] = linear[r];
            j[(r + 3, i)] = z[r];
        }
        z = frames[i].fixed_view::<3, 1>(0, 2).into_owned();
        o = frames[i].fixed_view::<3, 1>(0, 3).into_owned();
    }
}

fn kinematics(c: &mut Criterion) {
    for r in robots() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let qs: Vec<Vec<f64>> = (0..RING).map(|_| random_q(&mut rng, &r.limits)).collect();
        let n = r.phalanx.dof();
        // The floor must agree with both libraries.
        let tip = r.phalanx.fk(&qs[0]).unwrap().to_homogeneous();
        assert!(
            (floor_fk(&r.dh, &qs[0]) - tip).abs().max() < 1e-12,
            "floor disagrees"
        );

        let mut group = c.benchmark_group(format!("fk_end/{}", r.name));
        let mut i = 0;
        group.bench_function("phalanx", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                black_box(r.phalanx.fk(black_box(&qs[i])).unwrap())
            })
        });
        group.bench_function("k", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                r.k.set_joint_positions(black_box(&qs[i])).unwrap();
                black_box(r.k.end_transform())
            })
        });
        group.bench_function("nalgebra DH (floor)", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                black_box(floor_fk(black_box(&r.dh), black_box(&qs[i])))
            })
        });
        group.finish();

        let mut group = c.benchmark_group(format!("fk_frames/{}", r.name));
        let mut frames = vec![Isometry3::identity(); r.phalanx.joints().len()];
        let mut matrices = vec![Matrix4::identity(); n];
        group.bench_function("phalanx", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                black_box(
                    r.phalanx
                        .fk_frames_into(black_box(&qs[i]), &mut frames)
                        .unwrap(),
                );
            })
        });
        group.bench_function("k", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                r.k.set_joint_positions(black_box(&qs[i])).unwrap();
                black_box(r.k.update_transforms())
            })
        });
        group.bench_function("nalgebra DH (floor)", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                floor_frames(black_box(&r.dh), black_box(&qs[i]), &mut matrices);
                black_box(&matrices);
            })
        });
        group.finish();

        let mut group = c.benchmark_group(format!("jacobian/{}", r.name));
        let mut j = Matrix6xX::zeros(n);
        group.bench_function("phalanx", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                black_box(r.phalanx.jacobian_into(black_box(&qs[i]), &mut j).unwrap());
            })
        });
        group.bench_function("k", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                r.k.set_joint_positions(black_box(&qs[i])).unwrap();
                r.k.update_transforms();
                black_box(k::jacobian(&r.k))
            })
        });
        group.bench_function("nalgebra DH (floor)", |b| {
            b.iter(|| {
                i = (i + 1) % RING;
                floor_jacobian(black_box(&r.dh), black_box(&qs[i]), &mut matrices, &mut j);
                black_box(&j);
            })
        });
        group.finish();
    }
}

/// Median of a sample, in microseconds.
fn median_us(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2] * 1e6
}

fn ik_table(_: &mut Criterion) {
    println!("\nIK over 1000 seeded reachable targets (FK of random joints within limits)");
    println!("| robot | target | solver | start | solved | median per solve |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for r in robots() {
        let n = r.phalanx.dof();
        let position_only = n < 6;
        let mut rng = ChaCha8Rng::seed_from_u64(2026);
        let goals: Vec<Isometry3<f64>> = (0..1000)
            .map(|_| r.phalanx.fk(&random_q(&mut rng, &r.limits)).unwrap())
            .collect();
        let target_kind = if position_only {
            "position 1e-6 m"
        } else {
            "pose 1e-6 m, 1e-6 rad"
        };
        // A fixed start away from the stretched-out singularity at zero,
        // where k's undamped solver cannot invert its Jacobian.
        let zero = vec![0.3; n];

        // phalanx, fixed start.
        let ik = Restarts::new(DlsIk::default());
        let (mut solved, mut times) = (0, Vec::new());
        for g in &goals {
            let target = if position_only {
                IkTarget::Position(g.translation.vector)
            } else {
                IkTarget::Pose(*g)
            };
            let t0 = Instant::now();
            let rep = ik.solve(&r.phalanx, &target, &zero).unwrap();
            times.push(t0.elapsed().as_secs_f64());
            solved += usize::from(rep.status == IkStatus::Converged);
        }
        println!(
            "| {} | {target_kind} | phalanx Restarts<DlsIk> (up to 50 restarts) | 0.3 rad each | {:.1}% | {:.2} µs |",
            r.name,
            solved as f64 / 10.0,
            median_us(times)
        );

        // k, fixed start, at the same tolerances and at the looser ones of
        // the peer measurements (0.1 mm, 1 mrad).
        for (tolerance_m, tolerance_rad, label) in
            [(1e-6, 1e-6, target_kind), (1e-4, 1e-3, "0.1 mm, 1 mrad")]
        {
            let solver = k::JacobianIkSolver::new(tolerance_m, tolerance_rad, 0.5, 100);
            let constraints = if position_only {
                k::Constraints {
                    rotation_x: false,
                    rotation_y: false,
                    rotation_z: false,
                    ..Default::default()
                }
            } else {
                k::Constraints::default()
            };
            let (mut solved, mut times) = (0, Vec::new());
            for g in &goals {
                let t = g.translation.vector;
                let q = g.rotation.quaternion();
                let target = k::nalgebra::Isometry3::from_parts(
                    k::nalgebra::Translation3::new(t.x, t.y, t.z),
                    k::nalgebra::UnitQuaternion::new_normalize(k::nalgebra::Quaternion::new(
                        q.w, q.i, q.j, q.k,
                    )),
                );
                r.k.set_joint_positions(&zero).unwrap();
                let t0 = Instant::now();
                let result = k::InverseKinematicsSolver::solve_with_constraints(
                    &solver,
                    &r.k,
                    &target,
                    &constraints,
                );
                let ok = result.is_ok();
                times.push(t0.elapsed().as_secs_f64());
                solved += usize::from(ok);
            }
            println!(
                "| {} | {label} | k JacobianIkSolver | 0.3 rad each | {:.1}% | {:.2} µs |",
                r.name,
                solved as f64 / 10.0,
                median_us(times)
            );
        }

        // phalanx tracking: start from the previous solution, target moved
        // by at most 5 mm.
        let mut q = random_q(&mut rng, &r.limits);
        let (mut solved, mut times) = (0, Vec::new());
        let mut previous = q.clone();
        for _ in 0..1000 {
            let before = r.phalanx.fk(&q).unwrap().translation.vector;
            let mut step: Vec<f64> = (0..n).map(|_| rng.random_range(-0.02..0.02)).collect();
            let mut next: Vec<f64> = q.iter().zip(&step).map(|(a, b)| a + b).collect();
            while (r.phalanx.fk(&next).unwrap().translation.vector - before).norm() > 5e-3 {
                step.iter_mut().for_each(|s| *s *= 0.5);
                next = q.iter().zip(&step).map(|(a, b)| a + b).collect();
            }
            let goal = r.phalanx.fk(&next).unwrap();
            let target = if position_only {
                IkTarget::Position(goal.translation.vector)
            } else {
                IkTarget::Pose(goal)
            };
            let t0 = Instant::now();
            let rep = ik.solve(&r.phalanx, &target, &previous).unwrap();
            times.push(t0.elapsed().as_secs_f64());
            solved += usize::from(rep.status == IkStatus::Converged);
            previous = rep.q;
            q = next;
        }
        println!(
            "| {} | {target_kind}, moved ≤ 5 mm | phalanx DlsIk | previous solution | {:.1}% | {:.2} µs |",
            r.name,
            solved as f64 / 10.0,
            median_us(times)
        );
    }
}

/// A whole hand: every link frame of the Shadow hand (24 joints, 33 links)
/// from the tree in one pass, against the same fingertips as five serial
/// chains from the root, each with all its frames, one after another.
fn hand_tree(c: &mut Criterion) {
    use phalanx::kinematics::KinematicTree;
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/crates/kinematics/tests/data/hands/shadow_hand/shadow_hand_right.urdf"
    );
    let tree = KinematicTree::from_urdf_file(file).unwrap();
    let tips = ["thtip", "fftip", "mftip", "rftip", "lftip"];
    let names: Vec<&str> = tree.variable_names().collect();
    let chains: Vec<(SerialChain, Vec<usize>)> = tips
        .iter()
        .map(|tip| {
            let chain = SerialChain::from_urdf_file(file, tree.root(), tip).unwrap();
            let slots = chain
                .variable_names()
                .map(|n| names.iter().position(|m| *m == n).unwrap())
                .collect();
            (chain, slots)
        })
        .collect();
    let limits: Vec<(f64, f64)> = tree
        .variable_limits()
        .iter()
        .map(|l| l.map_or((-1.0, 1.0), |l| l.electrical()))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let qs: Vec<Vec<f64>> = (0..RING).map(|_| random_q(&mut rng, &limits)).collect();
    let mut frames = vec![Isometry3::identity(); tree.link_count()];
    let mut chain_frames: Vec<Vec<Isometry3<f64>>> = chains
        .iter()
        .map(|(c, _)| vec![Isometry3::identity(); c.joints().len()])
        .collect();
    let mut chain_q: Vec<Vec<f64>> = chains.iter().map(|(c, _)| vec![0.0; c.dof()]).collect();

    let mut group = c.benchmark_group("hand_fk/shadow");
    let mut i = 0;
    group.bench_function("tree, all 33 frames", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            tree.fk_into(black_box(&qs[i]), &mut frames).unwrap();
            black_box(&frames);
        })
    });
    group.bench_function("five chains, each with its frames", |b| {
        b.iter(|| {
            i = (i + 1) % RING;
            let q = black_box(&qs[i]);
            for (k, (chain, slots)) in chains.iter().enumerate() {
                for (v, &s) in chain_q[k].iter_mut().zip(slots) {
                    *v = q[s];
                }
                black_box(
                    chain
                        .fk_frames_into(&chain_q[k], &mut chain_frames[k])
                        .unwrap(),
                );
            }
        })
    });
    group.finish();
}

criterion_group!(benches, kinematics, hand_tree, ik_table);
criterion_main!(benches);
