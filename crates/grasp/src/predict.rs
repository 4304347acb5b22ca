//! Grasp patterns for new objects: a learned regressor (the thesis's
//! approach) and a nearest-neighbour baseline, both clamped to the servo
//! limits and flagging queries outside what the base has seen; and
//! leave-one-out evaluation against per-finger tolerances.

use crate::error::{Error, Result};
use crate::kb::{CSV_ORDER, KnowledgeBase, ObjectFeatures};
use phalanx_learn::{Activation, Init, LevenbergMarquardt, Regressor, Split, Trainer};
use phalanx_math::{Clamp, Deg, Finger, Hand, Limits, check};

/// A predicted grasp pattern.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Servo angle per finger, inside the base's servo limits.
    pub angles: Hand<Deg>,
    /// Which fingers the limits changed.
    pub clamped: Hand<bool>,
    /// True when a feature lies outside the range of the base the model
    /// was fitted to: the thesis warns such answers are unreliable.
    pub extrapolated: bool,
}

/// Anything that proposes a grasp pattern for an object.
pub trait GraspPredictor {
    /// The pattern for `object`.
    ///
    /// # Errors
    ///
    /// [`Error::NonFinite`] for non-finite features.
    fn predict(&self, object: &ObjectFeatures) -> Result<Prediction>;
}

/// What both predictors share: servo limits and the seen feature ranges.
#[derive(Debug, Clone, PartialEq)]
struct Guard {
    limits: Hand<Limits<Deg>>,
    ranges: [(f64, f64); 3],
}

impl Guard {
    fn new(kb: &KnowledgeBase) -> Result<Self> {
        if kb.is_empty() {
            return Err(Error::Empty("knowledge base"));
        }
        Ok(Self {
            limits: *kb.servo_limits(),
            ranges: kb.feature_ranges(),
        })
    }

    fn check(object: &ObjectFeatures) -> Result<[f64; 3]> {
        let x = object.to_array();
        check::all_finite("object features [diameter, height, location]", x)?;
        Ok(x)
    }

    fn finish(&self, x: &[f64; 3], raw: Hand<f64>) -> Prediction {
        // A non-finite output (±inf too) falls to the open-hand end, the
        // lower limit.
        let clamped = Hand::from_fn(|f: Finger| {
            let v = if raw[f].is_finite() { raw[f] } else { f64::NAN };
            self.limits[f].clamp(Deg(v))
        });
        Prediction {
            angles: clamped.map(|(a, _)| a),
            clamped: clamped.map(|(_, c)| c != Clamp::None),
            extrapolated: x
                .iter()
                .zip(&self.ranges)
                .any(|(v, (lo, hi))| v < lo || v > hi),
        }
    }
}

/// A regressor from object features to the pattern, as the thesis learned
/// it (a 3-H-5 tansig network; LabVIEW used backprop, this fits with
/// Levenberg–Marquardt unless given another trained regressor).
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkGrasp {
    regressor: Regressor,
    guard: Guard,
}

impl NetworkGrasp {
    /// Fits a 3-`hidden`-5 tansig network to every record with `trainer`
    /// from a seeded uniform start in ±0.5, and clamps to the base's servo
    /// limits. The network's outputs are the fingers in the order of
    /// Appendix C.
    ///
    /// # Errors
    ///
    /// [`Error::Empty`] for an empty base; learning errors.
    pub fn fit(
        kb: &KnowledgeBase,
        hidden: usize,
        trainer: &LevenbergMarquardt,
        seed: u64,
    ) -> Result<Self> {
        let guard = Guard::new(kb)?;
        let data = kb.dataset()?;
        let mut regressor = Regressor::new(
            &data,
            &[hidden],
            &[Activation::Tansig, Activation::Purelin],
            Init::Uniform { scale: 0.5, seed },
        )?;
        trainer.train(&mut regressor, &data, &Split::all(data.len())?)?;
        Ok(Self { regressor, guard })
    }

