//! The soft hand's vision pipeline of the soft-hand paper (section
//! IV-B/C) on a synthetic table top: hand–eye calibration, two depth views
//! merged by features, RANSAC and ICP, table removal, DBSCAN, a box per
//! object and the grasp (mode, size bin, motor input) each box calls for.
//!
//! Plots with `--features plot`, into `--out DIR` (default
//! `target/phalanx-plots`); `quick` renders smaller views.
//!
//! Run with `cargo run --release --example soft_hand_vision`; the numbers
//! feed docs/reproduction-soft-hand.md.

#![allow(clippy::print_stdout)]

mod common;
#[path = "systems/soft_hand_vision.rs"]
mod system;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    system::run(&common::Options::from_args())
}
