//! `phalanx simulate-glove`: a glove that opens and closes its hand, on a
//! pseudo-terminal (or a port), in the profile's line format, so that the
//! rest of a session can be tried without hardware.

use anyhow::{Context, Result, bail};
use phalanx::glove::{BendModel, HandMapping, Source};
use phalanx::io::GloveFormat;
use phalanx::io::Profile;
use std::f64::consts::TAU;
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

/// A glove whose every channel sweeps between its flat and bent readings,
/// the fingers a little out of phase.
#[derive(Debug, Clone)]
pub(crate) struct SimulatedGlove {
    format: GloveFormat,
    /// Flat and bent reading per channel.
    ranges: Vec<(f64, f64)>,
    period_s: f64,
}

impl SimulatedGlove {
    /// The glove of `profile`, with readings spanning what `mapping`
    /// expects: its calibration's ranges, its linear models' bounds, or
    /// the analog range of an OpenGloves glove.
    pub(crate) fn new(
        profile: &Profile,
        mapping: Option<&HandMapping>,
        period_s: f64,
    ) -> Result<Self> {
        if !(period_s.is_finite() && period_s > 0.0) {
            bail!("period {period_s}: a positive number of seconds");
        }
        let format = profile.glove.format()?;
        let n = format.channels().len();
        let full = f64::from(profile.glove.analog_max.unwrap_or(1));
        let mut ranges = vec![(0.0, full); n];
        if let Some(m) = mapping {
            if let Some(c) = m.calibration().filter(|c| c.channels().len() == n) {
                for (r, ch) in ranges.iter_mut().zip(c.channels()) {
                    *r = ch.raw_range();
                }
            }
            for o in m.outputs() {
                if let Source::Channel {
                    channel,
                    model: BendModel::Linear(l),
                } = o.source()
                    && let Some(r) = ranges.get_mut(*channel)
                {
                    *r = l.bounds();
                }
            }
        }
        Ok(Self {
            format,
            ranges,
            period_s,
        })
    }

    /// The readings at `t` seconds: an open-close cycle of the period,
    /// each channel 1/20 of a cycle after the one before.
    pub(crate) fn values_at(&self, t: f64, out: &mut [f64]) {
        for (k, (v, &(flat, bent))) in out.iter_mut().zip(&self.ranges).enumerate() {
            let phase = TAU * (t / self.period_s - k as f64 / 20.0);
            let s = 0.5 - 0.5 * phase.cos();
            *v = flat + (bent - flat) * s;
        }
    }

    /// The line at `t` seconds.
    pub(crate) fn line_at(&self, t: f64, values: &mut [f64], out: &mut [u8]) -> Result<usize> {
        self.values_at(t, values);
        Ok(self.format.encode(values, out)?)
    }

    /// The glove format.
    pub(crate) fn format(&self) -> &GloveFormat {
        &self.format
    }
}

/// The simulated glove as a [`GloveSource`] inside the process, at `rate`
/// frames per second of the wall clock (`phalanx serve --simulate`).
#[cfg(feature = "console")]
#[derive(Debug)]
pub(crate) struct SimulatedSource {
    glove: SimulatedGlove,
    rate: f64,
    started: Instant,
    stats: phalanx::io::Stats,
}

#[cfg(feature = "console")]
impl SimulatedSource {
    /// The glove at `rate` frames per second, in (0, 10 000].
    pub(crate) fn new(glove: SimulatedGlove, rate: f64) -> Result<Self> {
        check_rate(rate)?;
        Ok(Self {
            glove,
            rate,
            started: Instant::now(),
            stats: phalanx::io::Stats::default(),
        })
    }
}

#[cfg(feature = "console")]
impl phalanx::io::GloveSource for SimulatedSource {
    fn channels(&self) -> &[String] {
        self.glove.format().channels()
    }

    /// The next frame when it is due; `Idle` after 5 ms of waiting for it.
    fn next_event(
        &mut self,
        frame: &mut phalanx::io::Frame,
    ) -> phalanx::io::Result<phalanx::io::Event> {
        let t = self.stats.frames as f64 / self.rate;
        let due = self.started + Duration::from_secs_f64(t);
        let now = Instant::now();
        if due > now {
            std::thread::sleep((due - now).min(Duration::from_millis(5)));
            if due > Instant::now() {
                return Ok(phalanx::io::Event::Idle);
            }
        }
        frame
            .values
            .resize(self.glove.format().channels().len(), 0.0);
        self.glove.values_at(t, &mut frame.values);
        frame.time = Duration::from_secs_f64(t);
        self.stats.frames += 1;
        Ok(phalanx::io::Event::Frame)
    }

    fn stats(&self) -> phalanx::io::Stats {
        self.stats
    }
}

/// Checks a simulated glove's frames per second: in (0, 10 000].
fn check_rate(rate: f64) -> Result<()> {
    if rate.is_finite() && rate > 0.0 && rate <= 10_000.0 {
        Ok(())
    } else {
        bail!("--rate {rate}: frames per second in (0, 10000]")
    }
}

/// Runs `phalanx simulate-glove`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    check_rate(args.rate)?;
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
    bail!("pseudo-terminals need a Unix system: give --port (a virtual COM pair such as com0com)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_simulated_inmoov_glove_sweeps_table_3_3_bounds() {
        let p = Profile::load("inmoov").unwrap();
        let m = p.mapping(None).unwrap();
        let g = SimulatedGlove::new(&p, Some(&m), 2.0).unwrap();
        let mut v = [0.0; 5];
        let mut line = [0u8; 256];
        // At t = 0 the thumb is flat; half a period later it is bent.
        let n = g.line_at(0.0, &mut v, &mut line).unwrap();
        let text = std::str::from_utf8(&line[..n]).unwrap();
        assert_eq!(text.split(',').count(), 5, "{text}");
        let mut back = [0.0; 5];
        g.format().decode(&line[..n], &mut back).unwrap();
        assert_eq!(back, v);
        let (flat, bent) = g.ranges[0];
        assert!((v[0] - flat).abs() < 1e-12);
        g.values_at(1.0, &mut v);
        assert!((v[0] - bent).abs() < 1e-12);
        assert_ne!(flat, bent);
    }

    #[test]
    fn the_simulated_lucidglove_stays_inside_its_analog_range() {
        let p = Profile::load("lucidgloves").unwrap();
        let m = p.mapping(None).unwrap();
        let g = SimulatedGlove::new(&p, Some(&m), 2.0).unwrap();
        let mut v = [0.0; 5];
        let mut line = [0u8; 256];
        for k in 0..200 {
            let n = g.line_at(f64::from(k) * 0.013, &mut v, &mut line).unwrap();
            assert!(line[..n].starts_with(b"A"));
            assert!(v.iter().all(|&x| (0.0..=4095.0).contains(&x)));
        }
        assert!(SimulatedGlove::new(&p, None, 0.0).is_err());
        assert!(SimulatedGlove::new(&p, None, f64::NAN).is_err());
    }
}
