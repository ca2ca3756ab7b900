#!/usr/bin/env bash
# pymavlink: the autopilot peer of the link crate's SITL test (crates/link/tests/sitl.rs).
set -euo pipefail
if python3 -c "import pymavlink" >/dev/null 2>&1; then
  exit 0
fi
python3 -m pip install -q pymavlink 2>&1 | grep -v -i "running pip as the 'root' user" || true
python3 -c "import pymavlink" || { echo "pymavlink did not install" >&2; exit 1; }
