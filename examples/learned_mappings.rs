//! The two learned mappings of the papers, trained with phalanx-learn:
//!
//! 1. the extra robotic fingers: two flex
//!    readings → six servo angles, a 2-5-6 network trained by
//!    Levenberg–Marquardt with the Table 2 settings, linear (as in Table 2)
//!    and tansig, with MSE and SSE performance; scores per subset as in
//!    Table 3;
//! 2. the InMoov knowledge base: object
//!    diameter, height and location → five servo angles, 28 rows; MSE
//!    against hidden neurons (Fig. 4.10) and iterations (Fig. 4.11) for
//!    backprop and LM, the floor that duplicate inputs impose, and
//!    leave-one-out errors against the thesis tolerances.
//!
//! Run with `cargo run --release --example learned_mappings`; the numbers
//! feed docs/reproduction-learn.md. Add `quick` to skip the slow sweeps.

#![allow(clippy::print_stdout)]

use phalanx::learn::Trainer;
use phalanx::learn::{
    Activation, Backprop, Dataset, Init, LevenbergMarquardt, Performance, Ratios, Regressor,
    Scores, Split, TrainingRecord, leave_one_out,
};
use phalanx::math::MinMaxScaler;
use phalanx::na::DMatrix;
use phalanx::presets;

type Error = Box<dyn std::error::Error>;
type TrainFn<'a> = dyn Fn(&mut Regressor, &Dataset, &Split) -> Result<TrainingRecord, Error> + 'a;

/// Servo order of the knowledge base, with the thesis tolerances (°).
const FINGERS: [(&str, f64); 5] = [
    ("index", 10.0),
    ("middle", 15.0),
    ("ring", 10.0),
    ("pinky", 5.0),
    ("thumb", 5.0),
];

fn main() -> Result<(), Error> {
    let quick = std::env::args().any(|a| a == "quick");
    extra_fingers()?;
    knowledge_base(quick)?;
    Ok(())
}

fn r_cell(s: &Option<Scores>) -> String {
    match s {
        Some(s) => format!(
            "{:.4} / {}",
            s.fit_r.unwrap_or(f64::NAN),
            s.pearson_r.map_or("–".into(), |r| format!("{r:.4}"))
        ),
        None => "–".into(),
    }
}

fn extra_fingers() -> Result<(), Error> {
    let data = presets::extra_fingers::flex_to_servo_set();
    println!(
        "## the extra-fingers paper: flex glove → six servo angles ({} samples)\n",
        data.len()
    );
    let split = Split::random(data.len(), Ratios::default(), 2026)?;
    println!(
        "dividerand 70/15/15, seed 2026: {} / {} / {} samples; goal 0.001, 1000 epochs, trainlm defaults\n",
        split.train.len(),
        split.validation.len(),
        split.test.len()
    );
    println!(
        "| network | performance | stop | best epoch | train MSE (deg²) | all-data MSE | all-data SSE | R train | R validation | R test | R all |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (label, hidden) in [
        ("2-5-6 purelin", Activation::Purelin),
        ("2-5-6 tansig", Activation::Tansig),
    ] {
        for performance in [Performance::Mse, Performance::Sse] {
            let mut model = Regressor::new(
                &data,
                &[5],
                &[hidden, Activation::Purelin],
                Init::NguyenWidrow { seed: 7 },
            )?;
            let lm = LevenbergMarquardt::default()
                .with_goal(0.001)?
                .with_performance(performance);
            let rec = lm.train(&mut model, &data, &split)?;
            let s = &rec.scores;
            println!(
                "| {label} | {performance:?} | {:?} | {} | {:.4} | {:.4} | {:.2} | {} | {} | {} | {} |",
                rec.stop,
                rec.best_epoch,
                s.train.mse,
                s.all.mse,
                s.all.sse,
                r_cell(&Some(s.train)),
                r_cell(&s.validation),
                r_cell(&s.test),
                r_cell(&Some(s.all)),
            );
        }
    }
    println!("\n(R cells: Eq. (10) fit R / Pearson r.)\n");
    Ok(())
}

/// The numeric columns of the knowledge base: 3 inputs, 5 angles.
fn knowledge() -> Result<Dataset, Error> {
    Ok(presets::inmoov::knowledge_base().dataset()?)
}

/// Small uniform starts (±0.5, as the peers' `initB.csv`): with rate 0.5,
/// the larger Nguyen–Widrow weights of a 24-neuron layer can diverge.
fn model(data: &Dataset, hidden: usize, seed: u64) -> Result<Regressor, Error> {
    let init = Init::Uniform { scale: 0.5, seed };
    Ok(Regressor::new(
        data,
        &[hidden],
        &[Activation::Tansig, Activation::Purelin],
        init,
    )?)
}

/// Median over `seeds` starts of the final all-data MSE.
fn median_mse(
    data: &Dataset,
    hidden: usize,
    seeds: u64,
    train: impl Fn(&mut Regressor) -> Result<TrainingRecord, Error>,
) -> Result<f64, Error> {
    let mut v = Vec::new();
    for seed in 0..seeds {
        let mut m = model(data, hidden, seed)?;
        v.push(train(&mut m)?.scores.all.mse);
    }
    v.sort_by(f64::total_cmp);
    Ok(v[v.len() / 2])
}

/// Eq. (2.9) of the InMoov thesis (squared errors summed over the outputs, averaged over
/// the patterns) in the network's [−1, 1] units.
fn eq_2_9_scaled(m: &Regressor, data: &Dataset) -> Result<f64, Error> {
    let mut total = 0.0;
    for i in 0..data.len() {
        let (mut y, mut t) = (m.predict(data.input(i))?, data.target(i).to_vec());
        m.output_scaler().apply(&mut y)?;
        m.output_scaler().apply(&mut t)?;
        total += y.iter().zip(&t).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    }
    Ok(total / data.len() as f64)
}

