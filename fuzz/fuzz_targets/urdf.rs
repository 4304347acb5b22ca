//! The URDF reader: any document gives a chain or an error, in time
//! linear in its joints; a chain computes finite poses or errors, and its
//! own URDF reads back.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_fuzz::{assert_finite, numbers, split};
use phalanx_kinematics::{Deadline, DlsIk, IkSolver, IkTarget, SerialChain};
use phalanx_math::na::Vector3;
use std::time::Duration;

fuzz_target!(|data: &[u8]| {
    let (doc, xs) = split(data);
    let Ok(text) = std::str::from_utf8(doc) else {
        return;
    };
    for (root, tip) in [("base", "tool"), ("world", "tool"), ("palm", "tip")] {
        let Ok(chain) = SerialChain::from_urdf_str(text, root, tip) else {
            continue;
        };
        let q = numbers(&xs, chain.dof());
        if let Ok(pose) = chain.fk(&q) {
            assert_finite("fk", pose.translation.vector.iter().copied());
        }
        if let Ok(j) = chain.jacobian(&q) {
            assert_finite("jacobian", j.iter().copied());
        }
        let target = IkTarget::Position(Vector3::new(xs.first().copied().unwrap_or(0.1), 0.0, 0.0));
        let ik = DlsIk::default().with_max_iterations(20);
        if let Ok(r) = ik.solve_by(
            &chain,
            &target,
            &vec![0.0; chain.dof()],
            Deadline::after(Duration::from_millis(50)),
        ) {
            assert_finite("ik joints", r.q.iter().copied());
        }
        if let Ok(xml) = chain.to_urdf("fuzzed") {
            SerialChain::from_urdf_str(&xml, "world", "tool").unwrap();
        }
    }
});
