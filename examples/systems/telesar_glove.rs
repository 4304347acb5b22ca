//! telesar glove: the body of the `telesar_glove` example and of `paper_systems`.

use crate::common::{Chart, Noise, Options, Series, plot};
use phalanx::control::{Obstacle, Pid, PidGains, TorqueLimiter};
use phalanx::glove::{ArcsinBend, BendModel};
use phalanx::na::Vector3;
use phalanx::prelude::*;
use phalanx::presets::telesar as hand_preset;

type Error = Box<dyn std::error::Error>;

/// Index into the 14 channels of the index finger's middle sensor.
const INDEX_MIDDLE: usize = 4;
/// Output index of J7 (index middle joint) and of the index distal joint.
const J7: usize = 6;
const INDEX_DISTAL: usize = 16;

/// Volts the synthetic sensor gives for a joint angle (rad).
fn volts(theta: f64, beta: f64) -> f64 {
    1.0 + 1.4 * (theta / beta).clamp(0.0, std::f64::consts::FRAC_PI_2).sin()
}

/// Runs the system end to end, plots into `options.out`.
pub(crate) fn run(options: &Options) -> Result<(), Error> {
    println!("## TELESAR V glove\n");
    let beta = 1.35; // rad: the finger's sensor saturates near 121°
    let mut noise = Noise::new(11);
    let frame_for = |theta: f64, noise: &mut Noise| -> Vec<f64> {
        (0..14)
            .map(|c| {
                volts(theta * if c == INDEX_MIDDLE { 1.0 } else { 0.8 }, beta)
                    + 0.003 * noise.next()
            })
            .collect()
    };

    // 1. Min/max calibration: open and close the hand a few times.
    let layout = phalanx::sensors::presets::telesar::glove();
    let mut session = layout.start_calibration();
    for k in 0..200 {
        let theta = 112f64.to_radians() * (0.5 - 0.5 * (k as f64 * 0.1).cos());
        session.record(&frame_for(theta, &mut noise))?;
    }
    let calibration = session.confirm()?;
    let ch = calibration.channels()[INDEX_MIDDLE].clone();
    println!(
        "min/max calibration of the index middle sensor: {:.3} .. {:.3} V",
        ch.raw_range().0,
        ch.raw_range().1
    );

    // 2. The two poses of section 3.3: open hand (0°) and the OK sign (65° at J7).
    let n = |theta: f64, noise: &mut Noise| {
        ch.normalise(frame_for(theta, noise)[INDEX_MIDDLE])
            .map(|r| r.value)
    };
    let (n_open, n_ok) = (n(0.0, &mut noise)?, n(65f64.to_radians(), &mut noise)?);
    let j7 = ArcsinBend::fit(&[(n_open, 0.0), (n_ok, 65f64.to_radians())])?;
    println!(
        "OK-sign fit of J7: n_open {n_open:.3}, n_ok {n_ok:.3} → A = {:.4} rad, B = {:.4} rad",
        j7.a(),
        j7.b()
    );

    let mut hand = presets::telesar::mapping();
    hand.set_calibration(Some(calibration.clone()))?;
    if let Some(model) = hand.model_mut(J7) {
        *model = BendModel::Arcsin(j7);
    }
    // For comparison: the uncalibrated default model of the preset.
    let mut uncalibrated = presets::telesar::mapping();
    uncalibrated.set_calibration(Some(calibration))?;

    // 3. Free motion: sweep the index over its range.
    let steps = if options.quick { 200 } else { 1000 };
    let mut commands = [Command::default(); 20];
    let mut other = [Command::default(); 20];
    let (mut fig9_model, mut fig9_default, mut fig9_ideal, mut distal, mut sq, mut clamped) =
        (vec![], vec![], vec![], vec![], 0.0, 0);
    for k in 0..steps {
        let theta = 120f64.to_radians() * k as f64 / (steps - 1) as f64; // past the 112° limit at the end
        let frame = frame_for(theta, &mut noise);
        let report = hand.apply(&frame, &mut commands)?;
        uncalibrated.apply(&frame, &mut other)?;
        clamped += report.clamped;
        let normalised = ch.normalise(frame[INDEX_MIDDLE])?.value;
        let (ideal_deg, model_deg) = (theta.to_degrees().min(112.0), commands[J7].deg().0);
        sq += (model_deg - ideal_deg).powi(2);
        fig9_ideal.push((normalised, ideal_deg));
        fig9_model.push((normalised, model_deg));
        fig9_default.push((normalised, other[J7].deg().0));
        distal.push((theta.to_degrees(), commands[INDEX_DISTAL].deg().0));
    }
    println!(
        "J7 modelled vs real angle over 0-120°: RMS {:.2}° (limits clamp above 112°; {} clamped commands over the sweep)",
        (sq / steps as f64).sqrt(),
        clamped
    );
    println!(
        "index distal joint follows at 0.7: {:.1}° at J7 = 112°",
        distal.last().map_or(0.0, |d| d.1)
    );

    plot(
        options,
        "telesar_fig9.svg",
        &Chart {
            title: "Normalised glove bend vs joint angle (Fig. 9 of the TELESAR V paper)",
            x_label: "normalised bend (0..1)",
            y_label: "J7 angle (deg)",
            series: vec![
                Series {
                    name: "operator (ideal)",
                    points: fig9_ideal,
                },
                Series {
                    name: "arcsin model, OK-sign fit",
                    points: fig9_model,
                },
                Series {
                    name: "uncalibrated default model",
                    points: fig9_default,
                },
            ],
            points: false,
        },
    );
    plot(
        options,
        "telesar_coupling.svg",
        &Chart {
            title: "Index distal joint coupled at 0.7 to J7",
            x_label: "operator's index middle joint (deg)",
            y_label: "robot distal joint (deg)",
            series: vec![Series {
                name: "distal",
                points: distal,
            }],
            points: false,
        },
    );

    // The preset's nominal calibration (1.0–2.4 V) and default models.
    thumb(options, presets::telesar::mapping())?;
    spread(options, presets::telesar::mapping())?;
    torque_limiting(options)?;
    Ok(())
}

