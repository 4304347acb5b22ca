//! `phalanx calibrate`: the min/max session of Eq. (1) of
//! the TELESAR V paper (open hand and fist, confirm or redo, as the
//! paper's confirm/recalibrate step), then the OK-sign fit of the arcsin
//! model (section 3.3), written out as a calibrated hand mapping.

use super::SourceArgs;
use anyhow::{Context, Result, anyhow, bail};
use phalanx::console::calibration::{
    PoseRecorder, Range, RangeRecorder, apply_ranges, ok_sign_fit,
};
use phalanx::glove::{BendModel, HandMapping, OutputSource};
use phalanx::io::Profile;
use phalanx::io::profile::output_index;
use phalanx::io::{Event, Frame, GloveSource};
use phalanx::math::Persist;
use std::io::BufRead;
use std::time::Duration;

/// Calibrate a glove for a hand: min/max, then the OK sign.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx calibrate --profile inmoov --port /dev/ttyACM0 --out hand.json\n  \
    phalanx calibrate --profile telesar --port /dev/ttyUSB0 --ok-sign J10=60 --out telesar.json\n  \
    phalanx calibrate --profile inmoov --replay session.csv --fast --yes --out hand.json\n\n\
    Then: phalanx map --profile inmoov --mapping hand.json ...")]
pub(crate) struct Args {
    /// A built-in profile or a profile file.
    #[arg(long)]
    profile: String,
    #[command(flatten)]
    source: SourceArgs,
    /// The calibrated mapping to write (JSON; `map --mapping` reads it).
    #[arg(long)]
    out: std::path::PathBuf,
    /// Seconds of opening and closing the hand.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Seconds of holding each pose of the OK-sign fit.
    #[arg(long, default_value_t = 1.0)]
    pose_seconds: f64,
    /// Seconds skipped after each prompt while the hand settles.
    #[arg(long, default_value_t = 0.5)]
    settle_seconds: f64,
    /// An OK-sign joint angle, `OUTPUT=DEGREES`, added to the profile's.
    #[arg(long, value_name = "OUTPUT=DEG")]
    ok_sign: Vec<String>,
    /// Skip the OK-sign fit.
    #[arg(long)]
    no_ok_sign: bool,
    /// Accept each step without asking (scripts, replayed sessions).
    #[arg(long)]
    yes: bool,
}

/// Asks the operator on stderr and reads the answer from stdin.
struct Prompter {
    yes: bool,
    stdin: std::io::StdinLock<'static>,
}

impl Prompter {
    fn wait(&mut self, what: &str) -> Result<()> {
        eprintln!("{what}");
        if self.yes {
            return Ok(());
        }
        eprintln!("  press Enter when ready");
        self.line().map(|_| ())
    }

    /// Keep (`y`), redo (`r`) or quit (`q`).
    fn confirm(&mut self) -> Result<bool> {
        if self.yes {
            return Ok(true);
        }
        for _ in 0..5 {
            eprintln!("keep this calibration? [y]es, [r]edo, [q]uit");
            match self.line()?.trim() {
                "y" | "Y" | "yes" => return Ok(true),
                "r" | "R" | "redo" => return Ok(false),
                "q" | "Q" | "quit" => bail!("calibration abandoned; nothing written"),
                _ => {}
            }
        }
        bail!("no answer among y, r, q; nothing written")
    }

    fn line(&mut self) -> Result<String> {
        let mut s = String::new();
        if self.stdin.read_line(&mut s)? == 0 {
            bail!("stdin closed before an answer (use --yes to run without asking)");
        }
        Ok(s)
    }
}

/// Rounds of the min/max step before giving up.
const MAX_ROUNDS: usize = 10;

