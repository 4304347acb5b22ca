//! Arms for benchmarks and tests.

use crate::chain::SerialChain;
use phalanx_math::DhLink;
use phalanx_math::Limits;
use std::f64::consts::{FRAC_PI_2, PI};

/// A UR5-like 6-DOF arm from standard DH (d1 = 89.159, a2 = −425,
/// a3 = −392.25, d4 = 109.15, d5 = 94.65, d6 = 82.3 mm; α = 90°, 0, 0, 90°,
/// −90°, 0), limits ±180°: the `ur5_dh.urdf` peer fixture of the workspace.
pub fn ur5() -> SerialChain {
    let table = [
        (0.0, FRAC_PI_2, 0.089159),
        (-0.425, 0.0, 0.0),
        (-0.39225, 0.0, 0.0),
        (0.0, FRAC_PI_2, 0.10915),
        (0.0, -FRAC_PI_2, 0.09465),
        (0.0, 0.0, 0.0823),
    ];
    let links: Vec<DhLink> = table
        .iter()
        .map(|&(a, alpha, d)| DhLink {
            convention: phalanx_math::Convention::Standard,
            joint: phalanx_math::JointType::Revolute,
            a,
            alpha,
            d,
            theta: 0.0,
        })
        .collect();
    let names = [
        "shoulder_pan",
        "shoulder_lift",
        "elbow",
        "wrist_1",
        "wrist_2",
        "wrist_3",
    ];
    #[allow(clippy::expect_used)]
    let limits = [Limits::same(-PI, PI).expect("±π is ordered"); 6];
    #[allow(clippy::expect_used)]
    SerialChain::from_dh(&names, &links, &limits).expect("the UR5 table is a valid DH table")
}
