//! `phalanx fk` and `phalanx ik`: quick checks of a chain, a preset or a
//! URDF.

use super::parse_list;
use anyhow::{Context, Result, bail};
use phalanx::kinematics::{IkReport, IkSolver, IkStatus, IkTarget, Prefer, Restarts, SerialChain};
use phalanx::na::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::time::{Duration, Instant};

/// Which chain.
#[derive(Debug, clap::Args)]
pub(crate) struct ChainArgs {
    /// A preset: robotic-thumb, robotic-finger (Table 1 of
    /// the extra-fingers paper) or ur5.
    #[arg(long, conflicts_with = "urdf")]
    preset: Option<String>,
    /// A URDF file; give --root and --tip links.
    #[arg(long)]
    urdf: Option<std::path::PathBuf>,
    /// The URDF link the chain starts at (also `--base`).
    #[arg(long, alias = "base")]
    root: Option<String>,
    /// The URDF link the chain ends at (the tool).
    #[arg(long)]
    tip: Option<String>,
    /// Joint values are degrees (revolute joints) rather than radians.
    #[arg(long)]
    deg: bool,
}

impl ChainArgs {
    fn chain(&self) -> Result<SerialChain> {
        use phalanx::kinematics::presets;
        match (&self.preset, &self.urdf) {
            (Some(p), None) => presets::chain(p).with_context(|| {
                let names: Vec<&str> = presets::CHAINS.iter().map(|(n, _)| *n).collect();
                format!("--preset {p:?}: one of {}", names.join(", "))
            }),
            (None, Some(path)) => {
                let (root, tip) = (self.root.as_deref(), self.tip.as_deref());
                let (Some(root), Some(tip)) = (root, tip) else {
                    bail!("a URDF needs --base (or --root) and --tip links");
                };
                SerialChain::from_urdf_file(path, root, tip)
                    .with_context(|| format!("reading {}", path.display()))
            }
            _ => bail!("give a --preset or a --urdf file"),
        }
    }

    /// Joint values in radians (metres for prismatic joints).
    fn joints(&self, text: &str) -> Result<Vec<f64>> {
        let q = parse_list("joint values", text)?;
        Ok(if self.deg {
            q.iter().map(|d| d.to_radians()).collect()
        } else {
            q
        })
    }
}

/// Forward kinematics of a chain.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx fk --preset robotic-thumb --q 0.2,0.6,0.9\n  \
    phalanx fk --preset robotic-finger --deg --q 10,30,45 --json\n  \
    phalanx fk --urdf hand.urdf --root palm --tip index_tip --q 0,0.5,0.5,0.3")]
pub(crate) struct FkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Joint values, comma-separated (radians, or degrees with --deg).
    #[arg(long, allow_hyphen_values = true)]
    q: String,
}

/// Inverse kinematics of a chain to a tool position or pose.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx ik --preset robotic-thumb --target 0.12,0.08,0.0\n  \
    phalanx ik --urdf panda.urdf --base panda_link0 --tip panda_hand_tcp --pose 0.4,0.1,0.5,1,0,0,0 --json\n  \
    phalanx ik --urdf ur5.urdf --base base_link --tip tool0 --poses targets.csv --budget-ms 5 --json\n\n\
    Damped least squares with seeded random restarts, from --seed (the\n\
    middle of each joint's limits by default), until the tolerance is met\n\
    or the budget runs out (--prefer closest or manipulability searches the\n\
    whole budget). A joint that turns freely (continuous, or limited to a\n\
    turn or more) is reported within half a turn of the seed where its\n\
    limits allow. Poses are metres and a unit quaternion, w last;\n\
    a --poses file is a header line, then x,y,z,qx,qy,qz,qw a row. Each\n\
    target prints its status, joints, errors and time; the command exits\n\
    with status 1 when any target is not reached.")]
pub(crate) struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// The tool position, metres: x,y,z.
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["pose", "poses"])]
    target: Option<String>,
    /// The tool pose: x,y,z metres, then the quaternion qx,qy,qz,qw.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "poses")]
    pose: Option<String>,
    /// A CSV of poses: a header, then x,y,z,qx,qy,qz,qw a row.
    #[arg(long)]
    poses: Option<std::path::PathBuf>,
    /// Joint values to start from (radians, or degrees with --deg); the
    /// middle of each joint's limits by default.
    #[arg(long, alias = "start", allow_hyphen_values = true)]
    seed: Option<String>,
    /// Wall-clock budget per target, ms.
    #[arg(long, default_value_t = 5.0)]
    budget_ms: f64,
    /// Reached within this distance (m) and, for poses, this angle (rad).
    #[arg(long, default_value_t = 1e-5)]
    tolerance: f64,
    /// Which solution: the first found, or of all found within the budget
    /// the closest to the seed or the best conditioned.
    #[arg(long, value_enum, default_value_t = PreferArg::First)]
    prefer: PreferArg,
}

