//! The cloud readers (PLY in both encodings, XYZ) and what runs on a
//! cloud: whatever loads holds only finite points, writes and reads back
//! the same, and survives down-sampling, normals, DBSCAN and boxes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use phalanx_perception::{Dbscan, Obb, PlyEncoding, PointCloud};

fuzz_target!(|data: &[u8]| {
    let Some((&kind, doc)) = data.split_first() else {
        return;
    };
    let read = if kind % 2 == 0 {
        PointCloud::read_ply(doc)
    } else {
        PointCloud::read_xyz(doc)
    };
    let Ok((cloud, _)) = read else {
        return;
    };
    assert!(cloud.points().iter().all(|p| p.iter().all(|v| v.is_finite())));
    for encoding in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian] {
        let mut out = Vec::new();
        cloud.write_ply(&mut out, encoding).unwrap();
        let (back, dropped) = PointCloud::read_ply(out.as_slice()).unwrap();
        assert_eq!((back.points(), dropped), (cloud.points(), 0));
    }
    if cloud.len() <= 2000 {
        let _ = cloud.voxel_down_sample(0.01);
        let _ = cloud.estimate_normals(5, &phalanx_math::na::Point3::origin());
        let _ = Dbscan { eps: 0.05, min_points: 3 }.run(cloud.points());
        if let Ok(b) = Obb::min_volume(cloud.points()) {
            assert!(b.half_extents.iter().all(|v| v.is_finite() && *v >= 0.0));
            assert!(b.centre.iter().all(|v| v.is_finite()));
        }
    }
});
