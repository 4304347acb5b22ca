//! URDF in and out, with urdf-rs.

use super::{Joint, SerialChain};
use crate::error::{Error, Result};
use phalanx_math::JointType;
use phalanx_math::na::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use phalanx_math::{Coupling, Limits};
use std::collections::{HashMap, HashSet};
use std::path::Path;

pub(crate) fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn urdf_pose(t: &Isometry3<f64>) -> urdf_rs::Pose {
    let (roll, pitch, yaw) = t.rotation.euler_angles();
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([t.translation.x, t.translation.y, t.translation.z]),
        rpy: urdf_rs::Vec3([roll, pitch, yaw]),
    }
}

/// Each link's parent joint, checked once: every joint joins two links
/// that exist, and no link has two joints above it.
pub(crate) fn parent_joints(robot: &urdf_rs::Robot) -> Result<HashMap<&str, &urdf_rs::Joint>> {
    let links: HashSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        for link in [&j.parent.link, &j.child.link] {
            if !links.contains(link.as_str()) {
                return Err(Error::Urdf(format!(
                    "joint {} names link {link}, which does not exist",
                    j.name
                )));
            }
        }
        if let Some(other) = parent_joint.insert(&j.child.link, j) {
            return Err(Error::Urdf(format!(
                "link {} has two parent joints, {} and {}",
                j.child.link, other.name, j.name
            )));
        }
    }
    Ok(parent_joint)
}

/// A URDF joint with `origin` as a [`Joint`], or `None` for a fixed one.
/// Limits become equal mechanical and electrical limits; a revolute limit
/// of `[0, 0]`, which URDF 1.0 parsers report for a missing `<limit>`, is
/// read as no limit, and a continuous joint has none.
pub(crate) fn moving_joint(j: &urdf_rs::Joint, origin: Isometry3<f64>) -> Result<Option<Joint>> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Fixed => return Ok(None),
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointType::Revolute,
        urdf_rs::JointType::Prismatic => JointType::Prismatic,
        ref other => {
            return Err(Error::Urdf(format!(
                "joint {} is {other:?}, which phalanx cannot hold (revolute, continuous, \
                 prismatic and fixed joints only)",
                j.name
            )));
        }
    };
    let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let axis = Unit::try_new(axis, 1e-12)
        .ok_or_else(|| Error::Urdf(format!("joint {} has a zero axis", j.name)))?;
    let (lo, hi) = (j.limit.lower, j.limit.upper);
    let limited = j.joint_type != urdf_rs::JointType::Continuous && !(lo == 0.0 && hi == 0.0);
    let named = |e: phalanx_math::Error| Error::Urdf(format!("joint {}: {e}", j.name));
    Ok(Some(Joint {
        name: j.name.clone(),
        kind,
        origin,
        axis,
        limits: limited
            .then(|| Limits::same(lo, hi))
            .transpose()
            .map_err(named)?,
        mimic: j
            .mimic
            .as_ref()
            .map(|m| {
                Coupling::new(
                    m.joint.clone(),
                    m.multiplier.unwrap_or(1.0),
                    m.offset.unwrap_or(0.0),
                )
            })
            .transpose()
            .map_err(named)?,
    }))
}

