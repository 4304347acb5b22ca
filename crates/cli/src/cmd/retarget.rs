//! `phalanx retarget`: a keypoint sequence, or a live glove, onto a URDF
//! hand, one JSON line of joint positions per frame.

use super::{RunLimit, SourceArgs};
use anyhow::{Context, Result, bail};
use phalanx::glove::HandMapping;
use phalanx::io::profile::BridgeSection;
use phalanx::io::{Event, Frame, JointServos, LivePipeline, Profile, ServoBridge, serialport};
use phalanx::retarget::{
    GloveHand, HandKeypoints, HandSkeleton, KEYPOINTS, RetargetConfig, RetargetStatus, Retargeter,
    SolveOptions,
};
use phalanx::sensors::OneEuro;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Retarget human hand keypoints, or a glove, onto a robot hand.
///
/// Reads a dex-retargeting config (vector, position or DexPilot) and its
/// URDF, then a keypoint CSV (a header line, then 63 numbers a row: the 21
/// MediaPipe keypoints' x, y, z in metres, wrist at the origin), and
/// prints one JSON object per frame: `{"names": [...], "positions":
/// [...]}`, every moving joint of the URDF (mimic joints included),
/// radians and metres, always inside the URDF's limits. A row with NaN or
/// missing numbers keeps the last answer and is counted.
///
/// Live, `--profile P --port PORT` reads the glove instead: each finger's
/// output of the profile's mapping, as a fraction of its range, curls that
/// finger of an adult hand skeleton, whose keypoints are retargeted. The
/// joint lines are printed either way; `--servo-port` also drives the
/// servos of the profile's `[[retarget.servos]]`, `--dry-run` none.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx retarget --config allegro_hand_right.yml --urdf-dir hands --keypoints hand.csv\n  \
    phalanx retarget --config allegro_hand_right.yml --urdf-dir hands --profile inmoov --port /dev/ttyACM0 --dry-run\n  \
    phalanx retarget --profile my-hand.toml --port /dev/ttyACM0 --servo-port /dev/ttyUSB0\n\n\
    A profile's [retarget] section (config, urdf_dir) stands for --config and --urdf-dir;\n\
    its [[retarget.servos]] entries (joint, joint_range, pulse_us) are the board's channels\n\
    in order. Every pulse is clamped to its servo's range before it is sent.")]
pub(crate) struct Args {
    /// A dex-retargeting YAML config (or the profile's `[retarget]`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The folder the config's `urdf_path` is relative to.
    #[arg(long, requires = "config")]
    urdf_dir: Option<PathBuf>,
    /// The keypoint CSV.
    #[arg(long, conflicts_with = "profile")]
    keypoints: Option<PathBuf>,
    /// Apply the config's output low-pass (`low_pass_alpha`), as
    /// dex-retargeting's `retarget()` does; off by default, so that each
    /// line is the frame's own answer.
    #[arg(long)]
    low_pass: bool,
    /// Smooth each joint with a One Euro filter instead: its cutoff at
    /// rest (Hz; lower is smoother) and its speed gain (higher lags less),
    /// e.g. `1.0,0.5`.
    #[arg(long, value_name = "MIN_CUTOFF_HZ,BETA", value_parser = two_numbers, conflicts_with = "low_pass")]
    one_euro: Option<[f64; 2]>,
    /// The solver's wall-clock budget per frame, ms; 0 for none (the
    /// iteration count alone, so that a run gives the same answers on any
    /// machine).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(0..=60_000))]
    budget_ms: u64,
    /// The frame rate the One Euro filter assumes, Hz.
    #[arg(long, default_value_t = 30.0, requires = "one_euro")]
    frame_rate: f64,
    /// Live: a built-in profile or a profile file, whose glove and mapping
    /// drive the hand.
    #[arg(long)]
    profile: Option<String>,
    /// Live: a mapping saved by `phalanx calibrate` or the console,
    /// instead of the profile's.
    #[arg(long, requires = "profile")]
    mapping: Option<PathBuf>,
    #[command(flatten)]
    source: SourceArgs,
    /// Live: drive no servos, only print each frame's joint positions.
    #[arg(long, requires = "profile")]
    dry_run: bool,
    /// Live: the servo board's serial port, for the profile's
    /// `[[retarget.servos]]`.
    #[arg(long, requires = "profile", conflicts_with = "dry_run")]
    servo_port: Option<String>,
    #[command(flatten)]
    limit: RunLimit,
}

