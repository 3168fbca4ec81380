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
# What the test suite needs beyond the build: Debian's venv module (Python's own pip is not on a
# bare Debian 12, and its system Python is externally managed, PEP 668).
SKELFIT_TEST_PACKAGES=(python3 python3-venv)

# Installs the Debian packages given, or SKELFIT_PACKAGES, that are not installed yet.
skelfit_install_packages() {
  local wanted=("$@")
  if [ ${#wanted[@]} -eq 0 ]; then wanted=("${SKELFIT_PACKAGES[@]}"); fi
  local missing=()
  for package in "${wanted[@]}"; do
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

# Configures build/ (once, or again when CMake options are given) and builds it.
skelfit_build() {
  local build="$SKELFIT_ROOT/build"
  if [ ! -f "$build/build.ninja" ]; then
    cmake -S "$SKELFIT_ROOT" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
  elif [ $# -gt 0 ]; then
    cmake -S "$SKELFIT_ROOT" -B "$build" "$@" >/dev/null
  fi
  cmake --build "$build" --parallel "$(nproc)"
}

# The Python interpreter of the cross-check tests: a virtual environment in build/python made
# from Debian's python3 (/usr/bin/python3 when there), with tests/python-requirements.txt
# installed from PyPI. Done once; later runs only check that the readers import. Prints the
# interpreter's path.
skelfit_python_env() {
  local venv="$SKELFIT_ROOT/build/python"
  local requirements="$SKELFIT_ROOT/tests/python-requirements.txt"
  local stamp="$venv/.requirements"
  if [ -x "$venv/bin/python" ] && cmp -s "$requirements" "$stamp" &&
     "$venv/bin/python" -c "import ezc3d, bvhio, numpy" >/dev/null 2>&1; then
    echo "$venv/bin/python"
    return 0
  fi
  local base=python3
  if [ -x /usr/bin/python3 ]; then base=/usr/bin/python3; fi
  echo "setup: making the Python environment of the cross-check tests in $venv" >&2
  # Each step is checked: this runs in a command substitution, where `set -e` does not reach.
  rm -rf "$venv" && mkdir -p "$SKELFIT_ROOT/build" || return 1
  "$base" -m venv "$venv" >&2 || {
    echo "setup: $base -m venv failed (Debian's python3-venv is needed)" >&2
    return 1
  }
  "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-input \
    -r "$requirements" >&2 || {
    echo "setup: could not install $requirements from PyPI into $venv" >&2
    return 1
  }
  "$venv/bin/python" -c "import ezc3d, bvhio, numpy" >&2 || return 1
  cp "$requirements" "$stamp" || return 1
  echo "$venv/bin/python"
}

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
  skelfit_install_packages
  skelfit_build "$@"
fi
