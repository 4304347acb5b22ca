//! The retargeter on dex-retargeting's own configs and the shared hands:
//! configs load as they are, answers stay inside the URDF limits for any
//! input, the objective never ends above its warm start, and a frame that
//! is not finite holds the last answer.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use phalanx_kinematics::KinematicTree;
use phalanx_retarget::{
    Error, HandKeypoints, KEYPOINTS, RetargetConfig, RetargetStatus, Retargeter, SolveOptions, Task,
};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

const CONFIGS: [&str; 6] = [
    "allegro_hand_right",
    "allegro_hand_right_dexpilot",
    "leap_hand_right",
    "leap_hand_right_dexpilot",
    "shadow_hand_right",
    "shadow_hand_right_dexpilot",
];

fn data(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(file)
}

fn hands() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../kinematics/tests/data/hands")
}

fn config(name: &str) -> RetargetConfig {
    RetargetConfig::from_file(data(&format!("configs/{name}.yml")), &hands()).unwrap()
}

/// The first 30 frames of the shared sequence.
fn frames() -> Vec<HandKeypoints> {
    std::fs::read_to_string(data("human_hand_right_a.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .take(30)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            HandKeypoints::from_slice(&v).unwrap()
        })
        .collect()
}

/// The retargeter of config `name` without a deadline, so that a debug
/// build on a loaded machine still converges every frame (a test of
/// where the answer ends must not depend on the clock).
fn patient(name: &str) -> Retargeter {
    let options = SolveOptions {
        budget: None,
        ..SolveOptions::default()
    };
    Retargeter::new(&config(name))
        .unwrap()
        .with_options(options)
        .unwrap()
}

/// Every moving joint's position inside its URDF limits.
fn assert_inside(r: &Retargeter) {
    let mut q = vec![0.0; r.tree().joints().len()];
    r.joint_positions_into(&mut q).unwrap();
    for (v, j) in q.iter().zip(r.tree().joints()) {
        assert!(v.is_finite(), "{}", j.name);
        if let Some(l) = j.limits {
            let (lo, hi) = l.electrical();
            assert!(
                lo <= *v && *v <= hi,
                "{} = {v} outside [{lo}, {hi}]",
                j.name
            );
        }
    }
}

#[test]
fn dex_retargetings_own_configs_load_as_they_are() {
    let allegro = config("allegro_hand_right");
    assert_eq!(allegro.scaling, 1.6);
    assert_eq!(allegro.low_pass_alpha, Some(0.2));
    assert!(
        allegro
            .urdf_path
            .ends_with("allegro_hand/allegro_hand_right.urdf")
    );
    match &allegro.task {
        Task::Vector {
            origins,
            tasks,
            human,
        } => {
            assert_eq!(origins.len(), tasks.len());
            assert_eq!(human[0], (0, 4));
        }
        other => panic!("{other:?}"),
    }
    let shadow = config("shadow_hand_right_dexpilot");
    assert!(matches!(&shadow.task, Task::DexPilot { tips, .. } if tips.len() == 5));
    // DexPilot's own Huber width.
    assert_eq!(shadow.huber_delta, 0.03);
    for name in CONFIGS {
        Retargeter::new(&config(name)).unwrap();
    }
}

#[test]
fn every_frame_lowers_the_objective_and_stays_inside_the_limits() {
    let frames = frames();
    for name in CONFIGS {
        // Without a deadline: a debug build is tens of times slower.
        let options = SolveOptions {
            budget: None,
            ..SolveOptions::default()
        };
        let mut r = Retargeter::new(&config(name))
            .unwrap()
            .with_options(options)
            .unwrap();
        let mut converged = 0;
        for hand in &frames {
            let report = r.retarget(hand).unwrap();
            assert!(
                report.objective <= report.start_objective,
                "{name}: {report:?}"
            );
            assert!(report.objective.is_finite());
            converged += usize::from(report.status == RetargetStatus::Converged);
            assert_inside(&r);
        }
        assert!(
            converged >= frames.len() * 9 / 10,
            "{name}: {converged} converged"
        );
        // The answer is better than where the hand started (mid-limits).
        let mut fresh = Retargeter::new(&config(name)).unwrap();
        let start = fresh.variables().to_vec();
        let last = frames.last().unwrap();
        let at_start = fresh.objective(&start, last).unwrap();
        let answer = r.variables().to_vec();
        assert!(
            r.objective(&answer, last).unwrap() < at_start,
            "{name}: no better than the middle of the limits"
        );
    }
}

#[test]
fn a_lost_frame_holds_the_last_answer_and_is_counted() {
    let frames = frames();
    let mut r = Retargeter::new(&config("leap_hand_right")).unwrap();
    r.retarget(&frames[0]).unwrap();
    let before = r.variables().to_vec();
    for bad in [f64::NAN, f64::INFINITY, 1e308] {
        let mut values = [0.0; 3 * KEYPOINTS];
        values[13] = bad;
        let report = r
            .retarget(&HandKeypoints::from_slice(&values).unwrap())
            .unwrap();
        assert_eq!(report.status, RetargetStatus::Held);
        assert_eq!(r.variables(), before.as_slice());
    }
    assert_eq!(r.held(), 3);
}

#[test]
fn configs_naming_what_the_urdf_lacks_are_refused_by_name() {
    let text = std::fs::read_to_string(data("configs/allegro_hand_right.yml")).unwrap();
    let wrong = text.replace("link_3.0_tip", "link_3.0_tipp");
    let c = RetargetConfig::from_yaml_str(&wrong, &hands()).unwrap();
    match Retargeter::new(&c) {
        Err(Error::MissingLinks(links)) => assert_eq!(links, ["link_3.0_tipp"]),
        other => panic!("{other:?}"),
    }
    let missing_urdf = text.replace("allegro_hand_right.urdf", "nothing.urdf");
    let c = RetargetConfig::from_yaml_str(&missing_urdf, &hands()).unwrap();
    assert!(
        Retargeter::new(&c)
            .unwrap_err()
            .to_string()
            .contains("nothing.urdf")
    );
}

