//! soft hand: the body of the `soft_hand` example and of `paper_systems`.

use crate::common::{Chart, Options, Series, plot};
use phalanx::control::FingerMotors;
use phalanx::grasp::GraspMode;
use phalanx::kinematics::{PinchContact, SoftIk};
use phalanx::math::{Hand, Rad};
use phalanx::presets::soft_hand;

type Error = Box<dyn std::error::Error>;

/// Runs the system end to end, plots into `options.out`.
pub(crate) fn run(options: &Options) -> Result<(), Error> {
    let finger = soft_hand::finger();
    let mut profiles = Vec::new();
    let plain = finger.without_offsets();

    // Adjusted against plain model over the bending range of Fig. 5(a).
    let samples = 291; // 0.5° steps of fingertip bending, 0..145°
    let mut sq = 0.0;
    let mut worst: f64 = 0.0;
    for i in 0..samples {
        let q = finger.constrained(finger.max_bending * i as f64 / (samples - 1) as f64, 0.0)?;
        let d = (finger.fingertip(&q)? - plain.fingertip(&q)?).norm();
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
                let q = model.constrained(3.0 * deg.to_radians(), 0.0)?;
                Ok((deg, model.manipulability(&q)?))
            })
            .collect::<phalanx::kinematics::Result<_>>()?;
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
            "  maximum w = {w_max:.4e} m³/rad³ at q = {at:.2}° (Fig. 8(a): 21.9°; its value 0.136 has no unit and is not reproduced)"
        );
        println!(
            "  w ≥ 0.5 w_max for q in {:.2}° .. {:.2}°",
            high.first().copied().unwrap_or(f64::NAN),
            high.last().copied().unwrap_or(f64::NAN)
        );
        let every_tenth = profile
            .iter()
            .step_by(10)
            .map(|&(q, w)| (q, w * 1e4))
            .collect();
        profiles.push(Series {
            name,
            points: every_tenth,
        });
    }
    plot(
        options,
        "soft_hand_manipulability.svg",
        &Chart {
            title: "Manipulability of one finger at zero abduction (Fig. 8(a) of the soft-hand paper)",
            x_label: "joint angle q = q_a = q_b = q_c (deg)",
            y_label: "w (1e-4 m^3/rad^3)",
            series: profiles,
            points: false,
        },
    );

    // The 0.5° workspace map of one finger and of the hand.
    let step = if options.quick { 2.0f64 } else { 0.5 }.to_radians();
    let map = finger.manipulability_map(step)?;
    // Fig. 8(b): the fingertip workspace in the bending plane, by manipulability class.
    let mut classes = [vec![], vec![], vec![]];
    for (p, w) in map.points.iter().zip(map.normalised()) {
        let class = if w >= 0.5 {
            0
        } else if w >= 0.25 {
            1
        } else {
            2
        };
        classes[class].push((p.fingertip.y * 1e3, p.fingertip.z * 1e3));
    }
    let [high, mid, low] = classes;
    plot(
        options,
        "soft_hand_workspace.svg",
        &Chart {
            title: "Fingertip workspace by normalised manipulability (Fig. 8(b) of the soft-hand paper)",
            x_label: "y (mm)",
            y_label: "z (mm)",
            series: vec![
                Series {
                    name: "w_norm >= 0.5",
                    points: high,
                },
                Series {
                    name: "0.25 <= w_norm < 0.5",
                    points: mid,
                },
                Series {
                    name: "w_norm < 0.25",
                    points: low,
                },
            ],
            points: true,
        },
    );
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
    hand_workspace(options, &hand_map)?;
    box_pinch(&hand, hand_map.w_max)?;

    // IK to a reachable target (the tip at 70° bending, 10° abduction) and
    // the motor angles of Eq. (13).
    let target = finger.fingertip(&finger.constrained(70f64.to_radians(), 10f64.to_radians())?)?;
    let ik = finger.solve_ik(&target, &SoftIk::default())?;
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
        ik.position_error
    );

    // Motor torques to pinch with 2 N at that pose (Eq. 14-19).
    let contact = PinchContact::fingertip(&finger);
    let statics = finger.motor_torques(&ik.q, &[2.0, 0.0], &contact)?;
    println!("\nPinch of 2 N at that pose: {:?}", statics.status);
    println!(
        "  tensions {:.2?} N, motor torques {:.4?} N·m, torque mismatch {:.2e} N·m",
        statics.tensions, statics.motor_torques, statics.residual
    );

    size_bins()?;
    filling(options)?;
    Ok(())
}

