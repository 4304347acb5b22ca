//! The wearable extra robotic fingers: the
//! robotic thumb (RT, links 1-3 of Table 1) and robotic finger (RF, links
//! 4-6), standard DH, converted to metres and radians.
//!
//! The closed forms of Eq. (2)-(6) agree with the DH product of Table 1.
//! Eq. (7) does not: it prints `a5 sin θ6` where the product gives
//! `a5 sin θ5` (the tests check the corrected form, and the printed one
//! differs by up to 150 mm). The presets follow the DH table.
//!
//! Joint limits: the servos command 0..180°, which the offset block of the extra-fingers paper
//! maps around the straight pose; ±90° per joint is used here, the range of
//! the peer fixture `finger3.urdf`.

use crate::chain::SerialChain;
use phalanx_math::DhLink;
use phalanx_math::Limits;
use std::f64::consts::FRAC_PI_2;

const MM: f64 = 1e-3;

fn chain(names: [&str; 3], alphas_deg: [f64; 3]) -> SerialChain {
    let a = [25.0 * MM, 75.0 * MM, 116.0 * MM];
    let links: Vec<DhLink> = a
        .iter()
        .zip(alphas_deg)
        .map(|(&a, alpha)| DhLink {
            convention: phalanx_math::Convention::Standard,
            joint: phalanx_math::JointType::Revolute,
            a,
            alpha: alpha.to_radians(),
            d: 0.0,
            theta: 0.0,
        })
        .collect();
    // Finite constants and ordered limits: the conversion cannot fail, and
    // the tests build both presets.
    #[allow(clippy::expect_used)]
    let limits = [Limits::same(-FRAC_PI_2, FRAC_PI_2).expect("±π/2 is ordered"); 3];
    #[allow(clippy::expect_used)]
    SerialChain::from_dh(&names, &links, &limits).expect("Table 1 is a valid DH table")
}

/// The robotic thumb: `a = 25, 75, 116 mm`, `α = 90°, 90°, 0°`.
pub fn robotic_thumb() -> SerialChain {
    chain(["rt1", "rt2", "rt3"], [90.0, 90.0, 0.0])
}

/// The robotic finger: `a = 25, 75, 116 mm`, `α = 90°, 0°, 0°`.
pub fn robotic_finger() -> SerialChain {
    chain(["rf1", "rf2", "rf3"], [90.0, 0.0, 0.0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use phalanx_math::na::Vector3;

    fn eq2_4(q: &[f64]) -> Vector3<f64> {
        let (a1, a2, a3) = (0.025, 0.075, 0.116);
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s3, c3) = q[2].sin_cos();
        Vector3::new(
            a1 * c1 + a2 * c1 * c2 + a3 * s1 * s3 + a3 * c1 * c2 * c3,
            a1 * s1 + a2 * s1 * c2 - a3 * c1 * s3 + a3 * s1 * c2 * c3,
            a2 * s2 + a3 * s2 * c3,
        )
    }

    fn eq5_7(q: &[f64], as_printed: bool) -> Vector3<f64> {
        let (a4, a5, a6) = (0.025, 0.075, 0.116);
        let (s4, c4) = q[0].sin_cos();
        let (s5, c5) = q[1].sin_cos();
        let (s6, c6) = q[2].sin_cos();
        let planar = a4 + a5 * c5 + a6 * c5 * c6 - a6 * s5 * s6;
        let first = if as_printed { a5 * s6 } else { a5 * s5 };
        Vector3::new(
            c4 * planar,
            s4 * planar,
            first + a6 * c5 * s6 + a6 * s5 * c6,
        )
    }

    #[test]
    fn closed_forms_of_the_extra_fingers_paper() {
        let (rt, rf) = (robotic_thumb(), robotic_finger());
        let mut worst_printed: f64 = 0.0;
        for q in [
            [0.3, 0.6, -0.4],
            [1.2, -0.7, 0.9],
            [-0.5, 1.4, 1.5],
            [0.0, 0.0, 0.0],
        ] {
            assert_relative_eq!(
                rt.fk(&q).unwrap().translation.vector,
                eq2_4(&q),
                epsilon = 1e-15
            );
            let tip = rf.fk(&q).unwrap().translation.vector;
            assert_relative_eq!(tip, eq5_7(&q, false), epsilon = 1e-15);
            worst_printed = worst_printed.max((tip - eq5_7(&q, true)).norm());
        }
        // Eq. (7) as printed is off by centimetres: a typo, not round-off.
        assert!(worst_printed > 0.01);
        // Straight out: 216 mm along x, the length the paper states.
        assert_relative_eq!(
            rt.fk(&[0.0; 3]).unwrap().translation.vector.x,
            0.216,
            epsilon = 1e-15
        );
    }
}
