//! The learned grasp predictor on the InMoov knowledge base.

#![allow(clippy::unwrap_used)]

use phalanx_grasp::{
    GraspPredictor, INMOOV_SERVO_LIMITS_DEG, KnowledgeBase, NetworkGrasp, ObjectFeatures,
};
use phalanx_learn::LevenbergMarquardt;
use proptest::prelude::*;
use std::sync::LazyLock;

/// Fitted once for every test and case (LM in a debug build takes a while).
static NETWORK: LazyLock<NetworkGrasp> = LazyLock::new(|| {
    NetworkGrasp::fit(
        &KnowledgeBase::inmoov(),
        24,
        &LevenbergMarquardt::default().with_epochs(200),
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
    for (got, want) in p.angles_deg.iter().zip([56.5, 107.5, 90.0, 31.0, 72.5]) {
        assert!((got - want).abs() < 3.0, "{:?}", p.angles_deg);
    }
    assert!(!p.extrapolated);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    #[test]
    fn every_prediction_is_inside_the_servo_limits(d in -1e5f64..1e5, h in -1e5f64..1e5, l in -1e4f64..1e4) {
        let net = network();
        let p = net.predict(&ObjectFeatures { diameter_mm: d, height_mm: h, location_in: l }).unwrap();
        for ((a, (lo, hi)), c) in p.angles_deg.iter().zip(INMOOV_SERVO_LIMITS_DEG).zip(p.clamped) {
            prop_assert!(*a >= lo && *a <= hi);
            prop_assert!(!c || *a == lo || *a == hi);
        }
    }
}
