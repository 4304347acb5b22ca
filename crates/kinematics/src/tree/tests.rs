use super::*;
use phalanx_math::SplitMix64;

const HANDS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/hands");

/// The shared hands: file, root, fingertip links.
const SHARED: [(&str, &str, &[&str]); 3] = [
    (
        "allegro_hand/allegro_hand_right.urdf",
        "base_link",
        &[
            "link_3.0_tip",
            "link_7.0_tip",
            "link_11.0_tip",
            "link_15.0_tip",
        ],
    ),
    (
        "leap_hand/leap_hand_right.urdf",
        "base",
        &[
            "thumb_tip_head",
            "index_tip_head",
            "middle_tip_head",
            "ring_tip_head",
        ],
    ),
    (
        "shadow_hand/shadow_hand_right.urdf",
        "world",
        &["thtip", "fftip", "mftip", "rftip", "lftip"],
    ),
];

fn path(file: &str) -> String {
    format!("{HANDS}/{file}")
}

fn load(file: &str) -> KinematicTree {
    KinematicTree::from_urdf_file(path(file)).unwrap()
}

/// Joint values inside each joint's limits (±π without), seeded.
fn random_q(tree: &KinematicTree, rng: &mut SplitMix64) -> Vec<f64> {
    tree.variable_limits()
        .iter()
        .map(|l| {
            let (lo, hi) = l.map_or((-3.0, 3.0), |l| l.electrical());
            lo + (hi - lo) * rng.uniform()
        })
        .collect()
}

#[test]
fn the_shared_hands_load_every_link_and_joint() {
    for (file, root, _) in SHARED {
        let text = std::fs::read_to_string(path(file)).unwrap();
        let tree = KinematicTree::from_urdf_str(&text).unwrap();
        // Counted in the file, not by the loader.
        let links = text.matches("<link ").count();
        let moving = text.matches("type=\"revolute\"").count()
            + text.matches("type=\"continuous\"").count()
            + text.matches("type=\"prismatic\"").count();
        assert_eq!(tree.link_count(), links, "{file}");
        assert_eq!(tree.joints().len(), moving, "{file}");
        assert_eq!(tree.dof(), moving, "{file}: no mimic joints");
        assert_eq!(tree.root(), root, "{file}");
        // Parents come before their children.
        for i in 1..tree.link_count() {
            assert!(tree.parent(i).unwrap() < i, "{file}");
        }
    }
    assert_eq!(load(SHARED[0].0).dof(), 16);
    assert_eq!(load(SHARED[2].0).dof(), 24);
}

#[test]
fn every_fingertip_frame_is_its_serial_chain_tip() {
    let mut rng = SplitMix64::new(7);
    for (file, root, tips) in SHARED {
        let tree = load(file);
        let names: Vec<&str> = tree.variable_names().collect();
        for _ in 0..20 {
            let q = random_q(&tree, &mut rng);
            let frames = tree.fk(&q).unwrap();
            for tip in tips {
                // The chain loader walks the URDF on its own path.
                let chain = SerialChain::from_urdf_file(path(file), root, tip).unwrap();
                let qc: Vec<f64> = chain
                    .variable_names()
                    .map(|n| q[names.iter().position(|m| *m == n).unwrap()])
                    .collect();
                let want = chain.fk(&qc).unwrap();
                let got = frames[tree.link_index(tip).unwrap()];
                assert!(
                    (got.translation.vector - want.translation.vector).norm() < 1e-12,
                    "{file} {tip}"
                );
                assert!(got.rotation.angle_to(&want.rotation) < 1e-9, "{file} {tip}");
                // And the tree's own path is the same chain.
                let path_chain = tree.chain(root, tip).unwrap();
                let again = path_chain.fk(&qc).unwrap();
                assert!((again.translation.vector - want.translation.vector).norm() < 1e-12);
            }
        }
    }
}

