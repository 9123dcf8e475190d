#!/usr/bin/env bash
# Command B: install everything the tests need, then run all of them:
#   one build (build/cpp): the C++ engine, its tests and benchmarks, and the Python package
#   C++: ctest (unit tests per layer, the installed-package consumer test)
#   Python: pytest (bindings, end-to-end replays, real data)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/install_deps.sh
jobs="$(nproc)"

bash scripts/build_package.sh --tests

echo "irmocap: ctest ..."
ctest --test-dir build/cpp --output-on-failure -j "$jobs"

echo "irmocap: pytest ..."
# pytest exits 5 when it collects no tests: that is a failure here, not a pass.
set +e
.venv/bin/python -m pytest -q tests/python
status=$?
set -e
if [ "$status" -eq 5 ]; then
  echo "irmocap: pytest collected no tests - failing" >&2
  exit 1
fi
exit "$status"
