"""Loading a robot folder (scene.xml, robot.toml, optional robot.urdf) into
what the bridge needs: the MuJoCo model, the schema joint order, actuators,
IMU sensors and contact sites."""

from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np


def urdf_joint_order(urdf_path: Path) -> list[str]:
    """Movable joints of a URDF in tree order: depth first from the root
    link, children in file order (pinocchio's order)."""
    root = ET.parse(urdf_path).getroot()
    joints = root.findall("joint")
    children: dict[str, list[ET.Element]] = {}
    child_links = set()
    for j in joints:
        parent = j.find("parent").get("link")
        children.setdefault(parent, []).append(j)
        child_links.add(j.find("child").get("link"))
    roots = [l.get("name") for l in root.findall("link") if l.get("name") not in child_links]
    if len(roots) != 1:
        raise ValueError(f"{urdf_path}: expected one root link, found {roots}")
    order: list[str] = []
    stack = [roots[0]]

    def visit(link: str) -> None:
        for j in children.get(link, []):
            if j.get("type") not in ("fixed", "floating", "planar"):
                order.append(j.get("name"))
            visit(j.find("child").get("link"))

    visit(stack[0])
    return order


def _find_toml_str(d: dict, *paths: str) -> str | None:
    for p in paths:
        cur = d
        for k in p.split("."):
            if not isinstance(cur, dict) or k not in cur:
                cur = None
                break
            cur = cur[k]
        if isinstance(cur, str):
            return cur
    return None


@dataclass
class RobotSpec:
    name: str
    folder: Path
    scene: Path
    joint_names: list[str]
    toml: dict = field(default_factory=dict)


def load_robot_spec(folder: str | Path) -> RobotSpec:
    folder = Path(folder)
    scene = folder / "scene.xml"
    toml: dict = {}
    if (folder / "robot.toml").exists():
        toml = tomllib.loads((folder / "robot.toml").read_text())
        s = _find_toml_str(toml, "robot.scene", "mujoco.scene", "robot.mujoco.scene", "scene", "files.scene")
        if s:
            scene = folder / s
    if not scene.exists():
        raise FileNotFoundError(f"{scene}: no MuJoCo scene in the robot folder")
    name = _find_toml_str(toml, "name", "robot.name") or folder.name
    urdf_name = _find_toml_str(toml, "urdf", "robot.urdf", "files.urdf") or "robot.urdf"
    urdf = folder / urdf_name
    if urdf.exists():
        joints = urdf_joint_order(urdf)
    else:
        m = mujoco.MjModel.from_xml_path(str(scene))
        joints = [
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
            for j in range(m.njnt)
            if int(m.jnt_type[j]) in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
        ]
    return RobotSpec(name=name, folder=folder, scene=scene, joint_names=joints, toml=toml)


@dataclass
class Actuation:
    """Per schema joint: actuator id, gear and joint-torque limits."""

    actuator_ids: np.ndarray
    gear: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray


def actuation_for(model: mujoco.MjModel, joint_names: list[str]) -> Actuation:
    ids, gear, lo, hi = [], [], [], []
    for name in joint_names:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        found = [
            a
            for a in range(model.nu)
            if int(model.actuator_trntype[a]) == mujoco.mjtTrn.mjTRN_JOINT and model.actuator_trnid[a, 0] == jid
        ]
        if len(found) != 1:
            raise ValueError(f"joint {name!r}: need exactly one joint actuator (motor), found {len(found)}")
        a = found[0]
        g = float(model.actuator_gear[a, 0])
        if g == 0.0 or int(model.actuator_gaintype[a]) != mujoco.mjtGain.mjGAIN_FIXED or model.actuator_gainprm[a, 0] != 1.0 \
                or int(model.actuator_biastype[a]) != mujoco.mjtBias.mjBIAS_NONE:
            raise ValueError(f"joint {name!r}: actuator {a} is not a plain motor (gain 1, no bias, gear != 0)")
        # Actuator force = ctrl, clamped by ctrlrange and forcerange; joint torque = gear * force.
        f0, f1 = (model.actuator_ctrlrange[a] if model.actuator_ctrllimited[a] else (-np.inf, np.inf))
        if model.actuator_forcelimited[a]:
            f0, f1 = max(f0, model.actuator_forcerange[a, 0]), min(f1, model.actuator_forcerange[a, 1])
        t0, t1 = sorted((g * f0, g * f1))
        ids.append(a)
        gear.append(g)
        lo.append(t0)
        hi.append(t1)
    return Actuation(np.array(ids, dtype=int), np.array(gear), np.array(lo), np.array(hi))


@dataclass
class Sensors:
    quat_adr: int | None  # framequat (w x y z)
    gyro_adr: int | None
    acc_adr: int | None
    touch_names: list[str]
    touch_adr: np.ndarray
    # robot.toml [[contacts]]: name and the body whose contacts are summed
    contact_names: list[str] = field(default_factory=list)
    contact_bodies: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))


def contacts_from_toml(model: mujoco.MjModel, toml: dict) -> tuple[list[str], np.ndarray]:
    """robot.toml `[[contacts]]` entries (name, frame = a site or body name)."""
    names, bodies = [], []
    for c in toml.get("contacts", []) or []:
        frame = c.get("frame") or c.get("site") or c.get("body") or c.get("name")
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, frame)
        if sid >= 0:
            bid = int(model.site_bodyid[sid])
        else:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, frame)
            if bid < 0:
                raise ValueError(f"robot.toml contact {c!r}: no site or body {frame!r} in the scene")
        names.append(str(c.get("name", frame)))
        bodies.append(bid)
    return names, np.array(bodies, dtype=int)


def sensors_for(model: mujoco.MjModel, toml: dict | None = None) -> Sensors:
    S = mujoco.mjtSensor

    def first(t):
        for i in range(model.nsensor):
            if int(model.sensor_type[i]) == t:
                return int(model.sensor_adr[i])
        return None

    touch = [i for i in range(model.nsensor) if int(model.sensor_type[i]) == S.mjSENS_TOUCH]
    cnames, cbodies = contacts_from_toml(model, toml or {})
    return Sensors(
        contact_names=cnames,
        contact_bodies=cbodies,
        quat_adr=first(S.mjSENS_FRAMEQUAT),
        gyro_adr=first(S.mjSENS_GYRO),
        acc_adr=first(S.mjSENS_ACCELEROMETER),
        touch_names=[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, i) for i in touch],
        touch_adr=np.array([int(model.sensor_adr[i]) for i in touch], dtype=int),
    )