#[test]
fn hostile_configs_are_refused_with_the_key_named() {
    let base = std::fs::read_to_string(data("configs/leap_hand_right.yml")).unwrap();
    let cases = [
        (
            base.replace("scaling_factor", "scale"),
            "unknown field `scale`",
        ),
        (base.replace("type: vector", "type: vectors"), "vectors"),
        (base.replace("1.6", "-1.6"), "scaling_factor"),
        (base.replace("1.6", ".nan"), "scaling_factor"),
        (base.replace("[ 4, 8, 12, 16 ]", "[ 4, 8, 12, 21 ]"), "21"),
        (
            base.replace("[ 4, 8, 12, 16 ]", "[ 4, 8, 12 ]"),
            "must all agree",
        ),
        (
            base.clone() + "  add_dummy_free_joint: true\n",
            "free-floating",
        ),
        (base.clone() + "  has_joint_limits: false\n", "joint limits"),
        (base.clone() + "  ignore_mimic_joint: true\n", "mimic"),
        ("retargeting: [1, 2]".to_string(), "retargeting"),
        ("not: yaml: at: all".to_string(), "retargeting config"),
        ("a".repeat(70_000), "bytes"),
    ];
    for (text, want) in cases {
        let e = RetargetConfig::from_yaml_str(&text, &hands())
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{e} (wanted {want})");
    }
    // Aliases that would expand to billions of nodes are refused, not
    // expanded.
    let mut bomb = String::from(
        "retargeting:\n  type: vector\n  urdf_path: x\n  target_link_human_indices: [&a0 [1, 1]",
    );
    for k in 1..40 {
        bomb.push_str(&format!(", &a{k} [*a{}, *a{}]", k - 1, k - 1));
    }
    bomb.push_str("]\n");
    let e = RetargetConfig::from_yaml_str(&bomb, &hands())
        .unwrap_err()
        .to_string();
    assert!(e.contains("repetition limit"), "{e}");
}

/// Two fingers of one joint each and a third joint that mimics the
/// second (ratio −2), whose limits narrow what the second may do.
const MIMIC: &str = r#"<robot name="m">
  <link name="palm"/><link name="a"/><link name="a_tip"/><link name="b"/><link name="c"/><link name="c_tip"/>
  <joint name="ja" type="revolute"><parent link="palm"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="a_tip_joint" type="fixed"><parent link="a"/><child link="a_tip"/><origin xyz="0.1 0 0"/></joint>
  <joint name="jb" type="revolute"><parent link="palm"/><child link="b"/><origin xyz="0 0.02 0"/>
    <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="jc" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.05 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-0.8" upper="0.8" effort="1" velocity="1"/>
    <mimic joint="jb" multiplier="-2" offset="0"/></joint>
  <joint name="c_tip_joint" type="fixed"><parent link="c"/><child link="c_tip"/><origin xyz="0.05 0 0"/></joint>
</robot>"#;

fn mimic_retargeter() -> Retargeter {
    let yaml = "retargeting:\n  type: position\n  urdf_path: m.urdf\n  \
        target_link_names: [a_tip, c_tip]\n  target_link_human_indices: [[4, 8]]\n";
    let c = RetargetConfig::from_yaml_str(yaml, Path::new(".")).unwrap();
    Retargeter::with_tree(&c, KinematicTree::from_urdf_str(MIMIC).unwrap()).unwrap()
}

