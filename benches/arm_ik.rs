//! Arm IK on TRAC-IK's protocol, on the real arm URDFs of the test data
//! (Panda, UR5, xArm7): targets from FK of uniform random joints within
//! the limits (seeded), every solve from the mid-limit pose, success when
//! FK of the answer is within 1e-5 m of the target on each axis and 1e-5
//! rad in rotation, a 5 ms wall budget per solve. Prints success rate,
//! median, p99 and worst time per solve, for phalanx and, in the same
//! sitting, the `k` crate's Jacobian solver.
//!
//! Run: `cargo bench --bench arm_ik` (10 000 targets an arm). Settings
//! by environment: `ARM_IK_TARGETS=1000` for fewer targets,
//! `ARM_IK_SKIP_K=1` for phalanx alone, `ARM_IK_NO_BUDGET=1` to lift the
//! 5 ms budget, so that instruction counts under callgrind do not depend
//! on how slow the instrumented run is.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]

use phalanx::kinematics::{IkSolver, IkTarget, Restarts, SerialChain};
use phalanx::na::Isometry3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};

const ARMS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/crates/kinematics/tests/data/arms"
);

/// TRAC-IK's tolerance: per axis (m) and in rotation (rad).
const TOLERANCE: f64 = 1e-5;
/// TRAC-IK's budget per solve.
const BUDGET: Duration = Duration::from_millis(5);

/// An arm: its URDF, the chain's base and tip, and the tip's joint for `k`.
struct Arm {
    name: &'static str,
    file: &'static str,
    base: &'static str,
    tip: &'static str,
    k_tip_joint: &'static str,
}

const SHARED: [Arm; 3] = [
    Arm {
        name: "panda",
        file: "panda/panda.urdf",
        base: "panda_link0",
        tip: "panda_hand_tcp",
        k_tip_joint: "panda_hand_tcp_joint",
    },
    Arm {
        name: "ur5",
        file: "ur5/ur5_robot.urdf",
        base: "base_link",
        tip: "tool0",
        k_tip_joint: "wrist_3_link-tool0_fixed_joint",
    },
    Arm {
        name: "xarm7",
        file: "xarm7/xarm7.urdf",
        base: "link_base",
        tip: "link_eef",
        k_tip_joint: "joint_eef",
    },
];

/// Whether `got` is within TRAC-IK's tolerance of `goal`.
fn within(goal: &Isometry3<f64>, got: &Isometry3<f64>) -> bool {
    let d = goal.translation.vector - got.translation.vector;
    d.iter().all(|v| v.abs() <= TOLERANCE)
        && (goal.rotation.inverse() * got.rotation).angle() <= TOLERANCE
}

/// Success rate and times of one solver over the targets.
struct Tally {
    solved: usize,
    micros: Vec<f64>,
}

impl Tally {
    fn row(mut self, arm: &str, solver: &str) -> String {
        self.micros.sort_by(f64::total_cmp);
        let n = self.micros.len();
        let at = |p: f64| self.micros[((n as f64 * p) as usize).min(n - 1)];
        format!(
            "| {arm} | {solver} | {:.2} % | {:.1} µs | {:.1} µs | {:.1} µs |",
            100.0 * self.solved as f64 / n as f64,
            at(0.5),
            at(0.99),
            self.micros[n - 1]
        )
    }
}

/// The targets as `phalanx ik --poses` reads them, for the peer script
/// (benches/peers/arm_ik_peer.py) and the CLI: target/arm-ik/ARM.csv.
fn write_targets(arm: &str, goals: &[Isometry3<f64>]) {
    use std::fmt::Write;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/target/arm-ik");
    std::fs::create_dir_all(dir).unwrap();
    let mut text = String::from("x,y,z,qx,qy,qz,qw\n");
    for g in goals {
        let (t, q) = (g.translation.vector, g.rotation.quaternion());
        // Seventeen digits: the file is the same target to the last bit.
        let _ = writeln!(
            text,
            "{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e}",
            t.x, t.y, t.z, q.i, q.j, q.k, q.w
        );
    }
    std::fs::write(format!("{dir}/{arm}.csv"), text).unwrap();
}