/// `A,B`: two numbers.
fn two_numbers(s: &str) -> core::result::Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').collect();
    let number = |p: &str| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}"));
    match parts[..] {
        [a, b] => Ok([number(a)?, number(b)?]),
        _ => Err(format!("{s:?}: two numbers separated by a comma")),
    }
}

/// What a run counted.
#[derive(Debug, Default)]
struct Counts {
    frames: u64,
    limited: u64,
    deadlines: u64,
    solving: Duration,
}

/// The retargeter and the JSON line it prints.
struct Output {
    retargeter: Retargeter,
    names_json: String,
    positions: Vec<f64>,
    out: std::io::BufWriter<std::io::StdoutLock<'static>>,
    counts: Counts,
}

impl Output {
    fn new(config: &RetargetConfig, args: &Args) -> Result<Self> {
        let options = SolveOptions {
            budget: (args.budget_ms > 0).then(|| Duration::from_millis(args.budget_ms)),
            ..SolveOptions::default()
        };
        let mut retargeter = Retargeter::new(config)
            .with_context(|| format!("loading {}", config.urdf_path.display()))?
            .with_options(options)?;
        if args.low_pass {
            match config.low_pass_alpha {
                Some(alpha) if alpha > 0.0 => retargeter = retargeter.with_low_pass(alpha)?,
                _ => bail!("--low-pass: the config's low_pass_alpha is off"),
            }
        }
        if let Some([min_cutoff_hz, beta]) = args.one_euro {
            // 1 Hz on the speed estimate, as the filter's authors advise.
            let filter = OneEuro::new(args.frame_rate, min_cutoff_hz, beta, 1.0)
                .context("--one-euro / --frame-rate")?;
            retargeter = retargeter.with_one_euro(filter);
        }
        let names: Vec<&str> = retargeter.tree().joint_names().collect();
        let names_json = serde_json::to_string(&names)?;
        let positions = vec![0.0; names.len()];
        Ok(Self {
            retargeter,
            names_json,
            positions,
            out: std::io::BufWriter::new(std::io::stdout().lock()),
            counts: Counts::default(),
        })
    }

    /// Retargets one frame and prints its line; `false` once the reader
    /// went away (`| head`).
    fn frame(&mut self, hand: &HandKeypoints) -> Result<bool> {
        let start = Instant::now();
        let report = self.retargeter.retarget(hand)?;
        let c = &mut self.counts;
        c.solving += start.elapsed();
        c.frames += 1;
        match report.status {
            RetargetStatus::IterationLimit => c.limited += 1,
            RetargetStatus::Deadline => c.deadlines += 1,
            RetargetStatus::Converged | RetargetStatus::Held => {}
        }
        self.retargeter.joint_positions_into(&mut self.positions)?;
        let line = format!(
            "{{\"names\":{},\"positions\":{}}}",
            self.names_json,
            serde_json::to_string(&self.positions)?
        );
        match writeln!(self.out, "{line}") {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(false),
            r => Ok(r.is_ok()),
        }
    }

    fn finish(mut self) -> Result<()> {
        match self.out.flush() {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
            r => r?,
        }
        let c = &self.counts;
        let per_frame = if c.frames == 0 {
            0.0
        } else {
            c.solving.as_secs_f64() * 1e6 / c.frames as f64
        };
        eprintln!(
            "{} frames, {per_frame:.1} µs each; {} held (keypoints not finite), {} at the \
             iteration limit, {} at the deadline",
            c.frames,
            self.retargeter.held(),
            c.limited,
            c.deadlines
        );
        Ok(())
    }
}

