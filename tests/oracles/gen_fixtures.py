"""Oracle fixtures for stride's dynamics core: tests/fixtures/<robot>.json.

    .venv/bin/python tests/oracles/gen_fixtures.py [--out DIR] [robot ...]

Everything is computed by pinocchio (the oracle) from robots/<robot>/robot.urdf,
except `M_mujoco`, MuJoCo's mass matrix of robots/<robot>/scene.xml converted to
pinocchio's velocity convention (tests/oracles/convention.py).

Conventions (pinocchio free-flyer): q = [x y z qx qy qz qw, joints...] where a
continuous joint (the wheels) takes two slots (cos θ, sin θ); v = [base linear
vel in base frame, base angular vel in base frame, joint vels...]; joints in
pinocchio's model order. Matrices are lists of rows. Spatial quantities are
linear-first. Deterministic: fixed seed per robot.

Extra keys beyond the agreed layout (ignore them if you like): "joint_nq" (q slots
per joint), "joint_idx_q"/"joint_idx_v", per state "joint_angles" (one angle per
joint) and "qpos_mujoco"/"qvel_mujoco".
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tomllib
import xml.etree.ElementTree as ET
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)

from convention import Convention, full_mass_matrix  # noqa: E402

ROBOTS = ("point_foot", "wheel_legged_humanoid")
N_STATES = 24


def robot_dir(name):
    return os.path.join(REPO, "robots", name)


def load_robot(name):
    """(pinocchio model, robot.toml dict, urdf joint->child link map)."""
    import pinocchio as pin

    d = robot_dir(name)
    with open(os.path.join(d, "robot.toml"), "rb") as f:
        cfg = tomllib.load(f)
    urdf = os.path.join(d, cfg["robot"]["urdf"])
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    root = ET.parse(urdf).getroot()
    child = {j.get("name"): j.find("child").get("link") for j in root.findall("joint")}
    return model, cfg, child, urdf


def body_masses(model, cfg, child):
    out = {}
    for jid in range(1, model.njoints):
        name = model.names[jid]
        link = cfg["robot"]["base_link"] if name == "root_joint" else child[name]
        out[link] = float(model.inertias[jid].mass)
    return out


def rolling_contact_point(c, R, contact):
    """Lowest point on flat ground (normal n = z) of a rolling contact with centre c.

    Ball: p = c - r n. Wheel of world axis a and crown radius rho (the tread's cross-section):
    p = c - (r - rho) d - rho n, d = normalize((a x n) x a)."""
    n = np.array([0.0, 0.0, 1.0])
    r = contact["radius"]
    if contact["kind"] == "ball":
        return c - r * n
    a = R @ np.asarray(contact["axis"], float)
    t = np.cross(a, n)
    d = np.cross(t, a)
    d /= np.linalg.norm(d)
    rho = contact.get("crown_radius", 0.0)
    return c - (r - rho) * d - rho * n


def rolling_offset(R, w, contact):
    """o = p - c of a rolling contact (body orientation R, angular velocity w, world) and do/dt."""
    n = np.array([0.0, 0.0, 1.0])
    r = contact["radius"]
    if contact["kind"] == "ball":
        return -r * n, np.zeros(3)
    rho = contact.get("crown_radius", 0.0)
    a = R @ np.asarray(contact["axis"], float)
    u = n - a * a.dot(n)
    d = u / np.linalg.norm(u)
    a_dot = np.cross(w, a)
    u_dot = -a_dot * a.dot(n) - a * a_dot.dot(n)
    d_dot = (u_dot - d * d.dot(u_dot)) / np.linalg.norm(u)
    return -(r - rho) * d - rho * n, -(r - rho) * d_dot


def rolling_jacobian(model, q, contact):
    """LOCAL_WORLD_ALIGNED Jacobian of the body point at a rolling contact, at q."""
    import pinocchio as pin

    fid = model.getFrameId(contact["frame"], pin.FrameType.BODY)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    T = data.oMf[fid]
    p = rolling_contact_point(T.translation, T.rotation, contact)
    jid = model.frames[fid].parentJoint
    pin.computeJointJacobians(model, data, q)
    J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    J[:3] += np.cross(J[3:].T, p - data.oMi[jid].translation).T  # shift the point: v_p = v_o + w x (p - o)
    return J


def rolling_drift_fd(model, q, v, contact, h=1e-6):
    """d/dt (J(q) v) with v held, by central differences along v."""
    import pinocchio as pin

    qp, qm = pin.integrate(model, q, h * v), pin.integrate(model, q, -h * v)
    return (rolling_jacobian(model, qp, contact) @ v - rolling_jacobian(model, qm, contact) @ v) / (2 * h)


def random_state(model, rng):
    import pinocchio as pin

    q = np.zeros(model.nq)
    q[0:2] = rng.uniform(-1.0, 1.0, 2)
    q[2] = rng.uniform(0.2, 1.2)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    for jid in range(2, model.njoints):
        j = model.joints[jid]
        if j.nq == 1:
            lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
            q[j.idx_q] = rng.uniform(lo, hi)
        elif j.nq == 2:  # continuous (RUBY): (cos, sin)
            th = rng.uniform(-math.pi, math.pi)
            q[j.idx_q:j.idx_q + 2] = [math.cos(th), math.sin(th)]
        else:
            raise ValueError(j)
    assert pin.isNormalized(model, q)
    v = rng.normal(size=model.nv)
    a = rng.normal(size=model.nv)
    return q, v, a


def L(x):
    return np.asarray(x, float).tolist()


def generate(name):
    import mujoco
    import pinocchio as pin

    model, cfg, child, _ = load_robot(name)
    LWA, LOCAL = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, pin.ReferenceFrame.LOCAL
    joint_names = [model.names[j] for j in range(2, model.njoints)]

    # contact frames: point contacts use the URDF frame; balls and wheels get a body-fixed frame on
    # their body, re-placed per state at the current contact point, world-aligned.
    contacts = []
    for c in cfg["contacts"]:
        fid = model.getFrameId(c["frame"], pin.FrameType.BODY)
        assert fid < model.nframes, c
        rec = dict(c)
        if c["kind"] in ("ball", "wheel"):
            f = model.frames[fid]
            cid = model.addFrame(pin.Frame(c["name"], f.parentJoint, fid, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
            rec["_body_fid"], rec["_fid"] = fid, cid
        else:
            rec["_fid"] = fid
        contacts.append(rec)
    data = model.createData()

    mjm = mujoco.MjModel.from_xml_path(os.path.join(robot_dir(name), cfg["robot"]["scene"]))
    mjd = mujoco.MjData(mjm)
    conv = Convention(mjm, joint_names, joint_nq=[model.joints[j].nq for j in range(2, model.njoints)])
    assert conv.nq == model.nq and conv.nv == model.nv

    rng = np.random.default_rng(zlib.crc32(name.encode()))
    states = []
    for _ in range(N_STATES):
        q, v, a = random_state(model, rng)
        # place the rolling contact frames at this q
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for c in contacts:
            if c["kind"] not in ("ball", "wheel"):
                continue
            Tw = data.oMf[c["_body_fid"]]
            p = rolling_contact_point(Tw.translation, Tw.rotation, c)
            jid = model.frames[c["_fid"]].parentJoint
            oMj = data.oMi[jid]
            fr = model.frames[c["_fid"]]
            fr.placement = pin.SE3(oMj.rotation.T, oMj.rotation.T @ (p - oMj.translation))
            model.frames[c["_fid"]] = fr
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        tau = pin.rnea(model, data, q, v, a).copy()
        com = pin.centerOfMass(model, data, q, v).copy()
        vcom = data.vcom[0].copy()
        Jcom = pin.jacobianCenterOfMass(model, data, q).copy()
        Ag = pin.ccrba(model, data, q, v).copy()
        dAg = pin.dccrba(model, data, q, v).copy()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        cs = {}
        for c in contacts:
            fid = c["_fid"]
            oMf = data.oMf[fid]
            cs[c["name"]] = dict(
                position=L(oMf.translation), rotation=L(oMf.rotation),
                jacobian=L(pin.getFrameJacobian(model, data, fid, LWA)),
                jacobian_local=L(pin.getFrameJacobian(model, data, fid, LOCAL)))
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        for c in contacts:
            acc = pin.getFrameClassicalAcceleration(model, data, c["_fid"], LWA)
            lin = acc.linear.copy()
            if c["kind"] in ("ball", "wheel"):
                # The contact point p(q) = c + o(q) moves over the body as it rolls:
                # d/dt(J v) = a_classical - w x (w x o) + w x do/dt (see Contact::jdot_v).
                w = pin.getFrameVelocity(model, data, c["_fid"], LWA).angular
                o, o_dot = rolling_offset(data.oMf[c["_body_fid"]].rotation, w, c)
                lin += -np.cross(w, np.cross(w, o)) + np.cross(w, o_dot)
            cs[c["name"]]["jdot_v"] = L(np.concatenate([lin, acc.angular]))
            fd = rolling_drift_fd(model, q, v, c) if c["kind"] in ("ball", "wheel") else None
            if fd is not None:  # the formula against pinocchio's J(q) v differentiated along v
                assert np.allclose(lin, fd[:3], atol=1e-5) and np.allclose(acc.angular, fd[3:], atol=1e-5), (lin, fd)
        # MuJoCo's mass matrix, in pinocchio's velocity convention
        mjd.qpos[:] = conv.q_to_mj(q)
        mjd.qvel[:] = conv.v_to_mj(q, v)
        mujoco.mj_forward(mjm, mjd)
        M_mj = conv.mass_matrix_from_mj(q, full_mass_matrix(mjm, mjd))
        states.append(dict(
            q=L(q), v=L(v), a=L(a), joint_angles=L(conv.joint_angles(q)),
            qpos_mujoco=L(mjd.qpos), qvel_mujoco=L(mjd.qvel),
            M=L(M), h=L(h), g=L(g), tau=L(tau), com=L(com), vcom=L(vcom), J_com=L(Jcom),
            A_G=L(Ag), dA_G_v=L(dAg @ v), contacts=cs, M_mujoco=L(M_mj)))

    out_contacts = [{k: v for k, v in c.items() if not k.startswith("_")} for c in contacts]
    return dict(
        robot=name, nq=int(model.nq), nv=int(model.nv), joint_names=joint_names,
        joint_nq=[int(model.joints[j].nq) for j in range(2, model.njoints)],
        joint_idx_q=[int(model.joints[j].idx_q) for j in range(2, model.njoints)],
        joint_idx_v=[int(model.joints[j].idx_v) for j in range(2, model.njoints)],
        gravity=L(model.gravity.linear),
        total_mass=float(pin.computeTotalMass(model)), body_masses=body_masses(model, cfg, child),
        contacts=out_contacts, states=states)


def dumps(obj, indent=0):
    """JSON with numeric lists on one line (readable diffs, exact float repr)."""
    pad = " " * indent
    if isinstance(obj, dict):
        items = [f'{pad} {json.dumps(k)}: {dumps(v, indent + 1).lstrip()}' for k, v in obj.items()]
        return pad + "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list) and obj and all(isinstance(x, list) for x in obj) and \
            all(isinstance(y, (int, float)) for x in obj for y in x):
        return pad + "[" + ", ".join(json.dumps(x) for x in obj) + "]"
    if isinstance(obj, list) and any(isinstance(x, (dict, list)) for x in obj):
        return pad + "[\n" + ",\n".join(dumps(x, indent + 1) for x in obj) + "\n" + pad + "]"
    return pad + json.dumps(obj)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(REPO, "tests", "fixtures"))
    ap.add_argument("robots", nargs="*", default=list(ROBOTS))
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    for name in args.robots:
        fx = generate(name)
        path = os.path.join(args.out, f"{name}.json")
        with open(path, "w") as f:
            f.write(dumps(fx) + "\n")
        print(f"{path}: nq={fx['nq']} nv={fx['nv']} states={len(fx['states'])} mass={fx['total_mass']:.3f}")


if __name__ == "__main__":
    main()
