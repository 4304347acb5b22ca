//! Benchmark of phalanx-perception on depth clouds of the synthetic table
//! top of 003 (`Scene::table_top_003`, one 640 × 480 view): DBSCAN with
//! 003's ε = 2.5 cm and 225 points on 100 000 points, voxel
//! down-sampling and normal estimation on 300 000, and point-to-plane ICP
//! merging two views. The clouds are written to `target/perception-data/`
//! as PLY for the peers (`benches/peers/perception_peers.py`).
//!
//! Run: `cargo bench --bench perception`.

#![allow(clippy::unwrap_used, clippy::print_stdout, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use phalanx::na::{Isometry3, Point3, Vector3};
use phalanx::perception::{Dbscan, DepthCamera, Icp, IcpMetric, PlyEncoding, PointCloud, Scene};
use std::hint::black_box;

fn view(eye: Point3<f64>, seed: u64) -> (PointCloud, Isometry3<f64>) {
    let pose = DepthCamera::look_at(eye, Point3::origin()).unwrap();
    let v = Scene::table_top_003()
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

fn perception(c: &mut Criterion) {
    let (a, _) = view(Point3::new(0.05, -0.7, 0.55), 1);
    let (b, _) = view(Point3::new(0.45, 0.5, 0.6), 2);
    let dense = nearest(&a.merge(&b).unwrap(), 100_000);
    let big = nearest(&a.merge(&b).unwrap(), 300_000);
    let dir = std::path::Path::new("target/perception-data");
    std::fs::create_dir_all(dir).unwrap();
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
    };
    g.bench_function("point-to-plane ICP, 30 iterations", |bench| {
        bench.iter(|| {
            black_box(
                icp.register(&moved, &target, &Isometry3::identity())
                    .unwrap(),
            )
        });
    });
    g.finish();
}

criterion_group!(benches, perception);
criterion_main!(benches);
