//! `phalanx retarget`: a keypoint sequence onto a URDF hand, one JSON line
//! of joint positions per frame.

use anyhow::{Context, Result, bail};
use phalanx::retarget::{HandKeypoints, KEYPOINTS, RetargetConfig, RetargetStatus, Retargeter};
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::time::Instant;

/// Retarget human hand keypoints onto a robot hand.
///
/// Reads a dex-retargeting config (vector, position or DexPilot) and its
/// URDF, then a keypoint CSV (a header line, then 63 numbers a row: the 21
/// MediaPipe keypoints' x, y, z in metres, wrist at the origin), and
/// prints one JSON object per frame: `{"names": [...], "positions":
/// [...]}`, every moving joint of the URDF (mimic joints included),
/// radians and metres, always inside the URDF's limits. A row with NaN or
/// missing numbers keeps the last answer and is counted.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    /// A dex-retargeting YAML config.
    #[arg(long)]
    config: PathBuf,
    /// The folder the config's `urdf_path` is relative to.
    #[arg(long)]
    urdf_dir: PathBuf,
    /// The keypoint CSV.
    #[arg(long)]
    keypoints: PathBuf,
    /// Apply the config's output low-pass (`low_pass_alpha`), as
    /// dex-retargeting's `retarget()` does; off by default, so that each
    /// line is the frame's own answer.
    #[arg(long)]
    low_pass: bool,
}

/// Runs `phalanx retarget`.
pub(crate) fn run(args: &Args, _json: bool) -> Result<()> {
    let config = RetargetConfig::from_file(&args.config, &args.urdf_dir)
        .with_context(|| format!("reading {}", args.config.display()))?;
    let mut retargeter = Retargeter::new(&config)
        .with_context(|| format!("loading {}", config.urdf_path.display()))?;
    if args.low_pass {
        match config.low_pass_alpha {
            Some(alpha) if alpha > 0.0 => retargeter = retargeter.with_low_pass(alpha)?,
            _ => bail!("--low-pass: the config's low_pass_alpha is off"),
        }
    }
    let file = std::fs::File::open(&args.keypoints)
        .with_context(|| format!("opening {}", args.keypoints.display()))?;
    let names: Vec<String> = retargeter
        .tree()
        .joint_names()
        .map(str::to_string)
        .collect();
    let names_json = serde_json::to_string(&names)?;
    let mut positions = vec![0.0; names.len()];
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let (mut frames, mut limited, mut deadlines) = (0u64, 0u64, 0u64);
    let mut solving = std::time::Duration::ZERO;
    for (number, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.with_context(|| format!("reading {}", args.keypoints.display()))?;
        if number == 0 || line.trim().is_empty() {
            continue; // the header
        }
        // A row that is short, long or not numbers is a lost frame: NaN.
        let mut values: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        values.resize(3 * KEYPOINTS, f64::NAN);
        values.truncate(3 * KEYPOINTS);
        let hand = HandKeypoints::from_slice(&values)?;
        let start = Instant::now();
        let report = retargeter.retarget(&hand)?;
        solving += start.elapsed();
        frames += 1;
        match report.status {
            RetargetStatus::IterationLimit => limited += 1,
            RetargetStatus::Deadline => deadlines += 1,
            RetargetStatus::Converged | RetargetStatus::Held => {}
        }
        retargeter.joint_positions_into(&mut positions)?;
        writeln!(
            out,
            "{{\"names\":{names_json},\"positions\":{}}}",
            serde_json::to_string(&positions)?
        )?;
        if crate::stop::requested() {
            break;
        }
    }
    out.flush()?;
    let per_frame = if frames == 0 {
        0.0
    } else {
        solving.as_secs_f64() * 1e6 / frames as f64
    };
    eprintln!(
        "{frames} frames, {per_frame:.1} µs each; {} held (keypoints not finite), {limited} at \
         the iteration limit, {deadlines} at the deadline",
        retargeter.held()
    );
    Ok(())
}
