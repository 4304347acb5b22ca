//! `phalanx`: from a glove on a USB port to a moving hand, without
//! writing Rust. Subcommands in the order a person uses them: `ports`,
//! `simulate-glove`, `record`, `calibrate`, `train`, `map`, `kb`, `fk`,
//! `ik`. Errors go to stderr with a non-zero status; `--json` prints
//! results for scripts. docs/hardware.md walks through a session.

// A command-line tool prints its results.
#![allow(clippy::print_stdout, clippy::print_stderr)]

mod cmd;
mod simulate;
mod stop;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(
    name = "phalanx",
    version,
    about = "Glove-driven robot hands: serial gloves, calibration, learned mappings, servo bridges",
    after_help = "A session from a glove on a USB port to a moving hand:\n  \
        phalanx ports\n  \
        phalanx record --profile inmoov --port /dev/ttyACM0 --out session.csv --seconds 20\n  \
        phalanx calibrate --profile inmoov --port /dev/ttyACM0 --out hand.json\n  \
        phalanx map --profile inmoov --mapping hand.json --port /dev/ttyACM0 --dry-run\n  \
        phalanx map --profile inmoov --mapping hand.json --port /dev/ttyACM0 --servo-port /dev/ttyUSB0\n\n\
        Built-in profiles: inmoov, telesar, extra-fingers, lucidgloves (or a TOML file).\n\
        No glove at hand? `phalanx simulate-glove --profile inmoov` plays one on a pseudo-terminal."
)]
struct Cli {
    /// Print results as JSON (one object, or one per line for streams).
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Ports(cmd::ports::Args),
    SimulateGlove(simulate::Args),
    Record(cmd::record::Args),
    Calibrate(cmd::calibrate::Args),
    Train(cmd::train::Args),
    Map(cmd::map::Args),
    Kb(cmd::kb::Args),
    Fk(cmd::kinematics::FkArgs),
    Ik(cmd::kinematics::IkArgs),
    Retarget(cmd::retarget::Args),
    #[cfg(feature = "teleop")]
    Teleop(cmd::teleop::Args),
    #[cfg(feature = "console")]
    Serve(cmd::serve::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    stop::install();
    let json = cli.json;
    let result = match cli.command {
        Command::Ports(a) => cmd::ports::run(&a, json),
        Command::SimulateGlove(a) => simulate::run(&a, json),
        Command::Record(a) => cmd::record::run(&a, json),
        Command::Calibrate(a) => cmd::calibrate::run(&a, json),
        Command::Train(a) => cmd::train::run(&a, json),
        Command::Map(a) => cmd::map::run(&a, json),
        Command::Kb(a) => cmd::kb::run(&a, json),
        Command::Fk(a) => cmd::kinematics::fk(&a, json),
        Command::Ik(a) => cmd::kinematics::ik(&a, json),
        Command::Retarget(a) => cmd::retarget::run(&a, json),
        #[cfg(feature = "teleop")]
        Command::Teleop(a) => cmd::teleop::run(&a, json),
        #[cfg(feature = "console")]
        Command::Serve(a) => cmd::serve::run(&a, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
