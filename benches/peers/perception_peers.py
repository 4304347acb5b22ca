"""Peers of `cargo bench --bench perception`: scikit-learn's DBSCAN (and
Open3D's, voxel down-sampling, normals and ICP, when `open3d` imports) on
the PLY files the bench writes to target/perception-data/.

Run from the repository root after the bench:
    .peers-venv/bin/python benches/peers/perception_peers.py
Prints the median of a few timed runs per workload, and how DBSCAN's
labels compare with phalanx's (target/perception-data/dbscan_100k_labels.txt).
"""

import statistics
import sys
import time

import numpy as np

DATA = "target/perception-data"


def read_ply(path):
    """Binary little-endian PLY of double x y z (and nx ny nz), as written
    by phalanx-perception."""
    with open(path, "rb") as f:
        count, props = 0, 0
        while True:
            line = f.readline().decode().strip()
            if line.startswith("element vertex"):
                count = int(line.split()[2])
            elif line.startswith("property double"):
                props += 1
            elif line == "end_header":
                break
        data = np.frombuffer(f.read(count * props * 8), dtype="<f8").reshape(count, props).copy()
    return data


def timed(fn, repeats=3):
    times = []
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def same_partition(a, b):
    """Whether two labelings (−1 noise) split the points alike, up to
    numbering; returns the share of points on which they agree."""
    mapping = {}
    agree = 0
    for x, y in zip(a, b):
        if x < 0 or y < 0:
            agree += int(x < 0 and y < 0)
            continue
        if mapping.setdefault(x, y) == y:
            agree += 1
    return agree / len(a)


def handeye():
    """OpenCV's five hand-eye methods on the bench's trials."""
    try:
        import cv2
    except ImportError:
        print("opencv not installed: hand-eye rows are skipped", file=sys.stderr)
        return
    rows = np.loadtxt(f"{DATA}/handeye.txt")
    truth = np.vstack([np.loadtxt(f"{DATA}/handeye_truth.txt").reshape(3, 4), [0, 0, 0, 1]])
    methods = {
        "Tsai": cv2.CALIB_HAND_EYE_TSAI,
        "Park": cv2.CALIB_HAND_EYE_PARK,
        "Horaud": cv2.CALIB_HAND_EYE_HORAUD,
        "Andreff": cv2.CALIB_HAND_EYE_ANDREFF,
        "Daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
    }
    for name, flag in methods.items():
        rot, trans = [], []
        for trial in np.unique(rows[:, 0]):
            r = rows[rows[:, 0] == trial]
            g = r[:, 1:13].reshape(-1, 3, 4)
            t = r[:, 13:25].reshape(-1, 3, 4)
            R, T = cv2.calibrateHandEye(list(g[:, :, :3]), list(g[:, :, 3]), list(t[:, :, :3]), list(t[:, :, 3]), method=flag)
            e = np.linalg.inv(truth) @ np.vstack([np.hstack([R, T.reshape(3, 1)]), [0, 0, 0, 1]])
            angle = np.degrees(np.arccos(np.clip((np.trace(e[:3, :3]) - 1) / 2, -1, 1)))
            rot.append(angle)
            trans.append(1e3 * np.linalg.norm(e[:3, 3]))
        rms = lambda v: np.sqrt(np.mean(np.square(v)))
        print(f"opencv hand-eye {name}: median error {np.median(rot):.4f} deg and {np.median(trans):.3f} mm, "
              f"RMS {rms(rot):.4f} deg and {rms(trans):.3f} mm over {len(rot)} trials")


