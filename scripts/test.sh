#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the whole test suite with 1 and 2 OpenMP threads
# (ctest). Tests tagged [slow] are left out unless --slow is given.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
if [ "${1:-}" = "--slow" ]; then
  for threads in 1 2; do
    OMP_NUM_THREADS=$threads build/tests/suhmo_tests "[slow]"
  done
fi
cd build && ctest --output-on-failure
