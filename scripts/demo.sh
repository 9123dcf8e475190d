#!/usr/bin/env bash
# Command A: install, build the Python package and run the demo on the built-in sample session.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/install_deps.sh
echo "irmocap: building and installing the Python package (C++ engine included) ..."
.venv/bin/python -m pip install -q --no-build-isolation . 2>&1 | grep -v "^WARNING: Location" || true
cd "$(mktemp -d)"  # run from outside the source tree: the installed package is used
exec "$here/.venv/bin/python" -m irmocap.demo "$@"
