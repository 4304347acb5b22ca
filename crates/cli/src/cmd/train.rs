//! `phalanx train`: a regressor from a CSV of named columns, with the
//! progress MATLAB's training window shows, stopped by Ctrl-C with the best
//! weights kept.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use phalanx::learn::{
    Activation, Backprop, Control, Dataset, Init, LevenbergMarquardt, Progress, Ratios, Regressor,
    Split, StopRules, Trainer, TrainingRecord,
};
use phalanx::math::Persist;

/// Fit a network from a CSV file.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx train --data flex.csv --inputs flex1_adc,flex2_adc \\\n      \
    --outputs thumb_rot_deg,index_deg,middle_deg,ring_deg,pinky_deg,wrist_deg --hidden 10 --out net.json\n  \
    phalanx train --data grasps.csv --inputs diameter_mm,height_mm,location_in \\\n      \
    --outputs index,middle,ring,pinky,thumb --trainer backprop --epochs 5000 --out grasp.json\n\n\
    The network: tansig hidden layers and a linear output (Table 2 of\n\
    the extra-fingers paper), inputs and outputs scaled to [-1, 1].\n\
    Ctrl-C stops training and keeps the best weights so far.")]
pub(crate) struct Args {
    /// The CSV file, with a header of column names.
    #[arg(long)]
    data: std::path::PathBuf,
    /// Input columns, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    inputs: Vec<String>,
    /// Output columns, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    outputs: Vec<String>,
    /// Hidden layer sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "10")]
    hidden: Vec<usize>,
    /// `lm` (Levenberg–Marquardt, MATLAB's trainlm) or `backprop`.
    #[arg(long, default_value = "lm")]
    trainer: String,
    /// Most epochs.
    #[arg(long, default_value_t = 1000)]
    epochs: usize,
    /// Stop at this training MSE (scaled units).
    #[arg(long, default_value_t = 0.0)]
    goal: f64,
    /// Validation checks: epochs without improvement before stopping.
    #[arg(long, default_value_t = 6)]
    max_fail: usize,
    /// The stopping criteria of the LabVIEW panel of the InMoov thesis (MSE 1e-5,
    /// change of MSE 1e-8, step 1e-8, 1000 epochs) instead of --epochs
    /// and --goal.
    #[arg(long, conflicts_with_all = ["epochs", "goal"])]
    labview: bool,
    /// `random` (70/15/15, MATLAB's dividerand), `block` (the same in
    /// file order) or `all` (no validation or test set).
    #[arg(long, default_value = "random")]
    split: String,
    /// Seed of the weights and of the random split.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Where to write the trained regressor (JSON).
    #[arg(long)]
    out: std::path::PathBuf,
}

/// The largest data file read, bytes.
const MAX_DATA_BYTES: u64 = 256 << 20;

/// Runs `phalanx train`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    let file = std::fs::File::open(&args.data)
        .with_context(|| format!("opening {}", args.data.display()))?;
    let inputs: Vec<&str> = args.inputs.iter().map(String::as_str).collect();
    let outputs: Vec<&str> = args.outputs.iter().map(String::as_str).collect();
    let data = Dataset::from_reader(std::io::Read::take(file, MAX_DATA_BYTES), &inputs, &outputs)
        .with_context(|| format!("reading {}", args.data.display()))?;
    let split = match args.split.as_str() {
        "random" => Split::random(data.len(), Ratios::default(), args.seed)?,
        "block" => Split::block(data.len(), Ratios::default())?,
        "all" => Split::all(data.len())?,
        other => bail!("--split {other:?}: random, block or all"),
    };
    let mut activations = vec![Activation::Tansig; args.hidden.len()];
    activations.push(Activation::Purelin);
    let mut model = Regressor::new(
        &data,
        &args.hidden,
        &activations,
        Init::NguyenWidrow { seed: args.seed },
    )?;

    let epochs = if args.labview {
        StopRules::labview().epochs()
    } else {
        args.epochs
    };
    let bar = ProgressBar::new(epochs as u64);
    if let Ok(style) = ProgressStyle::with_template("{bar:30} epoch {pos}/{len} {msg}") {
        bar.set_style(style);
    }
    let max_fail = args.max_fail;
    let mut observer = |p: &Progress<'_>| {
        let r = p.record;
        let mut msg = format!("perf {:.3e}  grad {:.3e}", r.train, r.gradient);
        if let Some(mu) = r.mu {
            msg.push_str(&format!("  mu {mu:.1e}"));
        }
        if r.validation.is_some() {
            msg.push_str(&format!("  val checks {}/{max_fail}", p.validation_fails));
        }
        bar.set_position(r.epoch as u64);
        bar.set_message(msg);
        if crate::stop::requested() {
            Control::Stop
        } else {
            Control::Continue
        }
    };
    let record = match args.trainer.as_str() {
        "lm" => train_with(
            LevenbergMarquardt::default(),
            args,
            &mut model,
            &data,
            &split,
            &mut observer,
        )?,
        "backprop" => train_with(
            Backprop::default(),
            args,
            &mut model,
            &data,
            &split,
            &mut observer,
        )?,
        other => bail!("--trainer {other:?}: lm or backprop"),
    };
    bar.finish_and_clear();
    model
        .save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    report(&record, args, json);
    Ok(())
}

fn train_with<T: Trainer>(
    trainer: T,
    args: &Args,
    model: &mut Regressor,
    data: &Dataset,
    split: &Split,
    observer: &mut dyn phalanx::learn::Observer,
) -> Result<TrainingRecord> {
    let trainer = if args.labview {
        trainer.with_stop_rules(StopRules::labview())
    } else {
        trainer.with_epochs(args.epochs)?.with_goal(args.goal)?
    }
    .with_max_fail(args.max_fail)?;
    Ok(trainer.train_observed(model, data, split, observer)?)
}

fn report(record: &TrainingRecord, args: &Args, json: bool) {
    let s = &record.scores;
    let best = record.best();
    if json {
        let scores = |sc: Option<&phalanx::learn::Scores>| {
            sc.map(
                |sc| serde_json::json!({"mse": sc.mse, "r": sc.pearson_r, "samples": sc.samples}),
            )
        };
        println!(
            "{}",
            serde_json::json!({
                "out": args.out.display().to_string(),
                "stop": format!("{:?}", record.stop),
                "epochs": record.epochs.len() - 1,
                "best_epoch": record.best_epoch,
                "train": scores(Some(&s.train)),
                "validation": scores(s.validation.as_ref()),
                "test": scores(s.test.as_ref()),
                "all": scores(Some(&s.all)),
            })
        );
        return;
    }
    let r = |sc: &phalanx::learn::Scores| {
        sc.pearson_r
            .map_or("n/a".to_string(), |r| format!("{r:.4}"))
    };
    println!(
        "stopped: {:?} after {} epochs; kept epoch {} (perf {:.3e})",
        record.stop,
        record.epochs.len() - 1,
        record.best_epoch,
        best.train
    );
    println!("{:<12} {:>8} {:>12} {:>8}", "subset", "samples", "MSE", "R");
    let rows = [
        ("training", Some(&s.train)),
        ("validation", s.validation.as_ref()),
        ("test", s.test.as_ref()),
        ("all", Some(&s.all)),
    ];
    for (name, sc) in rows {
        if let Some(sc) = sc {
            println!(
                "{name:<12} {:>8} {:>12.4e} {:>8}",
                sc.samples,
                sc.mse,
                r(sc)
            );
        }
    }
    println!("regressor written to {}", args.out.display());
}
