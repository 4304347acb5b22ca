//! `phalanx record`: a glove's raw frames to a session file, written as
//! they come.

use super::{GloveArgs, RunLimit, SourceArgs};
use anyhow::{Context, Result};
use phalanx::io::Profile;
use phalanx::io::{Event, Frame, Recorder};

/// Record a glove's frames to a session file (CSV).
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx record --profile inmoov --port /dev/ttyACM0 --out session.csv --seconds 30\n  \
    phalanx record --format opengloves --analog-max 4095 --port /dev/ttyUSB0 --out fist.csv --frames 500\n  \
    phalanx record --format delimited --channels x1,x2,x3 --port /dev/ttyACM0 --out flex.csv")]
pub(crate) struct Args {
    /// A built-in profile or a profile file: the glove's format and channels.
    #[arg(long, required_unless_present = "format", conflicts_with = "format")]
    profile: Option<String>,
    #[command(flatten)]
    glove: GloveArgs,
    #[command(flatten)]
    source: SourceArgs,
    /// The session file to write.
    #[arg(long)]
    out: std::path::PathBuf,
    #[command(flatten)]
    limit: RunLimit,
}

/// Runs `phalanx record`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    let glove = match &args.profile {
        Some(p) => Profile::load(p)?.glove,
        None => args.glove.section(None)?,
    };
    let mut source = args.source.open(&glove)?;
    let channels = source.channels().to_vec();
    let mut recorder = Recorder::create(&args.out, &channels, &[], &[])?;
    let deadline = args.limit.deadline()?;
    let mut frame = Frame::default();
    let bar = super::map::status_bar();
    while !args.limit.reached(recorder.frames(), deadline) {
        match source.next_event(&mut frame)? {
            Event::Frame => recorder.record(frame.time, &frame.values, &[], &[])?,
            Event::End => break,
            Event::Disconnected => {
                super::map::note(&bar, "glove disconnected; waiting for it to come back")
            }
            Event::Reconnected => super::map::note(&bar, "glove reconnected"),
            _ => {}
        }
        let s = source.stats();
        bar.set_message(format!("{} frames, {} malformed", s.frames, s.malformed));
    }
    bar.finish_and_clear();
    recorder
        .sync()
        .with_context(|| format!("flushing {}", args.out.display()))?;
    let s = source.stats();
    if json {
        println!(
            "{}",
            serde_json::json!({
                "out": args.out.display().to_string(),
                "frames": recorder.frames(),
                "malformed": s.malformed,
                "gaps": s.gaps,
                "disconnects": s.disconnects,
            })
        );
    } else {
        println!(
            "{} frames to {} ({} malformed lines, {} gaps, {} disconnects)",
            recorder.frames(),
            args.out.display(),
            s.malformed,
            s.gaps,
            s.disconnects
        );
    }
    Ok(())
}
