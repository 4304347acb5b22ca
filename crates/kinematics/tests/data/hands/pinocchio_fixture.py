"""Reference frames and Jacobians of the shared hands from Pinocchio, for
phalanx's KinematicTree tests (crates/kinematics/src/tree/tests.rs).

Run from this folder with Pinocchio installed (PyPI `pin`, 4.x):
    python3 pinocchio_fixture.py > pinocchio_fixture.json
For each hand: eight seeded joint vectors inside the limits; at each, the
placement of some links in the root link's frame and their Jacobian
(LOCAL_WORLD_ALIGNED: the velocity of the link origin and the angular
velocity, both in the root frame), one column per joint in Pinocchio's
order.
"""
import json
import numpy as np
import pinocchio as pin

HANDS = {
    "allegro_hand/allegro_hand_right.urdf": ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip", "link_13.0"],
    "leap_hand/leap_hand_right.urdf": ["thumb_tip_head", "index_tip_head", "middle_tip_head", "ring_tip_head", "pip_2"],
    "shadow_hand/shadow_hand_right.urdf": ["thtip", "fftip", "mftip", "rftip", "lftip", "thmiddle", "palm"],
}

out = {}
rng = np.random.default_rng(20261224)
for path, links in HANDS.items():
    model = pin.buildModelFromUrdf(path)
    data = model.createData()
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    samples = []
    for _ in range(8):
        q = lo + (hi - lo) * rng.random(model.nq)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        frames = {}
        for name in links:
            fid = model.getFrameId(name, pin.BODY)
            m = data.oMf[fid]
            j = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            frames[name] = {
                "p": m.translation.tolist(),
                "R": m.rotation.flatten().tolist(),
                "J": j.flatten().tolist(),
            }
        samples.append({"q": q.tolist(), "frames": frames})
    out[path] = {"joint_names": list(model.names)[1:], "samples": samples}
print(json.dumps(out, indent=None))
