//! Any robot hand from a human hand: the shared 300-frame human hand
//! sequence retargeted onto the Allegro, LEAP and Shadow hands with
//! dex-retargeting's own configs (vector and DexPilot), then the InMoov
//! glove's recorded grasps (Appendix C of the InMoov thesis) onto the
//! Allegro hand through the tendon tables and a human hand skeleton.
//!
//! Prints, per config, the time per frame, the solver's iterations, the
//! mean task error (the score `dex_peer.py score` gives) and how many
//! answers left a joint limit; plots the task error over the sequence
//! into `--out DIR` (default `target/phalanx-plots`) with the `plot`
//! feature.
//!
//! Run: `cargo run --release --features plot --example retarget_hands`
//! (`-- quick` for the first 60 frames).

#![allow(clippy::print_stdout)]

mod common;

use phalanx::glove::presets::inmoov;
use phalanx::grasp::PatternSource;
use phalanx::math::{Finger, Hand};
use phalanx::retarget::{
    DigitAngles, HandKeypoints, HandSkeleton, RetargetConfig, RetargetStatus, Retargeter,
};
use std::path::Path;
use std::time::Instant;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/crates/retarget/tests/data");
const HANDS: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/crates/kinematics/tests/data/hands"
);

type Error = Box<dyn std::error::Error>;

fn frames(quick: bool) -> Result<Vec<HandKeypoints>, Error> {
    let text = std::fs::read_to_string(format!("{DATA}/human_hand_right_a.csv"))?;
    let mut out = Vec::new();
    for line in text
        .lines()
        .skip(1)
        .take(if quick { 60 } else { usize::MAX })
    {
        let values = line
            .split(',')
            .map(str::parse)
            .collect::<Result<Vec<f64>, _>>()?;
        out.push(HandKeypoints::from_slice(&values)?);
    }
    Ok(out)
}

fn config(name: &str) -> Result<RetargetConfig, Error> {
    Ok(RetargetConfig::from_file(
        format!("{DATA}/configs/{name}.yml"),
        Path::new(HANDS),
    )?)
}

/// Whether every moving joint of the last answer is inside its limits.
fn inside_limits(r: &Retargeter, positions: &mut [f64]) -> Result<bool, Error> {
    r.joint_positions_into(positions)?;
    Ok(positions.iter().zip(r.tree().joints()).all(|(q, j)| {
        j.limits.is_none_or(|l| {
            let (lo, hi) = l.electrical();
            (lo..=hi).contains(q)
        })
    }))
}

/// The shared sequence onto one hand: the task error of each frame (mm).
fn sequence(name: &str, frames: &[HandKeypoints]) -> Result<Vec<f64>, Error> {
    let mut r = Retargeter::new(&config(name)?)?;
    let mut positions = vec![0.0; r.tree().joints().len()];
    let (mut iterations, mut unconverged, mut outside) = (0, 0, 0);
    let mut solving = 0.0;
    let mut errors = Vec::with_capacity(frames.len());
    for hand in frames {
        let start = Instant::now();
        let report = r.retarget(hand)?;
        solving += start.elapsed().as_secs_f64();
        iterations += report.iterations;
        unconverged += usize::from(report.status != RetargetStatus::Converged);
        outside += usize::from(!inside_limits(&r, &mut positions)?);
        errors.push(1e3 * r.task_error(hand)?);
    }
    let n = frames.len() as f64;
    println!(
        "  {name:<28} {:>7.1} µs/frame {:>5.1} iterations  task error {:>6.2} mm  \
         {unconverged} not converged, {outside} outside the limits",
        1e6 * solving / n,
        iterations as f64 / n,
        errors.iter().sum::<f64>() / n,
    );
    Ok(errors)
}

