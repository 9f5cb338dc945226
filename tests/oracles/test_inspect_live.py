"""`stride robot inspect --json` against pinocchio, live, on a URDF from
elsewhere (prismatic joint, rotated inertial frames, absent meshes) that has no
MuJoCo scene and so no committed fixture.

Needs the release binary: scripts/test.sh builds it before running pytest.
"""
from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pinocchio as pin
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
STRIDE = os.path.join(REPO, "target", "release", "stride")
ROBOT = os.path.join(REPO, "tests", "data", "third_party")


@pytest.mark.skipif(not os.path.exists(STRIDE), reason="build stride first: cargo build --release")
@pytest.mark.parametrize("seed", range(5))
def test_third_party_urdf_matches_pinocchio(seed):
    model = pin.buildModelFromUrdf(os.path.join(ROBOT, "robot.urdf"), pin.JointModelFreeFlyer())
    data = model.createData()
    rng = np.random.default_rng(seed)
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    q[:3] = rng.normal(size=3)
    v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
    out = subprocess.run(
        [STRIDE, "robot", "inspect", ROBOT, "--json", "--q", json.dumps(q.tolist()),
         "--v", json.dumps(v.tolist()), "--a", json.dumps(a.tolist())],
        capture_output=True, text=True, check=True)
    got = json.loads(out.stdout)
    want = {
        "M": pin.crba(model, data, q),
        "h": pin.nonLinearEffects(model, data, q, v),
        "g": pin.computeGeneralizedGravity(model, data, q),
        "tau": pin.rnea(model, data, q, v, a),
        "com": pin.centerOfMass(model, data, q),
        "J_com": pin.jacobianCenterOfMass(model, data, q),
        "A_G": pin.ccrba(model, data, q, v),
    }
    want["M"] = np.triu(want["M"]) + np.triu(want["M"], 1).T
    for key, w in want.items():
        np.testing.assert_allclose(np.array(got[key]), w, rtol=1e-9, atol=1e-9, err_msg=key)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId("foot")
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    foot = got["contacts"]["foot"]
    np.testing.assert_allclose(foot["position"], data.oMf[fid].translation, atol=1e-9)
    np.testing.assert_allclose(np.array(foot["jacobian"]), J, atol=1e-9)
    np.testing.assert_allclose(foot["jdot_v"], acc.vector, atol=1e-9)
