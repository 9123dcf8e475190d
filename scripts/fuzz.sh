#!/usr/bin/env bash
# Fuzzes every reader and packet parser (tests/fuzz) with libFuzzer, ASan and UBSan (Debian's
# clang), FUZZ_SECONDS each (default 600), under a 2 GiB memory cap and a 10 s limit per input.
# New inputs join tests/fuzz/corpus/<target>/ (ctest replays them); crashes are kept in
# build/fuzz/crashes/<target>/ and fail the run. Results go in RELIABILITY.md.
#   bash scripts/fuzz.sh                  # every target, one after another
#   FUZZ_SECONDS=60 bash scripts/fuzz.sh c3d rig     # some, briefly
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bash scripts/install_deps.sh
if ! command -v clang++ >/dev/null || ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  echo "irmocap: installing clang and its fuzzer runtime (Debian clang, libclang-rt-14-dev) ..."
  ${SUDO:-$( [ "$(id -u)" -eq 0 ] || echo sudo )} apt-get install -y -q clang libclang-rt-14-dev >/dev/null
fi
seconds="${FUZZ_SECONDS:-600}"
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(c3d trc csm raw rig models mocap session png natnet_request vrpn_messages)
fi
instrument="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g"
cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
  -DCMAKE_CXX_COMPILER=clang++ -DIRMOCAP_FUZZ=ON -DIRMOCAP_BUILD_TESTS=OFF -DIRMOCAP_BUILD_BENCH=OFF \
  -DBUILD_SHARED_LIBS=OFF -DCMAKE_CXX_FLAGS="$instrument" >/dev/null
cmake --build build/fuzz -j "$(nproc)" --target $(printf 'fuzz_%s ' "${targets[@]}")
export ASAN_OPTIONS="detect_leaks=0:allocator_may_return_null=1"
failed=0
for t in "${targets[@]}"; do
  corpus="tests/fuzz/corpus/$t"
  crashes="build/fuzz/crashes/$t"
  mkdir -p "$crashes" "build/fuzz/new/$t"
  echo "irmocap: fuzzing $t for ${seconds} s ..."
  set +e
  build/fuzz/tests/fuzz/fuzz_"$t" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 \
    -artifact_prefix="$crashes/" -print_final_stats=1 "build/fuzz/new/$t" "$corpus" > "build/fuzz/$t.log" 2>&1
  status=$?
  set -e
  # Keep what grew the coverage (merged, so the corpus stays small).
  build/fuzz/tests/fuzz/fuzz_"$t" -merge=1 "$corpus" "build/fuzz/new/$t" >/dev/null 2>&1 || true
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "build/fuzz/$t.log" | grep -o '[0-9]*$' || echo 0)
  peak=$(grep -o 'stat::peak_rss_mb: *[0-9]*' "build/fuzz/$t.log" | grep -o '[0-9]*$' || echo "?")
  found=$(ls "$crashes" | wc -l)
  echo "irmocap: $t: ${runs} inputs in ${seconds} s, peak ${peak} MB, ${found} crashes (exit ${status})"
  if [ "$status" -ne 0 ] || [ "$found" -ne 0 ]; then failed=1; tail -30 "build/fuzz/$t.log"; fi
done
exit "$failed"
