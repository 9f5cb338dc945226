#!/usr/bin/env bash
# Every test stride has, from a fresh clone: installs the pinned Python
# packages into .venv, checks formatting and lints, builds, and runs the Python
# oracle and bridge tests and the Rust workspace tests (unit, oracle, end-to-end).
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$PWD/.venv/bin:$PATH"

echo "== python environment"
scripts/setup-python.sh

echo "== build"
cargo build --workspace --locked --release

# After the build: clippy in the release profile reuses its build scripts and
# proc macros (2 min 48 s here instead of 11 min 18 s in the dev profile).
echo "== format and lints"
cargo fmt --all --check
# the crates outside the workspace (the example plug-in, the test plug-ins)
rustfmt --edition 2024 --check $(git ls-files 'examples/*.rs' 'tests/data/*.rs')
cargo clippy --workspace --all-targets --locked --release -- -D warnings

echo "== python tests (pinocchio/MuJoCo oracles, bridge)"
python -m pytest -q tests/oracles $( [ -d bridges/mujoco/tests ] && echo bridges/mujoco/tests )

# The oracles again on OpenBLAS's most generic kernel: numbers a test compares
# as text (not to a tolerance) differ between kernels in the last digits, as
# they differ between CPUs, and this pass shows it on any machine (issue 13).
echo "== python oracle tests on another BLAS kernel (OPENBLAS_CORETYPE=Prescott)"
OPENBLAS_CORETYPE=Prescott python -m pytest -q tests/oracles

echo "== rust tests"
cargo test --workspace --locked --release
