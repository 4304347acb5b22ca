//! The wearable extra robotic fingers end to
//! end: a synthetic 60 s flex recording of bending and releasing the thumb
//! and index (like Fig. 10) → first-order low-pass at 50 Hz → the 2-5-6
//! network trained by Levenberg–Marquardt at start-up on the 30-point set
//! (R per subset as in Table 3) → servo commands at 20 Hz → the position
//! hold of Table 4 from the middle-finger flex and the fingertip FSRs → DH
//! forward kinematics of both fingertips (Fig. 11).
//!
//! Run: `cargo run --release --features plot --example extra_fingers [-- quick] [--out DIR]`.

#![allow(clippy::print_stdout)]

mod common;
#[path = "systems/extra_fingers.rs"]
mod system;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    system::run(&common::Options::from_args())
}
