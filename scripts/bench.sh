#!/usr/bin/env bash
# stride's benchmarks, medians and p99 (never asserted in tests: this machine
# is shared and noisy). Writes bench-out/*.md and prints them.
#
#   scripts/bench.sh            # everything
#   scripts/bench.sh dynamics   # one of: dynamics qp roundtrip loop tick push
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-python.sh
mkdir -p bench-out
what="${1:-all}"
cargo build --release --workspace --locked --quiet

if [ "$what" = all ] || [ "$what" = dynamics ]; then
  echo "== dynamics: stride vs pinocchio 4.1 C++ (same URDFs, same run)"
  scripts/bench_dynamics.sh
fi
if [ "$what" = all ] || [ "$what" = qp ]; then
  echo "== QP backends (criterion: Clarabel vs dense Goldfarb-Idnani)"
  cargo bench --locked -p stride-core --bench qp -- --warm-up-time 1 --measurement-time 3 2>&1 | grep -E "^qp|time:" | tee bench-out/qp.txt
fi
if [ "$what" = all ] || [ "$what" = roundtrip ]; then
  echo "== zenoh round trip Rust -> Python bridge (lockstep) -> Rust, loopback"
  cargo run --release --locked --quiet -p stride-zenoh --example roundtrip -- --n 3000 --robot robots/point_foot | tee bench-out/roundtrip.txt
fi
if [ "$what" = all ] || [ "$what" = loop ] || [ "$what" = tick ]; then
  echo "== lockstep loop, both backends, and tick latency per stage: stride run, 10 s simulated"
  for config in configs/point_foot_fixed_base.toml configs/point_foot_walk.toml configs/wheel_legged_humanoid_drive.toml; do
    outs=()
    for kind in mujoco mujoco_inprocess; do
      out="bench-out/run-$(basename "$config" .toml)-$kind"
      target/release/stride run "$config" --quiet --duration 10 --out "$out" --set "bridge.kind=\"$kind\"" || true
      outs+=("$out/summary.json")
    done
    .venv/bin/python - "${outs[@]}" <<'PY' | tee "bench-out/loop-$(basename "$config" .toml).md"
import json, sys
runs = [json.load(open(p)) for p in sys.argv[1:]]
print(f"{runs[0]['config']}, 10 s simulated, lockstep")
print("| backend | ticks/s | × real time | wall s | tick p50 / p99 µs | read p50 / p99 µs | write p50 µs | physics p50 µs | State p50 µs | fell |")
print("|---|---|---|---|---|---|---|---|---|---|")
for s in runs:
    t, l = s["tick_us"], s["loop_us"]
    ip = l.get("in_process") or {}
    phys = f"{ip['step']['p50']:.1f}" if ip else "(in the bridge)"
    conv = f"{ip['state']['p50']:.1f}" if ip else "(in the bridge)"
    print(f"| {s['bridge']['kind']} | {s['ticks_per_s']:.0f} | {s['ticks_per_s'] * s['bridge']['control_dt']:.1f} | {s['wall_s']:.2f} "
          f"| {t['p50']:.1f} / {t['p99']:.1f} | {l['read']['p50']:.1f} / {l['read']['p99']:.1f} | {l['write']['p50']:.1f} "
          f"| {phys} | {conv} | {s.get('fell')} |")
print(f"\nin process / zenoh: {runs[1]['ticks_per_s'] / runs[0]['ticks_per_s']:.1f}× the ticks per second")
s = runs[1]
print(f"\n| stage ({s['bridge']['kind']}) | plug-in | p50 µs | p99 µs | max µs |\n|---|---|---|---|---|")
for st in s["stages"]:
    u = st["us"]
    print(f"| {st['name']} | {st['plugin']} | {u['p50']:.1f} | {u['p99']:.1f} | {u['max']:.1f} |")
t = s["tick_us"]
print(f"| whole tick | | {t['p50']:.1f} | {t['p99']:.1f} | {t['max']:.1f} |")
PY
  done
fi
if [ "$what" = all ] || [ "$what" = push ]; then
  echo "== push recovery: largest recovered impulse, timing adaptation on and off (stride bench push)"
  target/release/stride bench push configs/point_foot_walk.toml --out bench-out/push
  echo "== push recovery on wheels: standing and at 1 m/s, four directions (stride bench push)"
  target/release/stride bench push configs/wheel_legged_humanoid_drive.toml --velocity 1.0 --out bench-out/push-wheels
fi
