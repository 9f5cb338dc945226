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
  echo "== lockstep loop and tick latency per stage: stride run, 10 s simulated"
  for config in configs/point_foot_fixed_base.toml configs/point_foot_walk.toml; do
    out="bench-out/run-$(basename "$config" .toml)"
    target/release/stride run "$config" --quiet --duration 10 --out "$out" --set 'transport.listen=["tcp/127.0.0.1:7461"]' || true
    .venv/bin/python - "$out/summary.json" <<'PY' | tee "bench-out/$(basename "$out").md"
import json, sys
s = json.load(open(sys.argv[1]))
print(f"{s['config']}: {s['ticks']} ticks in {s['wall_s']:.2f} s wall = {s['ticks_per_s']:.0f} ticks/s (lockstep, incl. the bridge); fell={s.get('fell')}")
print(f"| stage | plug-in | p50 µs | p99 µs | max µs |\n|---|---|---|---|---|")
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
fi
