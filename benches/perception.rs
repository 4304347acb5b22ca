//! Benchmark of phalanx-perception on depth clouds of the synthetic table
//! top of the soft-hand paper (`Scene::table_top`, one 640 × 480 view): DBSCAN with
//! the soft-hand paper's ε = 2.5 cm and 225 points on 100 000 points, voxel
//! down-sampling and normal estimation on 300 000, and point-to-plane ICP
//! merging two views. The clouds are written to `target/perception-data/`
//! as PLY for the peers (`benches/peers/perception_peers.py`).
//!
//! Run: `cargo bench --bench perception`.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx::na::{Isometry3, Point3, Vector3};
use phalanx::perception::{
    Dbscan, DepthCamera, DepthView, Icp, IcpMetric, Obb, PlyEncoding, PointCloud, Scene,
    TableTopMerge, TableTopPipeline,
};
use std::hint::black_box;

fn view(eye: Point3<f64>, seed: u64) -> (PointCloud, Isometry3<f64>) {
    let pose = DepthCamera::look_at(eye, Point3::origin()).unwrap();
    let v = Scene::table_top()
        .render(&DepthCamera::vga(pose), seed)
        .unwrap();
    (v.cloud.transform(&pose), pose)
}

/// The first `n` points nearest the scene's centre: a dense patch.
fn nearest(cloud: &PointCloud, n: usize) -> PointCloud {
    let mut order: Vec<usize> = (0..cloud.len()).collect();
    order.sort_by(|&a, &b| {
        cloud.points()[a]
            .coords
            .norm()
            .total_cmp(&cloud.points()[b].coords.norm())
    });
    order.truncate(n);
    order.sort_unstable();
    cloud.select(&order)
}

/// Trials of the hand–eye comparison.
const TRIALS: usize = 200;

/// Hand–eye accuracy: 200 trials of 20 noisy stations (0.2° and 1 mm on
/// each board pose) over a board, written for the OpenCV peer, and the
/// median errors of each of our methods (all pairs, as OpenCV uses).
fn handeye_accuracy(dir: &std::path::Path) {
    use phalanx::perception::{HandEye, Method, Pairs, Setup};
    let mut rng = phalanx::math::SplitMix64::new(7);
    let mut uniform = || rng.symmetric();
    let x = Isometry3::new(
        Vector3::new(0.03, -0.01, 0.06),
        Vector3::new(0.1, -0.05, 1.2),
    );
    let board = Isometry3::translation(0.5, 0.1, 0.0);
    let mut text = String::new();
    let methods = [
        ("Tsai-Lenz", Method::TsaiLenz, false),
        ("Park-Martin", Method::ParkMartin, false),
        ("Tsai-Lenz refined", Method::TsaiLenz, true),
        ("Park-Martin refined", Method::ParkMartin, true),
    ];
    let mut errors: Vec<(Vec<f64>, Vec<f64>)> = vec![(vec![], vec![]); methods.len()];
    let row = |p: &Isometry3<f64>| {
        let m = p.to_homogeneous();
        (0..3)
            .flat_map(|r| (0..4).map(move |c| (r, c)))
            .map(|(r, c)| format!("{:e}", m[(r, c)]))
            .collect::<Vec<_>>()
            .join(" ")
    };
    for trial in 0..TRIALS {
        let (mut g, mut t) = (vec![], vec![]);
        for _ in 0..20 {
            let gi = Isometry3::new(
                Vector3::new(
                    0.5 + 0.1 * uniform(),
                    0.1 + 0.1 * uniform(),
                    0.4 + 0.05 * uniform(),
                ),
                Vector3::new(
                    std::f64::consts::PI + 0.3 * uniform(),
                    0.3 * uniform(),
                    0.5 * uniform(),
                ),
            );
            let jitter = Isometry3::new(
                Vector3::new(uniform(), uniform(), uniform()) * 1e-3,
                Vector3::new(uniform(), uniform(), uniform()) * 0.2f64.to_radians(),
            );
            t.push(jitter * (gi * x).inverse() * board);
            g.push(gi);
        }
        for (gi, ti) in g.iter().zip(&t) {
            text += &format!("{trial} {} {}\n", row(gi), row(ti));
        }
        for (k, &(_, method, refine)) in methods.iter().enumerate() {
            let he = HandEye {
                setup: Setup::EyeInHand,
                method,
                pairs: Pairs::All,
                refine,
            };
            let e = x.inverse() * he.calibrate(&g, &t).unwrap().camera;
            errors[k].0.push(e.rotation.angle().to_degrees());
            errors[k].1.push(1e3 * e.translation.vector.norm());
        }
    }
    std::fs::write(dir.join("handeye.txt"), text).unwrap();
    std::fs::write(dir.join("handeye_truth.txt"), row(&x)).unwrap();
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let rms = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt();
    for ((name, ..), (r, t)) in methods.iter().zip(&errors) {
        println!(
            "hand-eye {name}: median error {:.4}° and {:.3} mm, RMS {:.4}° and {:.3} mm over {TRIALS} trials",
            median(r),
            median(t),
            rms(r),
            rms(t)
        );
    }
}

