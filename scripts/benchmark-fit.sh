#!/usr/bin/env bash
# Timing harness for the whole `skelfit fit` (load, local, global, write) on generated gyms of
# 60 s and 300 s at 120 Hz with 41 markers: prints the median wall time over several runs, the
# frames per second of the global stage and the peak memory. Build first (scripts/run.sh or
# scripts/test.sh). Usage: [SKELFIT_BUILD_DIR=DIR] scripts/benchmark-fit.sh [RUNS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${SKELFIT_BUILD_DIR:-$root/build}/bin"
runs="${1:-3}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for seconds in 60 300; do
  "$bin/skelfit-gym" --out "$work/gym$seconds.c3d" --seconds "$seconds" --noise 0.5 \
    --artefact 12 --gaps 0.03 --seed 3 > /dev/null
  walls=()
  peak=0
  for ((i = 0; i < runs; i++)); do
    start=$(date +%s.%N)
    /usr/bin/env time -f "%M" -o "$work/rss" "$bin/skelfit" fit "$work/gym$seconds.c3d" \
      --out "$work/out$seconds" > /dev/null
    end=$(date +%s.%N)
    walls+=("$(echo "$end - $start" | bc -l)")
    rss=$(tail -1 "$work/rss")
    (( rss > peak )) && peak=$rss
  done
  median=$(printf '%s\n' "${walls[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
  global=$(python3 -c "import json,sys; r=json.load(open(sys.argv[1])); t=r['timings']; \
print('%.3f' % t['global'])" "$work/out$seconds/report.json")
  frames=$((seconds * 120))
  fps=$(echo "$frames / $global" | bc -l)
  printf '%3d s trial (%d frames): median wall %.2f s over %d runs; global stage %.2f s (%.0f frames/s); peak memory %.0f MiB\n' \
    "$seconds" "$frames" "$median" "$runs" "$global" "$fps" "$(echo "$peak / 1024" | bc -l)"
done
