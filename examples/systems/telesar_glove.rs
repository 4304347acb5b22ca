//! telesar glove: the body of the `telesar_glove` example and of `paper_systems`.

use crate::common::{Chart, Noise, Options, Series, plot};
use phalanx::glove::{ArcsinBend, BendModel};
use phalanx::prelude::*;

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
    println!("## TELESAR V glove (001)\n");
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
            title: "Normalised glove bend vs joint angle (Fig. 9 of 001)",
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
    Ok(())
}
