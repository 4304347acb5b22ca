//! The InMoov knowledge base (Appendix C): its
//! duplicate-input floor, and a 24-neuron network trained to it.

#![allow(clippy::unwrap_used)]

use phalanx_learn::{
    Activation, Dataset, Init, LevenbergMarquardt, Regressor, Split, StopReason, Trainer,
};

fn knowledge() -> Dataset {
    let rows: Vec<Vec<f64>> = include_str!("../../grasp/data/knowledge_data.csv")
        .lines()
        .skip(1)
        // The three features and five angles; the orientation column is not a target.
        .map(|l| {
            l.split(',')
                .skip(3)
                .take(8)
                .map(|v| v.parse().unwrap())
                .collect()
        })
        .collect();
    Dataset::from_rows(3, 5, &rows).unwrap()
}

#[test]
fn floor_of_the_appendix_rows() {
    let data = knowledge();
    assert_eq!(data.len(), 28);
    // The groups of equal inputs, summed by hand: C1 at 5.5 in (53/60,
    // 105/110, 85/95, 30/32, 70/75), C1 at 6.5, C1 at 9.5, the five C2
    // pairs, C4 at 9.5 and S1 at 8.5. Their squared deviations from the
    // group means total 1024.5 deg² over 140 target values (the peers'
    // nn_peers.py floor_mse gives the same 7.318 deg²).
    assert!((data.irreducible_mse() - 1024.5 / 140.0).abs() < 1e-12);
}

#[test]
fn lm_with_24_neurons_matches_the_thesis_mse() {
    // Fig. 4.10 / Appendix A: MSE 7.40805 at 24 hidden neurons. The floor
    // is 7.318, so the thesis network is within 1.3 % of the best possible;
    // trainlm from a small uniform start gets there too.
    let data = knowledge();
    let mut model = Regressor::new(
        &data,
        &[24],
        &[Activation::Tansig, Activation::Purelin],
        Init::Uniform {
            scale: 0.5,
            seed: 0,
        },
    )
    .unwrap();
    let record = LevenbergMarquardt::default()
        .train(&mut model, &data, &Split::all(28).unwrap())
        .unwrap();
    assert!(matches!(
        record.stop,
        StopReason::MinGradient | StopReason::MuMax
    ));
    assert!(record.scores.all.mse <= 7.40805);
    assert!(record.scores.all.mse >= data.irreducible_mse() - 1e-9);
}
