//! soft hand vision: the body of the `soft_hand_vision` example and of
//! `paper_systems`. The pipeline of section IV-B/C of
//! the soft-hand paper on a synthetic table top: hand–eye calibration
//! of the in-hand camera (Eq. 21), two views placed by Eq. (22), merged
//! by features and RANSAC then ICP (Eq. 23), the table removed by RANSAC,
//! objects segmented by DBSCAN (ε = 0.025 m, 225 points), a box per
//! object, and the grasp of section IV-C from each box.

use crate::common::{Chart, Options, Series, plot};
use phalanx::grasp::{GraspMode, plan_grasp};
use phalanx::math::SplitMix64;
use phalanx::na::{Isometry3, Point3, Vector3};
use phalanx::perception::{
    DepthCamera, DepthView, GlobalRegistration, HandEye, Obb, PointCloud, Ransac, Scene, Solid,
    TableTopMerge, TableTopPipeline,
};
use std::time::Instant;

type Error = Box<dyn std::error::Error>;

/// Uniform draws in −1..1 from the shared seeded generator.
struct Draws(SplitMix64);

impl Draws {
    fn next(&mut self) -> f64 {
        self.0.symmetric()
    }

    fn vector(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next()) * scale
    }
}

/// The true box of a scene object (for the expected grasp).
fn true_box(shape: &Solid, pose: &Isometry3<f64>) -> Obb {
    let (size, centre) = match *shape {
        Solid::Box { size } => (size, Point3::origin()),
        Solid::Sphere { radius } => (Vector3::repeat(2.0 * radius), Point3::origin()),
        Solid::Cylinder { radius, height } => (
            Vector3::new(2.0 * radius, 2.0 * radius, height),
            Point3::new(0.0, 0.0, height / 2.0),
        ),
        Solid::Bottle {
            radius,
            height,
            neck_height,
            ..
        } => {
            let h = height + neck_height;
            (
                Vector3::new(2.0 * radius, 2.0 * radius, h),
                Point3::new(0.0, 0.0, h / 2.0),
            )
        }
    };
    Obb {
        centre: pose * centre,
        rotation: pose.rotation.to_rotation_matrix(),
        half_extents: size / 2.0,
    }
}

