#!/usr/bin/env bash
# The main job, from a fresh clone: installs what it needs, builds stride in
# release, and runs what stride can run end to end today: each robot's
# summary and its dynamics at the standing posture, checked against
# pinocchio.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup-python.sh
cargo build --release --locked
for robot in robots/point_foot robots/wheel_legged_humanoid; do
    target/release/stride robot inspect "$robot"
done
.venv/bin/python -m pytest -q tests/oracles
cargo test --release --locked -p stride-core --test pinocchio_oracle
