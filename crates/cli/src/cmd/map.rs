//! `phalanx map`: the live pipeline. Glove frames (a port or a replayed
//! session) → calibration → mapping → a servo board on a port, or JSON
//! lines on stdout.

use super::haptics::{Haptics, check_touch};
use super::{GloveArgs, RunLimit, SourceArgs, json_num, json_str};
use anyhow::{Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use phalanx::glove::Fault;
use phalanx::io::Profile;
use phalanx::io::{
    BOARD_SILENT_AFTER, BridgeStats, Event, Frame, LivePipeline, Recorder, ServoBridge, SetupCheck,
    Stats,
};
use std::fmt::Write as _;
use std::io::Write as _;
use std::time::{Duration, Instant};

/// Drive a hand from a glove, live.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx map --profile inmoov --port /dev/ttyACM0 --dry-run\n  \
    phalanx map --profile inmoov --mapping hand.json --port /dev/ttyACM0 --servo-port /dev/ttyUSB0\n  \
    phalanx map --profile telesar --replay session.csv --fast --dry-run --json\n  \
    phalanx map --profile lucidgloves --format legacy --analog-max 4095 --port /dev/ttyUSB0 --dry-run\n\n\
    The servo board speaks the line protocol of docs/hardware.md: one\n\
    checksummed frame of pulse widths per glove frame, acknowledged. Every\n\
    pulse is clamped to its servo's range before it is sent. When map stops\n\
    the board keeps the last frame.")]
pub(crate) struct Args {
    /// A built-in profile or a profile file.
    #[arg(long)]
    profile: String,
    /// A mapping saved by `phalanx calibrate`, instead of the profile's.
    #[arg(long)]
    mapping: Option<std::path::PathBuf>,
    #[command(flatten)]
    glove: GloveArgs,
    #[command(flatten)]
    source: SourceArgs,
    /// The servo board's serial port.
    #[arg(long, conflicts_with = "dry_run")]
    servo_port: Option<String>,
    /// Drive no board: print each frame's commands (degrees) and pulses
    /// (µs) on stdout.
    #[arg(long)]
    dry_run: bool,
    /// Also record the session (raw channels and commands) to this file.
    #[arg(long)]
    record: Option<std::path::PathBuf>,
    /// Force feedback to the glove (OpenGloves alpha gloves): after each
    /// frame a force line `A…E` (0 free to 1000 held) on the glove's own
    /// port, from each finger's contact (docs/hardware.md). The servo
    /// board reports no positions, so without --touch-at every contact is
    /// absent and the fingers stay free.
    #[arg(long)]
    haptics: bool,
    /// With --haptics: a simulated object that stops every finger at this
    /// servo angle (degrees); its contact is how far the command goes
    /// past it, fully held 20° past. To try the feedback before a hand
    /// that reports positions.
    #[arg(long, requires = "haptics", value_name = "DEG")]
    touch_at: Option<f64>,
    #[command(flatten)]
    limit: RunLimit,
}

/// A spinner on stderr for a status line; drawn only on a terminal.
pub(crate) fn status_bar() -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    if let Ok(style) = ProgressStyle::with_template("{spinner} {elapsed} {msg}") {
        bar.set_style(style);
    }
    bar
}

/// Prints a message above the status line, or on stderr when there is
/// no status line (stderr is not a terminal).
pub(crate) fn note(bar: &ProgressBar, message: impl AsRef<str>) {
    if bar.is_hidden() {
        eprintln!("{}", message.as_ref());
    } else {
        bar.println(message);
    }
}

/// What a run counted.
#[derive(Debug, Default)]
struct Counts {
    frames: u64,
    faults: u64,
    held: u64,
    clamped: u64,
}

