//! Small feed-forward networks for phalanx, trained the way MATLAB and
//! LabVIEW trained them in the papers.

#![deny(missing_docs)]

mod backprop;
mod data;
mod error;
mod fastmath;
mod lm;
mod mlp;
mod regressor;
mod train;

pub use backprop::{Backprop, Update};
pub use data::{Dataset, Fold, Ratios, Split, k_fold, leave_one_out};
pub use error::{Error, Result};
pub use lm::LevenbergMarquardt;
pub use mlp::{Activation, Init, Layer, Mlp, Workspace};
pub use regressor::{Regressor, Scores};
pub use train::{EpochRecord, Performance, StopReason, SubsetScores, TrainingRecord};
