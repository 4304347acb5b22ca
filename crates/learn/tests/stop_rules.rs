//! The stopping rules of the thesis's LabVIEW panel (Appendix A of the InMoov thesis):
//! minimum change of MSE and minimum step length, for both trainers.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use phalanx_learn::{
    Backprop, Control, Dataset, LevenbergMarquardt, Progress, Regressor, Split, StopReason,
    StopRules, Trainer,
};

fn data() -> Dataset {
    let rows: Vec<[f64; 2]> = (0..30)
        .map(|k| {
            let x = f64::from(k) / 29.0;
            [x, (3.0 * x).sin()]
        })
        .collect();
    Dataset::from_rows(1, 1, &rows).unwrap()
}

fn model(d: &Dataset) -> Regressor {
    Regressor::fitnet(d, 5, 3).unwrap()
}

fn params(m: &Regressor) -> Vec<f64> {
    m.net().parameters()
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn the_labview_preset_is_the_thesis_panel() {
    let s = StopRules::labview();
    assert_eq!(
        (s.goal(), s.min_delta(), s.min_step(), s.epochs()),
        (1e-5, 1e-8, 1e-8, 1000)
    );
    let d = StopRules::default();
    assert_eq!((d.min_delta(), d.min_step()), (0.0, 0.0), "off by default");
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(d.with_min_delta(bad).is_err());
        assert!(d.with_min_step(bad).is_err());
    }
}

/// Trains with `rules` from the same start; the record and every
/// progress step seen.
fn run<T: Trainer>(
    trainer: T,
    rules: StopRules,
) -> (phalanx_learn::TrainingRecord, Vec<Option<f64>>) {
    let d = data();
    let mut m = model(&d);
    let mut steps = Vec::new();
    let record = trainer
        .with_stop_rules(rules)
        .train_observed(
            &mut m,
            &d,
            &Split::all(d.len()).unwrap(),
            &mut |p: &Progress<'_>| {
                steps.push(p.step);
                Control::Continue
            },
        )
        .unwrap();
    (record, steps)
}

fn min_delta_stops_at_the_first_small_change<T: Trainer + Clone>(trainer: T) {
    let min_delta = 1e-3;
    let rules = StopRules::default()
        .with_epochs(500)
        .unwrap()
        .with_min_delta(min_delta)
        .unwrap();
    let (record, steps) = run(trainer, rules);
    assert_eq!(record.stop, StopReason::MinDelta);
    // The observer sees every epoch's step, with the step rule off too.
    assert_eq!(steps[0], None);
    assert!(
        steps[1..].iter().all(|s| s.is_some_and(f64::is_finite)),
        "{steps:?}"
    );
    let e = &record.epochs;
    let change = |k: usize| (e[k - 1].train - e[k].train).abs();
    assert!(change(e.len() - 1) < min_delta);
    assert!(
        (1..e.len() - 1).all(|k| change(k) >= min_delta),
        "it stops at the first"
    );
}

#[test]
fn min_delta_stops_both_trainers() {
    min_delta_stops_at_the_first_small_change(LevenbergMarquardt::default());
    min_delta_stops_at_the_first_small_change(Backprop::default().with_rate(0.05).unwrap());
}

/// The step of the first epoch, measured from the weights; the rule just
/// above it stops at epoch 1, just below it does not.
fn min_step_is_the_weight_change<T: Trainer + Clone>(trainer: T) {
    let d = data();
    let mut m = model(&d);
    let start = params(&m);
    let one = trainer.clone().with_epochs(1).unwrap();
    one.train(&mut m, &d, &Split::all(d.len()).unwrap())
        .unwrap();
    let step = distance(&start, &params(&m));
    assert!(step > 0.0);

    let rules = |min_step: f64| {
        StopRules::default()
            .with_epochs(5)
            .unwrap()
            .with_min_step(min_step)
            .unwrap()
    };
    let (record, steps) = run(trainer.clone(), rules(step * 1.000_001));
    assert_eq!((record.stop, record.epochs.len()), (StopReason::MinStep, 2));
    assert_eq!(steps[0], None, "no step before the first epoch");
    approx::assert_relative_eq!(steps[1].unwrap(), step, max_relative = 1e-9);
    let (record, _) = run(trainer, rules(step * 0.999_999));
    assert_ne!(record.epochs.len(), 2, "{:?}", record.stop);
}

#[test]
fn min_step_stops_both_trainers() {
    min_step_is_the_weight_change(LevenbergMarquardt::default());
    min_step_is_the_weight_change(Backprop::default().with_rate(0.05).unwrap());
}

#[test]
fn rules_saved_before_the_labview_rules_still_load() {
    let old =
        r#"{"epochs": 10, "goal": 0.0, "min_grad": 1e-7, "max_fail": 6, "performance": "Mse"}"#;
    let rules: StopRules = serde_json::from_str(old).unwrap();
    assert_eq!((rules.min_delta(), rules.min_step()), (0.0, 0.0));
    let bad = r#"{"epochs": 10, "goal": 0.0, "min_grad": 1e-7, "max_fail": 6, "performance": "Mse", "min_step": -1}"#;
    assert!(serde_json::from_str::<StopRules>(bad).is_err());
}