/// Runs `phalanx map`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    if args.servo_port.is_none() && !args.dry_run {
        bail!("give the servo board's --servo-port, or --dry-run to print the commands");
    }
    let mut profile = Profile::load(&args.profile)?;
    profile.glove = args.glove.section(Some(&profile.glove))?;
    let mapping = profile.mapping(args.mapping.as_deref())?;
    let format = profile.glove.format()?;
    let mut pipeline = LivePipeline::new(format.clone(), mapping)?;
    let mut bridge = match &args.servo_port {
        Some(port) => Some(
            profile
                .bridge
                .open(&pipeline, port, args.source.reset_wait_ms)?,
        ),
        None => None,
    };
    let started = Instant::now();
    if let Some(deg) = args.touch_at {
        check_touch(deg)?;
    }
    let mut haptics = match args.haptics {
        true => Some(Haptics::new(&pipeline, started)?),
        false => None,
    };
    let mut source = args.source.open(&profile.glove)?;
    let outputs: Vec<String> = pipeline
        .mapping()
        .outputs()
        .iter()
        .map(|o| o.name().to_string())
        .collect();
    let mut recorder = match &args.record {
        Some(path) => Some(Recorder::create(path, source.channels(), &[], &outputs)?),
        None => None,
    };
    let servos: Vec<String> = pipeline
        .servo_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    eprintln!(
        "{}: {} glove channels -> {} outputs ({} servos)",
        profile.name,
        source.channels().len(),
        outputs.len(),
        servos.len()
    );
    let mut degrees = vec![0.0; outputs.len()];
    let mut setup = SetupCheck::new(source.channels().len());
    // Outputs already said to read far out of range.
    let mut told_far = vec![false; outputs.len()];
    let mut line = String::new();
    let mut frame = Frame::default();
    let mut counts = Counts::default();
    let bar = status_bar();
    let deadline = args.limit.deadline()?;
    let mut warned_silent_board = false;
    while !args.limit.reached(counts.frames, deadline) {
        match source.next_event(&mut frame)? {
            Event::Frame => {
                let report = pipeline.map_values(&frame.values)?;
                setup.frame(&frame.values);
                counts.frames += 1;
                counts.faults += report.faults as u64;
                counts.held += report.held as u64;
                counts.clamped += report.clamped as u64;
                for ((told, c), name) in told_far.iter_mut().zip(pipeline.commands()).zip(&outputs)
                {
                    if c.fault == Some(Fault::FarOutOfRange) && !*told {
                        *told = true;
                        note(
                            &bar,
                            format!(
                                "{name}: its reading lies far outside its calibrated range, so it is at its safe \
                                 value: is the glove sending other units than the profile's (counts for volts)?"
                            ),
                        );
                    }
                }
                for (d, c) in degrees.iter_mut().zip(pipeline.commands()) {
                    *d = c.deg().0;
                }
                // The force line first: the board's send then reads its
                // answers, waiting up to its port's read timeout (2 ms).
                if let Some(h) = haptics.as_mut() {
                    let now = started.elapsed().as_secs_f64();
                    let contacts = h.touch(args.touch_at, &degrees);
                    h.send(source.as_mut(), now, Some(&contacts))?;
                }
                if let Some(b) = bridge.as_mut() {
                    b.send(pipeline.pulses_us())?;
                }
                if let Some(r) = recorder.as_mut() {
                    r.record(frame.time, &frame.values, &[], &degrees)?;
                }
                if args.dry_run {
                    frame_json(
                        &mut line,
                        &frame,
                        &outputs,
                        &degrees,
                        &servos,
                        pipeline.pulses_us(),
                        &report,
                    );
                    // A reader that went away (`| head`) ends the run.
                    match writeln!(std::io::stdout(), "{line}") {
                        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => break,
                        r => r?,
                    }
                }
            }
            Event::Idle => {
                if let Some(b) = bridge.as_mut() {
                    b.poll()?;
                }
            }
            Event::Disconnected => note(&bar, "glove disconnected; waiting for it to come back"),
            Event::Reconnected => note(&bar, "glove reconnected; the session goes on"),
            Event::End => break,
            Event::Malformed(m) => {
                setup.malformed(&m);
                if source.stats().malformed <= 3 {
                    note(&bar, format!("malformed line: {m}"));
                }
            }
            Event::Info(_) | Event::Header => {}
        }
        let board = bridge.as_ref().map(ServoBridge::stats);
        if board.is_some_and(|b| b.silent()) && !warned_silent_board {
            warned_silent_board = true;
            note(
                &bar,
                format!(
                    "the servo board has not answered {BOARD_SILENT_AFTER} frames in a row: check its port, baud rate and firmware"
                ),
            );
        }
        bar.set_message(status(
            &counts,
            &source.stats(),
            board.as_ref(),
            started.elapsed(),
        ));
    }
    bar.finish_and_clear();
    if let Some(b) = bridge.as_mut() {
        drain(b, profile.bridge.ack_timeout_ms)?;
    }
    if let Some(r) = &recorder {
        r.sync()?;
    }
    let stats = source.stats();
    let board = bridge.as_ref().map(ServoBridge::stats);
    if json {
        // Nothing to tell a reader that went away.
        let _ = writeln!(
            std::io::stdout(),
            "{}",
            summary_json(&counts, &stats, board.as_ref(), &setup, haptics.as_ref())
        );
    } else {
        eprintln!(
            "{}",
            status(&counts, &stats, board.as_ref(), started.elapsed())
        );
    }
    for advice in setup.advice(&format) {
        eprintln!("{advice}");
    }
    match board {
        Some(b) => answered(&b, profile.bridge.baud),
        None => Ok(()),
    }
}

