#!/usr/bin/env bash
# Same set-up as run.sh, then builds and runs the whole test suite with ctest. GUI tests run on
# Qt's offscreen platform or under xvfb-run. Exits non-zero on any failure.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"

skelfit_install_packages
# Independent readers used by the tests to cross-check ours (test-side only).
if ! python3 -c "import ezc3d, bvhio, numpy" >/dev/null 2>&1; then
  python3 -m pip install -q --disable-pip-version-check ezc3d bvhio numpy \
    || echo "test: could not install the Python cross-check readers; those tests will fail"
fi
skelfit_build

cd "$SKELFIT_ROOT/build"
export QT_QPA_PLATFORM="${QT_QPA_PLATFORM:-offscreen}"
export LIBGL_ALWAYS_SOFTWARE=1
ctest --output-on-failure --timeout 900 -j "$(nproc)" "$@"
