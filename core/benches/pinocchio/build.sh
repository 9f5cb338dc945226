#!/usr/bin/env bash
# Builds core/benches/pinocchio/bench against the libpinocchio of the `pin` wheel in
# the repo venv (.venv/bin/pip install -r tools/requirements.txt).
# No -march=native: Eigen's alignment must match the library's.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
py="${PYTHON:-$root/.venv/bin/python}"
prefix="${CMEEL_PREFIX:-$("$py" -c 'import sysconfig, os; print(os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix"))')}"
[ -d "$prefix/include/pinocchio" ] || { echo "pinocchio headers not found under $prefix: install tools/requirements.txt into .venv" >&2; exit 1; }
out="${1:-$root/bench-out/pinocchio_bench}"
mkdir -p "$(dirname "$out")"
"${CXX:-g++}" -O3 -DNDEBUG -std=c++17 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DPINOCCHIO_WITH_URDFDOM \
  -I"$prefix/include" -I"$prefix/include/eigen3" -I"$prefix/include/urdfdom_headers" \
  "$here/bench.cpp" -o "$out" \
  -L"$prefix/lib" -Wl,-rpath,"$prefix/lib" \
  -lpinocchio_default -lpinocchio_parsers -lurdfdom_model -lconsole_bridge -lboost_filesystem
echo "$out"
