#!/usr/bin/env python3
"""Plots of a `stride run` folder, readable at a glance.

    .venv/bin/python tools/report.py RUN_DIR [RUN_DIR ...]

Reads RUN_DIR/telemetry.csv (one row per control tick) and RUN_DIR/summary.json,
writes RUN_DIR/report/{top_view,velocity,step_timing,contact_forces,latency}.png
and RUN_DIR/report/index.md (figures + key numbers). Figures that make no sense
for a run (fixed base: no steps, no contact forces) are skipped and index.md says why.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import tomllib

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

PHASE_NAMES = {0: "stand", 1: "step in place", 2: "walk"}
PHASE_COLORS = {0: "#dddddd", 1: "#fde7c4", 2: "#d6ecd2"}
FOOT_MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]
FOOT_COLORS = ["tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray"]
DPI = 110


# --------------------------------------------------------------------------- loading

class Run:
    """Telemetry columns as a dict of float arrays plus the parsed summary."""

    def __init__(self, run_dir: str):
        self.dir = run_dir
        self.cols = load_csv(os.path.join(run_dir, "telemetry.csv"))
        spath = os.path.join(run_dir, "summary.json")
        self.summary = json.load(open(spath)) if os.path.exists(spath) else {}
        cpath = os.path.join(run_dir, "config.toml")
        self.config = {}
        if os.path.exists(cpath):
            try:
                self.config = tomllib.load(open(cpath, "rb"))
            except (tomllib.TOMLDecodeError, OSError):
                self.config = {}
        self.t = self.cols["t"]
        self.n = len(self.t)
        self.contacts = sorted(
            {c[: -len("_stance")] for c in self.cols if c.endswith("_stance")},
            key=lambda c: list(self.cols).index(c + "_stance"),
        )
        self.stages = [c[: -len("_us")] for c in self.cols if c.endswith("_us") and c != "tick_us"]
        self.pushes = [p for p in (self.summary.get("pushes") or []) if p.get("at_s") is not None]
        self.fall_time = self.summary.get("fall_time_s") if self.summary.get("fell") else None
        walk = self.summary.get("walk") or {}
        self.step_durations = np.array(walk.get("step_durations") or [], dtype=float).reshape(-1, 2)
        self.fixed_base = bool((self.summary.get("bridge") or {}).get("fixed_base", False))

    def has(self, *names: str) -> bool:
        return all(n in self.cols for n in names)

    def col(self, name: str, default: float = np.nan) -> np.ndarray:
        return self.cols[name] if name in self.cols else np.full(self.n, default)

    def at(self, name: str, t: float) -> float:
        i = int(np.clip(np.searchsorted(self.t, t), 0, self.n - 1))
        return float(self.col(name)[i])

    def touchdowns(self, contact: str) -> np.ndarray:
        """Indices where `<contact>_stance` goes 0→1 (plus tick 0 when it starts in stance)."""
        s = self.col(contact + "_stance", 0.0) > 0.5
        idx = np.flatnonzero(~s[:-1] & s[1:]) + 1
        if self.n and s[0]:
            idx = np.concatenate([[0], idx])
        return idx

    def stance_changes(self) -> int:
        return sum(int(np.count_nonzero(np.diff(self.col(c + "_stance", 0.0) > 0.5))) for c in self.contacts)

    def is_walking(self) -> bool:
        moving = self.has("base_x", "base_y") and np.ptp(self.col("base_x")) + np.ptp(self.col("base_y")) > 1e-6
        return not self.fixed_base and moving and self.stance_changes() > 0


def load_csv(path: str) -> dict[str, np.ndarray]:
    with open(path) as f:
        header = f.readline().strip().split(",")
    header = [h.strip() for h in header]
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=float)
    except ValueError:  # empty fields, odd tokens: the slow, forgiving path
        data = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=float, invalid_raise=False)
        data = np.atleast_2d(data)
    if data.size == 0:
        data = np.zeros((0, len(header)))
    if data.shape[1] != len(header):
        raise ValueError(f"{path}: {data.shape[1]} columns but {len(header)} header names")
    return {h: data[:, i] for i, h in enumerate(header)}


# --------------------------------------------------------------------------- decorations

def phase_spans(run: Run) -> list[tuple[float, float, int]]:
    """(start, end, phase) runs of the CSV `phase` column."""
    if "phase" not in run.cols or run.n == 0:
        return []
    p = np.round(run.cols["phase"]).astype(int)
    cuts = np.flatnonzero(np.diff(p)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [run.n - 1]])
    return [(run.t[a], run.t[b], int(p[a])) for a, b in zip(starts, ends)]


def shade(ax, run: Run, legend: bool = True):
    """Phases as background bands, safe mode hatched, pushes as orange bands, fall as a red line."""
    handles = []
    seen = set()
    for a, b, ph in phase_spans(run):
        ax.axvspan(a, b, color=PHASE_COLORS.get(ph, "#eeeeee"), alpha=0.6, lw=0, zorder=0)
        if ph not in seen:
            seen.add(ph)
            handles.append(Patch(color=PHASE_COLORS.get(ph, "#eeeeee"), alpha=0.6, label=PHASE_NAMES.get(ph, f"phase {ph}")))
    sm = run.col("safe_mode", 0.0) > 0.5
    if sm.any():
        i0 = int(np.argmax(sm))
        ax.axvspan(run.t[i0], run.t[-1], facecolor="none", edgecolor="red", hatch="///", alpha=0.3, lw=0, zorder=0)
        handles.append(Patch(facecolor="none", edgecolor="red", hatch="///", alpha=0.5, label="safe mode"))
    for k, p in enumerate(run.pushes):
        ax.axvspan(p["at_s"], p["at_s"] + max(p.get("duration_s", 0.0), 0.005), color="tab:orange", alpha=0.5, lw=0, zorder=1)
        ax.axvline(p["at_s"], color="tab:orange", lw=1.2, zorder=1)
    if run.pushes:
        handles.append(Patch(color="tab:orange", alpha=0.7, label="push"))
    if run.fall_time is not None:
        ax.axvline(run.fall_time, color="red", lw=2, zorder=3)
        handles.append(Line2D([], [], color="red", lw=2, label=f"fall {run.fall_time:.2f} s"))
    return handles if legend else []


def annotate_pushes(ax, run: Run):
    """Small text label per push at the top of an axis."""
    for p in run.pushes:
        f = np.asarray(p.get("force_n", [0, 0, 0]), dtype=float).ravel()
        mag = float(np.linalg.norm(f)) if f.size else 0.0
        ok = p.get("recovered")
        txt = f"{mag:.0f} N" + ("" if ok is None else (" ✓" if ok else " ✗"))
        ax.annotate("push " + txt, (p["at_s"], 0.0), xycoords=("data", "axes fraction"), xytext=(3, 3),
                    textcoords="offset points", fontsize=8, color="darkorange", va="bottom", fontweight="bold")


def title_of(run: Run, what: str) -> str:
    s = run.summary
    bits = [os.path.basename(os.path.normpath(run.dir))]
    if s.get("robot"):
        bits.append(str(s["robot"]))
    if s.get("fell"):
        bits.append(f"FELL at {run.fall_time:.2f} s" if run.fall_time is not None else "FELL")
    return f"{what} — " + ", ".join(bits)


def save(fig, path: str):
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# --------------------------------------------------------------------------- figures

def fig_top_view(run: Run, out: str):
    # size the figure to the path so a long straight walk is not a sliver in a square
    xs = np.concatenate([run.col("com_x")] + [run.col(c + "_pos_x") for c in run.contacts])
    ys = np.concatenate([run.col("com_y")] + [run.col(c + "_pos_y") for c in run.contacts])
    dx = max(float(np.nanmax(xs) - np.nanmin(xs)), 0.2)
    dy = max(float(np.nanmax(ys) - np.nanmin(ys)), 0.2)
    width = 14.0 if dx / dy > 4 else 10.0
    height = float(np.clip(width * dy / dx * 1.15, 3.0, 8.0)) + 1.6  # + room for the legend below
    fig, ax = plt.subplots(figsize=(width, height), layout="constrained")
    ax.plot(run.col("com_x"), run.col("com_y"), color="black", lw=1.5, label="CoM")
    if run.has("dcm_x", "dcm_y"):
        ax.plot(run.cols["dcm_x"], run.cols["dcm_y"], color="tab:red", lw=1, alpha=0.8, ls="--", label="DCM")
    # feet are drawn up to the fall (after it, "stance" is the robot lying on the ground)
    t_end = run.fall_time if run.fall_time is not None else run.t[-1]
    alive = run.t <= t_end
    all_td = np.unique(np.concatenate([run.touchdowns(c) for c in run.contacts]))
    all_td = all_td[all_td > 0]
    step_no = {int(i): k + 1 for k, i in enumerate(all_td)}
    for k, c in enumerate(run.contacts):
        m, col = FOOT_MARKERS[k % len(FOOT_MARKERS)], FOOT_COLORS[k % len(FOOT_COLORS)]
        stance = (run.col(c + "_stance", 0.0) > 0.5) & alive
        px, py = run.col(c + "_pos_x"), run.col(c + "_pos_y")
        # foot while in stance: tiny dots (slip shows as a smear)
        ax.plot(np.where(stance, px, np.nan), np.where(stance, py, np.nan), color=col, lw=2.5, alpha=0.35)
        td = run.touchdowns(c)
        td = td[run.t[td] <= t_end]
        ax.scatter(px[td], py[td], marker=m, s=70, facecolor=col, edgecolor="black", lw=0.6, zorder=4,
                   label=f"{c} touchdown (n = step #)")
        for i in td:
            if len(step_no) > 30 and step_no.get(int(i), 0) % 5:
                continue  # long runs: number every 5th step only
            ax.annotate(str(step_no[i]) if i > 0 else "0", (px[i], py[i]), xytext=(4, 4),
                        textcoords="offset points", fontsize=7, color=col)
        # planned landing target: the target the planner held just before each touchdown, faint & hollow
        if run.has(c + "_target_x", c + "_target_y"):
            tx, ty = run.cols[c + "_target_x"], run.cols[c + "_target_y"]
            swing = ~stance & alive
            ax.plot(np.where(swing, tx, np.nan), np.where(swing, ty, np.nan), color=col, lw=0.8, alpha=0.25)
            pre = td[td > 0] - 1
            ax.scatter(tx[pre], ty[pre], marker=m, s=70, facecolor="none", edgecolor=col, alpha=0.45, lw=1.0,
                       zorder=3, label=f"{c} planned target")
    for p in run.pushes:
        x, y = run.at("com_x", p["at_s"]), run.at("com_y", p["at_s"])
        f = np.asarray(p.get("force_n", [0, 0, 0]), dtype=float).ravel()
        ax.scatter([x], [y], marker="*", s=250, color="tab:orange", edgecolor="black", zorder=5)
        fxy = f[:2] if f.size >= 2 else np.zeros(2)
        if np.linalg.norm(fxy) > 0:
            d = fxy / np.linalg.norm(fxy) * 0.08
            ax.annotate("", (x + d[0], y + d[1]), (x, y), arrowprops=dict(arrowstyle="->", color="tab:orange", lw=2))
        ax.annotate(f"push {np.linalg.norm(f):.0f} N @ {p['at_s']:.2f} s", (x, y), xytext=(6, -14),
                    textcoords="offset points", fontsize=8, color="tab:orange")
    if run.pushes:
        ax.scatter([], [], marker="*", s=150, color="tab:orange", edgecolor="black", label="push (CoM at push)")
    if run.fall_time is not None:
        x, y = run.at("com_x", run.fall_time), run.at("com_y", run.fall_time)
        ax.scatter([x], [y], marker="X", s=180, color="red", edgecolor="black", zorder=6, label=f"fall {run.fall_time:.2f} s")
    ax.scatter([run.col("com_x")[0]], [run.col("com_y")[0]], marker=">", s=80, color="black", zorder=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.04)
    ax.set_xlabel("x [m] (world)")
    ax.set_ylabel("y [m] (world)")
    ax.grid(True, alpha=0.3)
    fig.legend(loc="outside lower center", fontsize=8, ncol=5)
    ax.set_title(title_of(run, "Top view: CoM, DCM, footsteps"))
    save(fig, out)


def rolling_mean(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1 or len(x) < n:
        return x
    c = np.cumsum(np.insert(np.nan_to_num(x), 0, 0.0))
    m = (c[n:] - c[:-n]) / n
    pad = n // 2
    return np.concatenate([np.full(pad, np.nan), m, np.full(len(x) - len(m) - pad, np.nan)])


def heading_frame(run: Run, vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame (vx, vy) turned into the base's heading frame (the frame of the velocity
    command): forward and sideways, as summary.json's walk figures."""
    if not run.has("base_qx", "base_qy", "base_qz", "base_qw"):
        return vx, vy
    x, y, z, w = (run.cols[f"base_q{a}"] for a in "xyzw")
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    c, s = np.cos(yaw), np.sin(yaw)
    return c * vx + s * vy, -s * vx + c * vy


