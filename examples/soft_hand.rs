//! The cable-driven soft hand on its own
//! parameters (Tables I-III): kinematics of the adjusted and plain models,
//! the manipulability statements of section III-D and its workspace map
//! (Fig. 8), IK to a target, motor torques for a pinch, the size-bin grasp
//! choice of section IV-C, and slip compensation while a held bottle fills
//! with water (Eq. (24)-(25), like Fig. 16(c)).
//!
//! Plots with `--features plot`, into `--out DIR` (default
//! `target/phalanx-plots`); `quick` runs a coarser map.
//!
//! Run with `cargo run --release --example soft_hand`; the numbers feed
//! docs/reproduction-soft-hand.md.

#![allow(clippy::print_stdout)]

mod common;
#[path = "systems/soft_hand.rs"]
mod system;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    system::run(&common::Options::from_args())
}