/// Runs `phalanx retarget`.
pub(crate) fn run(args: &Args, _json: bool) -> Result<()> {
    let profile = args.profile.as_deref().map(Profile::load).transpose()?;
    let config = config_of(
        args.config.as_ref(),
        args.urdf_dir.as_ref(),
        profile.as_ref(),
    )?;
    let output = Output::new(&config, args)?;
    match (&args.keypoints, profile) {
        (Some(path), _) => from_keypoints(path, output),
        (None, Some(profile)) => {
            if !args.dry_run && args.servo_port.is_none() {
                bail!("give the servo board's --servo-port, or --dry-run to drive no servos");
            }
            from_glove(args, &profile, output)
        }
        (None, None) => bail!("give --keypoints FILE.csv, or --profile and the glove's --port"),
    }
}

fn from_keypoints(path: &PathBuf, mut output: Output) -> Result<()> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    for (number, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.with_context(|| format!("reading {}", path.display()))?;
        if number == 0 || line.trim().is_empty() {
            continue; // the header
        }
        // A row that is short, long or not numbers is a lost frame: NaN.
        let mut values: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        if values.len() != 3 * KEYPOINTS {
            values = vec![f64::NAN; 3 * KEYPOINTS];
        }
        let hand = HandKeypoints::from_slice(&values)?;
        if !output.frame(&hand)? || crate::stop::requested() {
            break;
        }
    }
    output.finish()
}

/// The glove of `mapping` as a human hand on the adult skeleton.
pub(crate) fn glove_hand(mapping: &HandMapping) -> Result<GloveHand> {
    Ok(GloveHand::new(mapping, HandSkeleton::adult())?)
}

/// Each output's value in its own unit, the pipeline's latest commands.
pub(crate) fn output_values(pipeline: &LivePipeline, values: &mut Vec<f64>) {
    values.clear();
    values.extend(
        pipeline
            .commands()
            .iter()
            .zip(pipeline.mapping().outputs())
            .map(|(c, o)| c.value_in(o.unit())),
    );
}

/// A URDF hand to retarget a glove onto, for `serve` and `teleop
/// operator`: a dex-retargeting config, or the profile's `[retarget]`.
#[cfg(any(feature = "console", feature = "teleop"))]
#[derive(Debug, clap::Args)]
pub(crate) struct RetargetArgs {
    /// A dex-retargeting config for a URDF hand (as `phalanx retarget
    /// --profile`).
    #[arg(long, requires = "urdf_dir")]
    retarget_config: Option<PathBuf>,
    /// The folder the retarget config's `urdf_path` is relative to.
    #[arg(long, requires = "retarget_config")]
    urdf_dir: Option<PathBuf>,
    /// The URDF hand of the profile's `[retarget]` section.
    #[arg(long, conflicts_with = "retarget_config")]
    retarget: bool,
}

#[cfg(any(feature = "console", feature = "teleop"))]
impl RetargetArgs {
    /// The glove of `mapping` as a human hand, the retargeter and the
    /// URDF file's name; `None` when no hand was asked for.
    pub(crate) fn open(
        &self,
        profile: &Profile,
        mapping: &HandMapping,
    ) -> Result<Option<(GloveHand, Retargeter, String)>> {
        if !self.retarget && self.retarget_config.is_none() {
            return Ok(None);
        }
        let config = config_of(
            self.retarget_config.as_ref(),
            self.urdf_dir.as_ref(),
            Some(profile),
        )?;
        let retargeter = Retargeter::new(&config)
            .with_context(|| format!("loading {}", config.urdf_path.display()))?;
        let glove = glove_hand(mapping).with_context(|| format!("profile {}", profile.name))?;
        let name = config
            .urdf_path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        Ok(Some((glove, retargeter, name)))
    }
}

/// The config and URDF folder given on the command line, else the
/// profile's `[retarget]` section.
pub(crate) fn config_of(
    config: Option<&PathBuf>,
    urdf_dir: Option<&PathBuf>,
    profile: Option<&Profile>,
) -> Result<RetargetConfig> {
    let (config_path, urdf_dir) = match (config, urdf_dir) {
        (Some(c), Some(d)) => (c.clone(), d.clone()),
        (Some(_), None) => bail!("give --urdf-dir, the folder the config's urdf_path is read from"),
        _ => match profile.and_then(Profile::retarget_paths) {
            Some(paths) => paths,
            None => {
                bail!("give --config and --urdf-dir (or a --profile with a [retarget] section)")
            }
        },
    };
    RetargetConfig::from_file(&config_path, &urdf_dir)
        .with_context(|| format!("reading {}", config_path.display()))
}