/// Fig. 8(c): the whole hand's fingertip workspace, side view (x towards
/// the thumb, z out of the palm), by normalised manipulability. At most
/// 4000 points per class keep the SVG small.
fn hand_workspace(
    options: &Options,
    map: &phalanx::kinematics::HandManipulabilityMap,
) -> Result<(), Error> {
    let (mut high, mut low) = (vec![], vec![]);
    for (_, finger) in &map.fingers {
        for p in &finger.points {
            let point = (p.fingertip.x * 1e3, p.fingertip.z * 1e3);
            if p.w / map.w_max >= 0.5 {
                high.push(point);
            } else {
                low.push(point);
            }
        }
    }
    let share = high.len() as f64 / (high.len() + low.len()).max(1) as f64;
    println!(
        "  Fig. 8(c): {:.0} % of the hand's fingertip positions have w_norm ≥ 0.5",
        100.0 * share
    );
    let thin = |v: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        let every = v.len().div_ceil(4000).max(1);
        v.into_iter().step_by(every).collect()
    };
    plot(
        options,
        "soft_hand_hand_workspace.svg",
        &Chart {
            title: "Soft hand workspace by normalised manipulability (Fig. 8(c) of the soft-hand paper)",
            x_label: "x, towards the thumb (mm)",
            y_label: "z, out of the palm (mm)",
            series: vec![
                Series {
                    name: "w_norm >= 0.5",
                    points: thin(high),
                },
                Series {
                    name: "w_norm < 0.5",
                    points: thin(low),
                },
            ],
            points: true,
        },
    );
    Ok(())
}

/// Section IV-E: the 60 × 90 × 60 mm box held in a pinch across 60 mm,
/// "average normalized manipulability value w_norm of all fingers ... 0.71".
/// The paper does not give the posture; this is the best 60 mm pinch on a
/// 0.5° grid.
fn box_pinch(hand: &phalanx::kinematics::SoftHand, w_max: f64) -> Result<(), Error> {
    match hand.pinch_posture(0.060, 0.5f64.to_radians(), w_max)? {
        Some(p) => println!(
            "  60 mm box pinch (section IV-E, paper: mean w_norm 0.71): best mean w_norm {:.2}, fingers bent {:.1}°, thumb {:.1}°, tips {:.0} mm above the palm",
            p.mean_w_norm,
            p.finger_bending.to_degrees(),
            p.thumb_bending.to_degrees(),
            p.height * 1e3
        ),
        None => println!("  60 mm box pinch: no posture of the hand puts the tips 60 mm apart"),
    }
    Ok(())
}

/// Section IV-C: the shortest bounding-box edge picks a bin and its stored
/// motor input. The motor inputs here are placeholders (bin numbers); the
/// paper tunes one per bin on the hand.
fn size_bins() -> Result<(), Error> {
    println!("\nSize-bin grasp choice (section IV-C):");
    let power = phalanx::grasp::presets::soft_hand::size_bins(
        GraspMode::Power,
        ["P1", "P2", "P3", "P4", "P5"],
    )?;
    let pinch = phalanx::grasp::presets::soft_hand::size_bins(
        GraspMode::Pinch,
        ["p1", "p2", "p3", "p4", "p5"],
    )?;
    for (object, edge_mm, mode) in [
        ("red chip", 75.6, GraspMode::Power),
        ("tennis ball (from above)", 66.0, GraspMode::Pinch),
        ("jello box (from above)", 35.0, GraspMode::Pinch),
        ("pen", 10.0, GraspMode::Pinch),
    ] {
        let bins = if mode == GraspMode::Power {
            &power
        } else {
            &pinch
        };
        match bins.motor_input(edge_mm) {
            Ok(input) => println!("  {object}: {edge_mm} mm, {mode:?} → motor input {input}"),
            Err(e) => println!("  {object}: {e}"),
        }
    }
    Ok(())
}