fn main() {
    let count: usize = std::env::var("ARM_IK_TARGETS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000)
        .max(1);
    println!(
        "\nArm IK, TRAC-IK's protocol: {count} targets an arm, from the mid-limit pose, \
         1e-5 m per axis and 1e-5 rad, 5 ms a solve"
    );
    println!("| arm | solver | solved | median | p99 | worst |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for arm in &SHARED {
        let path = format!("{ARMS}/{}", arm.file);
        let chain = SerialChain::from_urdf_file(&path, arm.base, arm.tip).unwrap();
        let limits = chain.variable_limits();
        // An unlimited (continuous) joint counts as ±π.
        let pi = std::f64::consts::PI;
        let limits: Vec<(f64, f64)> = limits
            .iter()
            .map(|&(lo, hi)| {
                if lo.is_finite() && hi.is_finite() {
                    (lo, hi)
                } else {
                    (-pi, pi)
                }
            })
            .collect();
        let mid: Vec<f64> = limits.iter().map(|(lo, hi)| 0.5 * (lo + hi)).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(2026);
        let joints: Vec<Vec<f64>> = (0..count)
            .map(|_| {
                limits
                    .iter()
                    .map(|&(lo, hi)| rng.random_range(lo..=hi))
                    .collect()
            })
            .collect();
        let goals: Vec<Isometry3<f64>> = joints.iter().map(|q| chain.fk(q).unwrap()).collect();
        write_targets(arm.name, &goals);

        let budget =
            std::env::var("ARM_IK_NO_BUDGET").map_or(BUDGET, |_| Duration::from_secs(3600));
        let ik = Restarts::arm(TOLERANCE, budget).unwrap();
        let mut tally = Tally {
            solved: 0,
            micros: Vec::with_capacity(count),
        };
        for goal in &goals {
            let t0 = Instant::now();
            let r = ik.solve(&chain, &IkTarget::Pose(*goal), &mid).unwrap();
            tally.micros.push(t0.elapsed().as_secs_f64() * 1e6);
            tally.solved += usize::from(within(goal, &chain.fk(&r.q).unwrap()));
        }
        println!("{}", tally.row(arm.name, "phalanx Restarts::arm"));

        if std::env::var("ARM_IK_SKIP_K").is_ok() {
            continue;
        }
        // k, on its own FK of the same joints (its chain starts at the
        // URDF's root, which may sit above the base).
        let k_chain = k::Chain::<f64>::from_urdf_file(&path).unwrap();
        let k_arm = k::SerialChain::from_end(k_chain.find(arm.k_tip_joint).unwrap());
        let solver = k::JacobianIkSolver::new(TOLERANCE, TOLERANCE, 0.5, 100);
        let mut tally = Tally {
            solved: 0,
            micros: Vec::with_capacity(count),
        };
        for q in &joints {
            k_arm.set_joint_positions_clamped(q);
            let goal = k_arm.end_transform();
            k_arm.set_joint_positions_clamped(&mid);
            let t0 = Instant::now();
            let ok = k::InverseKinematicsSolver::solve(&solver, &k_arm, &goal).is_ok();
            tally.micros.push(t0.elapsed().as_secs_f64() * 1e6);
            if ok {
                let got = k_arm.end_transform();
                let d = goal.translation.vector - got.translation.vector;
                let angle = (goal.rotation.inverse() * got.rotation).angle();
                tally.solved +=
                    usize::from(d.iter().all(|v| v.abs() <= TOLERANCE) && angle <= TOLERANCE);
            }
        }
        println!("{}", tally.row(arm.name, "k JacobianIkSolver (one start)"));
    }
}
