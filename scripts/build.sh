#!/usr/bin/env bash
# Configures and builds suhmo (Release, tuned for this CPU) into build/. Extra arguments go to
# CMake's configure step, e.g. scripts/build.sh -DSUHMO_NATIVE=OFF for a portable binary.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" > build.log 2>&1 || { cat build.log; exit 1; }
cmake --build build -j"$(nproc)" >> build.log 2>&1 || { tail -50 build.log; exit 1; }
echo "build: ok (build/suhmo; log in build.log)"