/// `--prefer`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum PreferArg {
    First,
    Closest,
    Manipulability,
}

/// The largest budget per target, ms: a minute.
const MAX_BUDGET_MS: f64 = 60_000.0;

/// A quaternion within this of unit length is normalised; farther off,
/// it is a typing error.
const QUATERNION_SLACK: f64 = 1e-3;

/// `x,y,z,qx,qy,qz,qw` as a pose.
fn pose_of(what: &str, text: &str) -> Result<IkTarget> {
    let v = parse_list(what, text)?;
    let [x, y, z, qx, qy, qz, qw] = v[..] else {
        bail!("{what}: seven numbers x,y,z,qx,qy,qz,qw; got {}", v.len());
    };
    let q = Quaternion::new(qw, qx, qy, qz);
    let norm = q.norm();
    if !((1.0 - QUATERNION_SLACK)..=(1.0 + QUATERNION_SLACK)).contains(&norm) {
        bail!("{what}: the quaternion ({qx}, {qy}, {qz}, {qw}) has length {norm}, not 1");
    }
    Ok(IkTarget::Pose(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_quaternion(q),
    )))
}

/// One solve's line.
fn ik_json(chain: &SerialChain, report: &IkReport, deg: bool, micros: f64) -> serde_json::Value {
    let names: Vec<&str> = chain.variable_names().collect();
    serde_json::json!({
        "status": format!("{:?}", report.status),
        "names": names,
        "positions": out_joints(&report.q, deg),
        "position_error_m": report.position_error,
        "rotation_error_rad": report.orientation_error,
        "micros": micros,
    })
}

fn out_joints(q: &[f64], deg: bool) -> Vec<f64> {
    if deg {
        q.iter().map(|r| r.to_degrees()).collect()
    } else {
        q.to_vec()
    }
}

/// Runs `phalanx fk`.
pub(crate) fn fk(args: &FkArgs, json: bool) -> Result<()> {
    let chain = args.chain.chain()?;
    let q = args.chain.joints(&args.q)?;
    let pose = chain.fk(&q)?;
    let p = pose.translation.vector;
    let (roll, pitch, yaw) = pose.rotation.euler_angles();
    if json {
        println!(
            "{}",
            serde_json::json!({"position_m": [p.x, p.y, p.z], "rpy_rad": [roll, pitch, yaw]})
        );
    } else {
        println!("tool position: {:.6} {:.6} {:.6} m", p.x, p.y, p.z);
        println!("roll, pitch, yaw: {roll:.6} {pitch:.6} {yaw:.6} rad");
    }
    Ok(())
}

