#!/usr/bin/env bash
# Command A: install, build the Python package and run the demo on the built-in sample session.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/install_deps.sh --demo
bash scripts/build_package.sh
cd "$(mktemp -d)"  # run from outside the source tree: the installed package is used
"$here/.venv/bin/python" -m irmocap.demo "$@"
