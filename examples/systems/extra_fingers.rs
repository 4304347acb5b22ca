//! extra fingers: the body of the `extra_fingers` example and of `paper_systems`.

use crate::common::{Chart, Noise, Options, Series, plot};
use phalanx::learn::{Ratios, TrainingRecord};
use phalanx::prelude::*;
use phalanx::presets::extra_fingers;
use phalanx::sensors::LowPass;

type Error = Box<dyn std::error::Error>;

/// Bend of a finger over a 30 s cycle: straight (A), full flexion (B) at
/// 15 s, straight again (C), as the movement test of section 4.1.
fn bend(t: f64) -> f64 {
    let phase = (t % 30.0) / 30.0;
    0.5 - 0.5 * (2.0 * std::f64::consts::PI * phase).cos()
}

/// A synthetic FSR in the shape of common datasheets, `R = 100 kΩ / F^0.9`
/// (F in newtons), in a 10 kΩ divider on 5 V, read by the Mega's 10-bit
/// ADC. Fig. 9 of the extra-fingers paper is an image: its points are not in the text.
fn fsr_counts(newtons: f64) -> Result<f64, Error> {
    let ohms = 1e5 / newtons.max(0.01).powf(0.9);
    let divider =
        phalanx::sensors::VoltageDivider::new(5.0, 10_000.0, phalanx::sensors::SensorLeg::Upper)?;
    let adc = phalanx::sensors::Adc::arduino_mega();
    Ok(f64::from(adc.counts(divider.volts(ohms)?)?.counts))
}

/// The calibration masses, grams.
const FSR_MASSES_G: [f64; 9] = [
    50.0, 100.0, 200.0, 300.0, 500.0, 700.0, 1000.0, 1200.0, 1500.0,
];

/// Fig. 9's procedure: masses on the fingertip, counts read, a cubic fit.
fn fsr_calibration() -> Result<phalanx::sensors::FsrCalibration, Error> {
    let counts = FSR_MASSES_G
        .iter()
        .map(|g| fsr_counts(g * 1e-3 * phalanx::sensors::STANDARD_GRAVITY))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(phalanx::sensors::FsrCalibration::fit(
        &counts,
        &FSR_MASSES_G,
        3,
    )?)
}

/// The calibration's worst error over its own masses, grams.
fn fsr_worst_error_g(fsr: &phalanx::sensors::FsrCalibration) -> Result<f64, Error> {
    let mut worst: f64 = 0.0;
    for g in FSR_MASSES_G {
        let n = fsr.force(fsr_counts(g * 1e-3 * phalanx::sensors::STANDARD_GRAVITY)?)?;
        worst = worst.max((n.newtons / phalanx::sensors::STANDARD_GRAVITY * 1e3 - g).abs());
    }
    Ok(worst)
}

