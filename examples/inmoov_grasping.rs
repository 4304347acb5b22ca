//! The InMoov grasp knowledge base of 002_e7a614811c84d710.txt with
//! phalanx-grasp: learned (3-24-5 network) and nearest-neighbour patterns,
//! leave-one-out against the thesis tolerances, the known object C1 and
//! the unknown object of section 4.3, and the thumb-first closing; then
//! the soft hand's size bins and the GRASP taxonomy of
//! 003_ec059cf30876ebd3.txt.
//!
//! Run with `cargo run --release --example inmoov_grasping`; the numbers
//! feed docs/reproduction-inmoov.md.

#![allow(clippy::print_stdout)]

use phalanx::grasp::{
    FINGERS, Grasp, GraspMode, GraspPredictor, GraspSequence, GraspType, INMOOV_TOLERANCES_DEG,
    KnnGrasp, KnowledgeBase, NetworkGrasp, ObjectFeatures, SizeBins, leave_one_out,
};
use phalanx::learn::LevenbergMarquardt;

type Error = Box<dyn std::error::Error>;

fn main() -> Result<(), Error> {
    let kb = KnowledgeBase::inmoov();
    println!(
        "## InMoov knowledge base (002, Appendix C): {} records\n",
        kb.len()
    );
    let lm = LevenbergMarquardt::default();

    println!("### Known and unknown objects (section 4.3)\n");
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
            [56.0, 112.0, 81.0, 33.0, 76.0],
        ),
        (
            "unknown [61, 147, 6.5]",
            ObjectFeatures {
                diameter_mm: 61.0,
                height_mm: 147.0,
                location_in: 6.5,
            },
            [51.0, 132.0, 116.0, 6.0, 74.0],
        ),
    ];
    for (name, object, thesis) in &objects {
        let row = |model: &str, angles: [f64; 5], clamped: String, outside: String| {
            let a: Vec<String> = angles.iter().map(|v| format!("{v:.0}")).collect();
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
            let clamped: Vec<&str> = FINGERS
                .iter()
                .zip(p.clamped)
                .filter(|(_, c)| *c)
                .map(|(f, _)| *f)
                .collect();
            row(
                model,
                p.angles_deg,
                if clamped.is_empty() {
                    "none".into()
                } else {
                    clamped.join(", ")
                },
                p.extrapolated.to_string(),
            );
        }
    }

    println!(
        "\n### Leave-one-out: mean |error| per finger (°) and held-out rows within tolerance\n"
    );
    println!(
        "| model | {} |",
        FINGERS
            .iter()
            .zip(INMOOV_TOLERANCES_DEG)
            .map(|(f, t)| format!("{f} (±{t})"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    println!("| --- |{}", " --- |".repeat(5));
    let report = |name: &str, r: phalanx::grasp::LooReport| {
        let cells: Vec<String> = (0..5)
            .map(|k| format!("{:.1} ({}/28)", r.mean_abs_deg[k], r.within[k]))
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    };
    report(
        "3-24-5 LM",
        leave_one_out(&kb, INMOOV_TOLERANCES_DEG, |b| {
            NetworkGrasp::fit(b, 24, &lm, 0)
        })?,
    );
    report(
        "3-5-5 LM",
        leave_one_out(&kb, INMOOV_TOLERANCES_DEG, |b| {
            NetworkGrasp::fit(b, 5, &lm, 0)
        })?,
    );
    for k in [1, 2, 3] {
        report(
            &format!("{k}-NN"),
            leave_one_out(&kb, INMOOV_TOLERANCES_DEG, |b| KnnGrasp::new(b, k))?,
        );
    }

    println!("\n### Closing on the unknown object, thumb first, 60 °/s\n");
    let target = knn.predict(&objects[1].1)?.angles_deg;
    let closing = GraspSequence::new([0.0; 5], target, [60.0; 5])?;
    for t in [
        0.0,
        0.5,
        closing.finger_start_s(),
        closing.finger_start_s() + 0.5,
        closing.duration_s(),
    ] {
        let a: Vec<String> = closing.at(t).iter().map(|v| format!("{v:5.1}")).collect();
        println!("  t {t:4.2} s: index..thumb {}", a.join(" "));
    }

    println!("\n### Soft hand (003): size bins and the GRASP taxonomy\n");
    for mode in [GraspMode::Power, GraspMode::Pinch] {
        let bins = SizeBins::soft_hand(mode, [1, 2, 3, 4, 5])?;
        let edges: Vec<String> = bins.edges().iter().map(|e| format!("{e:.1}")).collect();
        println!("  {mode:?} grasp bin edges (mm): {}", edges.join(", "));
    }
    let chip = SizeBins::soft_hand(GraspMode::Power, [1, 2, 3, 4, 5])?;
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
