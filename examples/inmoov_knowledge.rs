//! The InMoov grasp knowledge base with
//! phalanx-grasp: learned (3-24-5 network) and nearest-neighbour patterns,
//! leave-one-out against the thesis tolerances, the known object C1 and
//! the unknown object of section 4.2.2, and the thumb-first closing; then
//! the soft hand's size bins and the GRASP taxonomy of
//! the soft-hand paper.
//!
//! Plots: MSE against hidden neurons and against iterations (Fig. 4.10,
//! 4.11) for backprop and LM, and the closing sequence.
//!
//! Run with `cargo run --release --features plot --example inmoov_knowledge
//! [-- quick] [--out DIR]`; the numbers feed docs/reproduction-inmoov.md.

#![allow(clippy::print_stdout)]

mod common;
#[path = "systems/inmoov_knowledge.rs"]
mod system;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    system::run(&common::Options::from_args())
}
