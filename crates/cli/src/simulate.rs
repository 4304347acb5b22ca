//! `phalanx simulate-glove`: a glove that opens and closes its hand, on a
//! pseudo-terminal (or a port), in the profile's line format, so that the
//! rest of a session can be tried without hardware.

use anyhow::{Context, Result};
use phalanx::io::Profile;
use phalanx::io::sim::{SimulatedGlove, check_rate};
use std::io::Write;
use std::time::{Duration, Instant};

/// Play a glove that opens and closes its hand, on a pseudo-terminal.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx simulate-glove --profile inmoov\n      \
    prints `glove on /dev/pts/N`; then: phalanx map --profile inmoov --port /dev/pts/N --dry-run\n  \
    phalanx simulate-glove --profile lucidgloves --link /tmp/glove --rate 100 --seconds 60")]
pub(crate) struct Args {
    /// A built-in profile (inmoov, telesar, extra-fingers, lucidgloves) or
    /// a profile file: the glove's format and channels.
    #[arg(long)]
    profile: String,
    /// Write to this port instead of a new pseudo-terminal.
    #[arg(long)]
    port: Option<String>,
    /// Make a symbolic link at this path to the pseudo-terminal, a name
    /// that does not change between runs.
    #[arg(long, conflicts_with = "port")]
    link: Option<std::path::PathBuf>,
    /// Frames per second.
    #[arg(long, default_value_t = 50.0)]
    rate: f64,
    /// Seconds of one open-close cycle.
    #[arg(long, default_value_t = 2.0)]
    period: f64,
    #[command(flatten)]
    limit: crate::cmd::RunLimit,
}

/// Runs `phalanx simulate-glove`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    check_rate(args.rate).context("--rate")?;
    let profile = Profile::load(&args.profile)?;
    let mapping = profile.mapping(None).ok();
    let glove = SimulatedGlove::new(&profile, mapping.as_ref(), args.period)?;
    let deadline = args.limit.deadline()?;

    // Keep both ends of a pseudo-terminal: the far end open means writes
    // never fail while no reader has opened it yet.
    let (mut port, _far_end, name): (Box<dyn serialport::SerialPort>, _, String) = match &args.port
    {
        Some(path) => {
            let p = serialport::new(path, profile.glove.baud)
                .timeout(Duration::from_millis(50))
                .open()
                .with_context(|| format!("opening {path}"))?;
            (p, None, path.clone())
        }
        None => open_pty(args.link.as_deref())?,
    };
    if json {
        println!("{{\"glove\":{}}}", crate::cmd::json_str(&name));
    } else {
        println!(
            "glove on {name} ({}, {} channels, {} frames/s); Ctrl-C to stop",
            glove.format().name(),
            glove.format().channels().len(),
            args.rate
        );
    }
    std::io::stdout().flush()?;

    let mut values = vec![0.0; glove.format().channels().len()];
    let mut line = vec![0u8; 64 + 32 * values.len()];
    let started = Instant::now();
    let mut frames = 0u64;
    while !args.limit.reached(frames, deadline) {
        let t = frames as f64 / args.rate;
        let due = started + Duration::from_secs_f64(t);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let n = glove.line_at(t, &mut values, &mut line)?;
        match port.write_all(&line[..n]) {
            // Nobody reading and the buffer full: the frame is lost, as
            // a real glove's would be.
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            r => r.with_context(|| format!("writing to {name}"))?,
        }
        frames += 1;
    }
    if let Some(link) = &args.link {
        let _ = std::fs::remove_file(link);
    }
    Ok(())
}

#[cfg(unix)]
fn open_pty(
    link: Option<&std::path::Path>,
) -> Result<(
    Box<dyn serialport::SerialPort>,
    Option<serialport::TTYPort>,
    String,
)> {
    use serialport::SerialPort as _;
    let (mut near, far) = serialport::TTYPort::pair().context("creating a pseudo-terminal")?;
    near.set_timeout(Duration::from_millis(50))?;
    let name = far.name().context("the pseudo-terminal has no name")?;
    if let Some(link) = link {
        let _ = std::fs::remove_file(link);
        std::os::unix::fs::symlink(&name, link)
            .with_context(|| format!("linking {} to {name}", link.display()))?;
    }
    Ok((Box::new(near), Some(far), name))
}

#[cfg(not(unix))]
fn open_pty(
    _link: Option<&std::path::Path>,
) -> Result<(Box<dyn serialport::SerialPort>, Option<()>, String)> {
    anyhow::bail!(
        "pseudo-terminals need a Unix system: give --port (a virtual COM pair such as com0com)"
    )
}
