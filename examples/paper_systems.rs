//! The four paper systems end to end, one after the other, on built-in
//! data: the extra robotic fingers, the TELESAR V glove, the
//! InMoov knowledge base and the soft hand with its vision
//! pipeline. Each prints its
//! summary and writes its SVG plots into `--out DIR` (default
//! `target/phalanx-plots`) when built with the `plot` feature.
//!
//! The README's main job:
//! `cargo run --release --features plot --example paper_systems`
//! (`-- quick` for the shorter runs CI uses).

#![allow(clippy::print_stdout)]

mod common;
#[path = "systems/extra_fingers.rs"]
mod extra_fingers;
#[path = "systems/inmoov_knowledge.rs"]
mod inmoov_knowledge;
#[path = "systems/soft_hand.rs"]
mod soft_hand;
#[path = "systems/soft_hand_vision.rs"]
mod soft_hand_vision;
#[path = "systems/telesar_glove.rs"]
mod telesar_glove;

use std::time::Instant;

type Run = fn(&common::Options) -> Result<(), Box<dyn std::error::Error>>;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let options = common::Options::from_args();
    let systems: [(&str, Run); 5] = [
        ("extra robotic fingers", extra_fingers::run),
        ("TELESAR V glove", telesar_glove::run),
        ("InMoov knowledge base", inmoov_knowledge::run),
        ("cable-driven soft hand", soft_hand::run),
        ("soft hand vision", soft_hand_vision::run),
    ];
    let all = Instant::now();
    for (name, run) in systems {
        let t = Instant::now();
        println!("\n==================== {name} ====================\n");
        run(&options)?;
        println!("\n({name}: {:.1} s)", t.elapsed().as_secs_f64());
    }
    println!(
        "\nAll four systems (five runs) in {:.1} s; plots in {}",
        all.elapsed().as_secs_f64(),
        options.out.display()
    );
    Ok(())
}
