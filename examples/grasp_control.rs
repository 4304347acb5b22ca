//! The grasp-time controllers of the papers with phalanx-control:
//!
//! 1. the position hold of the extra fingers (Table 4 of
//!    000_fb375101f8a70ec3.txt) gating servo targets in a 50 Hz loop whose
//!    network stage runs at 20 Hz;
//! 2. slip detection and compensation while a held bottle fills with water
//!    (Eq. (24)-(25) of 003_ec059cf30876ebd3.txt), on a simple simulated
//!    bottle documented below;
//! 3. the visual servo of 003 (section IV-E) rotating a held box to 12°
//!    and back, on the toy in-hand model `InHandObject`.
//!
//! Run with `cargo run --release --example grasp_control`.

#![allow(clippy::print_stdout)]

use phalanx::control::{
    HoldGate, InHandObject, MultiRate, ObjectPose, PositionHold, SlipCompensator, VisualServo,
};

type Error = Box<dyn std::error::Error>;

fn main() -> Result<(), Error> {
    hold()?;
    slip()?;
    servo()?;
    Ok(())
}

fn hold() -> Result<(), Error> {
    println!("## Position hold (000, Table 4), 50 Hz sensing, 20 Hz network\n");
    let mut lp = MultiRate::new(50, 20)?;
    let mut gate = HoldGate::new(PositionHold::extra_fingers(), 6);
    let mut targets = [0.0; 6];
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
            targets = [angle; 6];
        }
        let held = gate.apply(x3, f1, f2, &mut targets)?;
        println!(
            "  frame {k}: x3 {x3:>5.1}, F {f1:>4.1} / {f2:>4.1} N → hold {held:<5} servo targets {:>5.1}°",
            targets[0]
        );
    }
    println!();
    Ok(())
}

/// A bottle held by friction, invented for this example: the grip is
/// `mu · grip_per_rad ·` (how far the five bend motors have closed past
/// first contact); while the weight exceeds it the bottle slides at
/// 2 mm/s. Water comes in three pours of about 65 g each, as in Fig. 16;
/// the empty 40 g bottle is held, the first pour makes it slip.
fn fill(compensate: bool) -> Result<(f64, usize, [f64; 10]), Error> {
    let mut slip = SlipCompensator::soft_hand();
    let contact: f64 = 0.35; // bend-motor angle at first contact, rad
    let mut motors = [0.0; 10];
    for bend in motors.iter_mut().step_by(2) {
        *bend = contact + 0.02;
    }
    let (grip_per_rad, mu, dt) = (6.25, 0.8, 0.2);
    let (mut mass_kg, mut drop_m, mut events) = (0.040, 0.0, 0);
    for step in 0..150 {
        let t = step as f64 * dt;
        if (2.0..4.0).contains(&t) || (10.0..12.0).contains(&t) || (18.0..20.0).contains(&t) {
            mass_kg += 0.0065;
        }
        let squeeze: f64 = motors
            .iter()
            .step_by(2)
            .map(|m| (m - contact).max(0.0))
            .sum();
        if mass_kg * 9.81 > mu * grip_per_rad * squeeze {
            drop_m += 2e-3 * dt;
        }
        if drop_m > 0.05 {
            break; // fallen out of the hand
        }
        if compensate && slip.update(drop_m, &mut motors)?.is_some() {
            events += 1;
        }
        if compensate && step % 25 == 0 {
            println!(
                "  t {t:>5.1} s: water {:>4.0} g, marker drop {:>5.2} mm, thumb / index bend motors {:.3} / {:.3} rad",
                (mass_kg - 0.040) * 1e3,
                drop_m * 1e3,
                motors[0],
                motors[2]
            );
        }
    }
    Ok((drop_m, events, motors))
}

fn slip() -> Result<(), Error> {
    println!("## Slip compensation while filling a bottle (003, Eq. (24)-(25))\n");
    let fate = |drop: f64| if drop > 0.05 { "fell" } else { "held" };
    let (drop, events, _) = fill(true)?;
    println!(
        "  with compensation: {events} slip events, {:.2} mm lower at the end: {}",
        drop * 1e3,
        fate(drop)
    );
    let (drop, _, _) = fill(false)?;
    println!("  without: slid {:.0} mm: {}\n", drop * 1e3, fate(drop));
    Ok(())
}

fn servo() -> Result<(), Error> {
    println!("## Visual servo, in-plane rotation of a held box (003, section IV-E)\n");
    let mut servo = VisualServo::soft_hand();
    let mut motors: [f64; 10] = core::array::from_fn(|k| {
        let (lo, hi) = servo.motor_limits()[k];
        0.5 * (lo + hi)
    });
    let mut object = InHandObject::new(motors);
    let dt = 1.0 / 30.0;
    let target = ObjectPose {
        rot_z: 12f64.to_radians(),
        ..ObjectPose::default()
    };
    let mut rise = None;
    for step in 0..(40.0 / dt) as usize {
        let t = step as f64 * dt;
        servo.update(&target, &object.pose, dt, &mut motors)?;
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