/// Runs `phalanx calibrate`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    for (name, v) in [
        ("--seconds", args.seconds),
        ("--pose-seconds", args.pose_seconds),
        ("--settle-seconds", args.settle_seconds),
    ] {
        if !(v.is_finite() && (0.0..1e6).contains(&v)) {
            bail!("{name} {v}: a number of seconds in [0, 1e6)");
        }
    }
    let profile = Profile::load(&args.profile)?;
    let mut mapping = profile.mapping(None)?;
    let ok_angles = ok_sign_angles(&profile, &args.ok_sign, &mapping)?;
    let mut source = args.source.open(&profile.glove)?;
    let mut prompt = Prompter {
        yes: args.yes,
        stdin: std::io::stdin().lock(),
    };
    let mut frames = Frames {
        source: source.as_mut(),
        frame: Frame::default(),
    };

    let mut ranges = Vec::new();
    for round in 1..=MAX_ROUNDS {
        prompt.wait(&format!(
            "step 1 (round {round}): open your hand fully and make a fist, a few times, for {} s",
            args.seconds
        ))?;
        let mut recorder = RangeRecorder::new(profile.glove.channels.len());
        frames.collect(args.settle_seconds, args.seconds, |f| recorder.record(f))?;
        match apply_ranges(&mut mapping, &recorder, &profile.glove.channels) {
            Ok(r) => {
                print_ranges(&r);
                if prompt.confirm()? {
                    ranges = r;
                    break;
                }
            }
            Err(e) => eprintln!("{e:#}; again"),
        }
        if round == MAX_ROUNDS {
            bail!("no calibration kept after {MAX_ROUNDS} rounds; nothing written");
        }
    }

    let mut fits = Vec::new();
    if !args.no_ok_sign && !ok_angles.is_empty() {
        prompt.wait("step 2: hold your hand open, fingers straight")?;
        let n = profile.glove.channels.len();
        let mut open = PoseRecorder::new(n);
        frames.collect(args.settle_seconds, args.pose_seconds, |f| {
            open.record(&mapping, f)
        })?;
        prompt.wait(
            "step 3: make the OK sign: thumb and index tips touching in a circle, the other fingers along the index",
        )?;
        let mut ok = PoseRecorder::new(n);
        frames.collect(args.settle_seconds, args.pose_seconds, |f| {
            ok.record(&mapping, f)
        })?;
        fits = ok_sign_fit(&mut mapping, &ok_angles, &open, &ok)?;
        for (name, a, b) in &fits {
            eprintln!("OK-sign fit of {name}: A = {a:.4}, B = {b:.4}");
        }
    }

    mapping
        .save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    if json {
        let channels: Vec<_> = ranges
            .iter()
            .map(|r| serde_json::json!({"channel": r.channel, "min": r.min, "max": r.max}))
            .collect();
        let fits: Vec<_> = fits
            .iter()
            .map(|(n, a, b)| serde_json::json!({"output": n, "a": a, "b": b}))
            .collect();
        println!(
            "{}",
            serde_json::json!({"out": args.out.display().to_string(), "channels": channels, "ok_sign": fits})
        );
    } else {
        println!(
            "calibrated mapping written to {}; use it with: phalanx map --profile {} --mapping {}",
            args.out.display(),
            args.profile,
            args.out.display()
        );
    }
    Ok(())
}

/// Frames from a source, by stretches of the source's own time (the
/// recorded time on replay).
struct Frames<'a> {
    source: &'a mut dyn GloveSource,
    frame: Frame,
}

/// Most events read for one stretch: ten minutes of a 1 kHz glove.
const MAX_EVENTS: usize = 600_000;

impl Frames<'_> {
    /// Skips `settle` seconds of frames, then gives `seconds` of them to
    /// `sink`; returns how many.
    fn collect(
        &mut self,
        settle: f64,
        seconds: f64,
        mut sink: impl FnMut(&[f64]),
    ) -> Result<usize> {
        let mut start = None;
        let mut count = 0;
        for _ in 0..MAX_EVENTS {
            match self.source.next_event(&mut self.frame)? {
                Event::Frame => {}
                Event::End => break,
                Event::Disconnected => {
                    eprintln!("glove disconnected; waiting for it");
                    continue;
                }
                _ => continue,
            }
            let t = self.frame.time;
            let t0 = *start.get_or_insert(t);
            let since = t.saturating_sub(t0);
            if since < Duration::from_secs_f64(settle) {
                continue;
            }
            sink(&self.frame.values);
            count += 1;
            if since >= Duration::from_secs_f64(settle + seconds) {
                break;
            }
        }
        if count == 0 {
            bail!("no glove frames arrived: check the port, baud rate and profile");
        }
        Ok(count)
    }
}

fn print_ranges(ranges: &[Range]) {
    eprintln!("{:<20} {:>12} {:>12}", "channel", "min", "max");
    for r in ranges {
        eprintln!("{:<20} {:>12.4} {:>12.4}", r.channel, r.min, r.max);
    }
}

/// The OK-sign angles, degrees by output index: the profile's, then the
/// command line's.
fn ok_sign_angles(
    profile: &Profile,
    extra: &[String],
    mapping: &HandMapping,
) -> Result<Vec<(usize, f64)>> {
    let mut angles: Vec<(String, f64)> = profile
        .calibration
        .ok_sign_deg
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    for text in extra {
        let (name, deg) = text
            .split_once('=')
            .ok_or_else(|| anyhow!("--ok-sign {text:?}: write OUTPUT=DEGREES"))?;
        let deg: f64 = deg
            .trim()
            .parse()
            .with_context(|| format!("--ok-sign {text:?}: {deg:?} is not a number"))?;
        angles.retain(|(n, _)| n != name.trim());
        angles.push((name.trim().to_string(), deg));
    }
    angles
        .into_iter()
        .map(|(name, deg)| {
            if !deg.is_finite() {
                bail!("OK-sign angle of {name}: {deg} is not finite");
            }
            let k = output_index(mapping, &name)?;
            match mapping.outputs()[k].source() {
                OutputSource::Channel {
                    model: BendModel::Arcsin(_),
                    ..
                } => Ok((k, deg)),
                _ => bail!("OK-sign angle for {name:?}, which has no arcsin model"),
            }
        })
        .collect()
}