#[test]
fn jacobians_match_central_differences_of_the_frames() {
    let mut rng = SplitMix64::new(11);
    for (file, _, tips) in SHARED {
        let tree = load(file);
        let n = tree.dof();
        assert!(
            tree.variables_moving(0).is_empty() && tree.variables_moving(usize::MAX).is_empty()
        );
        let mut j = Matrix6xX::zeros(n);
        let mut jp = Matrix3xX::zeros(n);
        for _ in 0..5 {
            let q = random_q(&tree, &mut rng);
            let frames = tree.fk(&q).unwrap();
            let mut links: Vec<usize> = tips.iter().map(|t| tree.link_index(t).unwrap()).collect();
            links.push(tree.link_count() / 2);
            for &link in &links {
                tree.jacobian_into(&frames, link, &mut j).unwrap();
                tree.position_jacobian_into(&frames, link, &mut jp).unwrap();
                // Only the joints above the link move it.
                let moving = tree.variables_moving(link);
                assert!(!moving.is_empty() && moving.len() < n, "{file} link {link}");
                for c in (0..n).filter(|c| !moving.contains(c)) {
                    assert!(
                        j.column(c).iter().all(|&v| v == 0.0),
                        "{file} link {link} col {c}"
                    );
                }
                let h = 1e-6;
                for c in 0..n {
                    let (mut plus, mut minus) = (q.clone(), q.clone());
                    plus[c] += h;
                    minus[c] -= h;
                    let (fp, fm) = (
                        tree.fk(&plus).unwrap()[link],
                        tree.fk(&minus).unwrap()[link],
                    );
                    let v = (fp.translation.vector - fm.translation.vector) / (2.0 * h);
                    let w: Vector3<f64> =
                        (fp.rotation * fm.rotation.inverse()).scaled_axis() / (2.0 * h);
                    for r in 0..3 {
                        assert!(
                            (j[(r, c)] - v[r]).abs() < 1e-7,
                            "{file} link {link} col {c}"
                        );
                        assert!(
                            (j[(r + 3, c)] - w[r]).abs() < 1e-7,
                            "{file} link {link} col {c}"
                        );
                        assert_eq!(jp[(r, c)], j[(r, c)]);
                    }
                }
            }
        }
    }
}

/// Three revolute joints about z at the root, each a link of its own; `b`
/// follows `a` and `c` follows `b`.
fn mimic_chain(b_master: &str, c_master: &str) -> String {
    format!(
        r#"<robot name="m">
  <link name="root"/><link name="la"/><link name="lb"/><link name="lc"/>
  <joint name="a" type="revolute"><parent link="root"/><child link="la"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="b" type="revolute"><parent link="la"/><child link="lb"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="{b_master}" multiplier="2" offset="0.1"/></joint>
  <joint name="c" type="continuous"><parent link="lb"/><child link="lc"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>
    <mimic joint="{c_master}" multiplier="3" offset="0.2"/></joint>
</robot>"#
    )
}

#[test]
fn a_mimic_of_a_mimic_follows_the_independent_joint() {
    let tree = KinematicTree::from_urdf_str(&mimic_chain("a", "b")).unwrap();
    assert_eq!(tree.dof(), 1);
    assert_eq!(tree.variable_names().collect::<Vec<_>>(), ["a"]);
    assert_eq!(tree.joint_names().collect::<Vec<_>>(), ["a", "b", "c"]);
    let mut p = [0.0; 3];
    tree.joint_positions_into(&[0.5], &mut p).unwrap();
    // b = 2·0.5 + 0.1 = 1.1; c = 3·1.1 + 0.2 = 3.5.
    assert!((p[0] - 0.5).abs() < 1e-15 && (p[1] - 1.1).abs() < 1e-15);
    assert!((p[2] - 3.5).abs() < 1e-12, "{p:?}");
    // The tip of lc turns by a + b + c = 5.1 rad; the column of a carries
    // 1 + 2 + 6 = 9 rad per rad.
    let frames = tree.fk(&[0.5]).unwrap();
    assert!((frames[3].rotation.angle() - (2.0 * std::f64::consts::PI - 5.1)).abs() < 1e-12);
    let mut j = Matrix6xX::zeros(1);
    tree.jacobian_into(&frames, 3, &mut j).unwrap();
    assert!((j[(5, 0)] - 9.0).abs() < 1e-12, "{j}");
    // lc's origin is 0.1 from b's axis: b and c move it, a moves it too.
    let (lb, lc) = (frames[2].translation.vector, frames[3].translation.vector);
    let want_v = Vector3::z().cross(&lc) + 2.0 * Vector3::z().cross(&(lc - lb));
    assert!((j.fixed_view::<3, 1>(0, 0) - want_v).norm() < 1e-12, "{j}");
}

#[test]
fn mimic_cycles_and_missing_masters_are_refused_by_name() {
    for (b, c, joint, master) in [("c", "b", "b", "c"), ("a", "nothing", "c", "nothing")] {
        let e = KinematicTree::from_urdf_str(&mimic_chain(b, c)).unwrap_err();
        assert!(
            matches!(&e, Error::InvalidMimic { joint: j, master: m } if j == joint && m == master),
            "{e:?}"
        );
    }
}

