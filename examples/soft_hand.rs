//! The cable-driven soft hand of 003_ec059cf30876ebd3.txt on its own
//! parameters (Tables I-III): kinematics of the adjusted and plain models,
//! the manipulability statements of section III-D, IK to a target, and
//! motor torques for a pinch.
//!
//! Run with `cargo run --release --example soft_hand`; the numbers feed
//! docs/reproduction-soft-hand.md.

#![allow(clippy::print_stdout)]

use phalanx::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let finger = soft_hand::finger();
    let plain = finger.without_offsets();

    // Adjusted against plain model over the bending range of Fig. 5(a).
    let samples = 291; // 0.5° steps of fingertip bending, 0..145°
    let mut sq = 0.0;
    let mut worst: f64 = 0.0;
    for i in 0..samples {
        let q = finger.constrained(finger.max_bending * i as f64 / (samples - 1) as f64, 0.0);
        let d = (finger.fingertip(&q) - plain.fingertip(&q)).norm();
        sq += d * d;
        worst = worst.max(d);
    }
    println!("Adjusted vs plain pseudo-rigid model, fingertip bending 0..145°:");
    println!(
        "  RMS difference {:.2} mm, largest {:.2} mm",
        (sq / samples as f64).sqrt() * 1e3,
        worst * 1e3
    );

    // Section III-D: w at q_d = 0 against the joint angle q = q_a = q_b = q_c.
    for (name, model) in [("adjusted", &finger), ("plain", &plain)] {
        let profile: Vec<(f64, f64)> = (0..=4833)
            .map(|i| {
                let deg = i as f64 * 0.01;
                (
                    deg,
                    model.manipulability(&model.constrained(3.0 * deg.to_radians(), 0.0)),
                )
            })
            .collect();
        let (at, w_max) = profile
            .iter()
            .copied()
            .fold((0.0, 0.0), |b, p| if p.1 > b.1 { p } else { b });
        let high: Vec<f64> = profile
            .iter()
            .filter(|p| p.1 >= 0.5 * w_max)
            .map(|p| p.0)
            .collect();
        println!("\nManipulability at q_d = 0, {name} model (0.01° steps of the joint angle):");
        println!(
            "  maximum w = {:.4e} m³/rad³ = {:.4} dm³/rad³ at q = {:.2}°",
            w_max,
            w_max * 1e3,
            at
        );
        println!(
            "  w ≥ 0.5 w_max for q in {:.2}° .. {:.2}°",
            high.first().copied().unwrap_or(f64::NAN),
            high.last().copied().unwrap_or(f64::NAN)
        );
    }

    // The 0.5° workspace map of one finger and of the hand.
    let step = 0.5f64.to_radians();
    let map = finger.manipulability_map(step)?;
    if let (Some(best), Some((lo, hi))) = (map.best(), map.bending_range_above(0.5)) {
        println!(
            "\nWorkspace map of one finger, 0.5° grid ({} poses):",
            map.points.len()
        );
        println!(
            "  maximum w = {:.4e} m³/rad³ at bending {:.1}° (q = {:.2}°), abduction {:.1}°",
            best.w,
            best.bending.to_degrees(),
            best.bending.to_degrees() / 3.0,
            best.abduction.to_degrees()
        );
        println!(
            "  w_norm ≥ 0.5 for joint angles q in {:.2}° .. {:.2}° over abduction −30°..30°",
            lo.to_degrees() / 3.0,
            hi.to_degrees() / 3.0
        );
    }
    let hand = soft_hand::hand();
    let hand_map = hand.manipulability_map(step)?;
    println!(
        "  whole hand: {} fingers, largest w {:.4e} m³/rad³",
        hand_map.fingers.len(),
        hand_map.w_max
    );

    // IK to a reachable target (the tip at 70° bending, 10° abduction) and
    // the motor angles of Eq. (13).
    let target = finger.fingertip(&finger.constrained(70f64.to_radians(), 10f64.to_radians()));
    let ik = finger.solve_ik(&target, &SoftIkSettings::default())?;
    println!(
        "\nIK to {:.2?} mm: {:?} after {} iterations",
        (target * 1e3).as_slice(),
        ik.status,
        ik.iterations
    );
    println!(
        "  joints {:.2?}°, motors {:.2?}°, residual {:.2e} m",
        ik.q.map(f64::to_degrees),
        ik.motors.map(f64::to_degrees),
        ik.residual
    );

    // Motor torques to pinch with 2 N at that pose (Eq. 14-19).
    let contact = PinchContact::fingertip(&finger);
    let statics = finger.motor_torques(&ik.q, &[2.0, 0.0], &contact)?;
    println!("\nPinch of 2 N at that pose: {:?}", statics.status);
    println!(
        "  tensions {:.2?} N, motor torques {:.4?} N·m, torque mismatch {:.2e} N·m",
        statics.tensions, statics.motor_torques, statics.residual
    );
    Ok(())
}
