//! `phalanx teleop operator|robot`: the glove on one machine, the hand on
//! another, over Zenoh (docs/teleop.md). The operator maps glove frames
//! to joint targets and publishes them; the robot keeps the hand with the
//! deadman and drives the servo board (or prints its commands).

use super::haptics::{Haptics, check_touch, curl_outputs, touch_contacts};
use super::retarget::{RetargetArgs, output_values};
use super::{RunLimit, SourceArgs, json_num};
use crate::cmd::map::{note, status_bar};
use anyhow::{Context, Result, bail};
use phalanx::control::Contact;
use phalanx::io::Profile;
use phalanx::io::{BridgeStats, Event, Frame, LivePipeline, SERVO_HZ_RANGE, ServoThread};
use phalanx::math::{Hand, Order};
use phalanx::teleop::link::{LinkConfig, OperatorLink, RobotLink, Tls, id_hex, open};
use phalanx::teleop::msg::{DiagnosticStatus, Level};
use phalanx::teleop::{Deadman, HandJoints};
use std::io::Write as _;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Teleoperation over Zenoh: `operator` (the glove's side) and `robot`
/// (the hand's side).
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(subcommand)]
    role: Role,
}

#[derive(Debug, clap::Subcommand)]
enum Role {
    Operator(OperatorArgs),
    Robot(RobotArgs),
}

/// Where the link goes and how it is named in ROS 2.
#[derive(Debug, clap::Args)]
struct LinkArgs {
    /// ROS domain id.
    #[arg(long, default_value_t = 0)]
    domain: u32,
    /// ROS namespace of the topics and nodes.
    #[arg(long, default_value = "/phalanx")]
    namespace: String,
    /// Find peers by UDP multicast too (off: only --connect / --listen).
    #[arg(long)]
    multicast: bool,
    /// A shared-secret file of `user:password` lines (chmod 600; the same
    /// file on both machines): peers without a matching line are refused.
    #[arg(long)]
    secret_file: Option<std::path::PathBuf>,
    /// TLS on tls/HOST:PORT endpoints: the certificate (PEM) of the
    /// authority that signed the peers' certificates.
    #[arg(long, value_name = "PEM")]
    tls_ca: Option<std::path::PathBuf>,
    /// This side's TLS certificate (PEM): the robot's always, the
    /// operator's with --tls-mutual.
    #[arg(long, value_name = "PEM", requires_all = ["tls_ca", "tls_key"])]
    tls_cert: Option<std::path::PathBuf>,
    /// The private key (PEM, chmod 600) of --tls-cert.
    #[arg(long, value_name = "PEM", requires = "tls_cert")]
    tls_key: Option<std::path::PathBuf>,
    /// Mutual TLS, on both sides: the robot admits only peers with a
    /// certificate the authority signed.
    #[arg(long, requires = "tls_cert")]
    tls_mutual: bool,
}

/// The glove's side: glove frames → calibration → mapping → joint targets
/// published at the glove's rate.
#[derive(Debug, clap::Args)]
#[command(after_help = "Example:\n  \
    phalanx teleop operator --profile telesar --port /dev/ttyACM0 --connect tcp/192.168.1.20:7447 \\\n      \
    --secret-file ~/.phalanx-secret")]
struct OperatorArgs {
    /// A built-in profile or a profile file.
    #[arg(long)]
    profile: String,
    /// A mapping saved by `phalanx calibrate`, instead of the profile's.
    #[arg(long)]
    mapping: Option<std::path::PathBuf>,
    #[command(flatten)]
    source: SourceArgs,
    /// The robot's endpoint, as tcp/HOST:PORT (tls/HOST:PORT with the
    /// --tls-* files).
    #[arg(long)]
    connect: String,
    /// Publish a URDF hand's joints instead of the mapping's outputs: the
    /// glove through an adult hand skeleton, retargeted.
    #[command(flatten)]
    retarget: RetargetArgs,
    /// Send targets only while this channel of the glove reads 0.5 or
    /// more: a button (OpenGloves `a`, `b`, `trigger_click`, `grab`…) or
    /// any channel of the profile's glove, held by the operator. On
    /// release the targets stop, so the robot holds after its deadman
    /// timeout (50 ms) and then goes safe; pressed again, the hand
    /// re-engages at the paced rate. A channel that is not sent counts as
    /// released. Without it, targets go out whenever the glove sends.
    #[arg(long, value_name = "CHANNEL")]
    enable: Option<String>,
    /// Force feedback to the glove (OpenGloves alpha gloves): each frame,
    /// a force line on the glove's port from the contact the robot sends
    /// back on `<namespace>/contact`; fingers go free 30 ms after the last
    /// contact arrived (a lost return stream never holds a squeeze).
    #[arg(long)]
    haptics: bool,
    /// Runs the clock that stamps the targets this many parts per million
    /// fast (negative: slow), to try the robot's tolerance of clocks that
    /// drift apart.
    #[arg(long, hide = true, default_value_t = 0.0, allow_hyphen_values = true)]
    clock_skew_ppm: f64,
    #[command(flatten)]
    link: LinkArgs,
    #[command(flatten)]
    limit: RunLimit,
}

