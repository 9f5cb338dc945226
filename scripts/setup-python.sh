#!/usr/bin/env bash
# Creates .venv (git-ignored) with the pinned Python packages stride's tests,
# the MuJoCo bridge and the reports use. Idempotent: reinstalls only when
# tools/requirements.txt changed.
set -euo pipefail
cd "$(dirname "$0")/.."
req=tools/requirements.txt
stamp=.venv/.requirements.sha256
want=$(sha256sum "$req" | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    exit 0
fi
python3 -m venv .venv
.venv/bin/pip install --quiet --disable-pip-version-check -r "$req"
echo "$want" > "$stamp"
