//! Grasp patterns for new objects: a learned regressor (the thesis's
//! approach) and a nearest-neighbour baseline, both clamped to the servo
//! limits and flagging queries outside what the base has seen; and
//! leave-one-out evaluation against per-finger tolerances.

use crate::error::{Error, Result};
use crate::kb::{INMOOV_SERVO_LIMITS_DEG, KnowledgeBase, ObjectFeatures};
use phalanx_learn::{Activation, Dataset, Init, LevenbergMarquardt, Regressor, Split};

/// A predicted grasp pattern.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Servo angle per finger (index, middle, ring, pinky, thumb),
    /// degrees, inside the servo limits.
    pub angles_deg: [f64; 5],
    /// Which fingers the limits changed.
    pub clamped: [bool; 5],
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
    /// [`Error::InvalidParameter`] for non-finite features.
    fn predict(&self, object: &ObjectFeatures) -> Result<Prediction>;
}

/// What both predictors share: servo limits and the seen feature ranges.
#[derive(Debug, Clone, PartialEq)]
struct Guard {
    limits: [(f64, f64); 5],
    ranges: [(f64, f64); 3],
}

impl Guard {
    fn new(kb: &KnowledgeBase, limits: [(f64, f64); 5]) -> Result<Self> {
        if kb.is_empty() {
            return Err(Error::Empty("knowledge base"));
        }
        for &(lo, hi) in &limits {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(Error::InvalidParameter {
                    name: "servo limits",
                    value: hi,
                    reason: "need finite lower <= upper",
                });
            }
        }
        Ok(Self {
            limits,
            ranges: kb.feature_ranges(),
        })
    }

    fn check(object: &ObjectFeatures) -> Result<[f64; 3]> {
        let x = object.to_array();
        match x.iter().find(|v| !v.is_finite()) {
            Some(&v) => Err(Error::InvalidParameter {
                name: "object feature",
                value: v,
                reason: "must be finite",
            }),
            None => Ok(x),
        }
    }

    fn finish(&self, x: &[f64; 3], raw: [f64; 5]) -> Prediction {
        let mut p = Prediction {
            angles_deg: [0.0; 5],
            clamped: [false; 5],
            extrapolated: x
                .iter()
                .zip(&self.ranges)
                .any(|(v, (lo, hi))| v < lo || v > hi),
        };
        for (k, (&r, &(lo, hi))) in raw.iter().zip(&self.limits).enumerate() {
            // A non-finite network output falls to the open-hand end.
            let v = if r.is_finite() { r } else { lo };
            p.angles_deg[k] = v.clamp(lo, hi);
            p.clamped[k] = p.angles_deg[k] != r;
        }
        p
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

fn dataset(kb: &KnowledgeBase) -> Result<Dataset> {
    let rows: Vec<[f64; 8]> = kb
        .records()
        .iter()
        .map(|r| {
            let (x, y) = (r.features().to_array(), r.pattern_deg());
            [x[0], x[1], x[2], y[0], y[1], y[2], y[3], y[4]]
        })
        .collect();
    Ok(Dataset::from_rows(3, 5, &rows)?)
}

impl NetworkGrasp {
    /// Fits a 3-`hidden`-5 tansig network to every record with `trainer`
    /// from a seeded uniform start in ±0.5, and clamps to the InMoov servo
    /// limits.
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
        let guard = Guard::new(kb, INMOOV_SERVO_LIMITS_DEG)?;
        let data = dataset(kb)?;
        let mut regressor = Regressor::new(
            &data,
            &[hidden],
            &[Activation::Tansig, Activation::Purelin],
            Init::Uniform { scale: 0.5, seed },
        )?;
        trainer.train(&mut regressor, &data, &Split::all(data.len())?)?;
        Ok(Self { regressor, guard })
    }

    /// Wraps a regressor trained elsewhere (3 inputs, 5 outputs) for `kb`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a regressor of another shape or bad
    /// limits; [`Error::Empty`] for an empty base.
    pub fn from_regressor(
        regressor: Regressor,
        kb: &KnowledgeBase,
        limits: [(f64, f64); 5],
    ) -> Result<Self> {
        if regressor.inputs() != 3 || regressor.outputs() != 5 {
            return Err(Error::InvalidParameter {
                name: "regressor shape",
                value: regressor.inputs() as f64,
                reason: "need 3 inputs and 5 outputs",
            });
        }
        Ok(Self {
            guard: Guard::new(kb, limits)?,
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
        Ok(self.guard.finish(&x, [y[0], y[1], y[2], y[3], y[4]]))
    }
}

/// The mean pattern of the `k` records nearest to the query, distance
/// measured on features scaled to [0, 1] by the base's ranges (a feature
/// that does not vary is ignored).
///
/// ```
/// use phalanx_grasp::{GraspPredictor, KnnGrasp, KnowledgeBase, ObjectFeatures};
/// let kb = KnowledgeBase::inmoov();
/// let knn = KnnGrasp::new(&kb, 1)?;
/// let c1 = ObjectFeatures { diameter_mm: 51.5, height_mm: 197.0, location_in: 5.5 };
/// // The two C1 records at 5.5 in are equally near; with k = 1 the first wins.
/// assert_eq!(knn.predict(&c1)?.angles_deg, [53.0, 105.0, 85.0, 30.0, 70.0]);
/// # Ok::<(), phalanx_grasp::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct KnnGrasp {
    k: usize,
    points: Vec<([f64; 3], [f64; 5])>,
    guard: Guard,
}

impl KnnGrasp {
    /// A `k`-nearest-neighbour predictor over `kb`, clamped to the InMoov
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
        let guard = Guard::new(kb, INMOOV_SERVO_LIMITS_DEG)?;
        let points = kb
            .records()
            .iter()
            .map(|r| (r.features().to_array(), r.pattern_deg()))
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
        let mut mean = [0.0; 5];
        for &(_, i) in &by_distance[..k] {
            for (m, v) in mean.iter_mut().zip(self.points[i].1) {
                *m += v / k as f64;
            }
        }
        Ok(self.guard.finish(&x, mean))
    }
}

