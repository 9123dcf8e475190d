#!/usr/bin/env bash
# Builds the C++ engine and installs the Python package into .venv, showing ninja's progress.
#
# One build tree, build/cpp, serves every use: the demo builds the engine's layers and the
# extension; --tests adds the C++ tests and benchmarks, and ctest runs on the same tree. Every
# source is compiled once (the extension and the shared layer libraries are made of the same
# objects, CMakeLists.txt), and a second run compiles only what changed.
#   bash scripts/build_package.sh [--tests]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

tests=OFF
[ "${1:-}" = "--tests" ] && tests=ON
# Without the tests only the extension is built (the layers' objects and _core; not the shared
# layer libraries for C++ users, which the tests' tree adds).
targets=(-Cbuild.targets=_core)
[ "$tests" = ON ] && targets=()
# A tree that already holds the tests keeps them (turning them off would not save a thing).
if grep -q "^IRMOCAP_BUILD_TESTS:BOOL=ON" build/cpp/CMakeCache.txt 2>/dev/null; then
  tests=ON
fi

cores="$(nproc)"
if [ -f build/cpp/.ninja_log ]; then
  echo "irmocap: building what changed in build/cpp and installing the Python package ..."
else
  # Measured on 2 cores (BENCHMARKS.md, "First run"): the engine and extension about 200 s of CPU,
  # the C++ tests and benchmarks about 300 s more.
  cpu_s=200
  [ "$tests" = ON ] && cpu_s=500
  echo "irmocap: building the C++ engine$([ "$tests" = ON ] && echo ", its tests") and the Python package" \
       "(first build: about $(( (cpu_s / cores + 59) / 60 )) min with $cores cores; log in build/install.log) ..."
fi

set +e
.venv/bin/python -m pip install -v --no-build-isolation \
  -Cbuild-dir=build/cpp \
  -Ccmake.define.BUILD_SHARED_LIBS=ON \
  -Ccmake.define.IRMOCAP_BUILD_TESTS="$tests" \
  -Ccmake.define.IRMOCAP_BUILD_BENCH="$tests" \
  "${targets[@]}" \
  . 2>&1 | .venv/bin/python scripts/build_progress.py build/install.log
status="${PIPESTATUS[0]}"
set -e
if [ "$status" -ne 0 ]; then
  echo "irmocap: the build failed; its last lines (the whole log: build/install.log):" >&2
  tail -n 40 build/install.log >&2
  exit "$status"
fi
