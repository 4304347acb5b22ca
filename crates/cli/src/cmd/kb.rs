//! `phalanx kb`: a grasp knowledge base (Appendix C of
//! the InMoov thesis, or a CSV file of the same columns): predict a
//! pattern, add a record, leave-one-out against the thesis tolerances.

use super::parse_list;
use anyhow::{Context, Result, bail};
use phalanx::grasp::presets::inmoov;
use phalanx::grasp::{
    GraspPredictor, GraspRecord, KnnGrasp, KnowledgeBase, LooReport, NetworkGrasp, ObjectFeatures,
    PatternSource, Prediction, ShapeClass, leave_one_out,
};
use phalanx::learn::LevenbergMarquardt;
use phalanx::math::{Deg, Finger, Hand, Order, Persist};

/// Query and extend a grasp knowledge base.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    phalanx kb predict --diameter 61 --height 147 --location 6.5\n  \
    phalanx kb export --out grasps.csv\n  \
    phalanx kb add --kb grasps.csv --label mug --shape cylinder --diameter 80 --height 95 \\\n      \
    --location 5 --pattern 60,95,100,105,110\n  \
    phalanx kb loo --kb grasps.csv --method network")]
pub(crate) struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// The grasp pattern for an object.
    Predict {
        #[command(flatten)]
        base: Base,
        #[command(flatten)]
        object: Object,
    },
    /// Add a grasp record to a knowledge-base file.
    Add {
        /// The CSV file to extend (write one with `phalanx kb export`).
        #[arg(long)]
        kb: std::path::PathBuf,
        /// The object's label.
        #[arg(long)]
        label: String,
        /// cylinder, sphere or other.
        #[arg(long, default_value = "other")]
        shape: String,
        /// Whether the pattern came from the glove (else set by hand).
        #[arg(long)]
        glove: bool,
        #[command(flatten)]
        object: Object,
        /// Servo degrees, thumb, index, middle, ring, little.
        #[arg(long)]
        pattern: String,
        /// Appendix C's orientation column (80 in the thesis's rows).
        #[arg(long)]
        orientation: Option<f64>,
    },
    /// Leave-one-out errors per finger against the thesis tolerances.
    Loo {
        #[command(flatten)]
        base: Base,
    },
    /// Write the built-in base (Appendix C of the InMoov thesis) as CSV.
    Export {
        /// The file to write.
        #[arg(long)]
        out: std::path::PathBuf,
    },
}

#[derive(Debug, clap::Args)]
struct Base {
    /// A knowledge-base CSV (the built-in Appendix C base when absent).
    #[arg(long)]
    kb: Option<std::path::PathBuf>,
    /// `knn` (nearest neighbours) or `network` (the thesis's regressor).
    #[arg(long, default_value = "knn")]
    method: String,
    /// Neighbours of the knn method.
    #[arg(long, default_value_t = 3)]
    k: usize,
    /// Hidden neurons of the network method.
    #[arg(long, default_value_t = 8)]
    hidden: usize,
}

#[derive(Debug, clap::Args)]
struct Object {
    /// Diameter or width, mm.
    #[arg(long)]
    diameter: f64,
    /// Height, mm.
    #[arg(long)]
    height: f64,
    /// Location along the hand's Z axis, inches.
    #[arg(long)]
    location: f64,
}

impl Object {
    fn features(&self) -> ObjectFeatures {
        ObjectFeatures {
            diameter_mm: self.diameter,
            height_mm: self.height,
            location_in: self.location,
        }
    }
}

/// A base from a file, with the InMoov servo limits of the thesis's hand.
fn load(path: &std::path::Path) -> Result<KnowledgeBase> {
    // The error names the file already.
    let kb = KnowledgeBase::load(path)?;
    Ok(kb.with_servo_limits(*inmoov::knowledge_base().servo_limits())?)
}

impl Base {
    fn open(&self) -> Result<KnowledgeBase> {
        self.kb
            .as_deref()
            .map_or_else(|| Ok(inmoov::knowledge_base()), load)
    }

    fn predict(&self, kb: &KnowledgeBase, object: &ObjectFeatures) -> Result<Prediction> {
        Ok(match self.method()? {
            Method::Knn => KnnGrasp::new(kb, self.k)?.predict(object)?,
            Method::Network => self.network(kb)?.predict(object)?,
        })
    }

    fn loo(&self, kb: &KnowledgeBase, tolerances: &Hand<Deg>) -> Result<LooReport> {
        Ok(match self.method()? {
            Method::Knn => leave_one_out(kb, tolerances, |rest| KnnGrasp::new(rest, self.k))?,
            Method::Network => leave_one_out(kb, tolerances, |rest| self.network(rest))?,
        })
    }

    fn method(&self) -> Result<Method> {
        match self.method.as_str() {
            "knn" => Ok(Method::Knn),
            "network" => Ok(Method::Network),
            other => bail!("--method {other:?}: knn or network"),
        }
    }

