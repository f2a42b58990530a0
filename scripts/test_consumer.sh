#!/usr/bin/env bash
# Checks that suhmo works as a library for another CMake project (tests/consumer):
#   1. configure + build suhmo (or reuse --build-dir), install it into a temp prefix;
#   2. build tests/consumer against the installed copy with find_package(suhmo) and run it;
#   3. build tests/consumer with add_subdirectory() of this source tree and run it.
#
#   scripts/test_consumer.sh [--build-dir DIR] [--skip-subdir] [--keep] [-jN]
#
# --build-dir reuses an already configured suhmo build (only `cmake --build` + `cmake --install`
# run there); without it a fresh portable build (tests off) is made in the temp folder.
# Prints "test_consumer: ok" at the end; any failure stops the script with its log.
set -euo pipefail
cd "$(dirname "$0")/.."
src=$(pwd)
build_dir="" keep=0 subdir=1 jobs=2
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build_dir=$(cd "$2" && pwd); shift 2 ;;
    --skip-subdir) subdir=0; shift ;;
    --keep) keep=1; shift ;;
    -j*) jobs=${1#-j}; shift ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "test_consumer: unknown argument '$1'" >&2; exit 2 ;;
  esac
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/suhmo_consumer.XXXXXX")
cleanup() { if [ "$keep" = 1 ]; then echo "test_consumer: kept $tmp"; else rm -rf "$tmp"; fi; }
trap cleanup EXIT
log="$tmp/log.txt"
step() { echo "test_consumer: $*"; }
run() { "$@" >>"$log" 2>&1 || { echo "test_consumer: FAILED: $*" >&2; tail -40 "$log" >&2; exit 1; }; }

prefix="$tmp/prefix"
if [ -z "$build_dir" ]; then
  build_dir="$tmp/suhmo-build"
  step "configuring suhmo in $build_dir"
  run cmake -S "$src" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DSUHMO_BUILD_TESTS=OFF -DSUHMO_NATIVE=OFF
fi
step "building the installed targets (-j$jobs)"
# Only what `cmake --install` copies: the libraries and the program (not tests, benchmarks).
run cmake --build "$build_dir" -j"$jobs" --target suhmo_common suhmo_f32 suhmo_f64 suhmo
step "installing into $prefix"
run cmake --install "$build_dir" --prefix "$prefix"
for f in lib/cmake/suhmo/suhmoConfig.cmake lib/cmake/suhmo/suhmoTargets.cmake include/suhmo/models/animator.hpp bin/suhmo; do
  [ -e "$prefix/$f" ] || { echo "test_consumer: FAILED: $prefix/$f was not installed" >&2; exit 1; }
done
[ -e "$prefix/lib/libsuhmo_f32.a" ] || [ -e "$prefix/lib64/libsuhmo_f32.a" ] ||
  [ -n "$(find "$prefix" -name libsuhmo_f32.a -print -quit)" ] || { echo "test_consumer: FAILED: no libsuhmo_f32.a installed" >&2; exit 1; }

step "consumer via find_package(suhmo)"
run cmake -S "$src/tests/consumer" -B "$tmp/consumer-package" -DCMAKE_BUILD_TYPE=Release \
  -DSUHMO_CONSUMER_MODE=package -DCMAKE_PREFIX_PATH="$prefix"
run cmake --build "$tmp/consumer-package" -j"$jobs"
run "$tmp/consumer-package/consumer" "$tmp/package.png"
grep -q "consumer: ok" "$log" || { echo "test_consumer: FAILED: the package consumer did not report ok" >&2; exit 1; }
tail -1 "$log"

if [ "$subdir" = 1 ]; then
  step "consumer via add_subdirectory (builds the library inside the consumer, -j$jobs)"
  run cmake -S "$src/tests/consumer" -B "$tmp/consumer-subdir" -DCMAKE_BUILD_TYPE=Release -DSUHMO_CONSUMER_MODE=subdir
  run cmake --build "$tmp/consumer-subdir" --target consumer -j"$jobs"
  : >"$log.run"
  "$tmp/consumer-subdir/consumer" "$tmp/subdir.png" | tee "$log.run"
  grep -q "consumer: ok" "$log.run" || { echo "test_consumer: FAILED: the subdir consumer did not report ok" >&2; exit 1; }
fi
echo "test_consumer: ok"
