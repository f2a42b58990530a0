#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang + ASan + UBSan) into build-fuzz/ and runs one or all
# of them for a given time each:
#
#   scripts/fuzz.sh npy|manifest|checkpoint|all SECONDS [extra libFuzzer flags]
#
# Each target starts from its seed corpus fuzz/corpus/<target>/ (kept small, in git) and grows a
# working corpus in build-fuzz/corpus/<target>/ (not in git), so repeated runs continue where the
# last one stopped. A crash, sanitizer report, leak, timeout (> 10 s) or out-of-memory (> 2 GB)
# stops the target and leaves the input in build-fuzz/findings/<target>/; the script then exits
# non-zero. Reproduce a finding with: build-fuzz/fuzz_<target> build-fuzz/findings/<target>/crash-...
# The summary line per target gives executions, execs/s, coverage (edges) and features.
# Environment: FUZZ_NO_BUILD=1 (run the existing binaries, skip the rebuild), FUZZ_JOBS (parallel fuzzing processes per target, default 1), FUZZ_BUILD_JOBS
# (default 2), CXX (default clang++).
set -euo pipefail
cd "$(dirname "$0")/.."

usage() { echo "usage: $0 npy|manifest|checkpoint|all SECONDS [libFuzzer flags...]" >&2; exit 2; }
[ $# -ge 2 ] || usage
what=$1 seconds=$2
shift 2
[[ "$seconds" =~ ^[0-9]+$ ]] || usage
case "$what" in
  all) targets=(npy manifest checkpoint) ;;
  npy|manifest|checkpoint) targets=("$what") ;;
  *) usage ;;
esac

build=build-fuzz
mkdir -p "$build"
if [ ! -f "$build/CMakeCache.txt" ]; then
  CXX=${CXX:-clang++} cmake -S fuzz -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo > "$build/configure.log" 2>&1 ||
    { cat "$build/configure.log"; exit 1; }
fi
for t in "${targets[@]}"; do
  [ -n "${FUZZ_NO_BUILD:-}" ] && [ -x "$build/fuzz_$t" ] && continue
  cmake --build "$build" -j"${FUZZ_BUILD_JOBS:-2}" --target "fuzz_$t" >> "$build/build.log" 2>&1 ||
    { tail -40 "$build/build.log"; exit 1; }
done

status=0
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t findings=$build/findings/$t
  mkdir -p "$corpus" "$findings"
  extra=()
  [ -f "fuzz/$t.dict" ] && extra+=(-dict="fuzz/$t.dict")
  [ "${FUZZ_JOBS:-1}" -gt 1 ] && extra+=(-jobs="$FUZZ_JOBS" -workers="$FUZZ_JOBS")
  log=$build/fuzz_$t.log
  echo "fuzz_$t: ${seconds}s (log: $log)"
  set +e
  "$build/fuzz_$t" "$corpus" "fuzz/corpus/$t" "${extra[@]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -artifact_prefix="$findings/" -print_final_stats=1 \
    "$@" > "$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | awk '{s += $2} END {print s + 0}')
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | awk '{s += $2} END {print s + 0}')
  last=$(grep -E '^#[0-9]+' "$log" | grep -o 'cov: [0-9]* ft: [0-9]*' | tail -1)
  files=$(find "$corpus" -type f | wc -l)
  echo "  executions $execs, $rate exec/s, ${last:-cov: ? ft: ?}, corpus $files files, exit $rc"
  if [ $rc -ne 0 ]; then
    status=1
    echo "  FINDING: see $log and $findings/" >&2
    grep -E 'ERROR|SUMMARY|invariant|runtime error|deadly|uncaught|terminate' "$log" | head -10 >&2 || true
  fi
done
exit $status