def fig_velocity(run: Run, out: str):
    dt = float(np.median(np.diff(run.t))) if run.n > 1 else 1e-3
    win = max(1, int(round(0.05 / max(dt, 1e-6))))  # 50 ms moving average
    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True, layout="constrained")
    base = heading_frame(run, run.col("base_vx"), run.col("base_vy"))
    com = heading_frame(run, run.cols["vcom_x"], run.cols["vcom_y"]) if run.has("vcom_x", "vcom_y") else None
    for k, (ax, axis, name) in enumerate(zip(axes, "xy", ["forward v_x", "sideways v_y"])):
        handles = shade(ax, run)
        v = base[k]
        ax.plot(run.t, v, color="tab:blue", lw=0.6, alpha=0.35)
        h1, = ax.plot(run.t, rolling_mean(v, win), color="tab:blue", lw=1.6, label=f"base {name} (50 ms mean)")
        h2, = ax.plot(run.t, run.col(f"cmd_v{axis}"), color="black", lw=1.6, ls="--", label=f"command {name}")
        hs = [h1, h2]
        if com is not None:
            h3, = ax.plot(run.t, rolling_mean(com[k], win), color="tab:green", lw=1, alpha=0.8,
                          label=f"CoM {name} (50 ms mean)")
            hs.append(h3)
        ax.set_ylabel(f"{name} [m/s]")
        ax.grid(True, alpha=0.3)
        annotate_pushes(ax, run)
        ax.legend(handles=hs + handles, loc="upper left", fontsize=8, ncol=3)
        lo, hi = np.nanpercentile(np.concatenate([v, run.col(f"cmd_v{axis}")]), [0.5, 99.5])
        span = max(hi - lo, 0.2)
        ax.set_ylim(lo - 0.25 * span, hi + 0.45 * span)
    axes[-1].set_xlabel("t [s]")
    axes[-1].set_xlim(run.t[0], run.t[-1])
    axes[0].set_title(title_of(run, "Base velocity (heading frame) vs command"))
    save(fig, out)