/// The largest `--clock-skew-ppm`: 10 %.
const MAX_SKEW_PPM: f64 = 1e5;

/// The hand's side: targets in, the deadman's command to the servo board
/// (or JSON lines on stdout), the hand's state back to the operator.
#[derive(Debug, clap::Args)]
#[command(after_help = "Example:\n  \
    phalanx teleop robot --profile telesar --listen tcp/0.0.0.0:7447 --servo-port /dev/ttyUSB0 \\\n      \
    --secret-file ~/.phalanx-secret\n\n\
    Without targets for 50 ms the hand holds its command for 0.2 s, then\n\
    moves to the profile's safe pose at 1 rad/s; it follows targets again\n\
    after 20 good ones in a row, closing the gap at that rate while moving\n\
    with the glove, until it has caught up.")]
struct RobotArgs {
    /// A built-in profile or a profile file.
    #[arg(long)]
    profile: String,
    /// A mapping saved by `phalanx calibrate`, instead of the profile's.
    #[arg(long)]
    mapping: Option<std::path::PathBuf>,
    /// Where to listen, as tcp/127.0.0.1:7447 (tls/HOST:PORT with the
    /// --tls-* files). Another address than loopback lets other machines
    /// in, so it needs --secret-file or --tls-mutual (or --insecure, for a
    /// network you trust).
    #[arg(long)]
    listen: String,
    /// Listen beyond loopback without a shared secret or mutual TLS.
    #[arg(long, conflicts_with_all = ["secret_file", "tls_mutual"])]
    insecure: bool,
    /// The servo board's serial port.
    #[arg(long, conflicts_with = "dry_run")]
    servo_port: Option<String>,
    /// Drive no board: print the command every 20 ms on stdout.
    #[arg(long)]
    dry_run: bool,
    /// Frames per second to the servo board (the deadman runs at 1 kHz;
    /// a serial board takes far fewer frames).
    #[arg(long, default_value_t = 50)]
    servo_hz: u32,
    /// Wait after opening the board's port, ms (the profile's by default).
    #[arg(long)]
    reset_wait_ms: Option<u64>,
    /// A simulated object that stops every finger at this servo angle
    /// (degrees), its contact sent back to the operator's glove: the
    /// servo board reports no positions, so without it every finger's
    /// contact goes back as no reading.
    #[arg(long, value_name = "DEG")]
    touch_at: Option<f64>,
    #[command(flatten)]
    link: LinkArgs,
    #[command(flatten)]
    limit: RunLimit,
}

fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

fn config(link: &LinkArgs, listen: Vec<String>, connect: Vec<String>) -> LinkConfig {
    LinkConfig {
        listen,
        connect,
        multicast_scouting: link.multicast,
        domain: link.domain,
        namespace: link.namespace.clone(),
        secret_file: link.secret_file.clone(),
        tls: link.tls_ca.clone().map(|ca| Tls {
            ca,
            identity: link.tls_cert.clone().zip(link.tls_key.clone()),
            mutual: link.tls_mutual,
        }),
    }
}

