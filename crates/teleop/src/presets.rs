//! The TELESAR V paper's link settings, as values the caller can change.

/// TELESAR V.
pub mod telesar {
    use crate::DeadmanConfig;
    use phalanx_math::{Limits, Rad};

    /// The deadman of a link that sends a target every 1 ms, as the
    /// TELESAR V paper's PC does, for joints with `limits` (rad) and their
    /// `safe_pose`: 50 ms without a target is a lost link; hold 0.2 s,
    /// ramp at 1 rad/s, re-engage after 20 good targets, track at
    /// 6 rad/s; targets 20 ms later than the fastest are stale. The
    /// times and rates are ours; the paper gives only the 1 ms period.
    pub fn deadman_config(safe_pose: Vec<f64>, limits: Vec<Limits<Rad>>) -> DeadmanConfig {
        DeadmanConfig {
            timeout: 0.05,
            hold: 0.2,
            safe_pose,
            limits,
            track_rate: 6.0,
            ramp_rate: 1.0,
            resume_after: 20,
            max_delay: 0.02,
        }
    }
}
