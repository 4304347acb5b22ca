//! The learned grasp predictor on the InMoov knowledge base.

#![allow(clippy::unwrap_used)]

use phalanx_grasp::{GraspPredictor, NetworkGrasp, ObjectFeatures};
use phalanx_learn::{LevenbergMarquardt, Trainer};
use phalanx_math::{Hand, Order};
use phalanx_sensors::presets::inmoov::servo_limits;
use proptest::prelude::*;
use std::sync::LazyLock;

/// Fitted once for every test and case (LM in a debug build takes a while).
static NETWORK: LazyLock<NetworkGrasp> = LazyLock::new(|| {
    NetworkGrasp::fit(
        &phalanx_grasp::presets::inmoov::knowledge_base(),
        24,
        &LevenbergMarquardt::default().with_epochs(200).unwrap(),
        0,
    )
    .unwrap()
});

fn network() -> &'static NetworkGrasp {
    &NETWORK
}

#[test]
fn fits_the_known_object_within_the_floor() {
    // C1 at 5.5 in appears twice (manual and glove); a network on the
    // floor predicts close to their mean (56.5, 107.5, 90, 31, 72.5).
    let net = network();
    let c1 = ObjectFeatures {
        diameter_mm: 51.5,
        height_mm: 197.0,
        location_in: 5.5,
    };
    let p = net.predict(&c1).unwrap();
    let mean = Hand::from_order(Order::AppendixC, [56.5, 107.5, 90.0, 31.0, 72.5]);
    for ((_, got), want) in p.angles.iter().zip(mean.values()) {
        assert!((got.0 - want).abs() < 3.0, "{:?}", p.angles);
    }
    assert!(!p.extrapolated);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    #[test]
    fn every_prediction_is_inside_the_servo_limits(d in -1e5f64..1e5, h in -1e5f64..1e5, l in -1e4f64..1e4) {
        let net = network();
        let p = net.predict(&ObjectFeatures { diameter_mm: d, height_mm: h, location_in: l }).unwrap();
        for ((f, a), limits) in p.angles.iter().zip(servo_limits().values()) {
            let (lo, hi) = limits.electrical();
            prop_assert!(limits.contains(*a));
            prop_assert!(!p.clamped[f] || *a == lo || *a == hi);
        }
    }
}