    /// Wraps a regressor trained elsewhere for `kb`: 3 inputs
    /// (diameter mm, height mm, location in), 5 outputs in degrees, listed
    /// in the order of Appendix C (index, middle, ring, pinky, thumb).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a regressor of another shape;
    /// [`Error::Empty`] for an empty base.
    pub fn from_regressor(regressor: Regressor, kb: &KnowledgeBase) -> Result<Self> {
        if regressor.inputs() != 3 || regressor.outputs() != 5 {
            return Err(Error::InvalidParameter {
                name: "regressor shape",
                value: regressor.inputs() as f64,
                reason: "need 3 inputs and 5 outputs",
            });
        }
        Ok(Self {
            guard: Guard::new(kb)?,
            regressor,
        })
    }

    /// The regressor.
    pub fn regressor(&self) -> &Regressor {
        &self.regressor
    }
}

impl GraspPredictor for NetworkGrasp {
    fn predict(&self, object: &ObjectFeatures) -> Result<Prediction> {
        let x = Guard::check(object)?;
        let y = self.regressor.predict(&x)?;
        let pattern = Hand::from_order(CSV_ORDER, [y[0], y[1], y[2], y[3], y[4]]);
        Ok(self.guard.finish(&x, pattern))
    }
}

/// The mean pattern of the `k` records nearest to the query, distance
/// measured on features scaled to [0, 1] by the base's ranges (a feature
/// that does not vary is ignored).
///
/// ```
/// use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase, ObjectFeatures};
/// use phalanx_math::{Deg, Hand, Order};
/// let kb = phalanx_grasp::presets::inmoov::knowledge_base();
/// let knn = KnnGrasp::new(&kb, 1)?;
/// let c1 = ObjectFeatures { diameter_mm: 51.5, height_mm: 197.0, location_in: 5.5 };
/// // The two C1 records at 5.5 in are equally near; with k = 1 the first wins.
/// let c1_m = Hand::from_order(Order::AppendixC, [53.0, 105.0, 85.0, 30.0, 70.0]).map(Deg);
/// assert_eq!(knn.predict(&c1)?.angles, c1_m);
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct KnnGrasp {
    k: usize,
    points: Vec<([f64; 3], Hand<Deg>)>,
    guard: Guard,
}

impl KnnGrasp {
    /// A `k`-nearest-neighbour predictor over `kb`, clamped to the base's
    /// servo limits.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for `k = 0`; [`Error::Empty`] for an
    /// empty base.
    pub fn new(kb: &KnowledgeBase, k: usize) -> Result<Self> {
        if k == 0 {
            return Err(Error::InvalidParameter {
                name: "k",
                value: 0.0,
                reason: "need at least one neighbour",
            });
        }
        let guard = Guard::new(kb)?;
        let points = kb
            .records()
            .iter()
            .map(|r| (r.object.to_array(), r.pattern))
            .collect();
        Ok(Self { k, points, guard })
    }

    fn scaled(&self, x: &[f64; 3]) -> [f64; 3] {
        core::array::from_fn(|j| {
            let (lo, hi) = self.guard.ranges[j];
            if hi > lo {
                (x[j] - lo) / (hi - lo)
            } else {
                0.0
            }
        })
    }
}

impl GraspPredictor for KnnGrasp {
    fn predict(&self, object: &ObjectFeatures) -> Result<Prediction> {
        let x = Guard::check(object)?;
        let q = self.scaled(&x);
        let mut by_distance: Vec<(f64, usize)> = self
            .points
            .iter()
            .enumerate()
            .map(|(i, (p, _))| {
                let s = self.scaled(p);
                (
                    s.iter()
                        .zip(&q)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>(),
                    i,
                )
            })
            .collect();
        // Stable: equal distances keep record order.
        by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
        let k = self.k.min(by_distance.len());
        let mut mean = Hand::splat(0.0);
        for &(_, i) in &by_distance[..k] {
            for (f, v) in self.points[i].1.iter() {
                mean[f] += v.0 / k as f64;
            }
        }
        Ok(self.guard.finish(&x, mean))
    }
}

/// Leave-one-out errors per finger.
#[derive(Debug, Clone, PartialEq)]
pub struct LooReport {
    /// Held-out prediction minus record, degrees, one entry per record.
    pub errors_deg: Vec<Hand<f64>>,
    /// Mean absolute error per finger, degrees.
    pub mean_abs_deg: Hand<f64>,
    /// Held-out records within the tolerance, per finger.
    pub within: Hand<usize>,
}