def measured_step_durations(run: Run) -> np.ndarray:
    """[t_end, duration] per step, from summary.json or else from the `steps` counter / touchdowns."""
    if len(run.step_durations):
        return run.step_durations
    if "steps" in run.cols:
        idx = np.flatnonzero(np.diff(run.cols["steps"]) > 0) + 1
    else:
        idx = np.sort(np.concatenate([run.touchdowns(c)[1:] for c in run.contacts] or [np.array([], int)]))
    ts = run.t[idx]
    return np.column_stack([ts[1:], np.diff(ts)]) if len(ts) > 1 else np.zeros((0, 2))


def fig_step_timing(run: Run, out: str):
    fig, ax = plt.subplots(figsize=(11, 4.8), layout="constrained")
    handles = shade(ax, run)
    hs = []
    if "step_duration" in run.cols:
        sd = np.where(run.cols["step_duration"] > 0, run.cols["step_duration"], np.nan)
        h, = ax.plot(run.t, sd, color="tab:green", lw=1.4, label="planned step duration (planner, live)")
        hs.append(h)
    sdur = measured_step_durations(run)
    if len(sdur):
        h = ax.scatter(sdur[:, 0], sdur[:, 1], s=45, color="tab:blue", edgecolor="black", zorder=4,
                       label="measured step duration (at step end)")
        hs.append(h)
        mean = float(np.mean(sdur[:, 1]))
        h = ax.axhline(mean, color="tab:blue", lw=0.8, ls=":", label=f"mean measured {mean:.3f} s")
        hs.append(h)
    params = planner_params(run)
    for key, lab in (("t_min", "t_min"), ("t_max", "t_max")):
        if key in params:
            h = ax.axhline(float(params[key]), color="gray", lw=1, ls="--", label=f"planner {lab} {params[key]} s")
            hs.append(h)
    annotate_pushes(ax, run)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("step duration [s]")
    ax.set_xlim(run.t[0], run.t[-1])
    ax.grid(True, alpha=0.3)
    ymax = np.nanmax([np.nanmax(sdur[:, 1]) if len(sdur) else np.nan,
                      np.nanmax(run.col("step_duration", np.nan)) if "step_duration" in run.cols else np.nan,
                      float(params.get("t_max", np.nan))])
    if np.isfinite(ymax):
        ax.set_ylim(0, ymax * 1.35)
    ax.legend(handles=hs + handles, loc="upper left", fontsize=8, ncol=3)
    adapt = params.get("adapt_timing")
    ax.set_title(title_of(run, "Step timing" + ("" if adapt is None else f" (adapt_timing = {str(adapt).lower()})")))
    save(fig, out)


