#!/usr/bin/env bash
# Shared set-up for run.sh and test.sh: installs what is missing (Debian 12 packages), then
# configures and builds Release into build/ at the repository root. Idempotent and fast when
# nothing changed. Source it or run it.
set -euo pipefail
SKELFIT_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

SKELFIT_PACKAGES=(
  cmake ninja-build g++ pkg-config
  qtbase5-dev libqt5opengl5-dev
  libvtk9-dev libvtk9-qt-dev
  libceres-dev libeigen3-dev libopenmesh-dev
  nlohmann-json3-dev libtinygltf-dev libpugixml-dev
  libgtest-dev libbenchmark-dev
  xvfb xauth libgl1-mesa-dri
  time bc
)

skelfit_install_packages() {
  local missing=()
  for package in "${SKELFIT_PACKAGES[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$package")
    fi
  done
  if [ ${#missing[@]} -eq 0 ]; then return 0; fi
  echo "setup: installing ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
}

skelfit_build() {
  local build="$SKELFIT_ROOT/build"
  if [ ! -f "$build/build.ninja" ]; then
    cmake -S "$SKELFIT_ROOT" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
  fi
  cmake --build "$build" --parallel "$(nproc)"
}

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
  skelfit_install_packages
  skelfit_build "$@"
fi