fn knowledge_base(quick: bool) -> Result<(), Error> {
    let data = knowledge()?;
    let all = Split::all(data.len())?;
    let floor = data.irreducible_mse();
    // The same floor in the network's [-1, 1] target units.
    let scaler = MinMaxScaler::fit(&DMatrix::from_row_slice(
        data.len(),
        5,
        data.target_buffer(),
    ))?;
    let mut scaled = data.target_buffer().to_vec();
    for row in scaled.chunks_mut(5) {
        scaler.apply(row)?;
    }
    let floor_scaled = Dataset::new(3, 5, data.input_buffer().to_vec(), scaled)?.irreducible_mse();
    println!(
        "## the InMoov thesis: knowledge base → five servo angles ({} rows)\n",
        data.len()
    );
    println!(
        "Irreducible error of duplicate inputs: MSE {floor:.4} deg² per angle (Eq. (2.9), summed over the five angles: {:.3} deg²); in [-1, 1] scaled units {floor_scaled:.5} per angle, {:.4} summed.\n",
        5.0 * floor,
        5.0 * floor_scaled
    );

    let seeds = if quick { 1 } else { 5 };
    let bp = |epochs: usize| Backprop::default().with_epochs(epochs)?.with_min_grad(0.0);
    let lm = |epochs: usize| LevenbergMarquardt::default().with_epochs(epochs);
    println!(
        "### MSE (deg² per angle, all 28 rows) against hidden neurons at 1000 iterations, median of {seeds} starts (Fig. 4.10)\n"
    );
    println!("| hidden | backprop | LM |\n| --- | --- | --- |");
    let sizes: Vec<usize> = if quick {
        vec![1, 5, 24]
    } else {
        (1..=26).collect()
    };
    for &h in &sizes {
        let b = median_mse(&data, h, seeds, |m| Ok(bp(1000)?.train(m, &data, &all)?))?;
        let l = median_mse(&data, h, seeds, |m| Ok(lm(1000)?.train(m, &data, &all)?))?;
        println!("| {h} | {b:.3} | {l:.3} |");
    }

    println!(
        "\n### MSE (deg² per angle) against iterations, 24 hidden neurons, start 0 (Fig. 4.11)\n"
    );
    println!(
        "| iterations | backprop | backprop, Eq. (2.9) in scaled units | LM |\n| --- | --- | --- | --- |"
    );
    let budgets: &[usize] = if quick {
        &[10, 1000]
    } else {
        &[1, 10, 100, 1000, 10_000, 100_000]
    };
    for &n in budgets {
        let mut m = model(&data, 24, 0)?;
        let b = bp(n)?.train(&mut m, &data, &all)?.scores.all.mse;
        let b_scaled = eq_2_9_scaled(&m, &data)?;
        let mut m = model(&data, 24, 0)?;
        let l = lm(n.min(1000))?.train(&mut m, &data, &all)?;
        let lm_cell = if n > 1000 {
            "(as 1000)".to_string()
        } else {
            format!("{:.3} ({:?} at {})", l.scores.all.mse, l.stop, l.best_epoch)
        };
        println!("| {n} | {b:.3} | {b_scaled:.4} | {lm_cell} |");
    }

    println!("\n### Evaluation of section 4.2.2: 24 hidden neurons, LM, all 28 rows, start 0\n");
    let mut m = model(&data, 24, 0)?;
    lm(1000)?.train(&mut m, &data, &all)?;
    println!("| object | input | thesis output | phalanx output |\n| --- | --- | --- | --- |");
    for (name, x, thesis) in [
        ("C1 (known)", [51.5, 197.0, 5.5], "56, 112, 81, 33, 76"),
        ("unknown", [61.0, 147.0, 6.5], "51, 132, 116, 6, 74"),
    ] {
        let y: Vec<String> = m.predict(&x)?.iter().map(|v| format!("{v:.1}")).collect();
        println!("| {name} | {x:?} | {thesis} | {} |", y.join(", "));
    }

    println!(
        "\n### Leave-one-out, 24 hidden neurons: mean |error| per finger (°), and rows within tolerance\n"
    );
    println!(
        "| trainer | {} |",
        FINGERS.map(|(n, t)| format!("{n} (±{t})")).join(" | ")
    );
    println!("| --- |{}", " --- |".repeat(5));
    let folds = leave_one_out(data.len())?;
    let trainers: [(&str, &TrainFn<'_>); 2] = [
        ("backprop, 1000 iterations", &|m, d, s| {
            Ok(bp(1000)?.train(m, d, s)?)
        }),
        ("LM, 1000 epochs", &|m, d, s| Ok(lm(1000)?.train(m, d, s)?)),
    ];
    for (label, train) in &trainers {
        let mut abs = [0.0; 5];
        let mut within = [0usize; 5];
        for fold in &folds {
            let mut m = model(&data, 24, 0)?;
            train(
                &mut m,
                &data,
                &Split {
                    train: fold.train.clone(),
                    validation: vec![],
                    test: fold.test.clone(),
                },
            )?;
            let i = fold.test[0];
            let y = m.predict(data.input(i))?;
            for (k, (&p, &t)) in y.iter().zip(data.target(i)).enumerate() {
                abs[k] += (p - t).abs() / folds.len() as f64;
                within[k] += usize::from((p - t).abs() <= FINGERS[k].1);
            }
        }
        let cells: Vec<String> = (0..5)
            .map(|k| format!("{:.1} ({}/{})", abs[k], within[k], folds.len()))
            .collect();
        println!("| {label} | {} |", cells.join(" | "));
    }
    println!();
    Ok(())
}