    /// The thesis's 3-H-5 network, fitted with Levenberg–Marquardt, seed 1.
    fn network(&self, kb: &KnowledgeBase) -> phalanx::grasp::Result<NetworkGrasp> {
        NetworkGrasp::fit(kb, self.hidden, &LevenbergMarquardt::default(), 1)
    }
}

#[derive(Debug, Clone, Copy)]
enum Method {
    Knn,
    Network,
}

/// Runs `phalanx kb`.
pub(crate) fn run(args: &Args, json: bool) -> Result<()> {
    match &args.action {
        Action::Predict { base, object } => {
            let kb = base.open()?;
            warn_outside_grasp_space(&object.features());
            let p = base.predict(&kb, &object.features())?;
            print_prediction(&p, json);
        }
        Action::Add {
            kb: path,
            label,
            shape,
            glove,
            object,
            pattern,
            orientation,
        } => {
            let mut kb = load(path)?;
            let shape = match shape.as_str() {
                "cylinder" => ShapeClass::Cylinder,
                "sphere" => ShapeClass::Sphere,
                "other" => ShapeClass::Other,
                s => bail!("--shape {s:?}: cylinder, sphere or other"),
            };
            let p = parse_list("--pattern", pattern)?;
            let Ok(p) = <[f64; 5]>::try_from(p.as_slice()) else {
                bail!(
                    "--pattern: five servo degrees, thumb to little; got {}",
                    p.len()
                );
            };
            let pattern = Hand::from_order(Order::ThumbToLittle, p).map(Deg);
            warn_outside_grasp_space(&object.features());
            kb.push(GraspRecord {
                label: label.clone(),
                shape,
                source: if *glove {
                    PatternSource::Glove
                } else {
                    PatternSource::Manual
                },
                object: object.features(),
                pattern,
                orientation_deg: *orientation,
            })?;
            kb.save(path)
                .with_context(|| format!("writing {}", path.display()))?;
            if json {
                println!(
                    "{}",
                    serde_json::json!({"kb": path.display().to_string(), "records": kb.len()})
                );
            } else {
                println!("{} now holds {} records", path.display(), kb.len());
            }
        }
        Action::Loo { base } => {
            let kb = base.open()?;
            let tol = inmoov::tolerances();
            let report = base.loo(&kb, &tol)?;
            if json {
                let fingers: Vec<_> = Finger::ALL
                    .iter()
                    .map(|&f| {
                        serde_json::json!({
                            "finger": f.to_string(),
                            "mean_abs_deg": report.mean_abs_deg[f],
                            "within": report.within[f],
                            "tolerance_deg": tol[f].0,
                        })
                    })
                    .collect();
                println!(
                    "{}",
                    serde_json::json!({"records": kb.len(), "fingers": fingers})
                );
            } else {
                println!("leave-one-out over {} records ({}):", kb.len(), base.method);
                println!(
                    "{:<8} {:>14} {:>10} {:>10}",
                    "finger", "mean |err| °", "tol °", "within"
                );
                for f in Finger::ALL {
                    println!(
                        "{:<8} {:>14.2} {:>10.1} {:>7}/{}",
                        f.to_string(),
                        report.mean_abs_deg[f],
                        tol[f].0,
                        report.within[f],
                        kb.len()
                    );
                }
            }
        }
        Action::Export { out } => {
            inmoov::knowledge_base()
                .save(out)
                .with_context(|| format!("writing {}", out.display()))?;
            println!(
                "built-in knowledge base (Appendix C of the InMoov thesis) written to {}",
                out.display()
            );
        }
    }
    Ok(())
}

/// Warns on stderr when the InMoov hand could not hold `object` at all
/// (section 2.3.3 of the InMoov thesis); a base may describe another hand, so it is not
/// an error.
fn warn_outside_grasp_space(object: &ObjectFeatures) {
    if let Err(e) = inmoov::grasp_space().admit(object) {
        eprintln!("warning: {e}, for the InMoov hand");
    }
}

fn print_prediction(p: &Prediction, json: bool) {
    if json {
        let fingers: serde_json::Map<String, serde_json::Value> = Finger::ALL
            .iter()
            .map(|&f| (f.to_string(), serde_json::json!(p.angles[f].0)))
            .collect();
        println!(
            "{}",
            serde_json::json!({"deg": fingers, "extrapolated": p.extrapolated,
                "clamped": Finger::ALL.iter().filter(|&&f| p.clamped[f]).map(|f| f.to_string()).collect::<Vec<_>>()})
        );
        return;
    }
    for f in Finger::ALL {
        let mark = if p.clamped[f] {
            " (clamped to the servo's limits)"
        } else {
            ""
        };
        println!("{:<8} {:>7.1}°{mark}", f.to_string(), p.angles[f].0);
    }
    if p.extrapolated {
        println!(
            "warning: the object lies outside the sizes the base has seen; the pattern is a guess"
        );
    }
}
