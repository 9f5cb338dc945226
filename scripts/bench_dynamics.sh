#!/usr/bin/env bash
# stride's dynamics against pinocchio 4.1 (C++, from the `pin` wheel), same
# URDFs, same state, same timing method, in one run. Prints a markdown table
# per robot (medians and p99) and writes it to bench-out/dynamics.md.
#
#   scripts/bench_dynamics.sh            # ROUNDS=3 BATCHES=2000 by default
#
# Each round runs stride then pinocchio on each robot; the table shows, per
# algorithm, the median over rounds of each side's median per call. Needs
# .venv with tools/requirements.txt installed. The machine is shared and
# noisy: compare ratios, and rerun before believing a small change.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out=bench-out
rounds="${ROUNDS:-3}"
batches="${BATCHES:-2000}"
robots=(point_foot wheel_legged_humanoid)
mkdir -p "$out/raw"

if [ ! -x "$out/pinocchio_bench" ] || [ core/benches/pinocchio/bench.cpp -nt "$out/pinocchio_bench" ] || [ core/benches/pinocchio/build.sh -nt "$out/pinocchio_bench" ]; then
  echo "building pinocchio bench (about 2 minutes)..." >&2
  core/benches/pinocchio/build.sh "$out/pinocchio_bench" >/dev/null
fi
echo "building stride bench (release)..." >&2
cargo build --quiet --release -p stride-core --example bench_dynamics
stride_bin="$(cargo metadata --format-version 1 --no-deps | .venv/bin/python -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/release/examples/bench_dynamics"

for r in $(seq 1 "$rounds"); do
  for robot in "${robots[@]}"; do
    echo "round $r/$rounds: $robot" >&2
    "$stride_bin" "robots/$robot" --batches "$batches" --state-out "$out/raw/$robot.state" > "$out/raw/$robot.stride.$r.json"
    frame="$(.venv/bin/python -c 'import json,sys; print(json.load(open(sys.argv[1]))["contact_frame"])' "$out/raw/$robot.stride.$r.json")"
    "$out/pinocchio_bench" "robots/$robot/robot.urdf" "$out/raw/$robot.state" "$frame" "$batches" > "$out/raw/$robot.pinocchio.$r.json"
  done
done

.venv/bin/python - "$out" "$rounds" "$batches" "${robots[@]}" <<'PY' | tee "$out/dynamics.md"
import json, statistics, sys, subprocess
out, rounds, batches, robots = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4:]
def load(robot, lib):
    runs = [json.load(open(f"{out}/raw/{robot}.{lib}.{r}.json")) for r in range(1, rounds + 1)]
    med = lambda key: {k: statistics.median(run[key][k] for run in runs) for k in runs[0][key]}
    return runs[0], med("median_ns"), med("p99_ns")
def fmt(ns):
    return f"{ns:.0f} ns" if ns < 1000 else f"{ns / 1000:.2f} µs"
rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
print(f"# stride vs pinocchio, median and p99 per call\n")
print(f"stride commit {rev}; {rounds} rounds; each cell is the median over rounds of one side's median (or p99) over {batches} batches of the time per call; ratio = stride / pinocchio medians (< 1: stride faster).\n")
for robot in robots:
    meta, ours, ours99 = load(robot, "stride")
    pmeta, theirs, theirs99 = load(robot, "pinocchio")
    a, b = meta["check"], pmeta["check"]
    err = max([abs(x - y) for x, y in zip(a["com"], b["com"])] + [abs(a["tau_norm"] - b["tau_norm"]) / max(1.0, b["tau_norm"])])
    if err > 1e-9:
        sys.exit(f"{robot}: stride and pinocchio disagree on the benchmark state (CoM / |tau| error {err:e}): not the same robot or state")
    print(f"## {robot} (nq {meta['nq']} / pinocchio nq {pmeta['nq']}, nv {meta['nv']}; contact frame `{meta['contact_frame']}`; {pmeta['library']})\n")
    print("| algorithm | stride median | pinocchio median | ratio | stride p99 | pinocchio p99 |")
    print("|---|---:|---:|---:|---:|---:|")
    for k, their in theirs.items():  # pinocchio's output keeps the case order
        ns = ours[k]
        ratio = ns / their
        flag = " ⚠" if ratio > 2 else ""
        print(f"| {k} | {fmt(ns)} | {fmt(their)} | {ratio:.2f}{flag} | {fmt(ours99[k])} | {fmt(theirs99[k])} |")
    print()
print("fk+frames and joint jacobians: stride's forward kinematics always fills the world joint columns (pinocchio's data.J).")
print("frame jacobian: after the kinematics (pinocchio: getFrameJacobian after computeJointJacobians).")
print("dccrba: pinocchio gives A_G and the full dA_G; stride gives A_G (ccrba) and dA_G v (centroidal_momentum_drift), which is what a controller uses.")
print("crba: the upper triangle of M on both sides, in joint frames (stride crba_upper, pinocchio crba, Convention::LOCAL).")
print("crba, both triangles: stride crba (fills both in one pass); pinocchio crba, then the strictly lower triangle copied from the upper.")
print("com + J_com: both sides give the CoM and J_com (stride sums subtree masses and first moments only, pinocchio subtree masses and CoMs).")
print("integrate / difference: free-flyer base on both sides (quaternion exp / log).")
PY
