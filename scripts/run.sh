#!/usr/bin/env bash
# Installs what is missing, builds Release into build/, then runs the main job on the bundled
# demo actor session: with a display it opens SkelFit Studio on it; with --headless or without
# DISPLAY it runs the command-line job and says where the outputs are.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

headless=0
for argument in "$@"; do
  case "$argument" in
    --headless) headless=1 ;;
    *) echo "usage: scripts/run.sh [--headless]" >&2; exit 2 ;;
  esac
done
if [ -z "${DISPLAY:-}" ]; then headless=1; fi

skelfit_install_packages
skelfit_build

demo="$SKELFIT_ROOT/resources/demo/gym.c3d"
bin="$SKELFIT_ROOT/build/bin"
if [ "$headless" -eq 1 ]; then
  out="$SKELFIT_ROOT/build/demo-output"
  mkdir -p "$out"
  "$bin/skelfit" info "$demo" > "$out/info.json"
  "$bin/skelfit" fit "$demo" --out "$out"
  echo "run: fitted the demo session $demo"
  echo "run: outputs are in $out (joints.csv, skeleton.bvh, report.json, fitted.c3d, info.json)"
else
  exec "$bin/skelfit-studio" "$demo"
fi
