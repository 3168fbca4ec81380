#!/usr/bin/env bash
# Same set-up as run.sh, then builds and runs the whole test suite with ctest. GUI tests run on
# Qt's offscreen platform or under xvfb-run. Exits non-zero on any failure.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

skelfit_install_packages
skelfit_install_packages "${SKELFIT_TEST_PACKAGES[@]}"
# Independent readers used by the tests to cross-check ours (test-side only), in a virtual
# environment of the build tree; the Python tests run with its interpreter.
if ! python="$(skelfit_python_env)"; then
  echo "test: the Python cross-check readers could not be installed; not running the tests" >&2
  exit 1
fi
skelfit_build -DSKELFIT_TEST_PYTHON="$python"

cd "$SKELFIT_ROOT/build"
export QT_QPA_PLATFORM="${QT_QPA_PLATFORM:-offscreen}"
export LIBGL_ALWAYS_SOFTWARE=1
ctest --output-on-failure --timeout 900 -j "$(nproc)" "$@"
