#!/usr/bin/env bash
# The Python package's build and tests (python/): maturin builds it, numpy is
# its one dependency, pytest runs python/tests.
set -euo pipefail
if python3 -c "import maturin, numpy, pytest" >/dev/null 2>&1; then
  exit 0
fi
python3 -m pip install -q "maturin>=1.5,<2" numpy pytest 2>&1 | grep -v -i "running pip as the 'root' user" || true
python3 -c "import maturin, numpy, pytest" || { echo "maturin, numpy or pytest did not install" >&2; exit 1; }