/// Leave-one-out errors per finger.
#[derive(Debug, Clone, PartialEq)]
pub struct LooReport {
    /// Held-out prediction minus record, degrees, one row per record.
    pub errors_deg: Vec<[f64; 5]>,
    /// Mean absolute error per finger, degrees.
    pub mean_abs_deg: [f64; 5],
    /// Held-out records within the tolerance, per finger.
    pub within: [usize; 5],
}

/// Fits a predictor on all records but one, predicts that one, for every
/// record; errors are compared with `tolerances_deg` (see
/// [`crate::INMOOV_TOLERANCES_DEG`]).
///
/// # Errors
///
/// [`Error::Empty`] for fewer than two records; the fitting and prediction
/// errors of `fit`.
pub fn leave_one_out<P: GraspPredictor>(
    kb: &KnowledgeBase,
    tolerances_deg: [f64; 5],
    fit: impl Fn(&KnowledgeBase) -> Result<P>,
) -> Result<LooReport> {
    if kb.len() < 2 {
        return Err(Error::Empty("leave-one-out base (needs two records)"));
    }
    let n = kb.len();
    let mut report = LooReport {
        errors_deg: Vec::with_capacity(n),
        mean_abs_deg: [0.0; 5],
        within: [0; 5],
    };
    for held in 0..n {
        let rest: Vec<usize> = (0..n).filter(|&i| i != held).collect();
        let model = fit(&kb.subset(&rest))?;
        let record = &kb.records()[held];
        let p = model.predict(&record.features())?;
        let e: [f64; 5] = core::array::from_fn(|k| p.angles_deg[k] - record.pattern_deg()[k]);
        for k in 0..5 {
            report.mean_abs_deg[k] += e[k].abs() / n as f64;
            report.within[k] += usize::from(e[k].abs() <= tolerances_deg[k]);
        }
        report.errors_deg.push(e);
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kb::INMOOV_TOLERANCES_DEG;
    use proptest::prelude::*;

    #[test]
    fn knn_averages_duplicates_and_flags_extrapolation() {
        let kb = KnowledgeBase::inmoov();
        let knn = KnnGrasp::new(&kb, 2).unwrap();
        let c1 = ObjectFeatures {
            diameter_mm: 51.5,
            height_mm: 197.0,
            location_in: 5.5,
        };
        let p = knn.predict(&c1).unwrap();
        // The manual and glove C1 rows at 5.5 in: their mean.
        assert_eq!(p.angles_deg, [56.5, 107.5, 90.0, 31.0, 72.5]);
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
        let kb = KnowledgeBase::inmoov();
        let report = leave_one_out(&kb, INMOOV_TOLERANCES_DEG, |b| KnnGrasp::new(b, 1)).unwrap();
        assert_eq!(report.errors_deg.len(), 28);
        // C1-M at 5.5 in is predicted by C1-G: 60 − 53 = +7 on the index.
        assert_eq!(report.errors_deg[0][0], 7.0);
        assert!(report.within.iter().all(|&w| w <= 28));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn predictions_stay_inside_servo_limits(d in -1e4f64..1e4, h in -1e4f64..1e4, l in -1e3f64..1e3) {
            let kb = KnowledgeBase::inmoov();
            let knn = KnnGrasp::new(&kb, 3).unwrap();
            let o = ObjectFeatures { diameter_mm: d, height_mm: h, location_in: l };
            let p = knn.predict(&o).unwrap();
            for (a, (lo, hi)) in p.angles_deg.iter().zip(INMOOV_SERVO_LIMITS_DEG) {
                prop_assert!(*a >= lo && *a <= hi);
            }
        }
    }
}
