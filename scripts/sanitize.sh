#!/usr/bin/env bash
# The C++ tests under AddressSanitizer and UndefinedBehaviorSanitizer (GCC), in build/sanitize.
# Any report fails the run (halt_on_error; UBSan does not recover). Results go in RELIABILITY.md.
#   bash scripts/sanitize.sh            # all ctest tests but the installed-package consumer
#   bash scripts/sanitize.sh -R io/     # a subset (ctest -R)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/install_deps.sh
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g"
cmake -S . -B build/sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DIRMOCAP_BUILD_BENCH=OFF \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build build/sanitize -j "$(nproc)"
# Aravis and GLib keep some allocations for the process' life: leaks are not what this looks for.
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=0:strict_string_checks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
ctest --test-dir build/sanitize --output-on-failure -j "$(nproc)" -E "install/find_package" "$@"
echo "irmocap: sanitize: clean (ASan + UBSan) at $(git rev-parse --short HEAD)"
