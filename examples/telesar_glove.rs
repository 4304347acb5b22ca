//! TELESAR V's glove-to-hand mapping end to end
//! on a synthetic glove session: the operator opens and closes the hand
//! (min/max calibration, Eq. (1)), holds an open hand and the OK sign
//! (the two poses that fix A and B of Eq. (4)), then moves freely; the
//! mapping turns the 14 bend sensors into the 16 joints of Table 1 with
//! the 0.7 distal coupling and the electrical limits. The modelled joint
//! angle is compared with the angle the operator's finger really had
//! (Fig. 9).
//!
//! The synthetic glove: each sensor reads `1.0 + 1.4 · sin(θ / β)` volts
//! for a joint angle θ, with `β` per finger and a little noise, so that
//! its normalised reading follows the arcsin law the paper found; the
//! operator's OK sign puts the index middle joint at 65°.
//!
//! Run: `cargo run --release --features plot --example telesar_glove [-- quick] [--out DIR]`.

#![allow(clippy::print_stdout)]

mod common;
#[path = "systems/telesar_glove.rs"]
mod system;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    system::run(&common::Options::from_args())
}