/// Runs the pipeline, plots into `options.out`.
pub(crate) fn run(options: &Options) -> Result<(), Error> {
    println!("## Soft hand vision (section IV-B/C of the soft-hand paper)\n");
    let started = Instant::now();
    let scene = Scene::table_top();
    let mut draws = Draws(SplitMix64::new(2026));

    // 1. Hand–eye calibration of the in-hand camera (Eq. 21): twenty flange
    // poses over a board on the table, 0.1° and 0.5 mm of noise per board pose.
    let x_true = Isometry3::new(Vector3::new(0.0, 0.06, 0.03), Vector3::new(0.0, 0.0, -0.3));
    let board = Isometry3::translation(0.0, 0.0, 0.0);
    let (mut flanges, mut boards) = (vec![], vec![]);
    for _ in 0..20 {
        let eye = Point3::new(
            0.3 * draws.next(),
            -0.4 + 0.1 * draws.next(),
            0.5 + 0.1 * draws.next(),
        );
        let camera = DepthCamera::look_at(eye, Point3::from(draws.vector(0.05)))?;
        let flange = camera * x_true.inverse();
        let jitter = Isometry3::new(draws.vector(5e-4), draws.vector(0.1f64.to_radians()));
        boards.push(jitter * camera.inverse() * board);
        flanges.push(flange);
    }
    let calibration = HandEye::default().calibrate(&flanges, &boards)?;
    let err = x_true.inverse() * calibration.camera;
    println!(
        "hand-eye (Park-Martin, refined, {} motions): camera {:.2} mm and {:.3}° from the truth; residuals {:.3}° and {:.2} mm",
        calibration.motions,
        1e3 * err.translation.vector.norm(),
        err.rotation.angle().to_degrees(),
        calibration.rotation_rms.to_degrees(),
        1e3 * calibration.translation_rms
    );

    // 2. Two views from the arm, placed in the world by Eq. (22); the second
    // one's flange pose is off by 5 cm and 10° (a slipped joint reading).
    let (width, height, focal) = if options.quick {
        (480, 360, 433.0)
    } else {
        (640, 480, 578.0)
    };
    let eyes = [Point3::new(0.05, -0.7, 0.55), Point3::new(0.45, 0.5, 0.6)];
    let mut views = vec![];
    let mut estimated = vec![];
    for (k, eye) in eyes.iter().enumerate() {
        let truth = DepthCamera::look_at(*eye, Point3::origin())?;
        let camera = DepthCamera {
            width,
            height,
            focal,
            ..DepthCamera::vga(truth)
        };
        views.push(scene.render(&camera, 10 + k as u64)?);
        let flange = truth * x_true.inverse();
        let slip = if k == 1 {
            Isometry3::new(
                Vector3::new(0.03, -0.03, 0.028),
                Vector3::new(0.0, 0.0, 10f64.to_radians()),
            )
        } else {
            Isometry3::identity()
        };
        estimated.push(slip * flange * calibration.camera);
    }
    let world: Vec<PointCloud> = views
        .iter()
        .zip(&estimated)
        .map(|(v, pose)| v.cloud.transform(pose))
        .collect();
    println!(
        "views: {} and {} points ({width}×{height}, 1.5 mm noise at 1 m, 2 % dropout)",
        world[0].len(),
        world[1].len()
    );

    // 3. For comparison, FPFH + RANSAC on the points off each table: the
    // objects' cylinders and box faces repeat the same features, so few
    // matches are right.
    let t = Instant::now();
    let ransac = Ransac::default();
    let eye2_est = Point3::from(estimated[1].translation.vector);
    let off_table = |c: &PointCloud, eye: &Point3<f64>| -> Result<PointCloud, Error> {
        let c = c.voxel_down_sample(0.005)?.estimate_normals(20, eye)?;
        let table = ransac.fit_plane(c.points())?.plane;
        let keep: Vec<usize> = (0..c.len())
            .filter(|&i| table.distance(&c.points()[i]).abs() > 0.01)
            .collect();
        Ok(c.select(&keep))
    };
    let (a_obj, b_obj) = (
        off_table(&world[0], &eyes[0])?,
        off_table(&world[1], &eye2_est)?,
    );
    let (fa, fb) = (a_obj.fpfh(0.05, 100)?, b_obj.fpfh(0.05, 100)?);
    let global = GlobalRegistration {
        inlier_distance: 0.01,
        mutual: false,
        ..GlobalRegistration::default()
    }
    .register(&b_obj, &fb, &a_obj, &fa)?;
    let t_global = t.elapsed().as_secs_f64();

    // 4. The pipeline (`TableTopPipeline`): tables made to coincide,
    // object-only point-to-plane ICP coarse to fine, checked on the
    // objects; the table removed by RANSAC; DBSCAN with the soft-hand paper's parameters;
    // a box per cluster standing on the table.
    let t = Instant::now();
    let found = TableTopPipeline::default().run(
        DepthView {
            cloud: &world[0],
            eye: eyes[0],
        },
        DepthView {
            cloud: &world[1],
            eye: eye2_est,
        },
    )?;
    let t_pipeline = t.elapsed().as_secs_f64();
    // The correction that would undo the slip exactly.
    let true_fix = views[1].camera * (estimated[1]).inverse();
    let e_start = true_fix.inverse();
    let e_global = true_fix.inverse() * global.pose;
    let e_merge = true_fix.inverse() * found.merge.pose;
    let merge = &found.merge;
    println!(
        "merge: the arm's estimate starts {:.1} mm / {:.2}° off; FPFH + RANSAC alone ({} of {} feature matches agree) ends {:.1} mm / {:.2}° off ({:.1} s); tables aligned and object-only ICP ({:?}: {:.0} % of the objects within 1 cm, {:.2} mm RMS) end {:.2} mm / {:.3}° off",
        1e3 * e_start.translation.vector.norm(),
        e_start.rotation.angle().to_degrees(),
        global.inliers,
        global.correspondences,
        1e3 * e_global.translation.vector.norm(),
        e_global.rotation.angle().to_degrees(),
        t_global,
        merge.status,
        1e2 * merge.object_fitness,
        1e3 * merge.object_rmse,
        1e3 * e_merge.translation.vector.norm(),
        e_merge.rotation.angle().to_degrees(),
    );
    let truth: Vec<Option<usize>> = views[0]
        .truth
        .iter()
        .chain(&views[1].truth)
        .copied()
        .collect();
    let up = found.table.normal.into_inner();
    println!(
        "table: normal {:.3?}, {} of {} points above it; DBSCAN (ε = 0.025 m, 225 points): {} clusters, {} noise points; pipeline {:.0} ms",
        up.as_slice(),
        found.points.len(),
        truth.len(),
        found.labels.clusters,
        found.labels.noise(),
        t_pipeline * 1e3
    );

    // 5. The grasp of section IV-C from each box (the motor inputs are the
    // bin numbers: the paper tunes one per bin on the hand).
    let power = phalanx::grasp::presets::soft_hand::size_bins(GraspMode::Power, [1, 2, 3, 4, 5])?;
    let pinch = phalanx::grasp::presets::soft_hand::size_bins(GraspMode::Pinch, [1, 2, 3, 4, 5])?;
    let hand_from = |c: &Point3<f64>| Point3::new(c.x, c.y - 0.5, c.z + 0.05);
    println!("\n| object | points | box (mm) | grasp | expected |");
    println!("| --- | --- | --- | --- | --- |");
    let (mut right, mut top) = (0, vec![]);
    for (members, b) in found.members().iter().zip(&found.boxes) {
        let points: Vec<Point3<f64>> = members.iter().map(|&i| found.points.points()[i]).collect();
        let mut votes = vec![0usize; scene.objects.len()];
        for &i in members {
            if let Some(k) = truth[found.source[i]] {
                votes[k] += 1;
            }
        }
        let k = (0..votes.len()).max_by_key(|&k| votes[k]).unwrap_or(0);
        let mut e = [b.extents().x, b.extents().y, b.extents().z].map(|v| v * 1e3);
        e.sort_by(|x, y| y.total_cmp(x));
        // What a grasp decides: mode and bin, or which limit refused it.
        let describe = |r: Result<phalanx::grasp::GraspPlan<i32>, phalanx::grasp::Error>| match r {
            Ok(p) => format!("{:?}, bin {}", p.mode, p.bin + 1),
            Err(phalanx::grasp::Error::SizeOutOfRange {
                side,
                mode,
                limit_mm,
                ..
            }) => {
                format!("refused: {side} the {mode} limit of {limit_mm} mm")
            }
            Err(e) => format!("refused: {e}"),
        };
        let object = &scene.objects[k];
        let got = describe(plan_grasp(b, &up, &hand_from(&b.centre), &power, &pinch));
        let tb = true_box(&object.shape, &object.pose);
        let want = describe(plan_grasp(
            &tb,
            &Vector3::z(),
            &hand_from(&tb.centre),
            &power,
            &pinch,
        ));
        right += usize::from(got == want);
        println!(
            "| {} | {} | {:.0} × {:.0} × {:.0} | {got} | {want} |",
            object.name,
            points.len(),
            e[0],
            e[1],
            e[2]
        );
        top.push((
            object.name.clone(),
            points
                .iter()
                .step_by(7)
                .map(|p| (p.x * 1e3, p.y * 1e3))
                .collect::<Vec<_>>(),
        ));
    }
    let clusters = found.labels.clusters;
    println!(
        "\n{right} of {clusters} segmented objects get the grasp their true shape calls for; the example took {:.2} s",
        started.elapsed().as_secs_f64()
    );
    // The example is also a check, run by CI: every object found once, each
    // with the grasp its true shape calls for.
    if clusters != scene.objects.len() || right != clusters {
        return Err(format!(
            "{clusters} clusters for {} objects, {right} grasps right",
            scene.objects.len()
        )
        .into());
    }

    // Plots: the top view of segments and boxes, and ICP's error.
    let mut outline = vec![];
    for b in &found.boxes {
        let h = b.half_extents;
        for s in 0..=40 {
            let t = f64::from(s) / 40.0 * 4.0;
            let (u, v) = match t as u32 {
                0 => (-1.0 + 2.0 * t, -1.0),
                1 => (1.0, -1.0 + 2.0 * (t - 1.0)),
                2 => (1.0 - 2.0 * (t - 2.0), 1.0),
                _ => (-1.0, 1.0 - 2.0 * (t - 3.0)),
            };
            let p = b.centre + b.rotation * Vector3::new(u * h.x, v * h.y, 0.0);
            outline.push((p.x * 1e3, p.y * 1e3));
        }
    }
    let mut series: Vec<Series<'_>> = top
        .iter()
        .map(|(name, points)| Series {
            name: name.as_str(),
            points: points.clone(),
        })
        .collect();
    series.push(Series {
        name: "boxes (outline of the bottom face)",
        points: outline,
    });
    plot(
        options,
        "soft_hand_vision_segments.svg",
        &Chart {
            title: "Segments and boxes, top view (section IV-B of the soft-hand paper)",
            x_label: "x (mm)",
            y_label: "y (mm)",
            series,
            points: true,
        },
    );
    // Each stage's inlier RMSE within its own gate, one after the other.
    let stages: Vec<(String, &[f64])> = TableTopMerge::default()
        .gates
        .iter()
        .zip(&found.merge.stages)
        .map(|(gate, r)| {
            (
                format!("objects only, {:.1} cm gate", gate * 1e2),
                r.history.as_slice(),
            )
        })
        .collect();
    let mut start = 0;
    let series = stages
        .iter()
        .map(|(name, history)| {
            let points = history
                .iter()
                .enumerate()
                .map(|(k, r)| ((start + k) as f64, r * 1e3))
                .collect();
            start += history.len();
            Series {
                name: name.as_str(),
                points,
            }
        })
        .collect();
    plot(
        options,
        "soft_hand_vision_icp.svg",
        &Chart {
            title: "Registration of the second view: ICP inlier RMSE per iteration, stage by stage (Eq. 23)",
            x_label: "iteration",
            y_label: "inlier RMSE within the stage's gate (mm)",
            series,
            points: false,
        },
    );
    Ok(())
}
