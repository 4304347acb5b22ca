//! A first run of phalanx, from a preset to an actuator command, one step
//! at a time:
//!
//! 1. a preset chain: the robotic thumb of the extra-fingers paper
//!    (DH parameters of Table 1);
//! 2. forward kinematics and the fingertip Jacobian, with its
//!    manipulability (Eq. (20) of the soft-hand paper);
//! 3. inverse kinematics back to a reachable fingertip position;
//! 4. a glove mapping: the InMoov glove,
//!    divider volts to servo commands that carry their unit;
//! 5. a grasp pattern from the InMoov knowledge base driving the same
//!    servos, finger by finger.
//!
//! Run with `cargo run --release --example quickstart`.

#![allow(clippy::print_stdout)]

use phalanx::math::manipulability;
use phalanx::prelude::*;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 1. The robotic thumb: three revolute joints, metres and radians.
    let thumb = presets::extra_fingers::robotic_thumb();
    println!(
        "Robotic thumb of the extra-fingers paper (Table 1): {} joints",
        thumb.dof()
    );

    // 2. Where is the fingertip, and how freely can it move there?
    let q = [0.2, 0.6, 0.9];
    let tip = thumb.fk(&q)?.translation.vector;
    let j = thumb.jacobian(&q)?;
    let position_rows = j.fixed_rows::<3>(0).into_owned();
    println!("  at q = {q:?} rad the tip is at {:.4?} m", tip.as_slice());
    println!(
        "  position manipulability sqrt(det(J Jᵀ)) = {:.3e} m³/rad³",
        manipulability(&position_rows)?
    );

    // 3. Back from a fingertip position to joint angles.
    let target = thumb.fk(&[-0.3, 0.9, 0.4])?.translation.vector;
    let ik = DlsIk::default().solve(&thumb, &IkTarget::Position(target), &[0.0; 3])?;
    println!(
        "  IK to {:.4?} m: {:?} after {} iterations, error {:.1e} m",
        target.as_slice(),
        ik.status,
        ik.iterations,
        ik.position_error
    );

    // 4. The InMoov glove: five divider voltages, thumb first, into servo
    //    commands clamped to Table 3.1 and converted to pulses (Eq. (3.4)).
    let mut glove = presets::inmoov::mapping();
    let mut commands = [Command::default(); 5];
    glove.apply(&[0.49, 0.44, 0.51, 0.62, 0.30], &mut commands)?;
    println!("\nInMoov glove, one frame:");
    for finger in Finger::ALL {
        if let Some(k) = glove.finger_output(finger) {
            let c = commands[k];
            let pulse = c.pulse_us.unwrap_or(f64::NAN);
            println!("  {finger:<6} servo {:>6.1}° → {pulse:.0} µs", c.deg().0);
        }
    }

    // 5. A grasp pattern for a new object, sent to the same servos by finger.
    let knn = KnnGrasp::new(&presets::inmoov::knowledge_base(), 3)?;
    let object = ObjectFeatures {
        diameter_mm: 61.0,
        height_mm: 147.0,
        location_in: 6.5,
    };
    let pattern = knn.predict(&object)?;
    glove.command_fingers(&pattern.angles, &mut commands)?;
    println!("\nGrasp for a 61 × 147 mm object at 6.5 in (3 nearest records):");
    for (finger, angle) in pattern.angles.iter() {
        if let Some(k) = glove.finger_output(finger) {
            println!(
                "  {finger:<6} {:>6.1}° → servo {:>6.1}°",
                angle.0,
                commands[k].deg().0
            );
        }
    }
    Ok(())
}
