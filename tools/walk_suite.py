"""Runs the walking scenarios of tests/walking.rs (and optional pushes) for one
set of `--set` overrides and prints, per scenario, whether it held and the
heading-frame velocities over 10-20 s. For tuning: walking is chaotic in its
parameters, so check a candidate and its neighbours before committing it.

    .venv/bin/python tools/walk_suite.py [--pushes] [--jobs 2] [--set KEY=VALUE]...

Each scenario is a real lockstep `stride run` (build release first).
"""
import argparse
import concurrent.futures as cf
import json
import os
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# name: (extra --set values, want [forward, sideways, yaw rate], tolerances)
T, T_TURN = (0.1, 0.05, 0.05), (0.1, 0.1, 0.05)
SCENARIOS = {
    "seed": ([], (1.0, 0.0, 0.0), T),
    "speed_up": (["scenario.walk.velocity=[0.5, 0.0, 0.0]", "scenario.walk.changes=[{ at_s = 8.0, velocity = [1.0, 0.0, 0.0] }]"], (1.0, 0.0, 0.0), T),
    "slow_down": (["scenario.walk.changes=[{ at_s = 8.0, velocity = [0.5, 0.0, 0.0] }]"], (0.5, 0.0, 0.0), T),
    "backwards": (["scenario.walk.velocity=[-0.5, 0.0, 0.0]"], (-0.5, 0.0, 0.0), T),
    "left": (["scenario.walk.velocity=[0.0, 0.3, 0.0]"], (0.0, 0.3, 0.0), T),
    "right": (["scenario.walk.velocity=[0.0, -0.3, 0.0]"], (0.0, -0.3, 0.0), T),
    "turn_left": (["scenario.walk.velocity=[0.5, 0.0, 0.5]"], (0.5, 0.0, 0.5), T_TURN),
    "turn_right": (["scenario.walk.velocity=[0.5, 0.0, -0.5]"], (0.5, 0.0, -0.5), T_TURN),
    "fast": (["scenario.walk.velocity=[1.2, 0.0, 0.0]"], (1.2, 0.0, 0.0), T),
}
PUSHES = {f"push_{axis}_{at}": ([f"scenario.push=[{{ at_s = {at}, force_n = {force}, duration_s = 0.1 }}]", "duration_s = 10.0"], None, None)
          for at in (6.0, 6.09, 6.18) for axis, force in (("x30", "[30.0, 0.0, 0.0]"), ("y30", "[0.0, 30.0, 0.0]"))}


def heading_velocity(summary):
    """The summary's heading-frame [forward, sideways] velocity and yaw rate over the last 10 s of walking (10-20 s)."""
    w = summary["walk"]
    return w["forward_velocity"], w["sideways_velocity"], w["yaw_rate"]


def run(name, extra, overrides, out):
    # Each run listens on a free loopback port under an id of its own (the default transport).
    args = [os.path.join(ROOT, "target/release/stride"), "run", "configs/point_foot_walk.toml", "--quiet", "--out", out,
            "--set", 'transport.listen=["tcp/127.0.0.1:0"]']
    for kv in overrides + extra:
        args += ["--set", kv]
    status = subprocess.run(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
    summary = json.load(open(os.path.join(out, "summary.json")))
    return status, summary


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--pushes", action="store_true", help="also 3 N·s pushes, forwards and sideways, at three gait phases")
    ap.add_argument("--only", nargs="*", help="scenario names")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    scenarios = dict(SCENARIOS, **(PUSHES if a.pushes else {}))
    names = a.only or list(scenarios)
    tmp = tempfile.mkdtemp(prefix="walk-suite-")
    held = 0
    with cf.ThreadPoolExecutor(a.jobs) as ex:
        futures = {n: ex.submit(run, n, scenarios[n][0], a.overrides, os.path.join(tmp, n)) for n in names}
        for n in names:
            status, s = futures[n].result()
            extra, want, tol = scenarios[n]
            line = f"{n:12s} " + ("fell at %.2f s" % s["fall_time_s"] if s["fell"] else "up")
            ok = status == 0 and not s["fell"]
            if ok and want is not None:
                got = heading_velocity(s)
                tracked = all(abs(g - w) <= t for g, w, t in zip(got, want, tol))
                ok = ok and tracked
                line += f"  forward {got[0]:+.3f} sideways {got[1]:+.3f} yaw rate {got[2]:+.3f}" + ("" if tracked else f"  (want {want} ± {tol})")
            held += ok
            print(("ok   " if ok else "FAIL ") + line, flush=True)
    print(f"{held}/{len(names)} held; run folders in {tmp}")


if __name__ == "__main__":
    main()
