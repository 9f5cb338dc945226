"""Plot of `stride bench push`: the largest recovered impulse per direction
and gait phase, with and without step-timing adaptation; for a robot that does
not step (rows with a `velocity`, no `adapt_timing`), per direction, standing
and driving.

    .venv/bin/python tools/push_plot.py bench-out/push/push_sweep.json
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def steady(rows):
    """The rows of a robot that does not step: one group of bars per direction, a bar per motion."""
    directions = {
        "forward": "sagittal, forward",
        "backward": "sagittal, backward",
        "left": "lateral, left",
        "right": "lateral, right",
    }
    velocities = sorted({r["velocity"] for r in rows})
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.8 / len(velocities)
    for k, v in enumerate(velocities):
        vals = [next((r["max_impulse_ns"] for r in rows if r["direction"] == d and r["velocity"] == v), 0) for d in directions]
        xs = [i + (k - (len(velocities) - 1) / 2) * width for i in range(len(directions))]
        ax.bar(xs, vals, width=width * 0.95, label="standing" if v == 0 else f"driving at {v:.2f} m/s")
    ax.set_xticks(range(len(directions)), list(directions.values()))
    ax.set_ylabel("largest recovered impulse [N·s]")
    ax.grid(axis="y", alpha=0.3)
    ax.legend()
    ax.set_title("Push recovery without steps (no timing adaptation: nothing to time)")
    fig.tight_layout()
    return fig


def main(path):
    rows = json.load(open(path))
    if rows and "adapt_timing" not in rows[0]:
        fig = steady(rows)
        out = os.path.join(os.path.dirname(path), "push_sweep.png")
        fig.savefig(out, dpi=110)
        print(out)
        return
    directions = {
        "sagittal": "sagittal",
        "towards_stance": "sideways, towards the stance foot",
        "away_from_stance": "sideways, away from the stance foot",
    }
    fig, axes = plt.subplots(1, len(directions), figsize=(14, 4), sharey=True)
    for ax, (direction, title) in zip(axes, directions.items()):
        sel = [r for r in rows if r["direction"] == direction]
        phases = sorted({r["after_touchdown_s"] for r in sel})
        for k, adapt in enumerate((True, False)):
            vals = [next((r["max_impulse_ns"] for r in sel if r["after_touchdown_s"] == p and r["adapt_timing"] == adapt), 0) for p in phases]
            xs = [i + (k - 0.5) * 0.38 for i in range(len(phases))]
            ax.bar(xs, vals, width=0.36, label="timing adaptation " + ("on" if adapt else "off"))
        ax.set_xticks(range(len(phases)), [f"{p:.2f} s after touchdown" for p in phases])
        ax.set_title(f"{title} push")
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("largest recovered impulse [N·s]")
    axes[0].legend()
    fig.suptitle("Push recovery while walking")
    fig.tight_layout()
    out = os.path.join(os.path.dirname(path), "push_sweep.png")
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main(sys.argv[1])
