//! inmoov knowledge: the body of the `inmoov_knowledge` example and of `paper_systems`.

use crate::common::{Chart, Options, Series, plot};

use phalanx::grasp::{
    CSV_ORDER, Grasp, GraspMode, GraspSequence, GraspType, NetworkGrasp, leave_one_out,
};
use phalanx::learn::Backprop;
use phalanx::prelude::*;
use phalanx::presets::inmoov;

type Error = Box<dyn std::error::Error>;

/// The fingers in the column order of Appendix C, with the thesis's names.
fn appendix_c() -> impl Iterator<Item = (Finger, &'static str)> {
    CSV_ORDER.fingers().into_iter().map(|f| match f {
        Finger::Little => (f, "pinky"),
        _ => (f, f.name()),
    })
}

/// Runs the system end to end, plots into `options.out`.
pub(crate) fn run(options: &Options) -> Result<(), Error> {
    let kb = inmoov::knowledge_base();
    let tolerances = inmoov::tolerances();
    println!(
        "## InMoov knowledge base (Appendix C of the InMoov thesis): {} records\n",
        kb.len()
    );
    let lm = LevenbergMarquardt::default();

    println!("### Known and unknown objects (section 4.2.2)\n");
    println!(
        "| object | model | index | middle | ring | pinky | thumb | clamped | outside known ranges |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let net = NetworkGrasp::fit(&kb, 24, &lm, 0)?;
    let knn = KnnGrasp::new(&kb, 2)?;
    let objects = [
        (
            "C1 [51.5, 197, 5.5]",
            ObjectFeatures {
                diameter_mm: 51.5,
                height_mm: 197.0,
                location_in: 5.5,
            },
            Hand::from_order(CSV_ORDER, [56.0, 112.0, 81.0, 33.0, 76.0]).map(Deg),
        ),
        (
            "unknown [61, 147, 6.5]",
            ObjectFeatures {
                diameter_mm: 61.0,
                height_mm: 147.0,
                location_in: 6.5,
            },
            Hand::from_order(CSV_ORDER, [51.0, 132.0, 116.0, 6.0, 74.0]).map(Deg),
        ),
    ];
    for (name, object, thesis) in &objects {
        let row = |model: &str, angles: Hand<Deg>, clamped: String, outside: String| {
            let a: Vec<String> = appendix_c()
                .map(|(f, _)| format!("{:.1}", angles[f].0))
                .collect();
            println!(
                "| {name} | {model} | {} | {clamped} | {outside} |",
                a.join(" | ")
            );
        };
        row("thesis network", *thesis, "–".into(), "–".into());
        for (model, p) in [
            ("3-24-5 LM", net.predict(object)?),
            ("2-NN", knn.predict(object)?),
        ] {
            let clamped: Vec<&str> = appendix_c()
                .filter(|&(f, _)| p.clamped[f])
                .map(|(_, name)| name)
                .collect();
            row(
                model,
                p.angles,
                if clamped.is_empty() {
                    "none".into()
                } else {
                    clamped.join(", ")
                },
                p.extrapolated.to_string(),
            );
        }
    }
    // Section 4.2.2's check: the known object against its manual record.
    let c1_manual = kb.records()[0].pattern;
    let c1 = net.predict(&objects[0].1)?.angles;
    let checks: Vec<String> = appendix_c()
        .map(|(f, name)| {
            let d = c1[f].0 - c1_manual[f].0;
            let ok = if d.abs() <= tolerances[f].0 {
                "within"
            } else {
                "outside"
            };
            format!("{name} {d:+.1}° ({ok} ±{})", tolerances[f].0)
        })
        .collect();
    println!(
        "\nC1 network − manual record (53, 105, 85, 30, 70): {}",
        checks.join(", ")
    );

    println!(
        "\n### Leave-one-out: mean |error| per finger (°) and held-out rows within tolerance\n"
    );
    println!(
        "| model | {} |",
        appendix_c()
            .map(|(f, name)| format!("{name} (±{})", tolerances[f].0))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    println!("| --- |{}", " --- |".repeat(5));
    let report = |name: &str, r: phalanx::grasp::LooReport| {
        let cells: Vec<String> = appendix_c()
            .map(|(f, _)| format!("{:.1} ({}/28)", r.mean_abs_deg[f], r.within[f]))
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    };
    report(
        "3-24-5 LM",
        leave_one_out(&kb, &tolerances, |b| NetworkGrasp::fit(b, 24, &lm, 0))?,
    );
    report(
        "3-5-5 LM",
        leave_one_out(&kb, &tolerances, |b| NetworkGrasp::fit(b, 5, &lm, 0))?,
    );
    for k in [1, 2, 3] {
        report(
            &format!("{k}-NN"),
            leave_one_out(&kb, &tolerances, |b| KnnGrasp::new(b, k))?,
        );
    }

    // The grasp space of section 2.3.3: every Appendix C object must fit.
    let space = phalanx::grasp::presets::inmoov::grasp_space();
    let least = kb
        .records()
        .iter()
        .map(|r| space.admit(&r.object).map(|m| (m, r.label.as_str())))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .fold((f64::INFINITY, ""), |a, b| if b.0 < a.0 { b } else { a });
    let drum = ObjectFeatures {
        diameter_mm: 95.0,
        height_mm: 120.0,
        location_in: 8.0,
    };
    println!(
        "\ngrasp space 80 × 65 × 45 mm (section 2.3.3): every Appendix C object fits, the tightest {} with {:.1} mm to spare; a 95 mm drum: {}",
        least.1,
        least.0,
        space
            .admit(&drum)
            .err()
            .map_or("fits".to_string(), |e| e.to_string())
    );

    println!("\n### Closing on the unknown object, thumb first, 60 °/s\n");
    let target = knn.predict(&objects[1].1)?.angles;
    let closing = GraspSequence::new(
        Hand::splat(Deg(0.0)),
        target,
        Hand::splat(60.0),
        kb.servo_limits(),
    )?;
    for t in [
        0.0,
        0.5,
        closing.finger_start_s(),
        closing.finger_start_s() + 0.5,
        closing.duration_s(),
    ] {
        let at = closing.at(t);
        let a: Vec<String> = appendix_c()
            .map(|(f, _)| format!("{:5.1}", at[f].0))
            .collect();
        println!("  t {t:4.2} s: index..thumb {}", a.join(" "));
    }
    let samples: Vec<f64> = (0..=120)
        .map(|k| closing.duration_s() * 1.1 * k as f64 / 120.0)
        .collect();
    plot(
        options,
        "inmoov_closing.svg",
        &Chart {
            title: "Thumb-first closing on the unknown object, 60 deg/s",
            x_label: "time (s)",
            y_label: "servo angle (deg)",
            series: appendix_c()
                .map(|(f, name)| Series {
                    name,
                    points: samples.iter().map(|&t| (t, closing.at(t)[f].0)).collect(),
                })
                .collect(),
            points: false,
        },
    );

    mse_curves(options, &kb)?;

    println!("\n### Soft hand: size bins and the GRASP taxonomy\n");
    for mode in [GraspMode::Power, GraspMode::Pinch] {
        let bins = phalanx::grasp::presets::soft_hand::size_bins(mode, [1, 2, 3, 4, 5])?;
        let edges: Vec<String> = bins.edges().iter().map(|e| format!("{e:.1}")).collect();
        println!("  {mode:?} grasp bin edges (mm): {}", edges.join(", "));
    }
    let chip = phalanx::grasp::presets::soft_hand::size_bins(GraspMode::Power, [1, 2, 3, 4, 5])?;
    println!(
        "  red chip, shortest edge 75.6 mm → power bin {} (the paper: [65.2, 78.6) mm)",
        chip.bin(75.6)? + 1
    );
    let count = |t| Grasp::ALL.iter().filter(|g| g.grasp_type() == t).count();
    println!(
        "  GRASP taxonomy: {} grasps ({} power, {} intermediate, {} precision), all performed by the soft hand (Fig. 9)",
        Grasp::ALL.len(),
        count(GraspType::Power),
        count(GraspType::Intermediate),
        count(GraspType::Precision)
    );
    Ok(())
}

/// Fig. 4.10 and 4.11: MSE (deg² per angle) against hidden neurons at 1000
/// iterations and against iterations at 24 neurons, backprop (rate 0.5)
/// and LM, from start 0; the duplicate-input floor for reference.
fn mse_curves(options: &Options, kb: &KnowledgeBase) -> Result<(), Error> {
    let data = kb.dataset()?;
    let all = Split::all(data.len())?;
    let model = |h: usize| {
        Regressor::new(
            &data,
            &[h],
            &[Activation::Tansig, Activation::Purelin],
            Init::Uniform {
                scale: 0.5,
                seed: 0,
            },
        )
    };
    let bp = |n: usize| Backprop::default().with_epochs(n)?.with_min_grad(0.0);
    let sizes: Vec<usize> = if options.quick {
        vec![1, 3, 6, 12, 24]
    } else {
        (1..=26).collect()
    };
    let (mut bp_h, mut lm_h) = (vec![], vec![]);
    for &h in &sizes {
        bp_h.push((
            h as f64,
            bp(1000)?.train(&mut model(h)?, &data, &all)?.scores.all.mse,
        ));
        lm_h.push((
            h as f64,
            LevenbergMarquardt::default()
                .train(&mut model(h)?, &data, &all)?
                .scores
                .all
                .mse,
        ));
    }
    let floor = data.irreducible_mse();
    let floor_h: Vec<(f64, f64)> = sizes.iter().map(|&h| (h as f64, floor)).collect();
    println!(
        "\n### MSE against hidden neurons at 1000 iterations (Fig. 4.10): LM reaches the floor {floor:.3} deg² from {} neurons",
        lm_h.iter()
            .find(|p| p.1 < 1.01 * floor)
            .map_or(0.0, |p| p.0)
    );
    plot(
        options,
        "inmoov_mse_hidden.svg",
        &Chart {
            title: "MSE vs hidden neurons, 1000 iterations (Fig. 4.10 of the InMoov thesis)",
            x_label: "hidden neurons",
            y_label: "MSE (deg^2 per angle)",
            series: vec![
                Series {
                    name: "backprop",
                    points: bp_h,
                },
                Series {
                    name: "Levenberg-Marquardt",
                    points: lm_h,
                },
                Series {
                    name: "floor of duplicate inputs",
                    points: floor_h,
                },
            ],
            points: false,
        },
    );
    // One backprop run, its per-epoch record gives the whole curve.
    let budget = if options.quick { 5_000 } else { 100_000 };
    let record = bp(budget)?.train(&mut model(24)?, &data, &all)?;
    let curve: Vec<(f64, f64)> = record
        .epochs
        .iter()
        .filter(|e| e.epoch > 0 && (e.epoch & (e.epoch - 1) == 0 || e.epoch % 1000 == 0))
        .map(|e| ((e.epoch as f64).log10(), e.train))
        .collect();
    let lm_record = LevenbergMarquardt::default().train(&mut model(24)?, &data, &all)?;
    let lm_curve: Vec<(f64, f64)> = lm_record
        .epochs
        .iter()
        .filter(|e| e.epoch > 0)
        .map(|e| ((e.epoch as f64).log10(), e.train))
        .collect();
    println!(
        "### MSE against iterations, 24 neurons (Fig. 4.11): backprop {:.3} after {budget}, LM {:.3} after {} epochs",
        record.best().train,
        lm_record.best().train,
        lm_record.best_epoch
    );
    // The stop rules of the LabVIEW front panel (Appendix A of the InMoov thesis): minimum
    // MSE 1e-5, minimum change 1e-8, minimum step 1e-8, 1000 iterations.
    let rules = phalanx::learn::StopRules::labview();
    let lv_lm =
        LevenbergMarquardt::default()
            .with_stop_rules(rules)
            .train(&mut model(24)?, &data, &all)?;
    let lv_bp = Backprop::default()
        .with_stop_rules(rules)
        .train(&mut model(24)?, &data, &all)?;
    println!(
        "### LabVIEW stop rules: LM stops by {:?} after {} epochs (MSE {:.3}); backprop by {:?} after {} (MSE {:.3})",
        lv_lm.stop,
        lv_lm.epochs.len() - 1,
        lv_lm.best().train,
        lv_bp.stop,
        lv_bp.epochs.len() - 1,
        lv_bp.best().train
    );
    plot(
        options,
        "inmoov_mse_iterations.svg",
        &Chart {
            title: "MSE vs iterations, 24 hidden neurons (Fig. 4.11 of the InMoov thesis)",
            x_label: "log10(iterations)",
            y_label: "MSE (deg^2 per angle)",
            series: vec![
                Series {
                    name: "backprop, rate 0.5",
                    points: curve,
                },
                Series {
                    name: "Levenberg-Marquardt",
                    points: lm_curve,
                },
            ],
            points: false,
        },
    );
    Ok(())
}
