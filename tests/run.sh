#!/usr/bin/env bash
# The test command: installs the dependencies, builds, renders the test scenes with Blender and
# runs every test; then the same suite under AddressSanitizer + UndefinedBehaviorSanitizer, the
# parallel stress test under ThreadSanitizer, and the libFuzzer targets for a bounded run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
jobs=$(nproc)
here=$PWD

echo "== release build and tests"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DLIBFILTER_BUILD_TESTS=ON
cmake --build build -j"$jobs"
ctest --test-dir build --output-on-failure -j"$jobs"

echo "== AddressSanitizer + UndefinedBehaviorSanitizer (every test but those Blender or a downstream build host)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$here/tests/lsan.supp
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIBFILTER_SANITIZE=address,undefined \
      -DLIBFILTER_BUILD_BENCHMARKS=OFF
cmake --build build-asan -j"$jobs"
mkdir -p build-asan/tests && cp -rn build/tests/renders build-asan/tests/ 2>/dev/null || true
ctest --test-dir build-asan --output-on-failure -j"$jobs" -LE host_process

echo "== ThreadSanitizer: many denoises in parallel through the C API"
export TSAN_OPTIONS=halt_on_error=1:suppressions=$here/tests/tsan.supp
cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIBFILTER_SANITIZE=thread \
      -DLIBFILTER_BUILD_BENCHMARKS=OFF
cmake --build build-tsan -j"$jobs" --target test_stress
mkdir -p build-tsan/tests && cp -rn build/tests/renders build-tsan/tests/ 2>/dev/null || true
ctest --test-dir build-tsan --output-on-failure -R '^test_stress$'

echo "== libFuzzer: the EXR loader and the C API parameters, bounded runs"
CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLIBFILTER_FUZZ=ON \
      -DLIBFILTER_BUILD_BENCHMARKS=OFF
cmake --build build-fuzz -j"$jobs" --target fuzz_exr fuzz_params
ctest --test-dir build-fuzz --output-on-failure -L fuzz
