#!/usr/bin/env bash
# The main job, from a fresh clone: installs what it needs, builds stride and
# its plug-ins in release, and runs the seed scenario (point-foot biped in
# MuJoCo: stand → step in place → walk at 1.0 m/s, 20 s), writing the run
# folder runs/<timestamp>-point_foot_walk/ with summary.json, the telemetry
# log and the report plots. Exit status: 0 success, 1 the run failed (fall,
# fault: the summary says why), 2 bad input.
#
#   scripts/main.sh [CONFIG] [stride run options…]
#
# CONFIG (a .toml) runs another scenario, e.g. the second robot's main job,
# configs/wheel_legged_humanoid_drive.toml.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-python.sh
cargo build --release --locked --workspace
config=configs/point_foot_walk.toml
if [[ "${1:-}" == *.toml ]]; then
  config="$1"
  shift
fi
exec target/release/stride run "$config" "$@"