def planner_params(run: Run) -> dict:
    for st in run.config.get("stages", []) or []:
        if st.get("stage") == "planner":
            return st.get("params", {}) or {}
    return {}


def friction_mu(run: Run) -> float | None:
    for st in run.config.get("stages", []) or []:
        if st.get("stage") == "balance" and "mu" in (st.get("params") or {}):
            return float(st["params"]["mu"])
    return None


def has_forces(run: Run) -> list[str]:
    out = []
    for c in run.contacts:
        if run.has(c + "_force_x", c + "_force_y", c + "_force_z"):
            f = np.abs(np.column_stack([run.cols[c + f"_force_{a}"] for a in "xyz"]))
            if np.nanmax(f, initial=0.0) > 1e-9:
                out.append(c)
    return out


def fig_contact_forces(run: Run, out: str, contacts: list[str]):
    mu = friction_mu(run)
    fig, axes = plt.subplots(len(contacts), 1, figsize=(11, 2.6 + 2.2 * len(contacts)), sharex=True,
                             squeeze=False, layout="constrained")
    fmax = max(np.nanmax(run.cols[c + "_force_z"]) for c in contacts)
    for ax, c in zip(axes[:, 0], contacts):
        handles = shade(ax, run)
        stance = run.col(c + "_stance", 0.0) > 0.5
        fz = run.cols[c + "_force_z"]
        ft = np.hypot(run.cols[c + "_force_x"], run.cols[c + "_force_y"])
        ax.fill_between(run.t, 0, 1, where=~stance, color="white", alpha=0.75, lw=0, zorder=1, step="mid",
                        transform=ax.get_xaxis_transform())
        h1, = ax.plot(run.t, fz, color="tab:blue", lw=1.2, label="normal f_z", zorder=3)
        h2, = ax.plot(run.t, ft, color="tab:red", lw=1.0, label="tangential |f_xy|", zorder=3)
        hs = [h1, h2, Patch(color="white", ec="gray", label="swing (white)")]
        if mu is not None:
            h3, = ax.plot(run.t, mu * np.maximum(fz, 0), color="tab:red", lw=0.7, ls=":", alpha=0.7,
                          label=f"friction limit μ·f_z (μ={mu})", zorder=2)
            hs.append(h3)
        ax.set_ylabel(f"{c}\nforce [N]")
        ax.set_ylim(min(0.0, float(np.nanmin(np.minimum(fz, ft)))) * 1.1, fmax * 1.25)
        ax.grid(True, alpha=0.3)
        ax.legend(handles=hs + handles, loc="upper left", fontsize=7, ncol=4)
        annotate_pushes(ax, run)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 0].set_xlim(run.t[0], run.t[-1])
    axes[0, 0].set_title(title_of(run, "Desired contact forces"))
    save(fig, out)


