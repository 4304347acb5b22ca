//! `phalanx serve`: the live console in a browser, as
//! `phalanx_console::server` serves it, from a profile and the command
//! line.

use super::SourceArgs;
use super::retarget::RetargetArgs;
use crate::cmd::RunLimit;
use anyhow::{Context, Result, bail};
use phalanx::console::{Console, ProfileStore, RobotHand, Settings};
use phalanx::io::Profile;
use phalanx::io::profile::output_index;
use phalanx::io::sim::{SimulatedGlove, SimulatedSource};
use phalanx::io::{GloveSource, LivePipeline};
use phalanx_console::server::{Served, read_token};
use std::net::SocketAddr;
use std::path::PathBuf;

/// Run the live console in a browser.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx serve --profile inmoov --simulate\n      \
    open http://127.0.0.1:8080/ ; a glove is simulated in the server\n  \
    phalanx serve --profile inmoov --port /dev/ttyACM0 --servo-port /dev/ttyUSB0\n  \
    phalanx serve --profile telesar --port /dev/ttyUSB0 --listen 0.0.0.0:8080 --allow-remote --token-file token.txt\n\n\
    Keys in the page: Space or Escape engages the emergency stop. Without\n\
    --servo-port no board is driven: the page's 3-D hand shows the commands,\n\
    to check a calibration before the robot is connected. Profiles saved in\n\
    the page are mappings for `phalanx map --mapping FILE`.")]
pub(crate) struct Args {
    /// A built-in profile or a profile file.
    #[arg(long)]
    profile: String,
    /// A mapping saved by `phalanx calibrate` or the page, instead of the
    /// profile's.
    #[arg(long)]
    mapping: Option<PathBuf>,
    #[command(flatten)]
    source: SourceArgs,
    /// Simulate the profile's glove inside the server instead of reading
    /// a port.
    #[arg(long, conflicts_with_all = ["port", "replay"])]
    simulate: bool,
    /// Frames per second of the simulated glove.
    #[arg(long, default_value_t = 50.0, requires = "simulate")]
    rate: f64,
    /// The servo board's serial port (none: no board is driven).
    #[arg(long)]
    servo_port: Option<String>,
    /// Address and port to serve on (port 0 picks a free one).
    #[arg(long, default_value = "127.0.0.1:8080")]
    listen: SocketAddr,
    /// Allow a --listen address other than loopback; needs --token-file.
    #[arg(long)]
    allow_remote: bool,
    /// A file holding the token pages must give (`?token=…`); its first
    /// line, 16 characters at least.
    #[arg(long)]
    token_file: Option<PathBuf>,
    /// The folder of profiles saved and loaded from the page.
    #[arg(long, default_value = "console-profiles")]
    profiles: PathBuf,
    /// Seconds an output takes to cross its whole range when the console
    /// hands over (mode switch, slider, calibration, release of the stop).
    #[arg(long, default_value_t = 1.0)]
    handover_s: f64,
    /// Draw a URDF hand too, retargeted from the commanded hand.
    #[command(flatten)]
    retarget: RetargetArgs,
    #[command(flatten)]
    limit: RunLimit,
}

/// Runs `phalanx serve`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    let token = match &args.token_file {
        Some(path) => {
            Some(read_token(path).with_context(|| format!("--token-file {}", path.display()))?)
        }
        None => None,
    };
    let remote_allowed = args.allow_remote && token.is_some();
    if !(args.listen.ip().is_loopback() || remote_allowed) {
        bail!(
            "--listen {}: serving beyond this machine needs --allow-remote and a --token-file \
             (anyone who reaches the port can move the hand)",
            args.listen
        );
    }
    let profile = Profile::load(&args.profile)?;
    let mapping = profile.mapping(args.mapping.as_deref())?;
    let pipeline = LivePipeline::new(profile.glove.format()?, mapping.clone())?;
    let ok_angles = profile
        .calibration
        .ok_sign_deg
        .iter()
        .map(|(name, deg)| Ok((output_index(&mapping, name)?, *deg)))
        .collect::<Result<Vec<_>>>()?;
    let settings = Settings {
        handover_s: args.handover_s,
        ..Settings::default()
    };
    let store = ProfileStore::open(&args.profiles)?;
    let mut console = Console::new(pipeline, ok_angles, settings)?.with_store(store.clone());
    if console
        .pipeline()
        .mapping()
        .outputs()
        .iter()
        .any(|o| o.finger().is_some())
    {
        console = console.with_knowledge_base(phalanx::grasp::presets::inmoov::knowledge_base())?;
    }
    let bridge = match &args.servo_port {
        Some(port) => Some(profile.bridge.open(
            console.pipeline(),
            port,
            args.source.reset_wait_ms,
        )?),
        None => None,
    };
    let source: Box<dyn GloveSource + Send> = if args.simulate {
        let glove = SimulatedGlove::new(&profile, Some(&mapping), 2.0)?;
        Box::new(SimulatedSource::new(glove, args.rate)?)
    } else if args.source.port.is_none() && args.source.replay.is_none() {
        bail!("give the glove's --port, --replay a session file, or --simulate a glove");
    } else {
        args.source.open(&profile.glove)?
    };
    // Bound before anything runs, so that a port in use is the first error.
    let listener = std::net::TcpListener::bind(args.listen)
        .with_context(|| format!("listening on {}", args.listen))?;
    let robot = args
        .retarget
        .open(&profile, &mapping)?
        .map(|(glove, retargeter, name)| RobotHand::new(&name, glove, retargeter));
    let (limit, deadline) = (args.limit, args.limit.deadline()?);
    let served = Served {
        console,
        title: profile.name.clone(),
        source,
        bridge,
        token,
        robot,
    };
    served.run(
        listener,
        move |frames| limit.reached(frames, deadline),
        |url| {
            if json {
                println!("{}", serde_json::json!({ "url": url }));
            } else {
                println!("console on {url} (Ctrl-C to stop)");
            }
        },
    )?;
    Ok(())
}
