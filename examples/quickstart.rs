//! A first run of phalanx on built-in data: the robotic thumb and finger of
//! 000_fb375101f8a70ec3.txt (DH parameters of Table 1).
//!
//! 1. Forward kinematics by the DH product of Eq. (1), checked against the
//!    paper's closed forms, Eq. (2)-(7).
//! 2. The fingertip Jacobian by central differences, its manipulability
//!    (Eq. (20) of 003_ec059cf30876ebd3.txt) and its pseudo-inverse.
//! 3. Damped least-squares steps that move the thumb tip to a target.
//!
//! Run with `cargo run --release --example quickstart`.

#![allow(clippy::print_stdout)]

use phalanx::prelude::*;
use std::f64::consts::FRAC_PI_2;

/// Links 1-3 (robotic thumb) or 4-6 (robotic finger) of Table 1, in metres.
fn chain(alphas: [f64; 3]) -> Result<[DhLink; 3], phalanx::math::Error> {
    let a = [0.025, 0.075, 0.116];
    Ok([
        DhLink::revolute(a[0], alphas[0], 0.0, 0.0)?,
        DhLink::revolute(a[1], alphas[1], 0.0, 0.0)?,
        DhLink::revolute(a[2], alphas[2], 0.0, 0.0)?,
    ])
}

fn fingertip(links: &[DhLink; 3], q: &[f64]) -> Vector3<f64> {
    links
        .iter()
        .zip(q)
        .fold(Isometry3::identity(), |t, (link, &qi)| {
            t * link.transform(qi)
        })
        .translation
        .vector
}

/// Eq. (2)-(4) of 000: the thumb tip in closed form.
fn thumb_closed_form(q: &[f64]) -> Vector3<f64> {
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

/// Eq. (5)-(7) of 000: the finger tip in closed form. `as_printed` keeps the
/// `a5 sin θ6` term of Eq. (7); the DH product gives `a5 sin θ5`.
fn finger_closed_form(q: &[f64], as_printed: bool) -> Vector3<f64> {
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

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let thumb = chain([FRAC_PI_2, FRAC_PI_2, 0.0])?;
    let finger = chain([FRAC_PI_2, 0.0, 0.0])?;

    // 1. DH product against the closed forms over a grid of joint angles.
    let grid: Vec<f64> = (0..=12)
        .map(|i| (-90.0 + 15.0 * i as f64).to_radians())
        .collect();
    let (mut thumb_err, mut finger_err, mut printed_err) = (0.0f64, 0.0f64, 0.0f64);
    for &q1 in &grid {
        for &q2 in &grid {
            for &q3 in &grid {
                let q = [q1, q2, q3];
                thumb_err = thumb_err.max((fingertip(&thumb, &q) - thumb_closed_form(&q)).norm());
                let tip = fingertip(&finger, &q);
                finger_err = finger_err.max((tip - finger_closed_form(&q, false)).norm());
                printed_err = printed_err.max((tip - finger_closed_form(&q, true)).norm());
            }
        }
    }
    println!(
        "Forward kinematics of Table 1 (000_fb375101f8a70ec3.txt), {} poses:",
        grid.len().pow(3)
    );
    println!(
        "  thumb,  DH product vs Eq. (2)-(4):            max |diff| = {:.1e} m",
        thumb_err
    );
    println!(
        "  finger, DH product vs Eq. (5)-(7) corrected: max |diff| = {:.1e} m",
        finger_err
    );
    println!(
        "  finger, DH product vs Eq. (7) as printed:    max |diff| = {:.1} mm",
        printed_err * 1e3
    );
    println!("  (Eq. (7) prints a5·sin θ6 where the product gives a5·sin θ5)");

    // 2. Jacobian, manipulability and pseudo-inverse at one thumb pose.
    let q0 = [0.2, 0.6, 0.9];
    let tip = |q: &[f64], out: &mut [f64]| out.copy_from_slice(fingertip(&thumb, q).as_slice());
    let j = central_difference_jacobian(tip, &q0, 3)?;
    let j = Matrix3::from_iterator(j.iter().copied());
    let pinv = pseudo_inverse(&j)?;
    println!("\nThumb at q = {:?} rad:", q0);
    println!(
        "  fingertip        = {:.4?} m",
        fingertip(&thumb, &q0).as_slice()
    );
    println!("  manipulability w = {:.3e}", manipulability(&j));
    println!(
        "  singular values  = {:.4} .. {:.4} m/rad, rank {}",
        pinv.min_singular_value, pinv.max_singular_value, pinv.rank
    );

    // 3. Damped least-squares steps to a reachable target.
    let target = fingertip(&thumb, &[-0.3, 0.9, 0.4]);
    let mut q = q0;
    println!(
        "\nDamped least squares (λ = 0.005) to {:.4?} m:",
        target.as_slice()
    );
    for step in 1..=12 {
        let j = central_difference_jacobian(tip, &q, 3)?;
        let j = Matrix3::from_iterator(j.iter().copied());
        let error = target - fingertip(&thumb, &q);
        let dq = damped_least_squares(&j, &error, 0.005)?;
        q.iter_mut().zip(dq.iter()).for_each(|(qi, d)| *qi += d);
        let residual = (target - fingertip(&thumb, &q)).norm();
        println!("  step {step}: residual {:.2e} m", residual);
        if residual < 1e-9 {
            break;
        }
    }
    Ok(())
}
