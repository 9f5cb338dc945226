"""tools/report.py on synthetic run folders: a walking run with pushes and a fixed-base run.

    .venv/bin/python -m pytest -q tests/oracles/test_report.py
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "tools", "report.py")
sys.path.insert(0, os.path.join(ROOT, "tools"))

import report  # noqa: E402

JOINTS = ["left_hip_abduction", "left_hip_flexion", "left_knee", "right_hip_abduction", "right_hip_flexion", "right_knee"]
CONTACTS = ["left_foot", "right_foot"]
WALK_STAGES = ["dynamics", "planner", "swing", "balance", "kinematic_wbc", "dynamic_wbc"]
FIGURES = ["top_view.png", "velocity.png", "step_timing.png", "contact_forces.png", "latency.png"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def header(stages: list[str]) -> list[str]:
    h = ["t", "tick", "tick_us"] + [f"{s}_us" for s in stages]
    h += ["safe_mode", "faults", "phase", "cmd_vx", "cmd_vy", "cmd_yaw_rate"]
    h += [f"base_{a}" for a in ("x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz")]
    for p in ("q", "v", "tau"):
        h += [f"{p}_{j}" for j in JOINTS]
    for p in ("com", "vcom", "dcm"):
        h += [f"{p}_{a}" for a in "xyz"]
    h += ["steps", "step_duration"]
    for c in CONTACTS:
        h += [f"{c}_stance"] + [f"{c}_{k}_{a}" for k in ("target", "force", "pos") for a in "xyz"]
    return h


def stage_stats(stages, rng):
    return [{"name": s, "plugin": "fake", "us": {"count": 1, "p50": float(rng.uniform(2, 20)),
                                                   "p99": float(rng.uniform(20, 60)), "max": 300.0, "mean": 10.0}}
            for s in stages]


def write_walk_run(d, n=20000, fall=True):
    """A fake biped: stands 0.5 s, steps in place until 1.5 s, then walks at 0.5 m/s; two pushes, falls near the end."""
    rng = np.random.default_rng(0)
    dt = 1e-3
    h = header(WALK_STAGES)
    A = np.zeros((n, len(h)))
    col = {name: i for i, name in enumerate(h)}
    t = np.arange(n) * dt
    A[:, col["t"]] = t
    A[:, col["tick"]] = np.arange(n)
    for s in WALK_STAGES:
        A[:, col[f"{s}_us"]] = rng.lognormal(np.log(8), 0.4, n)
    A[:, col["tick_us"]] = sum(A[:, col[f"{s}_us"]] for s in WALK_STAGES) + 3
    phase = np.where(t < 0.5, 0, np.where(t < 1.5, 1, 2))
    A[:, col["phase"]] = phase
    A[:, col["cmd_vx"]] = np.where(phase == 2, 0.5, 0.0)
    vx = np.where(phase == 2, 0.5 * (1 - np.exp(-(t - 1.5) / 0.3)), 0.0) + 0.02 * np.sin(20 * t)
    x = np.cumsum(vx) * dt
    y = 0.03 * np.sin(np.pi * t / 0.25) * (t > 0.5)
    A[:, col["base_vx"]], A[:, col["base_vy"]] = vx, np.gradient(y, dt)
    A[:, col["base_x"]], A[:, col["base_y"]], A[:, col["base_z"]], A[:, col["base_qw"]] = x, y, 0.8, 1.0
    A[:, col["com_x"]], A[:, col["com_y"]], A[:, col["com_z"]] = x, y, 0.66
    A[:, col["vcom_x"]], A[:, col["vcom_y"]] = vx, np.gradient(y, dt)
    A[:, col["dcm_x"]], A[:, col["dcm_y"]] = x + vx * 0.26, y + np.gradient(y, dt) * 0.26
    # alternate single support every 0.25 s after 0.5 s (left swings first)
    step_t = 0.25
    k = np.floor((t - 0.5) / step_t).astype(int)
    walking = t >= 0.5
    left_stance = ~walking | (k % 2 == 1)
    right_stance = ~walking | (k % 2 == 0)
    A[:, col["steps"]] = np.where(walking, k, 0)
    A[:, col["step_duration"]] = np.where(walking, step_t + 0.02 * np.sin(3 * t), 0.0)
    for c, stance, side in (("left_foot", left_stance, 0.1), ("right_foot", right_stance, -0.1)):
        A[:, col[f"{c}_stance"]] = stance
        # the foot sits where it landed: x of the CoM at touchdown + a bit
        td = np.flatnonzero(np.diff(stance.astype(int)) == 1) + 1
        land = np.zeros(n)
        idx = np.searchsorted(td, np.arange(n), side="right") - 1
        land = np.where(idx >= 0, x[td[np.clip(idx, 0, None)]] + 0.1, 0.0) if len(td) else land
        A[:, col[f"{c}_pos_x"]] = np.where(stance, land, x + 0.05)
        A[:, col[f"{c}_pos_y"]] = side
        A[:, col[f"{c}_target_x"]] = x + 0.12
        A[:, col[f"{c}_target_y"]] = side
        A[:, col[f"{c}_force_z"]] = np.where(stance, 200.0, 0.0)
        A[:, col[f"{c}_force_x"]] = np.where(stance, 20.0 * np.sin(t), 0.0)
        A[:, col[f"{c}_force_y"]] = np.where(stance, 10.0, 0.0)
    fall_t = t[-1] - 0.5 if fall else None
    if fall:
        A[t >= fall_t, col["safe_mode"]] = 1
    os.makedirs(d, exist_ok=True)
    np.savetxt(os.path.join(d, "telemetry.csv"), A, delimiter=",", header=",".join(h), comments="", fmt="%.6g")
    step_ends = t[np.flatnonzero(np.diff(A[:, col["steps"]]) > 0) + 1]
    summary = {
        "bridge": {"control_dt": dt, "fixed_base": False, "mode": "lockstep", "sim_dt": dt},
        "config": "configs/fake_walk.toml", "robot": "point_foot", "duration_s": float(t[-1]), "ticks": n,
        "rate_hz": 1000.0, "overruns": 0, "telemetry_dropped": 0, "safe_mode": bool(fall),
        "clamped_torques": 0, "qp_failures": {"planner": 0.0},
        "fell": fall, "fall_time_s": fall_t,
        "faults": [{"message": "the robot fell", "source": "fall", "tick": int(fall_t / dt), "time_s": fall_t}] if fall else [],
        "phases": [{"name": "stand", "start_s": 0.0, "end_s": 0.499}, {"name": "step_in_place", "start_s": 0.5, "end_s": 1.499},
                   {"name": "walk", "start_s": 1.5, "end_s": float(t[-1])}],
        "pushes": [{"at_s": 3.0, "force_n": [0.0, 60.0, 0.0], "duration_s": 0.1, "impulse_ns": 6.0, "recovered": True},
                   {"at_s": 6.0, "force_n": [-80.0, 0.0, 0.0], "duration_s": 0.1, "impulse_ns": 8.0, "recovered": False}],
        "stages": stage_stats(WALK_STAGES, rng),
        "tick_us": {"p50": 50.0, "p99": 120.0, "max": 400.0, "mean": 55.0},
        "walk": {"steps": len(step_ends), "forward_velocity": 0.45, "sideways_velocity": 0.0, "yaw_rate": 0.0,
                 "mean_velocity_world": [0.45, 0.0], "lateral_drift_m": 0.03,
                 "window_s": [1.5, float(t[-1])],
                 "step_duration_s": {"min": 0.25, "mean": 0.25, "max": 0.25},
                 "step_durations": [[float(b), float(b - a)] for a, b in zip(step_ends[:-1], step_ends[1:])]},
    }
    json.dump(summary, open(os.path.join(d, "summary.json"), "w"), indent=2)
    return d


def write_fixed_base_run(d, n=2000):
    """Joint tracking on a fixed base: contact columns exist but never change, no walk section, other stages."""
    rng = np.random.default_rng(1)
    stages = ["dynamics", "joint_controller"]
    h = header(stages)
    A = np.zeros((n, len(h)))
    col = {name: i for i, name in enumerate(h)}
    t = np.arange(n) * 1e-3
    A[:, col["t"]], A[:, col["tick"]] = t, np.arange(n)
    for s in stages:
        A[:, col[f"{s}_us"]] = rng.lognormal(np.log(3), 0.3, n)
    A[:, col["tick_us"]] = A[:, col["dynamics_us"]] + A[:, col["joint_controller_us"]] + 1
    A[:, col["phase"]] = 2
    A[:, col["base_z"]], A[:, col["base_qw"]] = 0.8, 1.0
    for j in JOINTS:
        A[:, col[f"q_{j}"]] = 0.3 * np.sin(2 * np.pi * t)
    for c in CONTACTS:
        A[:, col[f"{c}_stance"]] = 1
    os.makedirs(d, exist_ok=True)
    np.savetxt(os.path.join(d, "telemetry.csv"), A, delimiter=",", header=",".join(h), comments="", fmt="%.6g")
    summary = {
        "bridge": {"fixed_base": True}, "robot": "point_foot", "config": "configs/fake_fixed.toml",
        "duration_s": float(t[-1]), "ticks": n, "rate_hz": 1000.0, "fell": False, "fall_time_s": None, "faults": [],
        "phases": [{"name": "walk", "start_s": 0.0, "end_s": float(t[-1])}], "pushes": [],
        "stages": stage_stats(stages, rng), "tick_us": {"p50": 6.0, "p99": 10.0, "max": 100.0},
        "walk": None,
    }
    json.dump(summary, open(os.path.join(d, "summary.json"), "w"), indent=2)
    return d


def assert_png(path):
    assert os.path.exists(path), path
    assert os.path.getsize(path) > 5000, f"{path} is suspiciously small"
    with open(path, "rb") as f:
        assert f.read(8) == PNG_MAGIC, path


def test_walking_run_makes_every_figure(tmp_path):
    # 20k rows, a 20 s run at 1 kHz; no wall-clock limit here (the machine is shared)
    d = write_walk_run(str(tmp_path / "walk"), n=20000)
    made, skipped = report.report(d)
    assert made == FIGURES and skipped == []
    for f in FIGURES:
        assert_png(os.path.join(d, "report", f))
    index = open(os.path.join(d, "report", "index.md")).read()
    for f in FIGURES:
        assert f"]({f})" in index
    assert "FELL" in index and "| 6.00 |" in index and "**no**" in index  # fall + unrecovered push listed
    # The walk line reports the summary's heading-frame figures, and the world-frame mean by that name.
    assert "forward 0.450 m/s, sideways 0.000 m/s, yaw rate 0.000 rad/s" in index, index
    assert "world-frame mean v_x 0.450 m/s" in index, index


def test_fixed_base_run_skips_walking_figures(tmp_path):
    d = write_fixed_base_run(str(tmp_path / "fixed"))
    made, skipped = report.report(d)
    assert made == ["latency.png"]
    assert {f for f, _ in skipped} == set(FIGURES) - {"latency.png"}
    assert_png(os.path.join(d, "report", "latency.png"))
    for f in set(FIGURES) - {"latency.png"}:
        assert not os.path.exists(os.path.join(d, "report", f))
    index = open(os.path.join(d, "report", "index.md")).read()
    assert "## Skipped" in index and "fixed-base" in index and "no walking" in index


def test_cli_several_runs_and_no_summary_walk_section(tmp_path):
    """The command line takes several folders; step durations fall back to the `steps` counter."""
    a = write_walk_run(str(tmp_path / "a"), n=3000, fall=False)
    s = json.load(open(os.path.join(a, "summary.json")))
    del s["walk"]
    json.dump(s, open(os.path.join(a, "summary.json"), "w"))
    b = write_fixed_base_run(str(tmp_path / "b"), n=500)
    r = subprocess.run([sys.executable, SCRIPT, a, b], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for f in FIGURES:
        assert_png(os.path.join(a, "report", f))
    assert_png(os.path.join(b, "report", "latency.png"))
    assert "skipped top_view.png" in r.stdout