/// Fits a predictor on all records but one, predicts that one, for every
/// record; errors are compared with `tolerances` (see
/// [`crate::presets::inmoov::tolerances`]).
///
/// # Errors
///
/// [`Error::Empty`] for fewer than two records; the fitting and prediction
/// errors of `fit`.
pub fn leave_one_out<P: GraspPredictor>(
    kb: &KnowledgeBase,
    tolerances: &Hand<Deg>,
    fit: impl Fn(&KnowledgeBase) -> Result<P>,
) -> Result<LooReport> {
    if kb.len() < 2 {
        return Err(Error::Empty("leave-one-out base (needs two records)"));
    }
    let n = kb.len();
    let mut report = LooReport {
        errors_deg: Vec::with_capacity(n),
        mean_abs_deg: Hand::splat(0.0),
        within: Hand::splat(0),
    };
    for (held, record) in kb.records().iter().enumerate() {
        let rest: Vec<usize> = (0..n).filter(|&i| i != held).collect();
        let model = fit(&kb.subset(&rest))?;
        let p = model.predict(&record.object)?;
        let e = Hand::from_fn(|f| p.angles[f].0 - record.pattern[f].0);
        for (f, e) in e.iter() {
            report.mean_abs_deg[f] += e.abs() / n as f64;
            report.within[f] += usize::from(e.abs() <= tolerances[f].0);
        }
        report.errors_deg.push(e);
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    use phalanx_math::Order;
    use proptest::prelude::*;

    #[test]
    fn knn_averages_duplicates_and_flags_extrapolation() {
        let kb = crate::presets::inmoov::knowledge_base();
        let knn = KnnGrasp::new(&kb, 2).unwrap();
        let c1 = ObjectFeatures {
            diameter_mm: 51.5,
            height_mm: 197.0,
            location_in: 5.5,
        };
        let p = knn.predict(&c1).unwrap();
        // The manual and glove C1 rows at 5.5 in: their mean.
        let mean = Hand::from_order(Order::AppendixC, [56.5, 107.5, 90.0, 31.0, 72.5]).map(Deg);
        assert_eq!(p.angles, mean);
        assert!(!p.extrapolated);
        let far = ObjectFeatures {
            diameter_mm: 150.0,
            height_mm: 100.0,
            location_in: 7.0,
        };
        assert!(knn.predict(&far).unwrap().extrapolated);
        assert!(KnnGrasp::new(&kb, 0).is_err());
        assert!(
            knn.predict(&ObjectFeatures {
                diameter_mm: f64::NAN,
                ..c1
            })
            .is_err()
        );
    }

    #[test]
    fn leave_one_out_with_one_neighbour_on_duplicates() {
        // Held-out rows whose twin (same input) stays in the base are
        // predicted by the twin: the floor of the data shows up here.
        let kb = crate::presets::inmoov::knowledge_base();
        let report = leave_one_out(&kb, &crate::presets::inmoov::tolerances(), |b| {
            KnnGrasp::new(b, 1)
        })
        .unwrap();
        assert_eq!(report.errors_deg.len(), 28);
        // C1-M at 5.5 in is predicted by C1-G: 60 − 53 = +7 on the index.
        assert_eq!(report.errors_deg[0].index, 7.0);
        assert!(report.within.values().all(|&w| w <= 28));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn predictions_stay_inside_servo_limits(
            d in phalanx_testkit::mostly(-1e4..1e4),
            h in phalanx_testkit::mostly(-1e4..1e4),
            l in phalanx_testkit::mostly(-1e3..1e3),
        ) {
            let kb = crate::presets::inmoov::knowledge_base();
            let knn = KnnGrasp::new(&kb, 3).unwrap();
            let o = ObjectFeatures { diameter_mm: d, height_mm: h, location_in: l };
            match knn.predict(&o) {
                Ok(p) => {
                    for (f, a) in p.angles.iter() {
                        prop_assert!(kb.servo_limits()[f].contains(*a));
                    }
                }
                // Only non-finite features are refused.
                Err(_) => prop_assert!(!(d.is_finite() && h.is_finite() && l.is_finite())),
            }
        }
    }
}