/// Volts for a calibrated bend `n` (0..1) on the nominal range.
fn nominal_volts(n: f64) -> f64 {
    1.0 + 1.4 * n.clamp(0.0, 1.0)
}

/// Output index of a joint of Table 1 in the preset.
fn joint(hand: &HandMapping, name: &str) -> Result<usize, Error> {
    hand.outputs()
        .iter()
        .position(|o| o.name() == name)
        .ok_or_else(|| format!("no output {name}").into())
}

/// Step 4, the thumb: sensor 10 opposes, the thumb–index sensor abducts, the
/// roll of sensors 1, 2, 3, 10 turns the pad; the five joints drive the
/// thumb's kinematics. The operator moves from the open hand to a
/// thumb–index pinch.
fn thumb(options: &Options, mut hand: HandMapping) -> Result<(), Error> {
    let chain = hand_preset::thumb();
    let names = ["J1", "J2", "J3", "J5", "J4"];
    let outputs = names
        .iter()
        .map(|n| joint(&hand, n))
        .collect::<Result<Vec<_>, _>>()?;
    let mut commands = [Command::default(); 20];
    let mut series: Vec<Vec<(f64, f64)>> = vec![vec![]; 5];
    let steps = 50;
    let mut tip = Vector3::zeros();
    for k in 0..=steps {
        let s = f64::from(k) / f64::from(steps);
        let mut frame = [nominal_volts(0.0); 14];
        frame[hand_preset::OPPOSITION] = nominal_volts(s); // sensor 10
        frame[0] = nominal_volts(0.4 * s); // thumb knuckle
        frame[1] = nominal_volts(0.5 * s); // thumb middle
        frame[2] = nominal_volts(0.1 * s); // thumb–index: closing on the index
        hand.apply(&frame, &mut commands)?;
        let q: Vec<f64> = outputs.iter().map(|&o| commands[o].rad().0).collect();
        for (points, v) in series.iter_mut().zip(&q) {
            points.push((100.0 * s, v.to_degrees()));
        }
        tip = chain.fk(&q)?.translation.vector;
    }
    println!(
        "thumb at the end of the pinch motion: J1 {:.1}°, J3 roll {:.1}°, tip at ({:.1}, {:.1}, {:.1}) mm",
        series[0].last().map_or(0.0, |p| p.1),
        series[2].last().map_or(0.0, |p| p.1),
        1e3 * tip.x,
        1e3 * tip.y,
        1e3 * tip.z
    );
    // Which fingertips can the thumb meet? (Section 4.1 of the TELESAR V paper: index,
    // middle and ring, not the little finger.)
    let mut reach = vec![];
    for finger in [Finger::Index, Finger::Middle, Finger::Ring, Finger::Little] {
        let gap = hand_preset::pinch_gap(finger)?;
        reach.push(format!("{finger} {:.1} mm", 1e3 * gap));
    }
    println!(
        "closest thumb-to-fingertip approach (our hand geometry): {}",
        reach.join(", ")
    );
    let labels = [
        "J1 opposition (sensor 10)",
        "J2 abduction (sensor 3)",
        "J3 roll (sensors 1, 2, 3, 10)",
        "J5 thumb knuckle (sensor 1)",
        "J4 thumb middle (sensor 2)",
    ];
    plot(
        options,
        "telesar_thumb.svg",
        &Chart {
            title: "TELESAR V thumb from open hand to a thumb-index pinch",
            x_label: "motion (%)",
            y_label: "joint angle (deg)",
            series: labels
                .iter()
                .zip(series)
                .map(|(name, points)| Series { name, points })
                .collect(),
            points: false,
        },
    );
    Ok(())
}

