//! Small feed-forward networks for phalanx, trained the way MATLAB and
//! LabVIEW trained them in the papers.
//!
//! | item | what | paper |
//! | --- | --- | --- |
//! | [`Mlp`] | any number of layers, purelin / tansig / logsig / relu, allocation-free inference | Eq. (2.1)-(2.8) of the InMoov thesis |
//! | [`Regressor`] | input `mapminmax` + network + output `mapminmax`, predicting in data units; JSON save/load | Eq. (11) of the extra-fingers paper |
//! | [`Dataset`], [`Split`], [`k_fold`], [`leave_one_out`] | data, `dividerand` / `divideblock` splits, cross-validation | Table 2 of the extra-fingers paper |
//! | [`LevenbergMarquardt`] | MATLAB `trainlm`: its defaults, mu schedule, stopping rules, best-validation weights | Table 2 of the extra-fingers paper |
//! | [`Backprop`] | gradient descent with learning rate and momentum, batch or online | Eq. (2.9)-(2.14) of the InMoov thesis |
//! | [`TrainingRecord`] | per-epoch performance, mu, gradient, stop reason, scores and R per subset | Eq. (8)-(10), Table 3 of the extra-fingers paper |
//! | [`RegressorF32`], [`Regressor::to_rust_module`], [`Regressor::to_c_header`] | single precision for microcontrollers | section 3.1 of the extra-fingers paper (Arduino Mega) |
//!
//! Units: a regressor takes and returns the units of its training data
//! (ADC counts in, degrees out for the papers); networks work in the
//! [−1, 1] units of the scalers. Errors and performance values are in
//! target units (deg² for MSE).
//!
//! # Example
//!
//! A 2-5-6 tansig network from two flex readings (ADC counts) to six servo
//! angles (degrees), trained by Levenberg–Marquardt with a 70/15/15 split:
//!
//! ```
//! use phalanx_learn::{Dataset, LevenbergMarquardt, Ratios, Regressor, Split, Trainer};
//!
//! // A smooth made-up calibration: thumb and index flex → six angles.
//! let rows: Vec<[f64; 8]> = (0..30)
//!     .map(|k| {
//!         let (t, i) = (k as f64 / 29.0, ((k * 7) % 30) as f64 / 29.0);
//!         [300.0 + 140.0 * t, 250.0 + 110.0 * i, 60.0 * t, 80.0 * i, 70.0 * i * i, 90.0 * t * i, 40.0 * t, 20.0 + 10.0 * i]
//!     })
//!     .collect();
//! let data = Dataset::from_rows(2, 6, &rows)?;
//! let split = Split::random(data.len(), Ratios::default(), 1)?;
//! let mut model = Regressor::fitnet(&data, 5, 1)?;
//! let record = LevenbergMarquardt::default().with_goal(1e-3)?.train(&mut model, &data, &split)?;
//! assert!(record.scores.all.mse < 1.0); // deg²
//! let angles = model.predict(&[370.0, 305.0])?;
//! assert_eq!(angles.len(), 6);
//!
//! // Single precision and C source for the microcontroller.
//! let on_board = model.to_f32()?;
//! let header = model.to_c_header("fingers")?;
//! assert!(header.contains("fingers_predict"));
//! # let _ = on_board;
//! # Ok::<(), phalanx_learn::Error>(())
//! ```

#![deny(missing_docs)]

mod data;
mod error;
mod export;
mod fixed;
mod kernel;
mod mlp;
mod regressor;
mod train;

pub use data::{
    Dataset, Fold, MAX_DATASET_VALUES, MAX_SPLIT_INDICES, Ratios, Split, k_fold, leave_one_out,
};
pub use error::{Error, Result};
pub use export::{RegressorF32, ScratchF32};
pub use fixed::{FixedRegressor, Real};
pub use mlp::{Activation, Init, Layer, MAX_PARAMETERS, Mlp, Scratch};
pub use regressor::{Regressor, Scores};
pub use train::backprop::{Backprop, Update};
pub use train::lm::{LevenbergMarquardt, MAX_TRAINING_VALUES};
pub use train::{
    Control, EpochRecord, MAX_EPOCHS, Observer, Performance, Progress, StopReason, StopRules,
    SubsetScores, Trainer, TrainingRecord,
};