#[test]
fn broken_trees_are_refused_naming_what_is_wrong() {
    let link = |n: &str| format!(r#"<link name="{n}"/>"#);
    let joint = |n: &str, kind: &str, p: &str, c: &str| {
        format!(
            r#"<joint name="{n}" type="{kind}"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/></joint>"#
        )
    };
    let robot = |body: String| format!(r#"<robot name="r">{body}</robot>"#);
    let cases = [
        // two roots
        (robot(link("a") + &link("b")), "2 root links (a, b)"),
        // a cycle below the root
        (
            robot(
                link("r")
                    + &link("a")
                    + &link("b")
                    + &joint("j1", "fixed", "a", "b")
                    + &joint("j2", "fixed", "b", "a"),
            ),
            "2 links are not below the root r",
        ),
        // a missing link
        (
            robot(link("r") + &joint("j", "fixed", "r", "x")),
            "names link x",
        ),
        // two links of one name
        (robot(link("r") + &link("r")), "two links are named r"),
        // a floating joint
        (
            robot(link("r") + &link("a") + &joint("j", "floating", "r", "a")),
            "joint j is Floating",
        ),
    ];
    for (urdf, want) in cases {
        let e = KinematicTree::from_urdf_str(&urdf).unwrap_err().to_string();
        assert!(e.contains(want), "{e} (wanted {want})");
    }
    let two = robot(
        link("r")
            + &link("a")
            + &joint("j", "revolute", "r", "a")
            + &joint("j", "revolute", "a", "r"),
    );
    assert!(KinematicTree::from_urdf_str(&two).is_err());
}

#[test]
fn hostile_joint_values_and_buffers_are_refused() {
    let tree = load(SHARED[0].0);
    let mut frames = vec![Isometry3::identity(); tree.link_count()];
    let mut q = vec![0.1; 16];
    assert!(tree.fk_into(&q, &mut frames).is_ok());
    for bad in [f64::NAN, f64::INFINITY, -f64::INFINITY] {
        q[3] = bad;
        assert!(matches!(
            tree.fk_into(&q, &mut frames),
            Err(Error::NonFinite { index: 3, .. })
        ));
    }
    q[3] = 1e308; // finite, far from a joint angle: sines stay finite
    assert!(tree.fk_into(&q, &mut frames).is_ok());
    assert!(matches!(
        tree.fk_into(&q[..15], &mut frames),
        Err(Error::LengthMismatch {
            expected: 16,
            got: 15,
            ..
        })
    ));
    assert!(tree.fk_into(&q, &mut frames[1..]).is_err());
    let mut j = Matrix6xX::zeros(16);
    assert!(
        tree.jacobian_into(&frames, tree.link_count(), &mut j)
            .is_err()
    );
    assert!(
        tree.jacobian_into(&frames, 0, &mut Matrix6xX::zeros(3))
            .is_err()
    );
    // The root's frame has no joint above it: a zero Jacobian.
    tree.jacobian_into(&frames, 0, &mut j).unwrap();
    assert_eq!(j.norm(), 0.0);
}

#[test]
fn the_path_to_a_fingertip_has_the_fingers_joints() {
    let tree = load(SHARED[2].0);
    let chain = tree.chain("palm", "fftip").unwrap();
    let names: Vec<&str> = chain.variable_names().collect();
    assert_eq!(names, ["FFJ4", "FFJ3", "FFJ2", "FFJ1"]);
    assert!(tree.chain("fftip", "palm").is_err());
    assert!(tree.chain("palm", "nowhere").is_err());
}

/// Frames and Jacobians of Pinocchio 4.1 for the shared hands at seeded
/// joint vectors (`tests/data/hands/pinocchio_fixture.py` wrote them).
#[test]
fn frames_and_jacobians_match_pinocchio() {
    let text = std::fs::read_to_string(path("pinocchio_fixture.json")).unwrap();
    let fixture: serde_json::Value = serde_json::from_str(&text).unwrap();
    let floats = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    for (file, hand) in fixture.as_object().unwrap() {
        let tree = load(file);
        let names: Vec<&str> = hand["joint_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap())
            .collect();
        // The same joint order, so q and the Jacobian columns line up.
        assert_eq!(tree.variable_names().collect::<Vec<_>>(), names, "{file}");
        let n = tree.dof();
        let mut j = Matrix6xX::zeros(n);
        for sample in hand["samples"].as_array().unwrap() {
            let q = floats(&sample["q"]);
            let frames = tree.fk(&q).unwrap();
            for (link, want) in sample["frames"].as_object().unwrap() {
                let i = tree.link_index(link).unwrap();
                let (p, r, jac) = (floats(&want["p"]), floats(&want["R"]), floats(&want["J"]));
                let got = frames[i];
                let rot = got.rotation.to_rotation_matrix();
                for a in 0..3 {
                    assert!(
                        (got.translation.vector[a] - p[a]).abs() < 1e-12,
                        "{file} {link}"
                    );
                    for b in 0..3 {
                        assert!((rot[(a, b)] - r[3 * a + b]).abs() < 1e-12, "{file} {link}");
                    }
                }
                tree.jacobian_into(&frames, i, &mut j).unwrap();
                for a in 0..6 {
                    for c in 0..n {
                        assert!(
                            (j[(a, c)] - jac[a * n + c]).abs() < 1e-12,
                            "{file} {link} J[{a},{c}]"
                        );
                    }
                }
            }
        }
    }
}

const ARMS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/arms");

/// The shared arms' chains: FK and the Jacobian's pose, which run on the
/// joints turned to move about z, against the joints composed as
/// quaternions one by one (as the tree does, checked against Pinocchio on
/// the hands); the Jacobian against central differences.
#[test]
fn arm_chains_agree_with_their_trees_frame_by_frame() {
    let mut rng = SplitMix64::new(23);
    for (file, base, tip) in [
        ("panda/panda.urdf", "panda_link0", "panda_hand_tcp"),
        ("ur5/ur5_robot.urdf", "base_link", "tool0"),
        ("xarm7/xarm7.urdf", "link_base", "link_eef"),
    ] {
        let file = format!("{ARMS}/{file}");
        let chain = SerialChain::from_urdf_file(&file, base, tip).unwrap();
        let tree = KinematicTree::from_urdf_file(&file)
            .unwrap()
            .chain(base, tip);
        let tree = tree.unwrap();
        assert_eq!(chain.joints(), tree.joints(), "{file}");
        let limits = chain.variable_limits();
        let mut frames = vec![Isometry3::identity(); chain.joints().len()];
        let mut j = Matrix6xX::zeros(chain.dof());
        for _ in 0..50 {
            let q: Vec<f64> = limits
                .iter()
                .map(|&(lo, hi)| lo.max(-4.0) + (hi.min(4.0) - lo.max(-4.0)) * rng.uniform())
                .collect();
            let tool = chain.fk_frames_into(&q, &mut frames).unwrap();
            // The reference: each joint's origin, then its motion, composed
            // as quaternions.
            let mut t = *chain.base();
            for ((joint, frame), &v) in chain.joints().iter().zip(&frames).zip(&q) {
                t *= SerialChain::joint_transform(joint, v);
                assert!((frame.translation.vector - t.translation.vector).norm() < 1e-12);
                assert!(frame.rotation.angle_to(&t.rotation) < 1e-9, "{file}");
            }
            let want = t * chain.tool();
            assert!((tool.translation.vector - want.translation.vector).norm() < 1e-12);
            assert!(tool.rotation.angle_to(&want.rotation) < 1e-9, "{file}");
            for pose in [
                chain.fk(&q).unwrap(),
                chain.jacobian_into(&q, &mut j).unwrap(),
            ] {
                assert!((pose.translation.vector - want.translation.vector).norm() < 1e-12);
                assert!(pose.rotation.angle_to(&want.rotation) < 1e-9, "{file}");
            }
            let position = |x: &[f64], out: &mut [f64]| {
                out.copy_from_slice(chain.fk(x).unwrap().translation.vector.as_slice());
            };
            let numeric = phalanx_math::central_difference_jacobian(position, &q, 3).unwrap();
            // Angular rows: the tool's turn per unit of each joint.
            for c in 0..chain.dof() {
                let mut qp = q.clone();
                qp[c] += 1e-6;
                let turn = (chain.fk(&qp).unwrap().rotation * tool.rotation.inverse())
                    .scaled_axis()
                    / 1e-6;
                for r in 0..3 {
                    assert!((j[(r + 3, c)] - turn[r]).abs() < 1e-5, "{file} ({r}, {c})");
                }
            }
            for (c, column) in j.column_iter().enumerate() {
                for r in 0..3 {
                    assert!(
                        (column[r] - numeric[(r, c)]).abs() < 1e-6,
                        "{file} ({r}, {c})"
                    );
                }
            }
        }
    }
}
