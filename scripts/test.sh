#!/usr/bin/env bash
# Every test stride has, from a fresh clone: installs the pinned Python
# packages into .venv, builds, and runs the Python oracle and bridge tests and
# the Rust workspace tests (unit, oracle, end-to-end).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"

echo "== python environment"
scripts/setup-python.sh

echo "== build"
cargo build --workspace --locked --release

echo "== python tests (pinocchio/MuJoCo oracles, bridge)"
python -m pytest -q tests/oracles $( [ -d bridges/mujoco/tests ] && echo bridges/mujoco/tests )

echo "== rust tests"
cargo test --workspace --locked --release