/// Runs the system end to end, plots into `options.out`.
pub(crate) fn run(options: &Options) -> Result<(), Error> {
    println!("## Extra robotic fingers\n");
    // The network of Table 2: 2-5-6, linear (purelin) transfer functions,
    // Levenberg–Marquardt, 70/15/15. Purelin layers compose to one affine
    // map, so this net is x ↦ A·x + b however many neurons it has; a
    // tansig hidden layer, the usual MATLAB choice, is trained beside it.
    let data = extra_fingers::flex_to_servo_set();
    let split = Split::random(data.len(), Ratios::default(), 2026)?;
    let train = |hidden: Activation| -> Result<(Regressor, TrainingRecord), Error> {
        let mut net = Regressor::new(
            &data,
            &[5],
            &[hidden, Activation::Purelin],
            Init::NguyenWidrow { seed: 3 },
        )?;
        let record = LevenbergMarquardt::default()
            .with_goal(0.001)?
            .train(&mut net, &data, &split)?;
        Ok((net, record))
    };
    // Table 3 reports R by Eq. (10); Pearson's r (MATLAB's regression
    // plot) is printed beside it.
    let r = |s: Option<&phalanx::learn::Scores>| {
        s.map_or("–".to_string(), |s| {
            let f = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.4}"));
            format!("{} ({})", f(s.fit_r), f(s.pearson_r))
        })
    };
    let mut paper_net = None;
    for (name, hidden) in [
        ("purelin, as Table 2", Activation::Purelin),
        ("tansig", Activation::Tansig),
    ] {
        let (net, record) = train(hidden)?;
        let s = &record.scores;
        println!(
            "network 2-5-6 {name}, LM: stop {:?} at epoch {}; R by Eq. (10) (Pearson): train {} validation {} test {} all {}",
            record.stop,
            record.best_epoch,
            r(Some(&s.train)),
            r(s.validation.as_ref()),
            r(s.test.as_ref()),
            r(Some(&s.all))
        );
        paper_net.get_or_insert(net);
    }
    println!("(Table 3: R 0.9997 0.9999 0.9994 0.9997)");
    let net = paper_net.ok_or("no network")?;

    // Fig. 9: each FSR is calibrated with known masses, ADC counts → mass.
    let fsr = fsr_calibration()?;
    let threshold = fsr.counts_for_force(9.3)?;
    println!(
        "FSR calibration (Fig. 9 procedure, synthetic FSR): cubic over 50-1500 g, worst error {:.1} g; Table 4's 9.3 N reads {threshold:.0} counts",
        fsr_worst_error_g(&fsr)?
    );
    let mu = extra_fingers::friction_to_hold(extra_fingers::SIDE_GRIP_MAX_KG, 9.3);
    let table6 = extra_fingers::TABLE_6;
    let successes: u32 = table6.iter().map(|r| u32::from(r.1[0])).sum();
    println!(
        "side grip: 400 g held by two fingertips squeezing at most 9.3 N (the hold freezes them there) needs friction {mu:.2}; Table 6: {successes} of {} trials succeed",
        table6.len() * usize::from(extra_fingers::TRIALS)
    );

    // The 50 Hz loop.
    let (fs, seconds) = (50.0, if options.quick { 20.0 } else { 60.0 });
    let mut mapping = extra_fingers::mapping(net, Deg(0.0))?;
    let mut gate = extra_fingers::hold_gate();
    let (mut lp1, mut lp2) = (LowPass::new(5.0, fs)?, LowPass::new(5.0, fs)?);
    let mut noise = Noise::new(7);
    let (thumb_chain, finger_chain) = (
        extra_fingers::robotic_thumb(),
        extra_fingers::robotic_finger(),
    );
    let mut commands = [Command::default(); 6];
    let (mut raw, mut filtered, mut servos, mut tips, mut held_s) =
        (vec![], vec![], vec![Vec::new(); 6], [vec![], vec![]], 0.0);
    for k in 0..(seconds * fs) as usize {
        let t = k as f64 / fs;
        // Flex ADC counts over the ranges of the 30-point set, with noise.
        let x1 = 304.0 + 349.0 * bend(t) + 4.0 * noise.next();
        let x2 = 310.0 + 358.0 * bend(t - 2.0) + 4.0 * noise.next();
        // Middle finger bent hard at 40-44 s; the robotic thumb presses 9.8 N at 20-23 s.
        let x3 = if (40.0..44.0).contains(&t) {
            125.0
        } else {
            30.0
        };
        let f_rt = if (20.0..23.0).contains(&t) { 9.8 } else { 0.5 };
        // The robotic thumb's FSR reads counts; the calibration gives newtons.
        let f_rt = fsr.force(fsr_counts(f_rt)?)?.newtons;
        // x1 and x2 are finite, so the filters always have an output.
        let (y1, y2) = (lp1.update(x1).unwrap_or(x1), lp2.update(x2).unwrap_or(x2));
        mapping.apply(&[y1, y2, x3], &mut commands)?;
        let mut targets: [Deg; 6] = core::array::from_fn(|i| commands[i].deg());
        if gate.apply(x3, f_rt, 0.0, &mut targets)?.held {
            held_s += 1.0 / fs;
        }
        raw.push((t, x1));
        filtered.push((t, y1));
        for (series, v) in servos.iter_mut().zip(targets) {
            series.push((t, v.0));
        }
        // Servo 90° is the straight finger (the offset block of the extra-fingers paper).
        let q = |a: &[Deg]| {
            a.iter()
                .map(|d| (d.0 - 90.0).to_radians())
                .collect::<Vec<_>>()
        };
        for (tip, (chain, angles)) in tips.iter_mut().zip([
            (&thumb_chain, &targets[..3]),
            (&finger_chain, &targets[3..]),
        ]) {
            let p = chain.fk(&q(angles))?.translation.vector;
            tip.push((p.x * 1e3, p.z * 1e3));
        }
    }
    println!(
        "{seconds} s at 50 Hz: the network ran at 20 Hz; servos held for {held_s:.1} s (FSR 9.8 N at 20-23 s, middle flex 125 at 40-44 s)"
    );
    let reach = |tip: &Vec<(f64, f64)>| {
        let (lo, hi) = tip
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            });
        hi - lo
    };
    println!(
        "fingertip vertical travel: RT {:.0} mm, RF {:.0} mm (Fig. 11: about 70 and 80 mm on the paper's own recordings;\n  the synthetic set spans servo angles of 20-144° and 90° is taken as the straight joint, so the fingers sweep further)",
        reach(&tips[0]),
        reach(&tips[1])
    );

    plot(
        options,
        "extra_fingers_flex.svg",
        &Chart {
            title: "Thumb flex x1: raw and low-passed (5 Hz)",
            x_label: "time (s)",
            y_label: "flex (ADC counts)",
            series: vec![
                Series {
                    name: "raw",
                    points: raw,
                },
                Series {
                    name: "low-pass",
                    points: filtered,
                },
            ],
            points: false,
        },
    );
    let names = extra_fingers::SERVOS;
    plot(
        options,
        "extra_fingers_servos.svg",
        &Chart {
            title: "Servo commands (network at 20 Hz, held by Table 4)",
            x_label: "time (s)",
            y_label: "servo angle (deg)",
            series: servos
                .into_iter()
                .zip(names)
                .map(|(points, name)| Series { name, points })
                .collect(),
            points: false,
        },
    );
    let [rt, rf] = tips;
    plot(
        options,
        "extra_fingers_fingertips.svg",
        &Chart {
            title: "Fingertip trajectories by DH forward kinematics",
            x_label: "x (mm)",
            y_label: "z (mm)",
            series: vec![
                Series {
                    name: "robotic thumb",
                    points: rt,
                },
                Series {
                    name: "robotic finger",
                    points: rf,
                },
            ],
            points: false,
        },
    );
    Ok(())
}