def main():
    handeye()
    points = read_ply(f"{DATA}/dbscan_100k.ply")[:, :3]
    ours = np.loadtxt(f"{DATA}/dbscan_100k_labels.txt", dtype=int)
    from sklearn.cluster import DBSCAN

    t, labels = timed(lambda: DBSCAN(eps=0.025, min_samples=225).fit(points).labels_, repeats=1)
    print(f"sklearn DBSCAN 100k: {t * 1e3:.0f} ms, {labels.max() + 1} clusters, "
          f"{(labels < 0).sum()} noise; agrees with phalanx on {100 * same_partition(labels, ours):.2f} % of points")
    try:
        import open3d as o3d
    except ImportError:
        print("open3d not installed: its rows are skipped", file=sys.stderr)
        return
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    t, labels = timed(lambda: np.asarray(pcd.cluster_dbscan(eps=0.025, min_points=225)), repeats=1)
    print(f"open3d DBSCAN 100k: {t * 1e3:.0f} ms, agrees with phalanx on {100 * same_partition(labels, ours):.2f} %")
    big = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(read_ply(f"{DATA}/cloud_300k.ply")[:, :3]))
    t, _ = timed(lambda: big.voxel_down_sample(0.005))
    print(f"open3d voxel down-sampling 300k: {t * 1e3:.1f} ms")
    t, _ = timed(lambda: big.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(20)))
    print(f"open3d normals 300k: {t * 1e3:.0f} ms")
    target = read_ply(f"{DATA}/icp_target.ply")
    source = read_ply(f"{DATA}/icp_source.ply")[:, :3]
    tp = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(target[:, :3]))
    tp.normals = o3d.utility.Vector3dVector(target[:, 3:6])
    sp = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(source))
    reg = o3d.pipelines.registration
    crit = reg.ICPConvergenceCriteria(max_iteration=30, relative_fitness=0, relative_rmse=0)
    t, _ = timed(lambda: reg.registration_icp(sp, tp, 0.01, np.eye(4), reg.TransformationEstimationPointToPlane(), crit))
    print(f"open3d point-to-plane ICP, 30 iterations: {t * 1e3:.0f} ms")

    # Merging: the second view slipped by the bench's 5 cm / 10°.
    slip = np.eye(4)
    c, s = np.cos(np.radians(10)), np.sin(np.radians(10))
    slip[:2, :2] = [[c, -s], [s, c]]
    slip[:3, 3] = [0.03, -0.03, 0.028]
    moved = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(read_ply(f"{DATA}/merge_source.ply")[:, :3]))

    def error(T):
        e = T @ slip  # the pose found should undo the slip
        angle = np.degrees(np.arccos(np.clip((np.trace(e[:3, :3]) - 1) / 2, -1, 1)))
        return 1e3 * np.linalg.norm(e[:3, 3]), angle

    for gate in (0.01, 0.05):
        t, r = timed(lambda: reg.registration_icp(moved, tp, gate, np.eye(4), reg.TransformationEstimationPointToPlane(), reg.ICPConvergenceCriteria(max_iteration=60)), repeats=1)
        mm, deg = error(r.transformation)
        print(f"open3d point-to-plane ICP alone, {gate * 100:.0f} cm gate, from 5 cm / 10°: {mm:.1f} mm / {deg:.2f} deg ({t * 1e3:.0f} ms)")
    # The same start, all 30 iterations, as the bench runs ours.
    crit = reg.ICPConvergenceCriteria(max_iteration=30, relative_fitness=0, relative_rmse=0)
    t, r = timed(lambda: reg.registration_icp(moved, tp, 0.05, np.eye(4), reg.TransformationEstimationPointToPlane(), crit))
    mm, deg = error(r.transformation)
    print(f"open3d point-to-plane ICP from 5 cm / 10 deg, 5 cm gate, 30 iterations: {t * 1e3:.0f} ms, {mm:.1f} mm / {deg:.2f} deg")
    moved.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(20))
    feat = lambda p: reg.compute_fpfh_feature(p, o3d.geometry.KDTreeSearchParamHybrid(radius=0.05, max_nn=100))
    def global_then_icp():
        g = reg.registration_ransac_based_on_feature_matching(
            moved, tp, feat(moved), feat(tp), True, 0.01,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(0.01)],
            reg.RANSACConvergenceCriteria(100000, 0.999))
        return reg.registration_icp(moved, tp, 0.01, g.transformation, reg.TransformationEstimationPointToPlane(), reg.ICPConvergenceCriteria(max_iteration=60))
    t, r = timed(global_then_icp, repeats=1)
    mm, deg = error(r.transformation)
    print(f"open3d FPFH + RANSAC, then point-to-plane ICP: {mm:.1f} mm / {deg:.2f} deg ({t * 1e3:.0f} ms)")
    boxes(o3d)


def boxes(o3d):
    """Open3D's oriented and minimal boxes of each object the bench's
    pipeline found, against our PCA, minimum and upright boxes."""
    ours = np.loadtxt(f"{DATA}/boxes.txt", ndmin=2)
    print("object | points | volume (cm^3): ours PCA, ours min_volume, ours upright | Open3D OBB, Open3D minimal OBB | time (ms): ours min_volume, Open3D minimal")
    for k, n, pca, least, upright, micros in ours:
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(read_ply(f"{DATA}/object_{int(k)}.ply")[:, :3]))
        obb = pcd.get_oriented_bounding_box()
        t, minimal = timed(lambda: pcd.get_minimal_oriented_bounding_box(), repeats=3)
        cm3 = lambda v: v * 1e6
        print(f"{int(k)} | {int(n)} | {cm3(pca):.1f}, {cm3(least):.1f}, {cm3(upright):.1f} | "
              f"{cm3(obb.volume()):.1f}, {cm3(minimal.volume()):.1f} | {micros / 1e3:.2f}, {t * 1e3:.2f}")


if __name__ == "__main__":
    main()