/// The servo board's counts as the status `phalanx/servo_board` of the
/// robot's diagnostics: ERROR once it stops answering.
fn board_status(s: &BridgeStats) -> DiagnosticStatus {
    let silent = s.silent();
    let values = [
        ("sent", s.sent),
        ("acknowledged", s.acknowledged),
        ("refused", s.refused.iter().sum()),
        ("unanswered", s.unanswered),
        ("unanswered_in_a_row", s.unanswered_in_a_row),
        ("clamped", s.clamped),
        ("held", s.held),
        ("bad_replies", s.bad_replies),
    ];
    DiagnosticStatus {
        level: if silent { Level::Error } else { Level::Ok },
        name: "phalanx/servo_board".into(),
        message: if silent { "not answering" } else { "answering" }.into(),
        hardware_id: String::new(),
        values: values
            .into_iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    }
}

/// The robot's link status as the operator's status line shows it: the
/// state, and who holds the hand (the secret's user, or the sender id).
fn robot_status(link: Option<&DiagnosticStatus>) -> String {
    let Some(l) = link else {
        return "no report from the robot yet".into();
    };
    let value = |k: &str| l.values.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let holder = value("user").or(value("sender"));
    let holder = holder.map_or(String::new(), |h| format!(", held by {h}"));
    format!("robot: {} ({:?}){holder}", l.message, l.level)
}

/// Runs `phalanx teleop`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    match &args.role {
        Role::Operator(a) => operator(a, json),
        Role::Robot(a) => robot(a, json),
    }
}

fn operator(args: &OperatorArgs, json: bool) -> Result<()> {
    let skew = args.clock_skew_ppm;
    if skew.is_nan() || skew.abs() > MAX_SKEW_PPM {
        bail!("--clock-skew-ppm {skew}: at most ±{MAX_SKEW_PPM}");
    }
    // The stamps' clock: the wall clock at the start, then the monotonic
    // time since (a wall clock stepped by time sync would look like a late
    // sender), scaled by the skew.
    let (began, began_ns) = (Instant::now(), wall_ns());
    let stamp = || {
        let elapsed = began.elapsed().as_nanos() as f64 * (1.0 + skew * 1e-6);
        began_ns.saturating_add(elapsed as i64)
    };
    let profile = Profile::load(&args.profile)?;
    let mapping = profile.mapping(args.mapping.as_deref())?;
    let joints = HandJoints::of(&mapping);
    // With a retarget config, the targets are a URDF hand's joints.
    let mut retarget = args
        .retarget
        .open(&profile, &mapping)?
        .map(|(glove, retargeter, _)| (glove, retargeter));
    let names: Vec<String> = match &retarget {
        Some((_, r)) => r.tree().joint_names().map(str::to_string).collect(),
        None => joints.names().to_vec(),
    };
    let mut pipeline = LivePipeline::new(profile.glove.format()?, mapping)?;
    let channels = pipeline.format().channels();
    let enable = match &args.enable {
        Some(name) => Some(channels.iter().position(|c| c == name).with_context(|| {
            format!(
                "--enable {name}: not a channel of {}'s glove (it has {}); add it to the \
                 profile's [glove] channels",
                profile.name,
                channels.join(", ")
            )
        })?),
        None => None,
    };
    let mut haptics = match args.haptics {
        true => Some(Haptics::new(&pipeline, began)?),
        false => None,
    };
    let link = config(&args.link, Vec::new(), vec![args.connect.clone()]);
    let session = open(&link).context("opening the Zenoh session")?;
    let mut operator = OperatorLink::new(&session, &link, names.clone())?;
    let mut source = args.source.open(&profile.glove)?;
    eprintln!(
        "{}: {} joints to {} as {}/joint_targets",
        profile.name,
        names.len(),
        args.connect,
        args.link.namespace
    );
    let (mut frame, mut targets, mut values) = (Frame::default(), Vec::new(), Vec::new());
    let (mut frames, mut sent, bar) = (0u64, 0u64, status_bar());
    // Whether the enable was held at the last frame, and its releases.
    let (mut held, mut releases) = (true, 0u64);
    let deadline = args.limit.deadline()?;
    while !args.limit.reached(frames, deadline) {
        let event = source.next_event(&mut frame)?;
        match event {
            Event::Frame => {
                frames += 1;
                let pressed = enable.is_none_or(|k| frame.values[k] >= 0.5);
                if pressed != held {
                    held = pressed;
                    releases += u64::from(!pressed);
                    note(
                        &bar,
                        if pressed {
                            "enable pressed: the hand re-engages"
                        } else {
                            "enable released: the hand holds, then goes safe"
                        },
                    );
                }
                if pressed {
                    pipeline.map_values(&frame.values)?;
                    match &mut retarget {
                        Some((glove, r)) => {
                            output_values(&pipeline, &mut values);
                            r.retarget(&glove.keypoints(&values))?;
                            targets.resize(names.len(), 0.0);
                            r.joint_positions_into(&mut targets)?;
                        }
                        None => joints.targets(pipeline.commands(), &mut targets)?,
                    }
                    operator.send(&targets, stamp())?;
                    sent += 1;
                }
            }
            Event::Disconnected => {
                note(&bar, "glove disconnected: the hand will hold, then go safe")
            }
            Event::Reconnected => note(&bar, "glove reconnected"),
            Event::End => break,
            _ => {}
        }
        operator.poll(100);
        if let (Event::Frame, Some(h)) = (&event, haptics.as_mut()) {
            // At the glove's rate: the contact that came, if any.
            let contacts = operator
                .take_contact()
                .map(|s| Hand::from_order(Order::ThumbToLittle, s.map(Contact::Share)));
            h.send(
                source.as_mut(),
                began.elapsed().as_secs_f64(),
                contacts.as_ref(),
            )?;
        }
        let mut link_state = robot_status(operator.link.as_ref());
        for h in &operator.hardware {
            link_state += &format!("; {}: {}", h.name, h.message);
        }
        let released = if held { "" } else { "enable released; " };
        bar.set_message(format!("{sent} targets sent; {released}{link_state}"));
    }
    bar.finish_and_clear();
    let summary = serde_json::json!({
        "summary": {
            "frames": frames,
            "targets_sent": sent,
            "enable_releases": releases,
            "feedback": haptics.as_ref().map(Haptics::summary),
            "robot": operator.link.as_ref().map(|l| l.message.clone()),
        }
    });
    if json {
        let _ = writeln!(std::io::stdout(), "{summary}");
    } else {
        eprintln!("{sent} targets sent of {frames} frames");
    }
    Ok(())
}