/// Step 5, the spread: the ring–little sensor drives J12, which turns the
/// index, ring and little fingers' planes (the middle finger is fixed).
fn spread(options: &Options, mut hand: HandMapping) -> Result<(), Error> {
    let j12 = joint(&hand, "J12")?;
    let mut commands = [Command::default(); 20];
    let fingers = [Finger::Index, Finger::Middle, Finger::Ring, Finger::Little];
    let mut series: Vec<Vec<(f64, f64)>> = vec![vec![]; 4];
    for k in 0..=30 {
        let n = f64::from(k) / 30.0;
        let mut frame = [nominal_volts(0.0); 14];
        frame[11] = nominal_volts(n); // ring–little sensor
        hand.apply(&frame, &mut commands)?;
        let spread = commands[j12].rad().0;
        for (points, finger) in series.iter_mut().zip(fingers) {
            let f = hand_preset::spread_finger(finger);
            let q = [hand_preset::spread_of(finger, spread), 0.0, 0.0];
            let tip = f.fingertip(q)? + hand_preset::base_of(finger);
            points.push((spread.to_degrees(), 1e3 * tip.z));
        }
    }
    println!(
        "spread: J12 at {:.1}° moves the straight little fingertip to z = {:.1} mm (from 40 mm)",
        series[3].last().map_or(0.0, |p| p.0),
        series[3].last().map_or(0.0, |p| p.1)
    );
    plot(
        options,
        "telesar_spread.svg",
        &Chart {
            title: "Fingertips across the palm as J12 spreads the hand",
            x_label: "J12 (deg)",
            y_label: "fingertip z, towards the little finger (mm)",
            series: ["index", "middle (fixed)", "ring", "little"]
                .iter()
                .zip(series)
                .map(|(name, points)| Series { name, points })
                .collect(),
            points: false,
        },
    );
    Ok(())
}

