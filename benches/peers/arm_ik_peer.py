"""Peer of `cargo bench --bench arm_ik`: OptIK (PyPI `optik-py`) on the
same targets, read from the files the bench writes to target/arm-ik/, with
the bench's protocol: every solve from the mid-limit pose, a 5 ms budget,
success judged here from OptIK's own FK (1e-5 m per axis, 1e-5 rad).

Install once and run from the repository root after the bench:
    .peers-venv/bin/pip install optik-py numpy
    .peers-venv/bin/python benches/peers/arm_ik_peer.py
OptIK runs on one thread (`set_parallelism(1)`), as phalanx does.
"""

import time

import numpy as np
import optik

ARMS = [
    ("panda", "panda/panda.urdf", "panda_link0", "panda_hand_tcp"),
    ("ur5", "ur5/ur5_robot.urdf", "base_link", "tool0"),
    ("xarm7", "xarm7/xarm7.urdf", "link_base", "link_eef"),
]
TOLERANCE = 1e-5


def pose(row):
    """x,y,z,qx,qy,qz,qw as a 4 x 4 matrix."""
    x, y, z, qx, qy, qz, qw = row
    r = np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = r, [x, y, z]
    return t


def within(goal, got):
    d = np.abs(goal[:3, 3] - got[:3, 3])
    c = np.clip((np.trace(goal[:3, :3].T @ got[:3, :3]) - 1) / 2, -1, 1)
    return bool(np.all(d <= TOLERANCE) and np.arccos(c) <= TOLERANCE)


def main():
    print("| arm | solver | solved | median | p99 | worst |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, file, base, tip in ARMS:
        robot = optik.Robot.from_urdf_file(f"crates/kinematics/tests/data/arms/{file}", base, tip)
        robot.set_parallelism(1)
        lo, hi = (np.array(v) for v in robot.joint_limits())
        mid = list((lo + hi) / 2)
        rows = np.loadtxt(f"target/arm-ik/{name}.csv", delimiter=",", skiprows=1)
        config = optik.SolverConfig(max_time=0.005, tol_f=TOLERANCE**2)
        solved, micros = 0, []
        for row in rows:
            goal = pose(row)
            target = goal.tolist()
            t0 = time.perf_counter()
            answer = robot.ik(config, target, mid)  # (q, cost), or None
            micros.append((time.perf_counter() - t0) * 1e6)
            if answer is not None:
                solved += within(goal, np.array(robot.fk(answer[0])))
        m = np.sort(micros)
        p = lambda f: m[min(int(len(m) * f), len(m) - 1)]
        print(f"| {name} | OptIK 0.5 (one thread) | {100 * solved / len(rows):.2f} % | "
              f"{p(0.5):.1f} µs | {p(0.99):.1f} µs | {m[-1]:.1f} µs |")


if __name__ == "__main__":
    main()