/// A bottle held by friction, invented for this example: the grip is
/// `mu · grip_per_rad ·` (how far the five bend motors have closed past
/// first contact); while the weight exceeds it the bottle slides at
/// 2 mm/s. Water comes in three pours of about 65 g, as in Fig. 16; the
/// empty 40 g bottle is held, the first pour makes it slip. Returns the
/// final drop (m) and, per 0.2 s sample, `(t, drop mm, thumb and index
/// bend motors deg)`.
fn fill(compensate: bool) -> Result<(f64, Vec<[f64; 4]>), Error> {
    let mut slip = soft_hand::slip_compensator();
    let contact: f64 = 0.35; // bend-motor angle at first contact, rad
    let mut motors = Hand::splat(FingerMotors {
        bend: Rad(contact + 0.02),
        lateral: Rad(0.0),
    });
    let (grip_per_rad, mu, dt) = (6.25, 0.8, 0.2);
    let (mut mass_kg, mut drop_m, mut trace) = (0.040, 0.0, vec![]);
    for step in 0..150 {
        let t = step as f64 * dt;
        if (2.0..4.0).contains(&t) || (10.0..12.0).contains(&t) || (18.0..20.0).contains(&t) {
            mass_kg += 0.0065;
        }
        let squeeze: f64 = motors.values().map(|m| (m.bend.0 - contact).max(0.0)).sum();
        if mass_kg * 9.81 > mu * grip_per_rad * squeeze {
            drop_m += 2e-3 * dt;
        }
        if compensate {
            slip.update(drop_m, &mut motors);
        }
        trace.push([
            t,
            drop_m * 1e3,
            motors.thumb.bend.to_deg().0,
            motors.index.bend.to_deg().0,
        ]);
        if drop_m > 0.05 {
            break; // fallen out of the hand
        }
    }
    Ok((drop_m, trace))
}

fn filling(options: &Options) -> Result<(), Error> {
    println!("\nSlip compensation while filling a held bottle (Eq. (24)-(25)):");
    let fate = |drop: f64| if drop > 0.05 { "fell" } else { "held" };
    let (drop, trace) = fill(true)?;
    println!(
        "  with compensation: {:.2} mm lower at the end: {}",
        drop * 1e3,
        fate(drop)
    );
    let (drop_without, without) = fill(false)?;
    println!(
        "  without: slid {:.0} mm: {}",
        drop_without * 1e3,
        fate(drop_without)
    );
    let col = |rows: &[[f64; 4]], k: usize| rows.iter().map(|r| (r[0], r[k])).collect::<Vec<_>>();
    plot(
        options,
        "soft_hand_slip_drop.svg",
        &Chart {
            title: "Marker drop along gravity while filling (like Fig. 16(c) of the soft-hand paper)",
            x_label: "time (s)",
            y_label: "marker drop (mm)",
            series: vec![
                Series {
                    name: "with slip compensation",
                    points: col(&trace, 1),
                },
                Series {
                    name: "without",
                    points: col(&without, 1),
                },
            ],
            points: false,
        },
    );
    plot(
        options,
        "soft_hand_slip_motors.svg",
        &Chart {
            title: "Bend motors raised by k_s |dx| on each slip (Eq. (25) of the soft-hand paper)",
            x_label: "time (s)",
            y_label: "bend motor angle (deg)",
            series: vec![
                Series {
                    name: "thumb (k_s 7.75)",
                    points: col(&trace, 2),
                },
                Series {
                    name: "index (k_s 9.46)",
                    points: col(&trace, 3),
                },
            ],
            points: false,
        },
    );
    Ok(())
}