/// Waits out the answers still on their way from the board, for its
/// acknowledgement timeout (2 s at most), polling every 5 ms: a count of
/// polls, so that a clock that jumps cannot keep it waiting.
pub(crate) fn drain<P: std::io::Read + std::io::Write>(
    b: &mut ServoBridge<P>,
    ack_timeout_ms: u64,
) -> Result<()> {
    let wait = Instant::now() + Duration::from_millis(ack_timeout_ms.min(2000));
    for _ in 0..=ack_timeout_ms.min(2000) / 5 {
        b.poll()?;
        if Instant::now() >= wait {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    b.poll()?;
    Ok(())
}

/// Fails a session whose board acknowledged none of the frames it was
/// sent.
pub(crate) fn answered(b: &BridgeStats, baud: u32) -> Result<()> {
    if b.sent > 0 && b.acknowledged == 0 {
        bail!(
            "the servo board acknowledged none of {} frames: check its port, baud rate ({baud}) and firmware",
            b.sent
        );
    }
    Ok(())
}

/// The board's counts, for a status line.
pub(crate) fn board_status(b: &BridgeStats) -> String {
    let refused: u64 = b.refused.iter().sum();
    format!(
        "board: {} sent, {} acknowledged, {refused} refused, {} unanswered, {} pulses clamped",
        b.sent, b.acknowledged, b.unanswered, b.clamped
    )
}

/// One frame as a JSON line: time, degrees per output, µs per servo.
fn frame_json(
    line: &mut String,
    frame: &Frame,
    outputs: &[String],
    degrees: &[f64],
    servos: &[String],
    pulses: &[f64],
    report: &phalanx::glove::FrameReport,
) {
    line.clear();
    let _ = write!(
        line,
        "{{\"t\":{},\"deg\":{{",
        json_num(frame.time.as_secs_f64())
    );
    for (k, (name, d)) in outputs.iter().zip(degrees).enumerate() {
        let sep = if k > 0 { "," } else { "" };
        let _ = write!(line, "{sep}{}:{}", json_str(name), json_num(*d));
    }
    line.push_str("},\"pulse_us\":{");
    for (k, (name, p)) in servos.iter().zip(pulses).enumerate() {
        let sep = if k > 0 { "," } else { "" };
        let _ = write!(line, "{sep}{}:{}", json_str(name), json_num(*p));
    }
    let _ = write!(
        line,
        "}},\"faults\":{},\"held\":{},\"clamped\":{}}}",
        report.faults, report.held, report.clamped
    );
}

fn status(counts: &Counts, s: &Stats, board: Option<&BridgeStats>, elapsed: Duration) -> String {
    let rate = counts.frames as f64 / elapsed.as_secs_f64().max(1e-3);
    let mut text = format!(
        "{} frames ({rate:.0}/s), {} malformed, {} gaps, {} disconnects, {} faults ({} held), {} clamped",
        counts.frames,
        s.malformed,
        s.gaps,
        s.disconnects,
        counts.faults,
        counts.held,
        counts.clamped
    );
    if let Some(b) = board {
        let _ = write!(text, "; {}", board_status(b));
    }
    text
}

fn summary_json(
    counts: &Counts,
    s: &Stats,
    board: Option<&BridgeStats>,
    setup: &SetupCheck,
    haptics: Option<&Haptics>,
) -> serde_json::Value {
    let mut v = serde_json::json!({
        "summary": {
            "frames": counts.frames,
            "malformed": s.malformed,
            "too_long": s.too_long,
            "gaps": s.gaps,
            "longest_gap_s": s.longest_gap.as_secs_f64(),
            "disconnects": s.disconnects,
            "reconnects": s.reconnects,
            "faults": counts.faults,
            "held": counts.held,
            "clamped": counts.clamped,
            "above_analog_max": setup.above_max(),
        }
    });
    if let Some(h) = haptics {
        v["summary"]["feedback"] = h.summary();
    }
    if let Some(b) = board {
        v["summary"]["board"] = serde_json::json!({
            "sent": b.sent,
            "acknowledged": b.acknowledged,
            "refused": b.refused.iter().sum::<u64>(),
            "unanswered": b.unanswered,
            "clamped": b.clamped,
            "held": b.held,
        });
    }
    v
}
