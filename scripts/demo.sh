#!/usr/bin/env bash
# Command A: install, build the Python package and run the demo on the built-in sample session.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/install_deps.sh --demo
bash scripts/build_package.sh
cd "$(mktemp -d)"  # run from outside the source tree: the installed package is used
"$here/.venv/bin/python" -m irmocap.demo "$@"
echo
echo "Next: activate the environment, then the command line (irmocap --help lists every command):"
echo "  source $here/.venv/bin/activate"
echo "  irmocap demo --session /tmp/walk && irmocap replay /tmp/walk   # keep the sample session, replay it"
echo "  irmocap ui /tmp/walk                                           # watch it in the browser"
echo "  irmocap demo --actor --session /tmp/actor                      # an actor with models and a skeleton"
echo "The README's walk-through goes on from there: calibration, teaching an actor, export, streaming."