fn perception(c: &mut Criterion) {
    let (a, _) = view(Point3::new(0.05, -0.7, 0.55), 1);
    let (b, _) = view(Point3::new(0.45, 0.5, 0.6), 2);
    let dense = nearest(&a.merge(&b).unwrap(), 100_000);
    let big = nearest(&a.merge(&b).unwrap(), 300_000);
    let dir = std::path::Path::new("target/perception-data");
    std::fs::create_dir_all(dir).unwrap();
    handeye_accuracy(dir);
    dense
        .write_ply_file(dir.join("dbscan_100k.ply"), PlyEncoding::BinaryLittleEndian)
        .unwrap();
    big.write_ply_file(dir.join("cloud_300k.ply"), PlyEncoding::BinaryLittleEndian)
        .unwrap();

    let labels = Dbscan::default().run(dense.points()).unwrap();
    println!(
        "DBSCAN on {} points: {} clusters, {} noise",
        dense.len(),
        labels.clusters,
        labels.noise()
    );
    let text: String = labels
        .labels
        .iter()
        .map(|l| l.map_or("-1\n".to_string(), |c| format!("{c}\n")))
        .collect();
    std::fs::write(dir.join("dbscan_100k_labels.txt"), text).unwrap();
    let mut g = c.benchmark_group("perception");
    g.sample_size(10);
    g.bench_function("dbscan 100k, eps 2.5 cm, 225 points", |bench| {
        bench.iter(|| black_box(Dbscan::default().run(black_box(dense.points())).unwrap()));
    });
    g.bench_function("voxel down-sampling 300k, 5 mm", |bench| {
        bench.iter(|| black_box(big.voxel_down_sample(0.005).unwrap()));
    });
    g.bench_function("normals 300k, 20 neighbours", |bench| {
        bench.iter(|| {
            black_box(
                big.estimate_normals(20, &Point3::new(0.0, 0.0, 1.0))
                    .unwrap(),
            )
        });
    });
    let target = a
        .voxel_down_sample(0.005)
        .unwrap()
        .estimate_normals(20, &Point3::new(0.05, -0.7, 0.55))
        .unwrap();
    let source = b.voxel_down_sample(0.005).unwrap();
    let start = Isometry3::new(
        Vector3::new(0.004, -0.003, 0.002),
        Vector3::new(0.0, 0.0, 0.01),
    );
    target
        .write_ply_file(dir.join("icp_target.ply"), PlyEncoding::BinaryLittleEndian)
        .unwrap();
    source
        .transform(&start)
        .write_ply_file(dir.join("icp_source.ply"), PlyEncoding::BinaryLittleEndian)
        .unwrap();
    let moved = source.transform(&start);
    let icp = Icp {
        metric: IcpMetric::PointToPlane,
        max_distance: 0.01,
        max_iterations: 30,
        tolerance: 1e-7,
        // All 30 iterations, as the peer is told to run.
        rmse_change: 0.0,
        ..Icp::default()
    };
    g.bench_function("point-to-plane ICP, 30 iterations", |bench| {
        bench.iter(|| {
            black_box(
                icp.register(&moved, &target, &Isometry3::identity())
                    .unwrap(),
            )
        });
    });
    // Merging the two views from a 5 cm / 10° slip of the second one's
    // extrinsics (written for the Open3D peer with the slip to undo).
    let slip = Isometry3::new(
        Vector3::new(0.03, -0.03, 0.028),
        Vector3::new(0.0, 0.0, 10f64.to_radians()),
    );
    let slipped = source.transform(&slip);
    slipped
        .write_ply_file(
            dir.join("merge_source.ply"),
            PlyEncoding::BinaryLittleEndian,
        )
        .unwrap();
    // Plain point-to-plane ICP from that start, 5 cm gate, all 30
    // iterations as the peer is told to run them: the early searches
    // start far from the surface.
    let far = Icp {
        metric: IcpMetric::PointToPlane,
        max_distance: 0.05,
        max_iterations: 30,
        tolerance: 1e-12,
        rmse_change: 0.0,
        ..Icp::default()
    };
    let r = far
        .register(&slipped, &target, &Isometry3::identity())
        .unwrap();
    let e = slip * r.pose;
    println!(
        "point-to-plane ICP from 5 cm / 10°: {} iterations, {:?}, {:.1} mm / {:.2}° from the truth",
        r.iterations,
        r.status,
        1e3 * e.translation.vector.norm(),
        e.rotation.angle().to_degrees()
    );
    g.bench_function(
        "point-to-plane ICP from 5 cm / 10°, 30 iterations",
        |bench| {
            bench.iter(|| {
                black_box(
                    far.register(&slipped, &target, &Isometry3::identity())
                        .unwrap(),
                )
            });
        },
    );
    let (eye_a, eye_b) = (Point3::new(0.05, -0.7, 0.55), Point3::new(0.45, 0.5, 0.6));
    let views = |eye: Point3<f64>| {
        (
            DepthView {
                cloud: &target,
                eye: eye_a,
            },
            DepthView {
                cloud: &slipped,
                eye,
            },
        )
    };
    let merge = TableTopMerge::default();
    let (first, second) = views(slip * eye_b);
    let r = merge.register(first, second).unwrap();
    let e = slip * r.pose;
    println!(
        "table-top merge of {} onto {} points from 5 cm / 10°: {:.2} mm / {:.3}° from the truth, {:?}",
        slipped.len(),
        target.len(),
        1e3 * e.translation.vector.norm(),
        e.rotation.angle().to_degrees(),
        r.status
    );
    g.bench_function("table-top merge of two views from 5 cm / 10°", |bench| {
        bench.iter(|| {
            let (first, second) = views(slip * eye_b);
            black_box(merge.register(first, second).unwrap())
        });
    });
    // The whole pipeline on the two 640 × 480 views, the second slipped.
    let b_slipped = b.transform(&slip);
    let pipeline = TableTopPipeline::default();
    let run = || {
        pipeline.run(
            DepthView {
                cloud: &a,
                eye: eye_a,
            },
            DepthView {
                cloud: &b_slipped,
                eye: slip * eye_b,
            },
        )
    };
    let found = run().unwrap();
    println!(
        "pipeline on {} + {} points: {} objects",
        a.len(),
        b.len(),
        found.labels.clusters
    );
    g.bench_function("table-top pipeline, two 640x480 views", |bench| {
        bench.iter(|| black_box(run().unwrap()));
    });
    // Each object's points for the peer's boxes, and our box volumes.
    let mut volumes = String::new();
    for (k, members) in found.members().iter().enumerate() {
        let cluster = found.points.select(members);
        cluster
            .write_ply_file(
                dir.join(format!("object_{k}.ply")),
                PlyEncoding::BinaryLittleEndian,
            )
            .unwrap();
        let p = cluster.points();
        let t = std::time::Instant::now();
        let min = Obb::min_volume(p).unwrap();
        let micros = t.elapsed().as_secs_f64() * 1e6;
        volumes += &format!(
            "{k} {} {:e} {:e} {:e} {micros:.0}\n",
            p.len(),
            Obb::pca(p).unwrap().volume(),
            min.volume(),
            Obb::upright(p, &found.table.normal).unwrap().volume(),
        );
    }
    std::fs::write(dir.join("boxes.txt"), volumes).unwrap();
    g.finish();
}

criterion_group!(benches, perception);
criterion_main!(benches);
