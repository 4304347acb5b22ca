//! Every kinematic model and solver setting that loads from JSON: loaded,
//! then asked for poses and inverse kinematics under a short deadline.
//! Results are finite or errors; solutions stay inside their limits.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_fuzz::{assert_finite, case, load, number, numbers};
use phalanx_kinematics::planar::CoupledPlanarFinger;
use phalanx_kinematics::{
    Deadline, DlsIk, IkSolver, IkTarget, Joint, SerialChain, SoftFinger, SoftIk, presets,
};
use phalanx_math::DhLink;
use phalanx_math::na::{Isometry3, Vector2, Vector3};
use std::time::Duration;

fn deadline() -> Deadline {
    Deadline::after(Duration::from_millis(50))
}

fn exercise(chain: &SerialChain, xs: &[f64]) {
    let q = numbers(xs, chain.dof());
    if let Ok(pose) = chain.fk(&q) {
        assert_finite("fk", pose.translation.vector.iter().copied());
    }
    let target = IkTarget::Position(Vector3::new(number(xs, 0), number(xs, 1), number(xs, 2)));
    let start = vec![0.0; chain.dof()];
    if let Ok(r) =
        DlsIk::default()
            .with_max_iterations(30)
            .solve_by(chain, &target, &start, deadline())
    {
        assert_finite("ik joints", r.q.iter().copied());
        assert_finite("ik error", [r.position_error]);
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((kind, doc, xs)) = case(data) else {
        return;
    };
    let x = |i| number(&xs, i);
    match kind % 6 {
        0 => {
            if let Some(chain) = load::<SerialChain>(doc) {
                exercise(&chain, &xs);
            }
        }
        1 => {
            if let Some(f) = load::<SoftFinger>(doc) {
                let target = Vector3::new(x(0), x(1), x(2));
                if let Ok(r) = f.solve_ik(&target, &SoftIk::default()) {
                    assert_finite("soft ik", r.q.iter().chain(&r.motors).copied());
                }
            }
        }
        2 => {
            if let Some(settings) = load::<SoftIk>(doc) {
                let f = presets::soft_hand::finger();
                let target = Vector3::new(x(0), x(1), x(2));
                if let Ok(r) = settings.solve_by(&f, &target, &[0.0; 4], deadline()) {
                    assert_finite("soft ik", r.q.iter().copied());
                }
            }
        }
        3 => {
            if let Some(f) = load::<CoupledPlanarFinger>(doc) {
                if let Ok(r) = f.solve(Vector2::new(x(0), x(1))) {
                    let [mcp, pip] = f.limits();
                    assert!(
                        mcp.0 <= r.q[0] && r.q[0] <= mcp.1 && pip.0 <= r.q[1] && r.q[1] <= pip.1
                    );
                }
                if let Ok(chain) = f.to_chain() {
                    exercise(&chain, &xs);
                }
            }
        }
        4 => {
            if let Some(links) = load::<Vec<DhLink>>(doc) {
                let names: Vec<String> = (0..links.len()).map(|k| format!("j{k}")).collect();
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                if let Ok(chain) = SerialChain::from_dh(&names, &links, &[]) {
                    exercise(&chain, &xs);
                }
            }
        }
        _ => {
            if let Some(joints) = load::<Vec<Joint>>(doc) {
                let id = Isometry3::identity();
                if let Ok(chain) = SerialChain::new(joints, id, id) {
                    exercise(&chain, &xs);
                }
            }
        }
    }
});
