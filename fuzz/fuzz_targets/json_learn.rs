//! Every learned model, trainer setting and math type that loads from
//! JSON, and the grasp knowledge base: loaded, then asked to predict,
//! train (under a short time budget) or evaluate on arbitrary numbers.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_fuzz::{assert_finite, case, load, number, numbers};
use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase, ObjectFeatures};
use phalanx_learn::{
    Backprop, Dataset, LevenbergMarquardt, Mlp, Regressor, Split, Trainer,
};
use phalanx_math::{MinMaxScaler, Persist, Polynomial, Table1d};
use std::time::Duration;

fn tiny() -> (Dataset, Regressor) {
    let rows: Vec<[f64; 3]> = (0..6)
        .map(|k| [k as f64, (k * k) as f64, (k as f64).sin()])
        .collect();
    let data = Dataset::from_rows(2, 1, &rows).unwrap();
    let model = Regressor::fitnet(&data, 3, 1)
    .unwrap();
    (data, model)
}

fn train(trainer: impl Trainer) {
    let (data, mut model) = tiny();
    let split = Split::all(data.len()).unwrap();
    let trainer = trainer.with_time(Duration::from_millis(20));
    if trainer.train(&mut model, &data, &split).is_ok() {
        assert_finite("trained weights", model.net().parameters());
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((kind, doc, xs)) = case(data) else {
        return;
    };
    let x = |i| number(&xs, i);
    match kind % 8 {
        0 => {
            if let Ok(r) = Regressor::from_reader(doc) {
                assert_finite(
                    "prediction",
                    r.predict(&numbers(&xs, r.inputs()))
                        .ok()
                        .into_iter()
                        .flatten(),
                );
                if let Ok(f) = r.to_f32() {
                    let input: Vec<f32> =
                        numbers(&xs, r.inputs()).iter().map(|&v| v as f32).collect();
                    let _ = f.predict(&input);
                }
                let _ = r.to_c_header("fuzzed");
            }
        }
        1 => {
            if let Some(net) = load::<Mlp>(doc) {
                let mut work = net.scratch();
                let mut out = vec![0.0; net.outputs()];
                if net
                    .predict_into(&numbers(&xs, net.inputs()), &mut out, &mut work)
                    .is_ok()
                {
                    assert_finite("network output", out);
                }
            }
        }
        2 => {
            if let Some(lm) = load::<LevenbergMarquardt>(doc) {
                train(lm);
            }
        }
        3 => {
            if let Some(bp) = load::<Backprop>(doc) {
                train(bp);
            }
        }
        4 => {
            if let Some(s) = load::<MinMaxScaler>(doc) {
                let mut v = numbers(&xs, s.features());
                if s.apply(&mut v).is_ok() {
                    assert_finite("scaled", v.iter().copied());
                }
                if s.reverse(&mut v).is_ok() {
                    assert_finite("unscaled", v);
                }
            }
        }
        5 => {
            if let Some(p) = load::<Polynomial>(doc) {
                assert_finite("p(x)", p.eval(x(0)).ok());
                let _ = p.monotonicity(x(1), x(2));
                assert_finite("inverse", p.inverse_on(x(3), x(1), x(2)).ok());
            }
        }
        6 => {
            if let Some(t) = load::<Table1d>(doc) {
                assert_finite("table", t.eval(x(0)).ok());
                if let Ok(inv) = t.inverse() {
                    assert_finite("inverse table", inv.eval(x(1)).ok());
                }
            }
        }
        _ => {
            if let Some(kb) = load::<KnowledgeBase>(doc) {
                if let Ok(knn) = KnnGrasp::new(&kb, 2) {
                    let o = ObjectFeatures {
                        diameter_mm: x(0),
                        height_mm: x(1),
                        location_in: x(2),
                    };
                    if let Ok(p) = knn.predict(&o) {
                        for (f, a) in p.angles.iter() {
                            assert!(kb.servo_limits()[f].contains(*a));
                        }
                    }
                }
            }
        }
    }
});