impl SerialChain {
    /// The chain from link `root` to link `tip` of a URDF document.
    ///
    /// Revolute, continuous and prismatic joints become chain joints; fixed
    /// joints fold into the next joint's origin, or into the tool after the
    /// last one. Limits become equal mechanical and electrical limits; a
    /// revolute limit of `[0, 0]`, which URDF 1.0 parsers report for a
    /// missing `<limit>`, is read as no limit. `<mimic>` becomes a
    /// [`Coupling`] when its master lies earlier in the chain.
    ///
    /// # Errors
    ///
    /// [`Error::Urdf`] for a document that does not parse, links that do
    /// not exist, a tip not below the root, or floating, planar and
    /// spherical joints on the path; and the errors of
    /// [`SerialChain::new`].
    pub fn from_urdf_str(urdf: &str, root: &str, tip: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| Error::Urdf(e.to_string()))?;
        Self::from_urdf_robot(&robot, root, tip)
    }

    /// [`SerialChain::from_urdf_str`] from a file.
    ///
    /// # Errors
    ///
    /// As [`SerialChain::from_urdf_str`], and [`Error::Urdf`] if the file
    /// cannot be read.
    pub fn from_urdf_file(path: impl AsRef<Path>, root: &str, tip: &str) -> Result<Self> {
        let robot = urdf_rs::read_file(path).map_err(|e| Error::Urdf(e.to_string()))?;
        Self::from_urdf_robot(&robot, root, tip)
    }

    fn from_urdf_robot(robot: &urdf_rs::Robot, root: &str, tip: &str) -> Result<Self> {
        let links: HashSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        for link in [root, tip] {
            if !links.contains(link) {
                return Err(Error::Urdf(format!("no link named {link}")));
            }
        }
        let parent_joint = parent_joints(robot)?;
        // Walk up from the tip to the root. A path has at most one joint per
        // joint of the robot: a longer walk means the joints form a cycle.
        let mut path = Vec::new();
        let mut link = tip;
        while link != root {
            if path.len() == robot.joints.len() {
                return Err(Error::Urdf(format!(
                    "the joints above link {tip} form a cycle"
                )));
            }
            let joint = parent_joint
                .get(link)
                .ok_or_else(|| Error::Urdf(format!("link {tip} is not below link {root}")))?;
            path.push(*joint);
            link = &joint.parent.link;
        }
        path.reverse();

        let mut joints = Vec::new();
        let mut carried = Isometry3::identity();
        for j in path {
            let origin = carried * pose(&j.origin);
            match moving_joint(j, origin)? {
                Some(joint) => {
                    carried = Isometry3::identity();
                    joints.push(joint);
                }
                None => carried = origin,
            }
        }
        Self::new(joints, Isometry3::identity(), carried)
    }

    /// The chain as a URDF document named `name`: links `base`, `link1`
    /// .. `linkN` and `tool`, the base transform as a fixed joint from
    /// `world`, mechanical limits as `<limit>`, mimics as `<mimic>`.
    ///
    /// # Errors
    ///
    /// [`Error::Urdf`] if urdf-rs cannot write the document.
    pub fn to_urdf(&self, name: &str) -> Result<String> {
        let link = |name: String| urdf_rs::Link {
            name,
            inertial: urdf_rs::Inertial::default(),
            visual: Vec::new(),
            collision: Vec::new(),
        };
        let fixed =
            |name: &str, parent: &str, child: &str, origin: &Isometry3<f64>| urdf_rs::Joint {
                name: name.to_string(),
                joint_type: urdf_rs::JointType::Fixed,
                origin: urdf_pose(origin),
                parent: urdf_rs::LinkName {
                    link: parent.to_string(),
                },
                child: urdf_rs::LinkName {
                    link: child.to_string(),
                },
                axis: urdf_rs::Axis::default(),
                limit: urdf_rs::JointLimit::default(),
                calibration: None,
                dynamics: None,
                mimic: None,
                safety_controller: None,
            };
        let mut links = vec![link("world".into()), link("base".into())];
        let mut joints = vec![fixed("base_joint", "world", "base", &self.base)];
        let mut parent = "base".to_string();
        for (i, j) in self.joints.iter().enumerate() {
            let child = format!("link{}", i + 1);
            links.push(link(child.clone()));
            let mut joint = fixed(&j.name, &parent, &child, &j.origin);
            joint.joint_type = match (j.kind, j.limits) {
                (JointType::Prismatic, _) => urdf_rs::JointType::Prismatic,
                (JointType::Revolute, Some(_)) => urdf_rs::JointType::Revolute,
                (JointType::Revolute, None) => urdf_rs::JointType::Continuous,
            };
            joint.axis = urdf_rs::Axis {
                xyz: urdf_rs::Vec3([j.axis.x, j.axis.y, j.axis.z]),
            };
            if let Some(l) = j.limits {
                (joint.limit.lower, joint.limit.upper) = l.mechanical();
            }
            joint.mimic = j.mimic.as_ref().map(|m| urdf_rs::Mimic {
                joint: m.master().to_string(),
                multiplier: Some(m.ratio()),
                offset: Some(m.offset()),
            });
            joints.push(joint);
            parent = child;
        }
        links.push(link("tool".into()));
        joints.push(fixed("tool_joint", &parent, "tool", &self.tool));
        let robot = urdf_rs::Robot {
            name: name.to_string(),
            version: None,
            links,
            joints,
            materials: Vec::new(),
        };
        urdf_rs::write_to_string(&robot).map_err(|e| Error::Urdf(e.to_string()))
    }

    /// Writes [`SerialChain::to_urdf`] to `writer`.
    ///
    /// # Errors
    ///
    /// As [`SerialChain::to_urdf`]; the writer's errors as
    /// [`Error::Math`] (`Io`).
    pub fn to_urdf_writer<W: std::io::Write>(&self, mut writer: W, name: &str) -> Result<()> {
        let text = self.to_urdf(name)?;
        writer
            .write_all(text.as_bytes())
            .and_then(|()| writer.flush())
            .map_err(|e| phalanx_math::Error::Io(e.to_string()).into())
    }

    /// Saves [`SerialChain::to_urdf`] to `path` crash-safely (see
    /// [`phalanx_math::persist::write_atomically`]); read it back with
    /// [`SerialChain::from_urdf_file`].
    ///
    /// # Errors
    ///
    /// As [`SerialChain::to_urdf_writer`], and file errors naming the path.
    pub fn save_urdf(&self, path: impl AsRef<Path>, name: &str) -> Result<()> {
        phalanx_math::persist::write_atomically(path.as_ref(), |file| {
            self.to_urdf_writer(file, name)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::{arms, extra_fingers};
    use approx::relative_eq;
    use proptest::prelude::*;

    /// The peer fixture of the workspace: Table 1 links 1-3 of the extra-fingers paper in URDF.
    const FINGER3: &str = include_str!("../../tests/data/finger3.urdf");

    #[test]
    fn loads_the_finger3_fixture_like_the_dh_preset() {
        let urdf = SerialChain::from_urdf_str(FINGER3, "base", "tool").unwrap();
        let dh = extra_fingers::robotic_thumb();
        assert_eq!(urdf.dof(), 3);
        for q in [[0.0, 0.0, 0.0], [0.3, -0.5, 1.1], [-1.2, 0.7, -0.4]] {
            let a = urdf.fk(&q).unwrap();
            let b = dh.fk(&q).unwrap();
            assert!(relative_eq!(
                a.to_homogeneous(),
                b.to_homogeneous(),
                epsilon = 1e-12
            ));
        }
        assert_eq!(
            urdf.variable_limits()[0],
            (-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2)
        );
    }

    /// A coupled finger with a continuous base, a prismatic slide and a
    /// mimic joint, between two named links of a longer tree.
    const COUPLED: &str = r#"<robot name="coupled">
      <link name="palm"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="tip"/><link name="other"/>
      <joint name="base" type="continuous"><parent link="palm"/><child link="a"/><axis xyz="0 0 1"/></joint>
      <joint name="slide" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0.01 0 0"/><axis xyz="1 0 0"/>
        <limit lower="0" upper="0.02" effort="1" velocity="1"/></joint>
      <joint name="pip" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.045 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-0.7" upper="1.5" effort="1" velocity="1"/></joint>
      <joint name="dip" type="revolute"><parent link="c"/><child link="d"/><origin xyz="0.03 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-0.5" upper="1.1" effort="1" velocity="1"/><mimic joint="pip" multiplier="0.7" offset="0.1"/></joint>
      <joint name="pad" type="fixed"><parent link="d"/><child link="tip"/><origin xyz="0.025 0 0"/></joint>
      <joint name="side" type="fixed"><parent link="palm"/><child link="other"/></joint>
    </robot>"#;

    #[test]
    fn continuous_prismatic_and_mimic_joints() {
        let chain = SerialChain::from_urdf_str(COUPLED, "palm", "tip").unwrap();
        assert_eq!(chain.dof(), 3);
        assert_eq!(
            chain.variable_names().collect::<Vec<_>>(),
            ["base", "slide", "pip"]
        );
        let limits = chain.variable_limits();
        assert_eq!(limits[0], (f64::NEG_INFINITY, f64::INFINITY));
        assert_eq!(limits[1], (0.0, 0.02));
        // base 0, slide 5 mm, pip 0.4 rad → dip 0.7·0.4 + 0.1 = 0.38 rad.
        let tip = chain.fk(&[0.0, 0.005, 0.4]).unwrap().translation.vector;
        let (a, b): (f64, f64) = (0.4, 0.4 + 0.38);
        let x = 0.015 + 0.045 + 0.03 * a.cos() + 0.025 * b.cos();
        let y = 0.03 * a.sin() + 0.025 * b.sin();
        assert!((tip - Vector3::new(x, y, 0.0)).norm() < 1e-12, "{tip}");
    }

    #[test]
    fn rejects_bad_documents() {
        assert!(matches!(
            SerialChain::from_urdf_str("<robot", "a", "b"),
            Err(Error::Urdf(_))
        ));
        assert!(matches!(
            SerialChain::from_urdf_str(FINGER3, "base", "nowhere"),
            Err(Error::Urdf(_))
        ));
        assert!(matches!(
            SerialChain::from_urdf_str(FINGER3, "tool", "base"),
            Err(Error::Urdf(_))
        ));
    }

    #[test]
    fn a_cycle_of_joints_is_an_error_not_a_hang() {
        let joint = |name: &str, parent: &str, child: &str| {
            format!(
                r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/></joint>"#
            )
        };
        let urdf = format!(
            r#"<robot name="loop"><link name="root"/><link name="a"/><link name="b"/>{}{}</robot>"#,
            joint("ab", "a", "b"),
            joint("ba", "b", "a"),
        );
        assert!(matches!(
            SerialChain::from_urdf_str(&urdf, "root", "a"),
            Err(Error::Urdf(ref m)) if m.contains("cycle")
        ));
    }

    #[test]
    fn graphs_that_are_not_trees_are_errors() {
        let joint = |name: &str, parent: &str, child: &str| {
            format!(
                r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
            )
        };
        let robot = |joints: &[String]| {
            format!(
                r#"<robot name="r"><link name="root"/><link name="a"/><link name="b"/>{}</robot>"#,
                joints.concat()
            )
        };
        // Before, the second parent of link b was silently ignored.
        let two_parents = robot(&[joint("j1", "root", "b"), joint("j2", "a", "b")]);
        assert!(matches!(
            SerialChain::from_urdf_str(&two_parents, "root", "b"),
            Err(Error::Urdf(ref m)) if m.contains("two parent joints")
        ));
        let missing = robot(&[joint("j1", "root", "ghost")]);
        assert!(matches!(
            SerialChain::from_urdf_str(&missing, "root", "a"),
            Err(Error::Urdf(ref m)) if m.contains("ghost")
        ));
        let same_name = robot(&[joint("j", "root", "a"), joint("j", "a", "b")]);
        assert!(matches!(
            SerialChain::from_urdf_str(&same_name, "root", "b"),
            Err(Error::DuplicateJoint { .. })
        ));
        let inverted = robot(&[joint("j1", "root", "a")])
            .replace(r#"lower="-1" upper="1""#, r#"lower="1" upper="-1""#);
        assert!(SerialChain::from_urdf_str(&inverted, "root", "a").is_err());
        let nan = robot(&[joint("j1", "root", "a")]).replace(
            r#"<axis xyz="0 0 1"/>"#,
            r#"<axis xyz="0 0 1"/><origin xyz="NaN 0 0"/>"#,
        );
        assert!(SerialChain::from_urdf_str(&nan, "root", "a").is_err());
    }

    #[test]
    fn saved_urdf_reads_back() {
        let thumb = crate::presets::extra_fingers::robotic_thumb();
        let path = std::env::temp_dir().join(format!("phalanx-thumb-{}.urdf", std::process::id()));
        thumb.save_urdf(&path, "thumb").unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            thumb.to_urdf("thumb").unwrap()
        );
        let back = SerialChain::from_urdf_file(&path, "world", "tool").unwrap();
        let q = [0.2, -0.4, 0.9];
        assert!(relative_eq!(
            back.fk(&q).unwrap().to_homogeneous(),
            thumb.fk(&q).unwrap().to_homogeneous(),
            epsilon = 1e-12
        ));
        std::fs::remove_file(&path).unwrap();
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn export_then_import_gives_the_same_fk(q in proptest::collection::vec(-2.0..2.0f64, 6)) {
            let arm = arms::ur5();
            let xml = arm.to_urdf("ur5").unwrap();
            let back = SerialChain::from_urdf_str(&xml, "world", "tool").unwrap();
            prop_assert_eq!(back.dof(), 6);
            let (a, b) = (arm.fk(&q).unwrap(), back.fk(&q).unwrap());
            prop_assert!(relative_eq!(a.to_homogeneous(), b.to_homogeneous(), epsilon = 1e-12));
        }
    }
}
