#!/usr/bin/env bash
# Coverage-guided fuzzing of the core readers (C3D, TRC, template, marker set, project, BVH).
#
#   scripts/fuzz.sh [SECONDS]     (default 60 seconds per harness)
#
# Installs clang when it is missing (apt), builds the libFuzzer harnesses of tests/fuzz with
# -fsanitize=fuzzer,address,undefined into build-fuzz/ (the core library only: the Ceres-based
# solver is not built, Debian's libceres is not instrumented), then runs each harness for SECONDS
# on a working corpus seeded from tests/fuzz/corpus/<reader> and the seed files of tests/data and
# resources. Prints one line per harness (name, runs, corpus size, result). An input that crashes
# a harness is copied into tests/fuzz/corpus/<reader>/, where the ordinary test run replays it
# (ctest fuzz.replay.<reader>); commit it with the fix. Exits non-zero on any finding.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

seconds="${1:-60}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: scripts/fuzz.sh [SECONDS]" >&2
  exit 2
fi

skelfit_install_packages
# clang and its sanitizer and libFuzzer runtimes (libclang-rt-dev: clang only recommends it, so a
# machine with clang alone cannot link -fsanitize=fuzzer,address,undefined).
have_runtime() {
  command -v clang++ >/dev/null 2>&1 &&
    [ -f "$(clang++ -print-file-name=libclang_rt.fuzzer-x86_64.a)" ] &&
    [ -f "$(clang++ -print-file-name=libclang_rt.ubsan_standalone-x86_64.a)" ]
}
if ! have_runtime; then
  echo "fuzz: installing clang and its sanitizer runtimes"
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends clang \
    libclang-rt-dev >/dev/null
fi

build="$SKELFIT_ROOT/build-fuzz"
readers=(c3d trc template markerset project bvh vsk)
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$SKELFIT_ROOT" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link -fno-sanitize-recover=undefined" \
    -DSKELFIT_SANITIZER=address,undefined -DSKELFIT_BUILD_FUZZERS=ON \
    -DSKELFIT_BUILD_STUDIO=OFF -DSKELFIT_BUILD_BENCHMARKS=OFF >/dev/null
fi
targets=()
for reader in "${readers[@]}"; do targets+=("skelfit-fuzz-$reader"); done
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"

# Seed files per harness (small ones: libFuzzer runs faster on short inputs).
seeds() {
  case "$1" in
    c3d) find "$SKELFIT_ROOT/tests/data/c3d" "$SKELFIT_ROOT/resources/demo" -name '*.c3d' \
           -size -200k ;;
    trc) find "$SKELFIT_ROOT/tests/data/trc" -name '*.trc' -size -200k ;;
    template) find "$SKELFIT_ROOT/resources/templates" -name '*.json' ;;
    markerset) find "$SKELFIT_ROOT/resources/markersets" -name '*.json' ;;
    vsk) find "$SKELFIT_ROOT/tests/data/vicon" -name '*.vsk' ;;
    *) ;;
  esac
}

findings=0
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
for reader in "${readers[@]}"; do
  corpus="$build/corpus/$reader"
  artifacts="$build/findings/$reader"
  committed="$SKELFIT_ROOT/tests/fuzz/corpus/$reader"
  mkdir -p "$corpus" "$artifacts" "$committed"
  cp -n "$committed"/* "$corpus"/ 2>/dev/null || true
  while IFS= read -r seed; do cp -n "$seed" "$corpus/seed-$(basename "$seed")"; done \
    < <(seeds "$reader")
  log="$build/fuzz-$reader.log"
  status=0
  "$build/bin/skelfit-fuzz-$reader" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=262144 -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus" \
    >"$log" 2>&1 || status=$?
  runs="$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' | tail -1)"
  units="$(find "$corpus" -type f | wc -l)"
  crashes=("$artifacts"/*)
  if [ "$status" -ne 0 ] || [ -e "${crashes[0]}" ]; then
    findings=$((findings + 1))
    for crash in "$artifacts"/*; do
      [ -e "$crash" ] && cp "$crash" "$committed/"
    done
    echo "skelfit-fuzz-$reader: FINDING after ${runs:-?} runs (exit $status; input copied to" \
      "tests/fuzz/corpus/$reader; log $log)"
    grep -E 'ERROR: |runtime error|terminate called|what\(\)' "$log" | head -3 | sed 's/^/  /'
  else
    echo "skelfit-fuzz-$reader: ok, ${runs:-?} runs in ${seconds} s, corpus $units inputs"
  fi
done
if [ "$findings" -ne 0 ]; then
  echo "fuzz: $findings of ${#readers[@]} harnesses found a problem"
  exit 1
fi
echo "fuzz: ${#readers[@]} harnesses, no finding"
