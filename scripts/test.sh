#!/usr/bin/env bash
# Command B: install everything the tests need, then run all of them:
#   C++: configure + build + ctest (unit tests per layer, the installed-package consumer test)
#   Python: build + install the package, pytest (bindings, end-to-end replays, real data)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/install_deps.sh
jobs="$(nproc)"

echo "irmocap: C++ build and ctest ..."
cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release -DIRMOCAP_BUILD_BENCH=ON >/dev/null
cmake --build build/cpp -j "$jobs"
ctest --test-dir build/cpp --output-on-failure -j "$jobs"

echo "irmocap: Python package and pytest ..."
.venv/bin/python -m pip install -q --no-build-isolation . 2>&1 | grep -v "^WARNING: Location" || true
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