#[test]
fn mimic_joints_are_solved_once_and_kept_inside_their_own_limits() {
    let mut r = mimic_retargeter();
    assert_eq!(r.tree().dof(), 2);
    // Ask for a c_tip that needs jb far beyond what jc's limits allow
    // (|jb| ≤ 0.4 keeps |jc| = 2|jb| ≤ 0.8).
    let mut values = [0.0; 3 * KEYPOINTS];
    (values[12], values[13]) = (0.0, 0.12); // thumb tip: a_tip target
    (values[24], values[25]) = (-0.05, 0.1); // index tip: c_tip target
    let hand = HandKeypoints::from_slice(&values).unwrap();
    for _ in 0..5 {
        r.retarget(&hand).unwrap();
        assert_inside(&r);
    }
    let mut q = [0.0; 3];
    r.joint_positions_into(&mut q).unwrap();
    // The mimic follows its master exactly.
    assert!((q[2] + 2.0 * q[1]).abs() < 1e-12, "{q:?}");
    assert!(q[1].abs() <= 0.4 + 1e-12, "{q:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any keypoints (NaN, ±inf, 1e308, all equal, mirrored): an answer
    /// inside every limit, finite, or the last answer held.
    #[test]
    fn no_input_moves_a_joint_outside_its_limits(
        values in proptest::collection::vec(phalanx_testkit::hostile_f64(), 3 * KEYPOINTS),
        mirror in any::<bool>(),
        equal in any::<bool>(),
    ) {
        let mut values = values;
        if equal {
            let v = values[0];
            values.iter_mut().for_each(|x| *x = v);
        }
        if mirror {
            values.iter_mut().step_by(3).for_each(|x| *x = -*x);
        }
        let hand = HandKeypoints::from_slice(&values).unwrap();
        let mut r = mimic_retargeter();
        let report = r.retarget(&hand).unwrap();
        prop_assert!(report.status == RetargetStatus::Held || report.objective <= report.start_objective);
        assert_inside(&r);
        let mut allegro = Retargeter::new(&config("allegro_hand_right_dexpilot")).unwrap();
        allegro.retarget(&hand).unwrap();
        assert_inside(&allegro);
    }
}

/// A planar finger of two 10 cm links on a palm, its tip link at the end.
const TWO_LINK_FINGER: &str = r#"<robot name="finger"><link name="palm"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-0.2" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.1 0 0"/></joint></robot>"#;

/// A frame whose index tip (keypoint 8) is at `(x, y)` from the wrist.
fn index_tip_at(x: f64, y: f64) -> HandKeypoints {
    let mut row = [0.0; 3 * KEYPOINTS];
    (row[24], row[25]) = (x, y);
    HandKeypoints::from_slice(&row).unwrap()
}

#[test]
fn a_straight_finger_bends_to_the_side_that_reaches() {
    let yaml = "retargeting:\n  type: vector\n  urdf_path: f.urdf\n  \
        target_origin_link_names: [palm]\n  target_task_link_names: [tip]\n  \
        target_link_human_indices: [[0], [8]]\n";
    let config = RetargetConfig::from_yaml_str(yaml, ".".as_ref()).unwrap();
    let tree = KinematicTree::from_urdf_str(TWO_LINK_FINGER).unwrap();
    let mut r = Retargeter::with_tree(&config, tree).unwrap();
    // Straighten the finger out along x, reaching for a point past it.
    for _ in 0..40 {
        r.retarget(&index_tip_at(0.3, 0.0)).unwrap();
    }
    assert!(r.variables()[1].abs() < 1e-2, "{:?}", r.variables());
    // The tip now comes in to 15 cm, a little to -y: to first order only
    // bending j2 toward -y helps, but that side stops at -0.2 rad, 19.9 cm
    // out. Only the other side (j2 ≈ 1.45 rad) reaches.
    let target = index_tip_at(0.15 * 0.05f64.cos(), -0.15 * 0.05f64.sin());
    for _ in 0..40 {
        r.retarget(&target).unwrap();
    }
    let q = r.variables();
    assert!(q[1] > 1.3, "j2 = {} rad", q[1]);
    let frames = r.tree().fk(q).unwrap();
    let tip = frames[r.tree().link_index("tip").unwrap()]
        .translation
        .vector;
    let reach = (tip.x - 0.15 * 0.05f64.cos()).hypot(tip.y + 0.15 * 0.05f64.sin());
    assert!(reach < 2e-3, "tip {reach} m from its target");
    // The task error is the tip's distance from the target, the tip worked
    // out by hand from the two angles.
    let (a, b) = (q[0], q[0] + q[1]);
    let tip = (0.1 * (a.cos() + b.cos()), 0.1 * (a.sin() + b.sin()));
    let elsewhere = index_tip_at(0.05, 0.12);
    let expected = (tip.0 - 0.05).hypot(tip.1 - 0.12);
    assert!(expected > 0.05);
    assert!((r.task_error(&elsewhere).unwrap() - expected).abs() < 1e-12);
    assert!(r.task_error(&index_tip_at(f64::NAN, 0.0)).is_err());
}

/// A rotation and translation from three angles and a shift.
fn rigid(rx: f64, ry: f64, rz: f64, t: [f64; 3]) -> phalanx_math::na::Isometry3<f64> {
    use phalanx_math::na::{Isometry3, Translation3, UnitQuaternion};
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_euler_angles(rx, ry, rz),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The shared sequence is in the hand frame already: seen from any
    /// camera pose it comes back as it was, and its mirror image as a
    /// left hand comes back mirrored.
    #[test]
    fn camera_keypoints_come_back_in_the_hand_frame(
        k in 0usize..30,
        rx in -3.1f64..3.1, ry in -1.5f64..1.5, rz in -3.1f64..3.1,
        t in proptest::array::uniform3(-2.0f64..2.0),
    ) {
        use phalanx_math::na::Vector3;
        use phalanx_retarget::Handedness;
        let hand = frames()[k];
        let camera = rigid(rx, ry, rz, t);
        let seen: [Vector3<f64>; KEYPOINTS] = core::array::from_fn(|i| camera * phalanx_math::na::Point3::from(hand.point(i))).map(|p| p.coords);
        let back = HandKeypoints::from_camera(&seen, Handedness::Right).unwrap();
        // The sequence was computed in single precision.
        for i in 0..KEYPOINTS {
            prop_assert!((back.point(i) - hand.point(i)).norm() < 1e-5, "keypoint {i}");
        }
        let mirror = |p: Vector3<f64>| Vector3::new(p.x, -p.y, p.z);
        let left: [Vector3<f64>; KEYPOINTS] = core::array::from_fn(|i| camera * phalanx_math::na::Point3::from(mirror(hand.point(i)))).map(|p| p.coords);
        let back = HandKeypoints::from_camera(&left, Handedness::Left).unwrap();
        for i in 0..KEYPOINTS {
            prop_assert!((back.point(i) - mirror(hand.point(i))).norm() < 1e-5, "keypoint {i}");
        }
    }
}

#[test]
fn camera_keypoints_without_a_palm_plane_are_refused() {
    use phalanx_math::na::Vector3;
    use phalanx_retarget::Handedness;
    let hand = frames()[0];
    let mut points: [Vector3<f64>; KEYPOINTS] = *hand.points();
    points[3].y = f64::NAN;
    let err = HandKeypoints::from_camera(&points, Handedness::Right).unwrap_err();
    assert!(err.to_string().contains("camera keypoint"), "{err}");
    // The index knuckle on the line from the wrist to the middle knuckle.
    let mut points: [Vector3<f64>; KEYPOINTS] = *hand.points();
    points[5] = points[9] * 0.5;
    let err = HandKeypoints::from_camera(&points, Handedness::Right).unwrap_err();
    assert!(err.to_string().contains("span a plane"), "{err}");
    points[5].y = 1e308;
    assert!(HandKeypoints::from_camera(&points, Handedness::Left).is_err());
}

/// The skeleton's default bones are the shared sequence's mean bones,
/// measured here from the keypoints themselves.
#[test]
fn the_adult_skeleton_has_the_shared_hands_bones() {
    use phalanx_math::Finger;
    use phalanx_retarget::HandSkeleton;
    let text = std::fs::read_to_string(data("human_hand_right_a.csv")).unwrap();
    let all: Vec<HandKeypoints> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            HandKeypoints::from_slice(&v).unwrap()
        })
        .collect();
    let adult = HandSkeleton::adult();
    for (k, finger) in [
        Finger::Thumb,
        Finger::Index,
        Finger::Middle,
        Finger::Ring,
        Finger::Little,
    ]
    .into_iter()
    .enumerate()
    {
        let first = 1 + 4 * k;
        let digit = adult.digits()[finger];
        let base: phalanx_math::na::Vector3<f64> = all
            .iter()
            .map(|h| h.point(first))
            .sum::<phalanx_math::na::Vector3<f64>>()
            / all.len() as f64;
        assert!((digit.base - base).norm() < 1e-3, "{finger} base");
        for b in 0..3 {
            let mean = all
                .iter()
                .map(|h| (h.point(first + b + 1) - h.point(first + b)).norm())
                .sum::<f64>()
                / all.len() as f64;
            assert!(
                (digit.bones[b] - mean).abs() < 5e-4,
                "{finger} bone {b}: {mean}"
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the angles, hostile ones included, the skeleton's bones
    /// keep their lengths and its keypoints stay finite.
    #[test]
    fn skeleton_bones_keep_their_lengths_at_any_angle(
        angles in proptest::collection::vec(
            prop_oneof![-4.0f64..4.0, Just(1e308), Just(-1e308), Just(1e-300)], 20),
        scale in 0.5f64..1.5,
    ) {
        use phalanx_math::{Finger, Hand};
        use phalanx_retarget::{DigitAngles, HandSkeleton};
        let skeleton = HandSkeleton::adult().scaled(scale).unwrap();
        let fingers = [Finger::Thumb, Finger::Index, Finger::Middle, Finger::Ring, Finger::Little];
        let pose = Hand::from_fn(|f| {
            let k = 4 * fingers.iter().position(|&g| g == f).unwrap();
            DigitAngles { flexion: [angles[k], angles[k + 1], angles[k + 2]], spread: angles[k + 3] }
        });
        let hand = skeleton.keypoints(&pose).unwrap();
        prop_assert!(hand.is_finite());
        for (k, &f) in fingers.iter().enumerate() {
            let d = skeleton.digits()[f];
            let first = 1 + 4 * k;
            prop_assert!((hand.point(first) - d.base).norm() < 1e-12);
            for b in 0..3 {
                let length = (hand.point(first + b + 1) - hand.point(first + b)).norm();
                prop_assert!((length - d.bones[b]).abs() < 1e-12, "{f} bone {b}");
            }
        }
    }
}

#[test]
fn a_glove_curling_its_fingers_closes_the_allegro_hand() {
    use phalanx_math::{Finger, Hand};
    use phalanx_retarget::{DigitAngles, HandSkeleton};
    let skeleton = HandSkeleton::adult();
    let mut allegro = patient("allegro_hand_right");
    let names: Vec<String> = allegro.tree().joint_names().map(str::to_string).collect();
    // The sum of the finger joints that bend (all but each finger's
    // first, sideways joint and the thumb's).
    let bend = |r: &Retargeter| -> f64 {
        let mut q = vec![0.0; names.len()];
        r.joint_positions_into(&mut q).unwrap();
        names
            .iter()
            .zip(&q)
            .filter(|(n, _)| {
                [
                    "joint_1.0",
                    "joint_2.0",
                    "joint_5.0",
                    "joint_6.0",
                    "joint_9.0",
                    "joint_10.0",
                ]
                .contains(&n.as_str())
            })
            .map(|(_, v)| v)
            .sum()
    };
    for curl in [0.0, 0.6] {
        let hand = skeleton
            .keypoints(&Hand::from_fn(|f| {
                DigitAngles::curled(f, if f == Finger::Thumb { 0.0 } else { curl })
            }))
            .unwrap();
        for _ in 0..10 {
            allegro.retarget(&hand).unwrap();
        }
        assert_inside(&allegro);
        if curl == 0.0 {
            assert!(bend(&allegro) < 0.6, "open: {}", bend(&allegro));
        } else {
            assert!(bend(&allegro) > 2.0, "curled: {}", bend(&allegro));
        }
    }
    // A lost glove channel is an error naming the digit, not a NaN hand.
    let mut pose = Hand::splat(DigitAngles::default());
    pose[Finger::Ring].flexion[1] = f64::NAN;
    let err = skeleton.keypoints(&pose).unwrap_err();
    assert!(err.to_string().contains("digit angles"), "{err}");
}

#[test]
fn skeletons_with_impossible_bones_are_refused_by_name() {
    use phalanx_math::Finger;
    use phalanx_retarget::HandSkeleton;
    let adult = HandSkeleton::adult();
    let mut digits = *adult.digits();
    digits[Finger::Ring].bones[2] = 0.0;
    let err = HandSkeleton::new(digits).unwrap_err().to_string();
    assert!(err.contains("ring bone"), "{err}");
    let mut digits = *adult.digits();
    digits[Finger::Thumb].direction.x = 0.5;
    let err = HandSkeleton::new(digits).unwrap_err().to_string();
    assert!(err.contains("thumb direction"), "{err}");
    let mut digits = *adult.digits();
    digits[Finger::Index].base.y = f64::INFINITY;
    assert!(HandSkeleton::new(digits).is_err());
    for bad in [0.0, -1.0, f64::NAN, 1e308] {
        assert!(adult.scaled(bad).is_err(), "{bad}");
    }
    assert!(adult.scaled(3.5).is_err());
    let big = adult.scaled(1.2).unwrap();
    assert!((big.digits()[Finger::Middle].bones[0] - 1.2 * 0.0383).abs() < 1e-12);
    let base = adult.digits()[Finger::Ring].base;
    assert!((big.digits()[Finger::Ring].base - 1.2 * base).norm() < 1e-12);
}

/// One Euro on the output: a sudden fist reaches the hand part of the way
/// on its first frame and all the way once the hand rests, inside the
/// limits throughout; unfiltered it arrives at once.
#[test]
fn a_one_euro_output_filter_smooths_a_jump_inside_the_limits() {
    use phalanx_math::{Finger, Hand};
    use phalanx_retarget::{DigitAngles, HandSkeleton};
    use phalanx_sensors::OneEuro;
    let skeleton = HandSkeleton::adult();
    let open = skeleton
        .keypoints(&Hand::splat(DigitAngles::default()))
        .unwrap();
    let fist = skeleton
        .keypoints(&Hand::from_fn(|f| {
            DigitAngles::curled(f, if f == Finger::Thumb { 0.0 } else { 0.7 })
        }))
        .unwrap();
    let plain = patient("allegro_hand_right");
    let filter = OneEuro::new(30.0, 1.0, 0.0, 1.0).unwrap();
    let smooth = plain.clone().with_one_euro(filter);
    let n = plain.tree().joints().len();
    let positions = |r: &Retargeter| {
        let mut q = vec![0.0; n];
        r.joint_positions_into(&mut q).unwrap();
        q
    };
    let (mut plain, mut smooth) = (plain, smooth);
    for _ in 0..30 {
        plain.retarget(&open).unwrap();
        smooth.retarget(&open).unwrap();
    }
    let before = positions(&plain);
    plain.retarget(&fist).unwrap();
    smooth.retarget(&fist).unwrap();
    let (jumped, eased) = (positions(&plain), positions(&smooth));
    // The joint that moved most unfiltered: the filter moved it a part.
    let k = (0..n)
        .max_by(|&a, &b| {
            (jumped[a] - before[a])
                .abs()
                .total_cmp(&(jumped[b] - before[b]).abs())
        })
        .unwrap();
    let full = jumped[k] - before[k];
    assert!(full.abs() > 0.3, "{full}");
    let part = (eased[k] - before[k]) / full;
    assert!(part > 0.05 && part < 0.5, "{part}");
    for _ in 0..150 {
        plain.retarget(&fist).unwrap();
        smooth.retarget(&fist).unwrap();
        assert_inside(&smooth);
    }
    let (rest, eased) = (positions(&plain), positions(&smooth));
    assert!(
        (rest[k] - eased[k]).abs() < 1e-2,
        "{} vs {}",
        rest[k],
        eased[k]
    );
}

/// A glove mapping's finger outputs as keypoints: clamped to their
/// ranges, and a short or non-finite frame is a lost one.
#[test]
fn a_glove_mappings_outputs_curl_the_skeleton() {
    use phalanx_retarget::{GloveHand, HandSkeleton};
    let mapping = phalanx_glove::presets::inmoov::mapping();
    let glove = GloveHand::new(&mapping, HandSkeleton::adult()).unwrap();
    assert!(glove.open_fingers().is_empty());
    let highs: Vec<f64> = mapping
        .outputs()
        .iter()
        .map(|o| o.limits().electrical().1)
        .collect();
    let fist = glove.keypoints(&highs);
    assert!(fist.is_finite());
    let past: Vec<f64> = highs.iter().map(|h| h + 1e308).collect();
    assert_eq!(glove.keypoints(&past), fist);
    let mut lost = highs.clone();
    lost[2] = f64::NAN;
    assert!(!glove.keypoints(&lost).is_finite());
    assert!(!glove.keypoints(&highs[..4]).is_finite());
    // Half way is neither end.
    let lows: Vec<f64> = mapping
        .outputs()
        .iter()
        .map(|o| o.limits().electrical().0)
        .collect();
    let half: Vec<f64> = lows
        .iter()
        .zip(&highs)
        .map(|(l, h)| 0.5 * (l + h))
        .collect();
    let (open, mid) = (glove.keypoints(&lows), glove.keypoints(&half));
    let z = |h: &HandKeypoints| h.point(8).z;
    assert!(
        z(&fist) < z(&mid) && z(&mid) < z(&open),
        "{} {} {}",
        z(&fist),
        z(&mid),
        z(&open)
    );
}

/// TELESAR V's joints carry no finger marks: named outputs read as
/// curls, each from the low end of its range (open) to the high end (a
/// fist), exactly as `DigitAngles::curled` has them.
#[test]
fn named_outputs_curl_the_skeleton_over_their_ranges() {
    use phalanx_glove::presets::telesar::FLEXION_OF_FINGER;
    use phalanx_glove::{HandMapping, OutputSource, OutputSpec};
    use phalanx_math::{Deg, Finger, Hand};
    use phalanx_retarget::{DigitAngles, GloveHand, HandSkeleton};
    let mapping = phalanx_glove::presets::telesar::mapping();
    // By default, the flexion joints of the fingers.
    let flexions =
        GloveHand::from_outputs(&mapping, FLEXION_OF_FINGER.map(Some), HandSkeleton::adult());
    assert_eq!(
        GloveHand::new(&mapping, HandSkeleton::adult()).unwrap(),
        flexions.unwrap()
    );
    // A mapping with neither finger marks nor TELESAR's joints curls
    // nothing, and says so.
    let held = OutputSpec::new(
        "wrist",
        OutputSource::Fixed(0.0),
        phalanx_math::Limits::new((Deg(-10.0), Deg(10.0)), (Deg(-10.0), Deg(10.0))).unwrap(),
        Deg(0.0),
    )
    .unwrap();
    let none = HandMapping::new(None, None, vec![held]).unwrap();
    let e = GloveHand::new(&none, HandSkeleton::adult()).unwrap_err();
    assert!(e.to_string().contains("curls a finger"), "{e}");
    // The knuckles (-40° to 85°), so that the low end is not zero; the
    // thumb left open.
    let names = [None, Some("J8"), Some("J11"), Some("J14"), Some("J16")];
    let glove = GloveHand::from_outputs(&mapping, names, HandSkeleton::adult()).unwrap();
    assert_eq!(glove.open_fingers(), [Finger::Thumb]);
    let skeleton = HandSkeleton::adult();
    let at = |fraction: f64| -> Vec<f64> {
        mapping
            .outputs()
            .iter()
            .map(|o| {
                let (lo, hi) = o.limits().electrical();
                lo + fraction * (hi - lo)
            })
            .collect()
    };
    for fraction in [0.0, 0.25, 1.0] {
        let expected = skeleton
            .keypoints(&Hand::from_fn(|f| {
                DigitAngles::curled(f, if f == Finger::Thumb { 0.0 } else { fraction })
            }))
            .unwrap();
        let got = glove.keypoints(&at(fraction));
        for k in 0..KEYPOINTS {
            assert!(
                (got.point(k) - expected.point(k)).norm() < 1e-12,
                "{fraction}: keypoint {k}"
            );
        }
    }
    let err = GloveHand::from_outputs(&mapping, [Some("J99"), None, None, None, None], skeleton)
        .unwrap_err()
        .to_string();
    assert!(err.contains("J99") && err.contains("thumb"), "{err}");
    // The thumb's typical ranges: 15°, 55° and 80° at a full curl.
    let thumb = DigitAngles::curled(Finger::Thumb, 1.0).flexion;
    for (got, deg) in thumb.iter().zip([15.0f64, 55.0, 80.0]) {
        assert!((got - deg.to_radians()).abs() < 1e-3, "{got}");
    }
    let index = DigitAngles::curled(Finger::Index, 1.0).flexion;
    for (got, deg) in index.iter().zip([90.0f64, 100.0, 80.0]) {
        assert!((got - deg.to_radians()).abs() < 1e-3, "{got}");
    }
}

/// Spread and abduction turn the right way: a finger spread positive
/// toward the thumb (+y), the thumb's abduction out of the palm (+x), its
/// flexion across the palm (−y).
#[test]
fn digits_spread_and_curl_the_way_their_angles_say() {
    use phalanx_math::{Finger, Hand};
    use phalanx_retarget::{DigitAngles, HandSkeleton, TIPS};
    let skeleton = HandSkeleton::adult();
    let at = |finger: Finger, angles: DigitAngles| {
        let mut pose = Hand::splat(DigitAngles::default());
        pose[finger] = angles;
        skeleton.keypoints(&pose).unwrap()
    };
    let rest = at(Finger::Index, DigitAngles::default());
    let spread = |spread| DigitAngles {
        spread,
        ..DigitAngles::default()
    };
    assert!(at(Finger::Index, spread(0.2)).point(TIPS[1]).y > rest.point(TIPS[1]).y + 0.01);
    assert!(at(Finger::Little, spread(-0.2)).point(TIPS[4]).y < rest.point(TIPS[4]).y - 0.01);
    let thumb = rest.point(TIPS[0]);
    assert!(at(Finger::Thumb, spread(0.5)).point(TIPS[0]).x > thumb.x + 0.03);
    let flexed = DigitAngles {
        flexion: [0.5, 0.0, 0.0],
        spread: 0.0,
    };
    assert!(at(Finger::Thumb, flexed).point(TIPS[0]).y < thumb.y - 0.02);
}

/// The task error of dex-retargeting's own answers for the first 30
/// frames of Allegro DexPilot (its `retarget()`, low-pass off), scored
/// here as Pinocchio scores them: `dex_peer.py score` gives 26.865273097
/// mm for these answers (its print widened to nine decimals). This checks
/// DexPilot's vectors, their human keypoints and the scaling.
#[test]
fn the_task_error_of_dex_retargetings_answers_is_its_peers_score() {
    let text = std::fs::read_to_string(data("dex_allegro_dexpilot_30.csv")).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let mut r = Retargeter::new(&config("allegro_hand_right_dexpilot")).unwrap();
    let variables: Vec<String> = r.tree().variable_names().map(str::to_string).collect();
    let frames = frames();
    let mut total = 0.0;
    for (row, hand) in lines.zip(&frames) {
        let values: Vec<f64> = row.split(',').map(|v| v.parse().unwrap()).collect();
        let q: Vec<f64> = variables
            .iter()
            .map(|v| values[names.iter().position(|n| n == v).unwrap()])
            .collect();
        total += r.task_error_of(&q, hand).unwrap();
    }
    let mean_mm = 1e3 * total / frames.len() as f64;
    assert!((mean_mm - 26.865273097).abs() < 1e-6, "{mean_mm} mm");
}

/// A config naming the joints to solve moves those only; the others stay
/// at zero (inside their limits), and the first answer starts from the
/// middle of the solved joints' limits, as dex-retargeting's does.
#[test]
fn only_the_target_joints_are_solved() {
    let yaml = std::fs::read_to_string(data("configs/allegro_hand_right.yml"))
        .unwrap()
        .replace(
            "  type: vector\n",
            "  type: vector\n  target_joint_names: [joint_1.0, joint_2.0, joint_13.0]\n",
        );
    let c = RetargetConfig::from_yaml_str(&yaml, &hands()).unwrap();
    let mut r = Retargeter::new(&c).unwrap();
    let names: Vec<String> = r.tree().variable_names().map(str::to_string).collect();
    let limits = r.tree().variable_limits();
    for (k, n) in names.iter().enumerate() {
        let (lo, hi) = limits[k].unwrap().electrical();
        let start = r.variables()[k];
        if ["joint_1.0", "joint_2.0", "joint_13.0"].contains(&n.as_str()) {
            assert!(
                (start - 0.5 * (lo + hi)).abs() < 1e-12,
                "{n} starts at {start}"
            );
        } else {
            assert_eq!(start, 0.0f64.clamp(lo, hi), "{n}");
        }
    }
    let before = r.variables().to_vec();
    for hand in &frames() {
        r.retarget(hand).unwrap();
    }
    for (k, n) in names.iter().enumerate() {
        let moved = r.variables()[k] != before[k];
        assert_eq!(
            moved,
            ["joint_1.0", "joint_2.0", "joint_13.0"].contains(&n.as_str()),
            "{n}"
        );
    }
    let missing = yaml.replace("joint_13.0]", "joint_99]");
    let err = Retargeter::new(&RetargetConfig::from_yaml_str(&missing, &hands()).unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("joint_99") && !err.contains("joint_1.0"),
        "{err}"
    );
}

/// A Gauss–Newton solver, not a gradient one: on the first 30 shared
/// frames, warm-started frame to frame, it converges in few iterations (a
/// count, not a clock). A wrong curvature or damping still converges,
/// but takes many times more.
#[test]
fn frames_converge_in_few_iterations() {
    for (name, most) in [
        ("allegro_hand_right_dexpilot", 12.0),
        ("shadow_hand_right", 7.5),
    ] {
        let mut r = patient(name);
        let frames = frames();
        let mut iterations = 0;
        for hand in &frames {
            let report = r.retarget(hand).unwrap();
            assert_eq!(report.status, RetargetStatus::Converged, "{name}");
            iterations += report.iterations;
        }
        let mean = iterations as f64 / frames.len() as f64;
        eprintln!("{name}: {mean} iterations a frame");
        assert!(mean <= most, "{name}: {mean} iterations a frame");
    }
}

/// The two-link finger under a position objective: its tip goes to the
/// keypoint itself, not along a vector from the palm.
#[test]
fn a_position_objective_puts_the_tip_on_the_keypoint() {
    let yaml = "retargeting:\n  type: position\n  urdf_path: f.urdf\n  \
        target_link_names: [tip]\n  target_link_human_indices: [8]\n";
    let config = RetargetConfig::from_yaml_str(yaml, ".".as_ref()).unwrap();
    let tree = KinematicTree::from_urdf_str(TWO_LINK_FINGER).unwrap();
    let mut r = Retargeter::with_tree(&config, tree).unwrap();
    // Worked by hand: j1 = 0.3, j2 = 0.6 puts the tip at
    // 0.1 (cos 0.3 + cos 0.9, sin 0.3 + sin 0.9).
    let (x, y) = (
        0.1 * (0.3f64.cos() + 0.9f64.cos()),
        0.1 * (0.3f64.sin() + 0.9f64.sin()),
    );
    let target = index_tip_at(x, y);
    // Before any frame the error is the start pose's tip's distance from
    // the target.
    let q0 = r.variables().to_vec();
    let (a, b) = (q0[0], q0[0] + q0[1]);
    let start = (0.1 * (a.cos() + b.cos()) - x).hypot(0.1 * (a.sin() + b.sin()) - y);
    assert!(start > 0.01, "{q0:?}");
    assert!((r.task_error(&target).unwrap() - start).abs() < 1e-12);
    // The objective at (0.3, 0.6): the tip is on the target in x and y, the
    // keypoint 1 cm above the palm's plane in z: a Huber loss (δ = 2 cm) per
    // coordinate, averaged over the three, plus the pull toward the start.
    let mut lifted = [0.0; 3 * KEYPOINTS];
    (lifted[24], lifted[25], lifted[26]) = (x, y, 0.01);
    let lifted = HandKeypoints::from_slice(&lifted).unwrap();
    let pull = 4e-3 * ((0.3 - q0[0]).powi(2) + (0.6 - q0[1]).powi(2));
    let expected = (0.5 * 0.01f64.powi(2) / 0.02) / 3.0 + pull;
    let got = r.objective(&[0.3, 0.6], &lifted).unwrap();
    assert!((got - expected).abs() < 1e-12, "{got} against {expected}");
    for _ in 0..40 {
        r.retarget(&target).unwrap();
    }
    let q = r.variables();
    assert!(
        (q[0] - 0.3).abs() < 1e-3 && (q[1] - 0.6).abs() < 1e-3,
        "{q:?}"
    );
    assert!(r.task_error(&target).unwrap() < 1e-4);
}

#[test]
fn the_low_pass_mixes_each_answer_into_the_last_output() {
    let plain = patient("allegro_hand_right");
    for alpha in [0.0, -0.1, 1.5, f64::NAN] {
        assert!(plain.clone().with_low_pass(alpha).is_err(), "{alpha}");
    }
    assert!(plain.clone().with_low_pass(1.0).is_ok());
    let alpha = 0.25;
    let mut smooth = plain.clone().with_low_pass(alpha).unwrap();
    let mut plain = plain;
    let n = plain.tree().joints().len();
    let (mut x, mut y, mut expected) = (vec![0.0; n], vec![0.0; n], Vec::new());
    for (k, hand) in frames().iter().take(10).enumerate() {
        plain.retarget(hand).unwrap();
        smooth.retarget(hand).unwrap();
        plain.joint_positions_into(&mut x).unwrap();
        smooth.joint_positions_into(&mut y).unwrap();
        if k == 0 {
            expected = x.clone();
        } else {
            for (e, xi) in expected.iter_mut().zip(&x) {
                *e += alpha * (xi - *e);
            }
        }
        for (e, yi) in expected.iter().zip(&y) {
            assert!((e - yi).abs() < 1e-12, "frame {k}: {yi}, not {e}");
        }
    }
    assert!(x.iter().zip(&y).any(|(a, b)| (a - b).abs() > 1e-3));
}

/// DexPilot's pinch, with its hysteresis: a human thumb within 3 cm of
/// the index pulls the robot's tips together; between 3 and 5 cm the pinch
/// holds if it was on and stays off if it was off; past 5 cm it lets go.
#[test]
fn dexpilot_pinches_below_the_project_distance_and_lets_go_past_the_escape() {
    let base = frames()[0];
    // The human thumb tip `gap` from the index tip, across the palm (y).
    let at = |gap: f64| {
        let mut p = *base.points();
        p[4] = p[8] + phalanx_math::na::Vector3::new(0.0, gap, 0.0);
        HandKeypoints::from_points(p)
    };
    let robot_gap = |r: &mut Retargeter, gap: f64| {
        for _ in 0..25 {
            r.retarget(&at(gap)).unwrap();
        }
        let frames = r.tree().fk(r.variables()).unwrap();
        let tip = |name: &str| {
            frames[r.tree().link_index(name).unwrap()]
                .translation
                .vector
        };
        (tip("link_15.0_tip") - tip("link_3.0_tip")).norm()
    };
    let mut from_pinch = patient("allegro_hand_right_dexpilot");
    let pinched = robot_gap(&mut from_pinch, 0.01);
    let held = robot_gap(&mut from_pinch, 0.04);
    let released = robot_gap(&mut from_pinch, 0.07);
    let mut from_apart = patient("allegro_hand_right_dexpilot");
    robot_gap(&mut from_apart, 0.07);
    let never = robot_gap(&mut from_apart, 0.04);
    assert!(pinched < 0.005, "pinching: tips {pinched} m apart");
    assert!(held < 0.005, "held at 4 cm: tips {held} m apart");
    // Let go, the robot's gap follows the human's, scaled by 1.6.
    assert!(released > 0.08, "released at 7 cm: {released} m");
    assert!(never > 0.05, "never pinched at 4 cm: {never} m");
}

/// DexPilot's objective worked out from its definition (dex-retargeting's
/// DexPilot optimizer) on a frame where the thumb pinches the index and
/// the middle finger, and those two are within 3 cm of each other: thumb
/// pairs under 3 cm pulled to 0.1 mm at weight 200, the finger pair to
/// 3 cm at 400, the rest at 1 along 1.6 × the human vector, the wrist
/// vectors at 10 (the vector count), each term's Huber loss (δ = 3 cm)
/// over the 10 vectors, and the pull toward the start at 4e-3.
#[test]
fn dexpilots_objective_is_its_definitions() {
    use phalanx_math::na::Vector3;
    let mut p = *frames()[0].points();
    p[4] = p[8] + Vector3::new(0.0, 0.01, 0.0);
    p[12] = p[8] + Vector3::new(0.0, 0.02, 0.0);
    let hand = HandKeypoints::from_points(p);
    let mut r = patient("allegro_hand_right_dexpilot");
    let start = r.variables().to_vec();
    let q: Vec<f64> = start
        .iter()
        .enumerate()
        .map(|(i, v)| v + 0.05 * ((i % 3) as f64 - 1.0))
        .collect();
    let frames = r.tree().fk(&q).unwrap();
    let link = |name: &str| {
        frames[r.tree().link_index(name).unwrap()]
            .translation
            .vector
    };
    // Wrist, then the tips thumb to ring, and their keypoints.
    let robot = [
        "wrist",
        "link_15.0_tip",
        "link_3.0_tip",
        "link_7.0_tip",
        "link_11.0_tip",
    ]
    .map(link);
    let human = [0, 4, 8, 12, 16].map(|k| p[k]);
    let mut vectors = Vec::new(); // (task, origin): task − origin
    for i in 1..4 {
        for j in i + 1..=4 {
            vectors.push((i, j));
        }
    }
    vectors.extend((1..=4).map(|i| (i, 0)));
    assert_eq!(vectors.len(), 10);
    let h = |(t, o): (usize, usize)| human[t] - human[o];
    let thumb_pinch: Vec<bool> = (0..3).map(|k| h(vectors[k]).norm() < 0.03).collect();
    assert_eq!(thumb_pinch, [true, true, false], "the frame is as designed");
    let huber = |x: f64| {
        if x < 0.03 {
            0.5 * x * x / 0.03
        } else {
            x - 0.015
        }
    };
    let mut expected = 0.0;
    for (k, &(t, o)) in vectors.iter().enumerate() {
        let v = h((t, o));
        let (target, weight) = match k {
            0..=2 if thumb_pinch[k] => (v / (v.norm() + 1e-6) * 1e-4, 200.0),
            // Index–middle: both pinch the thumb, 2 cm apart.
            3 => (v / (v.norm() + 1e-6) * 3e-2, 400.0),
            0..=5 => (1.6 * v, 1.0),
            _ => (1.6 * v, 10.0),
        };
        expected += weight / 10.0 * huber((robot[t] - robot[o] - target).norm());
    }
    expected += 4e-3
        * q.iter()
            .zip(&start)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>();
    let got = r.objective(&q, &hand).unwrap();
    assert!(
        (got - expected).abs() < 1e-12 * expected.max(1.0),
        "{got} against {expected}"
    );
}
