//! The grasp-time controllers of the papers with phalanx-control:
//!
//! 1. the position hold of the extra fingers (Table 4 of
//!    the extra-fingers paper) gating servo targets in a 50 Hz loop whose
//!    network stage runs at 20 Hz;
//! 2. the visual servo of the soft-hand paper (section IV-E) rotating
//!    a held box to 12°, on the toy in-hand model `InHandObject`.
//!
//! Slip compensation while a bottle fills (Eq. (24)-(25) of the soft-hand paper) runs in
//! the `soft_hand` example.
//!
//! Run with `cargo run --release --example grasp_control`.

#![allow(clippy::print_stdout)]

use phalanx::control::{InHandObject, MultiRate, ObjectPose};
use phalanx::prelude::*;

type Error = Box<dyn std::error::Error>;

fn main() -> Result<(), Error> {
    hold()?;
    servo()?;
    Ok(())
}

fn hold() -> Result<(), Error> {
    println!(
        "## Position hold (Table 4 of the extra-fingers paper), 50 Hz sensing, 20 Hz network\n"
    );
    let mut lp = MultiRate::new(50, 20)?;
    let mut gate = presets::extra_fingers::hold_gate();
    let mut targets = [Deg(0.0); 6];
    // (middle flex x3 counts, RT force N, RF force N) per 50 Hz frame.
    let frames = [
        (40.0, 0.0, 0.0),
        (60.0, 0.0, 0.0),
        (80.0, 2.0, 0.0),
        (90.0, 9.6, 0.0),
        (90.0, 9.6, 0.0),
        (90.0, 4.0, 0.0),
        (118.0, 0.0, 0.0),
        (60.0, 0.0, 0.0),
    ];
    for (k, &(x3, f1, f2)) in frames.iter().enumerate() {
        // The slow stage stands in for the network: thumb flex ramps the servos.
        if let Some(angle) = lp.step(|| 10.0 * k as f64, |flex| flex + 20.0) {
            targets = [Deg(angle); 6];
        }
        let held = gate.apply(x3, f1, f2, &mut targets)?.held;
        println!(
            "  frame {k}: x3 {x3:>5.1}, F {f1:>4.1} / {f2:>4.1} N → hold {held:<5} servo targets {:>5.1}°",
            targets[0].0
        );
    }
    println!();
    Ok(())
}

fn servo() -> Result<(), Error> {
    println!(
        "## Visual servo, in-plane rotation of a held box (section IV-E of the soft-hand paper)\n"
    );
    let mut servo = presets::soft_hand::visual_servo();
    // Half way along every motor range: room to move both ways.
    let mid = |l: Limits<Rad>| Rad(0.5 * (l.electrical().0.0 + l.electrical().1.0));
    let mut motors = servo.motor_limits().map(|m| m.map(mid));
    let mut object = InHandObject::new(motors);
    let dt = 1.0 / 30.0;
    let target = ObjectPose {
        rot_z: 12f64.to_radians(),
        ..ObjectPose::default()
    };
    let mut rise = None;
    for step in 0..(40.0 / dt) as usize {
        let t = step as f64 * dt;
        servo.update(&target, &object.pose, dt, &mut motors);
        object.step(&motors, dt);
        if rise.is_none() && object.pose.rot_z >= 0.9 * target.rot_z {
            rise = Some(t);
        }
        if step % 150 == 0 {
            println!(
                "  t {t:>5.1} s: box at {:>6.2}°",
                object.pose.rot_z.to_degrees()
            );
        }
    }
    let error = (object.pose.rot_z - target.rot_z) / target.rot_z;
    println!(
        "  rise to 90 % in {:.1} s, error after 40 s {:.1} % (the paper: rise 6.7 s, steady-state error 3.4 % on the real box)",
        rise.unwrap_or(f64::NAN),
        100.0 * error.abs()
    );
    Ok(())
}
