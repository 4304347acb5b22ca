//! The three gloves of the papers mapped to their hands with
//! phalanx-glove:
//!
//! 1. InMoov: five flex voltages → Eq. (3.5)
//!    → servo angles → 0.5–2 ms pulses (Eq. (3.4)), with the bounds moved
//!    at run time, a broken sensor, and the tendon table of Table 2.1;
//! 2. TELESAR V: 14 bend sensors → min/max →
//!    arcsin model fitted from the open hand and the OK sign → Table 1
//!    limits, with the 0.7 distal coupling;
//! 3. extra robotic fingers: a 2-5-6 network
//!    trained on the flex-to-servo set, run at 20 Hz of 50 Hz frames.
//!
//! Run with `cargo run --release --example glove_mapping`.

#![allow(clippy::print_stdout)]

use phalanx::glove::{ArcsinBend, BendModel};
use phalanx::math::Clamp;
use phalanx::prelude::*;

type Error = Box<dyn std::error::Error>;

fn main() -> Result<(), Error> {
    inmoov()?;
    telesar()?;
    extra_fingers()?;
    Ok(())
}

/// Every command in degrees, whatever its output's unit.
fn show(mapping: &HandMapping, commands: &[Command]) {
    for (o, c) in mapping.outputs().iter().zip(commands) {
        let pulse = c
            .pulse_us
            .map_or(String::new(), |p| format!("  pulse {p:.0} µs"));
        let flags = match (c.fault, c.clamp) {
            (Some(f), _) => format!("  fault {f:?} (safe value)"),
            (None, Clamp::None) => String::new(),
            (None, clamp) => format!("  clamped {clamp:?}"),
        };
        println!("  {:<16} {:>8.2} °{pulse}{flags}", o.name(), c.deg().0);
    }
}

fn inmoov() -> Result<(), Error> {
    println!("## InMoov glove: volts → servo degrees → pulses\n");
    let mut hand = presets::inmoov::mapping();
    let mut commands = [Command::default(); 5];
    // Thumb half bent, index fully bent, middle sensor broken, ring flat, pinky past bent.
    let frame = [0.49, 0.44, f64::NAN, 0.62, 0.25];
    hand.apply(&frame, &mut commands)?;
    println!("frame {frame:?} V, Table 3.3 bounds:");
    show(&hand, &commands);

    // The thesis GUI lets the user move the bounds: back to the measured thumb bounds.
    let thumb_servo = hand.finger_output(Finger::Thumb).unwrap_or(0);
    if let Some(BendModel::Linear(thumb)) = hand.model_mut(thumb_servo) {
        thumb.set_bounds(0.651, 0.355)?;
    }
    hand.apply(&frame, &mut commands)?;
    println!(
        "thumb bounds reset to Table 3.1 (0.651 / 0.355 V): thumb {:.2}°\n",
        commands[thumb_servo].deg().0
    );

    let index = phalanx::glove::presets::inmoov::index_joints();
    println!("index finger joints through its tendon (Table 2.1):");
    for servo in [0.0, 20.0, 45.0, 90.0, 130.0] {
        let j = index.joints_deg(servo)?;
        println!(
            "  servo {servo:>5.1}° → joints {:>5.1}° {:>5.1}° {:>5.1}°",
            j[0], j[1], j[2]
        );
    }
    println!(
        "  joint 1 at 65° needs servo {:.1}°\n",
        index.servo_deg_for(0, 65.0)?
    );
    Ok(())
}

fn telesar() -> Result<(), Error> {
    println!("## TELESAR V glove: 14 bends → arcsin model → joints (Table 1)\n");
    let mut hand = presets::telesar::mapping();
    let cal = presets::telesar::nominal_calibration();
    let normalise =
        |channel: usize, volts: f64| cal.channels()[channel].normalise(volts).map(|n| n.value);

    // Calibration poses for the index finger's middle joint J7 (sensor 4):
    // open hand at 1.15 V → 0°, OK sign at 1.85 V → 65° (the robot angle at
    // which the index meets the thumb; assumed here, the paper gives none).
    let open = normalise(4, 1.15)?;
    let ok = normalise(4, 1.85)?;
    let j7 = ArcsinBend::fit(&[(open, 0.0), (ok, 65f64.to_radians())])?;
    println!(
        "J7 fit from two poses: A = {:.4} rad, B = {:.4} rad per rad of asin",
        j7.a(),
        j7.b()
    );
    if let Some(model) = hand.model_mut(6) {
        *model = BendModel::Arcsin(j7);
    }

    let mut frame = [1.2; 14];
    frame[4] = 1.85; // OK-sign reading on the index middle sensor
    frame[3] = 2.6; // index knuckle beyond the 2.4 V calibrated top
    frame[2] = 1.9; // thumb-index (J1, thumb rotation)
    let mut commands = [Command::default(); 20];
    let report = hand.apply(&frame, &mut commands)?;
    println!("frame: index middle 1.85 V, index knuckle 2.6 V, thumb-index 1.9 V, others 1.2 V");
    show(&hand, &commands);
    println!("{} clamped, {} faults\n", report.clamped, report.faults);
    Ok(())
}

fn extra_fingers() -> Result<(), Error> {
    println!("## Extra robotic fingers: 2 flex → 2-5-6 network at 20 Hz → 6 servos\n");
    let data = presets::extra_fingers::flex_to_servo_set();
    let mut net = Regressor::fitnet(&data, 5, 3)?;
    let record = LevenbergMarquardt::default().with_goal(0.01)?.train(
        &mut net,
        &data,
        &Split::all(data.len())?,
    )?;
    println!(
        "trained in {} epochs ({:?}), MSE {:.4} deg²",
        record.best_epoch, record.stop, record.scores.all.mse
    );

    let mut hand = presets::extra_fingers::mapping(net, Deg(0.0))?;
    let mut commands = [Command::default(); 6];
    println!("50 Hz frames, thumb flex rising; the network runs on frames 0, 2, 5, 7 (20 Hz):");
    for k in 0..8 {
        let frame = [320.0 + 40.0 * k as f64, 400.0, 0.0];
        hand.apply(&frame, &mut commands)?;
        let angles: Vec<String> = commands
            .iter()
            .map(|c| format!("{:6.1}", c.deg().0))
            .collect();
        println!("  frame {k}: x1 {:>5.0} → {}°", frame[0], angles.join(" "));
    }
    Ok(())
}