def block_percentile(x: np.ndarray, t: np.ndarray, n: int, q: float):
    m = len(x) // n
    if m < 1:
        return t, x
    xb = x[: m * n].reshape(m, n)
    tb = t[: m * n].reshape(m, n).mean(axis=1)
    return tb, np.nanpercentile(xb, q, axis=1)


def fig_latency(run: Run, out: str):
    stats = {s.get("name"): (s.get("us") or {}) for s in run.summary.get("stages", []) or []}
    dt = float(np.median(np.diff(run.t))) if run.n > 1 else 1e-3
    block = max(20, run.n // 150)  # ~150 points per line whatever the run length
    series = [(s, run.cols[s + "_us"], stats.get(s, {})) for s in run.stages]
    if "tick_us" in run.cols:
        series.append(("tick (total)", run.cols["tick_us"], run.summary.get("tick_us") or {}))
    fig, ax = plt.subplots(figsize=(11, 5.8), layout="constrained")
    shade(ax, run, legend=False)
    cmap = plt.get_cmap("tab10")
    hs = []
    for k, (name, us, st) in enumerate(series):
        col = "black" if name.startswith("tick") else cmap(k % 10)
        ok = us > 0
        ax.plot(run.t[ok], us[ok], color=col, lw=0.4, alpha=0.18)
        tb, p99 = block_percentile(us, run.t, block, 99)
        lab = name
        if st.get("p50") is not None and st.get("p99") is not None:
            lab += f"  p50 {st['p50']:.1f} / p99 {st['p99']:.1f}"
            if st.get("max") is not None:
                lab += f" / max {st['max']:.0f}"
            lab += " µs"
        h, = ax.plot(tb, p99, color=col, lw=2.2 if name.startswith("tick") else 1.6, label=lab)
        hs.append(h)
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("latency [µs] (log)")
    ax.set_xlim(run.t[0], run.t[-1])
    ax.grid(True, which="both", alpha=0.25)
    rate = run.summary.get("rate_hz")
    if rate:
        budget = 1e6 / float(rate)
        ax.axhline(budget, color="red", ls="--", lw=1)
        hs.append(Line2D([], [], color="red", ls="--", label=f"tick budget {budget:.0f} µs ({rate:g} Hz)"))
    hs.append(Line2D([], [], color="gray", lw=0.6, alpha=0.5, label="raw per tick (faint)"))
    hs.append(Line2D([], [], color="gray", lw=1.6, label=f"lines: p99 per {block}-tick block ({block * dt * 1e3:.0f} ms)"))
    ax.legend(handles=hs, loc="upper left", fontsize=8, ncol=2, title="stage   (summary p50 / p99 / max)",
              title_fontsize=8)
    lo = min((np.nanmin(us[us > 0]) for _, us, _ in series if np.any(us > 0)), default=0.1)
    hi = max((np.nanmax(us) for _, us, _ in series if len(us)), default=1e3)
    ax.set_ylim(max(lo * 0.5, 1e-2), max(hi, budget if rate else hi) * 30)
    ax.set_title(title_of(run, "Control-tick latency per stage"))
    save(fig, out)


# --------------------------------------------------------------------------- index

def fmt(x, unit="", nd=3):
    if x is None:
        return "—"
    if isinstance(x, float):
        return f"{x:.{nd}f}{unit}"
    return f"{x}{unit}"


def write_index(run: Run, outdir: str, made: list[tuple[str, str]], skipped: list[tuple[str, str]]):
    s = run.summary
    L = [f"# Run report: `{os.path.abspath(run.dir)}`", ""]
    L.append(f"- robot: **{s.get('robot', '?')}**, config `{s.get('config', '?')}`"
             + (", fixed base" if run.fixed_base else ""))
    L.append(f"- duration {fmt(s.get('duration_s'), ' s', 2)}, {s.get('ticks', run.n)} ticks at "
             f"{fmt(s.get('rate_hz'), ' Hz', 0)}, overruns {s.get('overruns', '—')}, "
             f"telemetry dropped {s.get('telemetry_dropped', '—')}")
    if s.get("fell"):
        L.append(f"- **FELL** at {fmt(run.fall_time, ' s', 3)}")
    else:
        L.append("- did not fall")
    for f in s.get("faults", []) or []:
        L.append(f"  - fault `{f.get('source')}` at {fmt(f.get('time_s'), ' s', 3)}: {f.get('message')}")
    L.append(f"- safe mode {'yes' if s.get('safe_mode') else 'no'}, clamped torques {s.get('clamped_torques', '—')}")
    qp = {k: v for k, v in (s.get("qp_failures") or {}).items() if v}
    L.append(f"- QP failures: {', '.join(f'{k} {v:g}' for k, v in qp.items()) if qp else 'none'}")
    if s.get("phases"):
        L.append("- phases: " + ", ".join(f"{p['name']} {p['start_s']:.2f}–{p['end_s']:.2f} s" for p in s["phases"]))
    w = s.get("walk")
    if w and w.get("steps"):
        mv = w.get("mean_velocity_world") or [None, None]
        L.append(f"- walk (window {fmt(w['window_s'][0], '', 2)}–{fmt(w['window_s'][1], ' s', 2)}): "
                 f"{w.get('steps')} steps, heading frame: forward {fmt(w.get('forward_velocity'), ' m/s')}, "
                 f"sideways {fmt(w.get('sideways_velocity'), ' m/s')}, yaw rate {fmt(w.get('yaw_rate'), ' rad/s')}; "
                 f"world-frame mean v_x {fmt(mv[0], ' m/s')}, v_y {fmt(mv[1], ' m/s')}; "
                 f"lateral drift {fmt(w.get('lateral_drift_m'), ' m')}")
        sd = w.get("step_duration_s")
        if sd:
            L.append(f"- step duration min/mean/max {sd['min']:.3f} / {sd['mean']:.3f} / {sd['max']:.3f} s")
    else:
        L.append("- no walking (no steps)")
    if run.pushes:
        L += ["", "| push at [s] | force [N] | duration [s] | impulse [N·s] | recovered |", "|---|---|---|---|---|"]
        for p in run.pushes:
            f = ", ".join(f"{x:g}" for x in np.asarray(p.get("force_n", []), dtype=float).ravel())
            L.append(f"| {p['at_s']:.2f} | [{f}] | {fmt(p.get('duration_s'), '', 3)} | "
                     f"{fmt(p.get('impulse_ns'), '', 2)} | {'yes' if p.get('recovered') else '**no**'} |")
    L += ["", "## Latency (µs)", "", "| stage | plugin | p50 | p99 | max |", "|---|---|---|---|---|"]
    for st in s.get("stages", []) or []:
        u = st.get("us") or {}
        L.append(f"| {st.get('name')} | {st.get('plugin', '')} | {fmt(u.get('p50'), '', 1)} | "
                 f"{fmt(u.get('p99'), '', 1)} | {fmt(u.get('max'), '', 1)} |")
    tu = s.get("tick_us") or {}
    if tu:
        L.append(f"| **tick** | | {fmt(tu.get('p50'), '', 1)} | {fmt(tu.get('p99'), '', 1)} | {fmt(tu.get('max'), '', 1)} |")
    L += ["", "## Figures", ""]
    for fname, what in made:
        L += [f"### {what}", "", f"![{what}]({fname})", ""]
    if skipped:
        L += ["## Skipped", ""]
        L += [f"- `{f}`: {why}" for f, why in skipped]
        L.append("")
    with open(os.path.join(outdir, "index.md"), "w") as fh:
        fh.write("\n".join(L) + "\n")


# --------------------------------------------------------------------------- driver

def report(run_dir: str) -> tuple[list[str], list[tuple[str, str]]]:
    run = Run(run_dir)
    outdir = os.path.join(run_dir, "report")
    os.makedirs(outdir, exist_ok=True)
    made, skipped = [], []
    if run.n < 2:
        skipped = [(f, "telemetry has fewer than 2 rows") for f in
                   ("top_view.png", "velocity.png", "step_timing.png", "contact_forces.png", "latency.png")]
        write_index(run, outdir, made, skipped)
        return [], skipped
    walking = run.is_walking()
    why_not = ("fixed-base run" if run.fixed_base else "no contact stance changes / base does not move")

    def attempt(fname, what, fn, *args):
        path = os.path.join(outdir, fname)
        fn(run, path, *args)
        made.append((fname, what))

    if walking and run.contacts and run.has("com_x", "com_y"):
        attempt("top_view.png", "Top view: CoM, DCM, footsteps", fig_top_view)
    else:
        skipped.append(("top_view.png", why_not))
    if not run.fixed_base and run.has("base_vx", "base_vy") and np.ptp(run.cols["base_vx"]) + np.ptp(run.cols["base_vy"]) > 0:
        attempt("velocity.png", "Base velocity vs command", fig_velocity)
    else:
        skipped.append(("velocity.png", "fixed-base run (base does not move)" if run.fixed_base else "base velocity is constant"))
    if walking and (len(measured_step_durations(run)) or np.nanmax(run.col("step_duration", 0.0)) > 0):
        attempt("step_timing.png", "Step timing", fig_step_timing)
    else:
        skipped.append(("step_timing.png", "no steps taken (" + why_not + ")"))
    fc = has_forces(run)
    if fc:
        attempt("contact_forces.png", "Desired contact forces", fig_contact_forces, fc)
    else:
        skipped.append(("contact_forces.png", "no contacts or all desired contact forces are zero"
                        + (" (fixed-base run)" if run.fixed_base else "")))
    if run.stages or "tick_us" in run.cols:
        attempt("latency.png", "Tick latency per stage", fig_latency)
    else:
        skipped.append(("latency.png", "no `<stage>_us` columns"))
    write_index(run, outdir, made, skipped)
    return [f for f, _ in made], skipped


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    args = ap.parse_args(argv)
    rc = 0
    for d in args.run_dirs:
        t0 = time.perf_counter()
        if not os.path.exists(os.path.join(d, "telemetry.csv")):
            print(f"{d}: no telemetry.csv", file=sys.stderr)
            rc = 1
            continue
        made, skipped = report(d)
        msg = f"{d}/report: {', '.join(made) or 'no figures'} ({time.perf_counter() - t0:.1f} s)"
        for f, why in skipped:
            msg += f"\n  skipped {f}: {why}"
        print(msg)
    return rc


if __name__ == "__main__":
    sys.exit(main())
