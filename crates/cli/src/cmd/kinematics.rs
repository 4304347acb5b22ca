//! `phalanx fk` and `phalanx ik`: quick checks of a chain, a preset or a
//! URDF.

use super::parse_list;
use anyhow::{Context, Result, bail};
use phalanx::kinematics::{DlsIk, IkSolver, IkStatus, IkTarget, SerialChain};
use phalanx::na::Vector3;

/// Which chain.
#[derive(Debug, clap::Args)]
pub(crate) struct ChainArgs {
    /// A preset: robotic-thumb, robotic-finger (Table 1 of
    /// the extra-fingers paper) or ur5.
    #[arg(long, conflicts_with = "urdf")]
    preset: Option<String>,
    /// A URDF file; give --root and --tip links.
    #[arg(long, requires_all = ["root", "tip"])]
    urdf: Option<std::path::PathBuf>,
    /// The URDF link the chain starts at.
    #[arg(long)]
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
                    bail!("a URDF needs --root and --tip");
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

/// Inverse kinematics of a chain to a tool position.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx ik --preset robotic-thumb --target 0.12,0.08,0.0\n  \
    phalanx ik --preset ur5 --target 0.4,0.1,0.3 --start 0,-1,1,0,1,0 --json\n\n\
    Damped least squares from --start (zeros by default); exits with\n\
    status 1 when the target is not reached, printing the closest joints.")]
pub(crate) struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// The tool position, metres: x,y,z.
    #[arg(long, allow_hyphen_values = true)]
    target: String,
    /// Joint values to start from (radians, or degrees with --deg).
    #[arg(long, allow_hyphen_values = true)]
    start: Option<String>,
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
    let t = parse_list("--target", &args.target)?;
    let [x, y, z] = t[..] else {
        bail!(
            "--target: three coordinates x,y,z in metres; got {}",
            t.len()
        );
    };
    let start = match &args.start {
        Some(s) => args.chain.joints(s)?,
        None => vec![0.0; chain.dof()],
    };
    let report =
        DlsIk::default().solve(&chain, &IkTarget::Position(Vector3::new(x, y, z)), &start)?;
    let q = out_joints(&report.q, args.chain.deg);
    let unit = if args.chain.deg { "deg" } else { "rad" };
    if json {
        println!(
            "{}",
            serde_json::json!({
                "status": format!("{:?}", report.status),
                "q": q,
                "unit": unit,
                "position_error_m": report.position_error,
                "iterations": report.iterations,
            })
        );
    } else {
        let text: Vec<String> = q.iter().map(|v| format!("{v:.6}")).collect();
        println!("q = {} {unit}", text.join(", "));
        println!(
            "{:?} after {} iterations, position error {:.3e} m",
            report.status, report.iterations, report.position_error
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