/// Runs `phalanx ik`.
pub(crate) fn ik(args: &IkArgs, json: bool) -> Result<()> {
    let chain = args.chain.chain()?;
    if !(args.budget_ms > 0.0 && args.budget_ms <= MAX_BUDGET_MS) {
        bail!(
            "--budget-ms {}: more than 0, at most {MAX_BUDGET_MS}",
            args.budget_ms
        );
    }
    let budget = Duration::from_secs_f64(args.budget_ms / 1e3);
    let prefer = match args.prefer {
        PreferArg::First => Prefer::First,
        PreferArg::Closest => Prefer::Closest,
        PreferArg::Manipulability => Prefer::Manipulability,
    };
    let ik = Restarts::arm(args.tolerance, budget)
        .with_context(|| format!("--tolerance {}", args.tolerance))?
        .with_prefer(prefer);
    let start = match &args.seed {
        Some(s) => args.chain.joints(s)?,
        None => chain
            .variable_limits()
            .iter()
            .map(|&(lo, hi)| {
                if lo.is_finite() && hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    0.0
                }
            })
            .collect(),
    };
    let solve = |target: &IkTarget| -> Result<(IkReport, f64)> {
        let t0 = Instant::now();
        let report = ik.solve(&chain, target, &start)?;
        Ok((report, t0.elapsed().as_secs_f64() * 1e6))
    };
    let single = match (&args.target, &args.pose, &args.poses) {
        (Some(t), _, _) => {
            let t = parse_list("--target", t)?;
            let [x, y, z] = t[..] else {
                bail!(
                    "--target: three coordinates x,y,z in metres; got {}",
                    t.len()
                );
            };
            IkTarget::Position(Vector3::new(x, y, z))
        }
        (None, Some(p), _) => pose_of("--pose", p)?,
        (None, None, Some(path)) => return ik_batch(args, &chain, path, solve),
        (None, None, None) => bail!("give a --target position, a --pose or a --poses file"),
    };
    let (report, micros) = solve(&single)?;
    if json {
        println!("{}", ik_json(&chain, &report, args.chain.deg, micros));
    } else {
        let unit = if args.chain.deg { "deg" } else { "rad" };
        let q = out_joints(&report.q, args.chain.deg);
        let text: Vec<String> = q.iter().map(|v| format!("{v:.6}")).collect();
        println!("q = {} {unit}", text.join(", "));
        println!(
            "{:?} after {} iterations in {} attempts ({micros:.0} µs): position error {:.3e} m, \
             rotation error {:.3e} rad",
            report.status,
            report.iterations,
            report.attempts,
            report.position_error,
            report.orientation_error
        );
    }
    if report.status != IkStatus::Converged {
        bail!(
            "target not reached ({:?}): the closest joints are printed above",
            report.status
        );
    }
    Ok(())
}

/// `phalanx ik --poses`: one line per row, a summary on stderr.
fn ik_batch(
    args: &IkArgs,
    chain: &SerialChain,
    path: &std::path::Path,
    solve: impl Fn(&IkTarget) -> Result<(IkReport, f64)>,
) -> Result<()> {
    use std::io::{BufRead, Write};
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let (mut reached, mut missed, mut micros) = (0u64, 0u64, Vec::new());
    for (number, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.with_context(|| format!("reading {}", path.display()))?;
        if number == 0 || line.trim().is_empty() {
            continue; // the header
        }
        let row = match pose_of(&format!("{} line {}", path.display(), number + 1), &line) {
            Ok(target) => {
                let (report, us) = solve(&target)?;
                if report.status == IkStatus::Converged {
                    reached += 1;
                } else {
                    missed += 1;
                }
                micros.push(us);
                ik_json(chain, &report, args.chain.deg, us)
            }
            Err(e) => {
                missed += 1;
                serde_json::json!({"status": "InvalidTarget", "error": format!("{e:#}")})
            }
        };
        match writeln!(out, "{row}") {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
            r => r?,
        }
        if crate::stop::requested() {
            break;
        }
    }
    match out.flush() {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        r => r?,
    }
    micros.sort_by(f64::total_cmp);
    let at = |p: f64| {
        micros
            .get(((micros.len() as f64 * p) as usize).min(micros.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
    };
    eprintln!(
        "{reached} of {} targets reached; {:.1} µs median, {:.1} µs p99",
        reached + missed,
        at(0.5),
        at(0.99)
    );
    if missed > 0 {
        bail!("{missed} targets not reached (their lines say why)");
    }
    Ok(())
}
