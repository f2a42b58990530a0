#!/usr/bin/env bash
# The whole test suite (except [slow]) under AddressSanitizer + UndefinedBehaviorSanitizer:
#
#   scripts/sanitize.sh [extra CMake configure flags]
#
# Configures build-asan/ with -DSUHMO_SANITIZE=ON -DSUHMO_WITH_MEDIA=ON (RelWithDebInfo: -O2 -g,
# so reports have line numbers), builds it, and runs every test binary once with 2 OpenMP
# threads. Any sanitizer report fails the run: ASan and UBSan stop at the first error
# (-fno-sanitize-recover) with exit code 86, also inside the suhmo processes the CLI tests start,
# whose tests then see an unexpected exit code. Leak checking is on where the kernel allows it.
# Environment: SANITIZE_JOBS (build parallelism, default 2), SANITIZE_FILTER (Catch2 test spec,
# default "~[slow]").
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-asan
mkdir -p "$build"
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSUHMO_SANITIZE=ON -DSUHMO_WITH_MEDIA=ON "$@" \
  > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
# Only what the suite needs (examples and benchmarks are left out: they add build time, no tests).
targets=(suhmo suhmo_tests)
available=$(cmake --build "$build" --target help)
[[ "$available" == *suhmo_tests_f32* ]] && targets+=(suhmo_tests_f32)
cmake --build "$build" -j"${SANITIZE_JOBS:-2}" --target "${targets[@]}" > "$build/build.log" 2>&1 ||
  { grep -E "error|Error" "$build/build.log" | head -40; exit 1; }
echo "sanitize: build ok ($build)"

# LeakSanitizer needs ptrace-like access to stop the process; some containers forbid it, and
# then LSan itself fails. Probe once and turn leak checking off (with a note) if it cannot run.
leaks=1
probe=$(mktemp -d)
printf 'int main() { return 0; }\n' > "$probe/p.cpp"
if c++ -fsanitize=address "$probe/p.cpp" -o "$probe/p" 2>/dev/null; then
  ASAN_OPTIONS=detect_leaks=1 "$probe/p" > /dev/null 2>&1 || leaks=0
fi
rm -rf "$probe"
[ $leaks = 1 ] || echo "sanitize: LeakSanitizer cannot run here (ptrace restricted); leak checking off"

export ASAN_OPTIONS="detect_leaks=$leaks:exitcode=86:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=86"
export LSAN_OPTIONS="exitcode=86"
export OMP_NUM_THREADS=2
status=0
for exe in "$build"/tests/suhmo_tests "$build"/tests/suhmo_tests_f32; do
  [ -x "$exe" ] || continue
  log=$build/$(basename "$exe").log
  echo "sanitize: $(basename "$exe") (log: $log)"
  if "$exe" "${SANITIZE_FILTER:-~[slow]}" --order decl > "$log" 2>&1; then
    tail -2 "$log" | grep -E "passed|test cases" || true
  else
    status=1
    echo "sanitize: FAILED" >&2
    grep -E "ERROR: AddressSanitizer|runtime error|LeakSanitizer|FAILED|failed" "$log" | head -20 >&2 || true
  fi
  if grep -qE "ERROR: AddressSanitizer|runtime error:|ERROR: LeakSanitizer" "$log"; then
    status=1
    echo "sanitize: sanitizer report in $log" >&2
  fi
done
[ $status = 0 ] && echo "sanitize: clean (ASan + UBSan$( [ $leaks = 1 ] && echo ' + LSan'))"
exit $status