fn from_glove(args: &Args, profile: &Profile, mut output: Output) -> Result<()> {
    let mapping = profile.mapping(args.mapping.as_deref())?;
    let format = profile.glove.format()?;
    let glove = glove_hand(&mapping).with_context(|| format!("profile {}", profile.name))?;
    let mut pipeline = LivePipeline::new(format, mapping)?;
    let mut board = match &args.servo_port {
        Some(port) => Some(Board::open(
            profile,
            &output,
            port,
            args.source.reset_wait_ms,
        )?),
        None => None,
    };
    let mut source = args.source.open(&profile.glove)?;
    let open: Vec<&str> = glove.open_fingers().iter().map(|f| f.name()).collect();
    eprintln!(
        "{}: {} glove channels -> a skeleton hand -> {} joints{}",
        profile.name,
        source.channels().len(),
        output.positions.len(),
        if open.is_empty() {
            String::new()
        } else {
            format!(" ({} stay open: no output drives them)", open.join(", "))
        }
    );
    let deadline = args.limit.deadline()?;
    let mut frame = Frame::default();
    let mut values = Vec::new();
    while !args.limit.reached(output.counts.frames, deadline) {
        match source.next_event(&mut frame)? {
            Event::Frame => {
                pipeline.map_values(&frame.values)?;
                output_values(&pipeline, &mut values);
                let more = output.frame(&glove.keypoints(&values))?;
                if let Some(b) = board.as_mut() {
                    b.send(&output.positions)?;
                }
                if !more {
                    break;
                }
            }
            Event::Idle => {
                if let Some(b) = board.as_mut() {
                    b.bridge.poll()?;
                }
            }
            Event::End => break,
            Event::Malformed(m) => {
                if source.stats().malformed <= 3 {
                    eprintln!("malformed line: {m}");
                }
            }
            Event::Disconnected => eprintln!("glove disconnected; waiting for it to come back"),
            Event::Reconnected => eprintln!("glove reconnected; the session goes on"),
            Event::Info(_) | Event::Header => {}
        }
    }
    output.finish()?;
    match board {
        Some(b) => b.finish(&profile.bridge),
        None => Ok(()),
    }
}

/// The servo board of a URDF hand, and its pulses.
struct Board {
    servos: JointServos,
    bridge: ServoBridge<Box<dyn serialport::SerialPort>>,
    pulses: Vec<f64>,
}

impl Board {
    /// The profile's `[[retarget.servos]]` on the board at `port`.
    fn open(
        profile: &Profile,
        output: &Output,
        port: &str,
        reset_wait_ms: Option<u64>,
    ) -> Result<Self> {
        let entries = profile.retarget.as_ref().map_or(&[][..], |r| &r.servos[..]);
        if entries.is_empty() {
            bail!(
                "--servo-port: profile {} names no servos; add [[retarget.servos]] entries \
                 (joint, joint_range, pulse_us), one per channel of the board",
                profile.name
            );
        }
        let joints: Vec<&str> = output.retargeter.tree().joint_names().collect();
        let servos = JointServos::new(entries, &joints)?;
        let bridge = profile
            .bridge
            .open_joint_servos(&servos, port, reset_wait_ms)?;
        eprintln!(
            "servo board on {port}: {} servos on {}",
            entries.len(),
            entries
                .iter()
                .map(|s| s.joint.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
        Ok(Self {
            pulses: vec![0.0; entries.len()],
            servos,
            bridge,
        })
    }

    /// Sends the pulses of one frame's joint positions.
    fn send(&mut self, positions: &[f64]) -> Result<()> {
        self.servos.pulses_into(positions, &mut self.pulses)?;
        Ok(self.bridge.send(&self.pulses)?)
    }

    /// Waits out the last answers, says what the board did, and fails
    /// when it acknowledged nothing.
    fn finish(mut self, section: &BridgeSection) -> Result<()> {
        super::map::drain(&mut self.bridge, section.ack_timeout_ms)?;
        let stats = self.bridge.stats();
        eprintln!("{}", super::map::board_status(&stats));
        super::map::answered(&stats, section.baud)
    }
}