/// The InMoov finger joints (degrees, Table 2.1 of the InMoov thesis) at
/// each servo angle of a recorded grasp, as skeleton angles: a finger's
/// three joints are its mcp, pip and dip; the thumb's two are its mcp and
/// ip.
fn inmoov_pose(pattern: &Hand<phalanx::math::Deg>) -> Result<Hand<DigitAngles>, Error> {
    let mut pose = Hand::splat(DigitAngles::default());
    for (finger, servo) in pattern.iter() {
        let table = match finger {
            Finger::Thumb => inmoov::thumb_joints(),
            Finger::Index => inmoov::index_joints(),
            Finger::Middle => inmoov::middle_joints(),
            Finger::Ring => inmoov::ring_joints(),
            Finger::Little => inmoov::pinky_joints(),
        };
        let joints = table.joints_deg(servo.0)?;
        let flexion = &mut pose[finger].flexion;
        let first = usize::from(finger == Finger::Thumb);
        for (slot, deg) in flexion[first..].iter_mut().zip(joints) {
            *slot = deg.to_radians();
        }
    }
    Ok(pose)
}

fn main() -> Result<(), Error> {
    let options = common::Options::from_args();
    let frames = frames(options.quick)?;
    println!(
        "The shared human hand sequence ({} frames) onto three robot hands:",
        frames.len()
    );
    for kind in ["vector", "DexPilot"] {
        let mut series = Vec::new();
        for hand in ["allegro", "leap", "shadow"] {
            let name = match kind {
                "vector" => format!("{hand}_hand_right"),
                _ => format!("{hand}_hand_right_dexpilot"),
            };
            let errors = sequence(&name, &frames)?;
            series.push((hand, errors));
        }
        let chart = common::Chart {
            title: &format!("{kind} retargeting: task error per frame"),
            x_label: "frame",
            y_label: "mean task error (mm)",
            series: series
                .iter()
                .map(|(hand, errors)| common::Series {
                    name: hand,
                    points: errors
                        .iter()
                        .enumerate()
                        .map(|(k, &e)| (k as f64, e))
                        .collect(),
                })
                .collect(),
            points: false,
        };
        common::plot(
            &options,
            &format!("retarget_{}.svg", kind.to_lowercase()),
            &chart,
        );
    }

    println!(
        "The InMoov glove's recorded grasps onto the Allegro hand \
         (servo angles thumb, index, middle, ring, little):"
    );
    let skeleton = HandSkeleton::adult();
    let mut allegro = Retargeter::new(&config("allegro_hand_right")?)?;
    let names: Vec<String> = allegro.tree().joint_names().map(str::to_string).collect();
    let mut positions = vec![0.0; names.len()];
    let kb = phalanx::grasp::presets::inmoov::knowledge_base();
    for record in kb.records() {
        if record.source != PatternSource::Glove {
            continue;
        }
        let hand = skeleton.keypoints(&inmoov_pose(&record.pattern)?)?;
        // A grasp is held: a few frames settle the pull toward the last one.
        for _ in 0..8 {
            allegro.retarget(&hand)?;
        }
        let inside = inside_limits(&allegro, &mut positions)?;
        let flexion: f64 = names
            .iter()
            .zip(&positions)
            .filter(|(n, _)| {
                !["joint_0.0", "joint_4.0", "joint_8.0", "joint_12.0"].contains(&n.as_str())
            })
            .map(|(_, q)| q)
            .sum();
        println!(
            "  {:<6} servos {:>3.0} {:>3.0} {:>3.0} {:>3.0} {:>3.0}°  Allegro flexion {:>5.2} rad  \
             task error {:>5.1} mm{}",
            record.label,
            record.pattern[Finger::Thumb].0,
            record.pattern[Finger::Index].0,
            record.pattern[Finger::Middle].0,
            record.pattern[Finger::Ring].0,
            record.pattern[Finger::Little].0,
            flexion,
            1e3 * allegro.task_error(&hand)?,
            if inside { "" } else { "  OUTSIDE A LIMIT" },
        );
    }
    Ok(())
}