/// Step 6, section 3.2's torque limiting on a finger closing on a 70 mm ball:
/// the fingertip holds its contact torque; the weak outer joint yields
/// into a pinch posture.
fn torque_limiting(options: &Options) -> Result<(), Error> {
    let caps = phalanx::control::presets::telesar::finger_torque_limiters();
    let uniform = [TorqueLimiter::new(1.0, 0.3)?; 2];
    let [knuckle_pi, middle_pi] = caps.map(|cap| {
        Pid::new(PidGains {
            kp: 1.0,
            ki: 3.0,
            kd: 0.0,
            output: (-cap.limit(), cap.limit()),
            derivative_tau: 0.0,
        })
    });
    let mut pid = [knuckle_pi?, middle_pi?];
    let run = |law: &mut dyn FnMut([f64; 2], [f64; 2]) -> [f64; 2]| -> Result<_, Error> {
        let mut finger = phalanx::control::presets::telesar::contact_finger(Obstacle::new(
            [0.05, 0.075],
            0.035,
            3000.0,
        )?);
        let (mut force, mut middle) = (vec![], vec![]);
        for k in 0..1600 {
            let t = f64::from(k) * 1e-3;
            let s = if t < 0.3 {
                t / 0.3
            } else if t < 1.0 {
                1.0
            } else {
                ((1.3 - t) / 0.3).max(0.0)
            };
            let target = [50f64.to_radians() * s, 70f64.to_radians() * s];
            let c = finger.step(law(target, finger.q), 1e-3)?;
            force.push((t, c.force));
            middle.push((t, finger.q[1].to_degrees()));
        }
        Ok((force, middle))
    };
    let (ff_force, ff_middle) = run(&mut |t, q| [0, 1].map(|j| caps[j].torque(t[j], q[j])))?;
    let (uni_force, uni_middle) = run(&mut |t, q| [0, 1].map(|j| uniform[j].torque(t[j], q[j])))?;
    let mut pi_law = |t: [f64; 2], q: [f64; 2]| {
        let mut out = [0.0; 2];
        for (j, p) in pid.iter_mut().enumerate() {
            out[j] = p.update(t[j], q[j], 1e-3);
        }
        out
    };
    let (pi_force, _) = run(&mut pi_law)?;
    let at = |s: &[(f64, f64)], t: f64| s.iter().find(|p| p.0 >= t - 1e-9).map_or(0.0, |p| p.1);
    println!(
        "torque limiting (section 3.2): contact force {:.2} N at 0.4 s and {:.2} N at 0.95 s with position-based caps; {:.2} → {:.2} N with a PI on the same caps",
        at(&ff_force, 0.4),
        at(&ff_force, 0.95),
        at(&pi_force, 0.4),
        at(&pi_force, 0.95)
    );
    println!(
        "pinch posture: middle joint {:.1}° (its stop) with weak outer caps, {:.1}° with the knuckle's cap on every joint",
        at(&ff_middle, 0.9),
        at(&uni_middle, 0.9)
    );
    plot(
        options,
        "telesar_torque.svg",
        &Chart {
            title: "Fingertip on a ball: contact force while the operator squeezes (0.3-1.0 s)",
            x_label: "time (s)",
            y_label: "contact force (N)",
            series: vec![
                Series {
                    name: "position-based caps (3.2 of the TELESAR V paper)",
                    points: ff_force,
                },
                Series {
                    name: "PI with the same caps",
                    points: pi_force,
                },
                Series {
                    name: "knuckle's cap on every joint",
                    points: uni_force,
                },
            ],
            points: false,
        },
    );
    plot(
        options,
        "telesar_pinch.svg",
        &Chart {
            title: "Middle joint pushed back by the contact: the pinch posture",
            x_label: "time (s)",
            y_label: "middle joint (deg)",
            series: vec![
                Series {
                    name: "weak outer caps (the TELESAR V paper)",
                    points: ff_middle,
                },
                Series {
                    name: "knuckle's cap on every joint",
                    points: uni_middle,
                },
            ],
            points: false,
        },
    );
    Ok(())
}