fn robot(args: &RobotArgs, json: bool) -> Result<()> {
    if args.servo_port.is_none() && !args.dry_run {
        bail!("give the servo board's --servo-port, or --dry-run to print the commands");
    }
    let link = config(&args.link, vec![args.listen.clone()], Vec::new());
    // Peers are authenticated by the secret, or by certificates with
    // mutual TLS.
    let authenticated = link.secret_file.is_some() || args.link.tls_mutual;
    if let Some(exposed) = link.listens_beyond_loopback()
        && !authenticated
        && !args.insecure
    {
        bail!(
            "--listen {exposed} lets other machines drive the hand: give --secret-file \
             or --tls-mutual (docs/teleop.md, Security), or --insecure on a network you trust"
        );
    }
    let profile = Profile::load(&args.profile)?;
    let mapping = profile.mapping(args.mapping.as_deref())?;
    let joints = HandJoints::of(&mapping);
    let curl = curl_outputs(&mapping);
    if let Some(deg) = args.touch_at {
        check_touch(deg)?;
    }
    let pipeline = LivePipeline::new(profile.glove.format()?, mapping)?;
    if !SERVO_HZ_RANGE.contains(&args.servo_hz) {
        bail!("--servo-hz {}: 1 to 1000 frames per second", args.servo_hz);
    }
    let mut board = match &args.servo_port {
        Some(port) => Some(ServoThread::start(
            profile.bridge.open(&pipeline, port, args.reset_wait_ms)?,
            args.servo_hz,
        )?),
        None => None,
    };
    let session = open(&link).context("opening the Zenoh session")?;
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let deadman = Deadman::new(joints.deadman(), joints.safe_pose(), clock())?;
    let mut robot = RobotLink::new(&session, &link, joints.names().to_vec(), deadman)?;
    eprintln!(
        "{}: listening on {} for {}/joint_targets; {} joints",
        profile.name,
        args.listen,
        args.link.namespace,
        joints.names().len()
    );
    let (mut ticks, mut pulses, mut servo_pulses) = (0u64, Vec::new(), Vec::new());
    let mut stdout = std::io::stdout();
    let deadline = args.limit.deadline()?;
    let period = Duration::from_millis(1);
    let mut next = Instant::now();
    // One tick per millisecond: TELESAR V's rate.
    while !args.limit.reached(ticks, deadline) {
        let command = robot.step(clock()).to_vec();
        joints.pulses_us(&command, &mut pulses)?;
        servo_pulses.clear();
        servo_pulses.extend(pulses.iter().flatten());
        if let Some(b) = board.as_mut() {
            b.hand(&servo_pulses)?;
        }
        ticks += 1;
        // Contact back to the operator's glove at 100 Hz, ahead of the
        // glove law's 30 ms for stale.
        if ticks.is_multiple_of(10) {
            let degrees: Vec<f64> = command.iter().map(|r| r.to_degrees()).collect();
            let contacts = touch_contacts(&curl, args.touch_at, &degrees);
            let shares = contacts.into_order(Order::ThumbToLittle).map(|c| match c {
                Contact::Absent => f64::NAN,
                c => c.share(1.0),
            });
            robot.report_contact(&shares, wall_ns())?;
        }
        if ticks.is_multiple_of(20) {
            let status = board.as_ref().map(|b| board_status(&b.stats()));
            robot.report_with(wall_ns(), status.into_iter().collect())?;
            if args.dry_run {
                let rad: Vec<String> = command.iter().map(|v| json_num(*v)).collect();
                let line = format!(
                    "{{\"t\":{},\"state\":\"{:?}\",\"rad\":[{}]}}",
                    json_num(clock()),
                    robot.deadman().state(),
                    rad.join(",")
                );
                match writeln!(stdout, "{line}") {
                    Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => break,
                    r => r?,
                }
            }
        }
        next += period;
        match next.checked_duration_since(Instant::now()) {
            Some(wait) => std::thread::sleep(wait),
            None => next = Instant::now(),
        }
    }
    let board = board.map(ServoThread::stop).transpose()?;
    let s = robot.deadman().stats();
    let summary = serde_json::json!({
        "summary": {
            "board": board.map(|b| serde_json::json!({
                "sent": b.sent,
                "acknowledged": b.acknowledged,
                "unanswered": b.unanswered,
            })),
            "ticks": ticks,
            "state": format!("{:?}", robot.deadman().state()),
            "accepted": s.accepted,
            "stale": s.stale,
            "out_of_order": s.out_of_order,
            "other_sender": s.other_sender,
            "malformed": s.malformed + robot.malformed(),
            "misnamed": robot.misnamed(),
            "oversized": robot.oversized(),
            "forged": robot.forged(),
            "replayed": robot.replayed(),
            "timeouts": s.timeouts,
            "holder": robot.holder().map(|(id, user)| {
                serde_json::json!({ "sender": id_hex(&id), "user": user })
            }),
        }
    });
    if json {
        let _ = writeln!(stdout, "{summary}");
    } else {
        eprintln!("{summary}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_operators_status_names_who_holds_the_hand() {
        let mut link = DiagnosticStatus {
            level: Level::Ok,
            name: "phalanx/link".into(),
            message: "Engaged".into(),
            hardware_id: String::new(),
            values: vec![("sender".into(), "ab12".into())],
        };
        assert_eq!(robot_status(None), "no report from the robot yet");
        assert_eq!(
            robot_status(Some(&link)),
            "robot: Engaged (Ok), held by ab12"
        );
        link.values.push(("user".into(), "operator".into()));
        assert_eq!(
            robot_status(Some(&link)),
            "robot: Engaged (Ok), held by operator"
        );
        link.values.clear();
        assert_eq!(robot_status(Some(&link)), "robot: Engaged (Ok)");
    }

    #[test]
    fn a_silent_board_is_an_error_in_the_diagnostics() {
        let mut s = BridgeStats {
            sent: 80,
            acknowledged: 30,
            unanswered: 50,
            unanswered_in_a_row: 49,
            ..BridgeStats::default()
        };
        let answering = board_status(&s);
        assert_eq!(answering.level, Level::Ok);
        assert!(
            answering
                .values
                .contains(&("unanswered".into(), "50".into()))
        );
        s.unanswered_in_a_row = 50;
        let silent = board_status(&s);
        assert_eq!(
            (silent.level, silent.message.as_str()),
            (Level::Error, "not answering")
        );
    }
}
