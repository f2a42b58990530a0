#!/usr/bin/env bash
# Times Debian's OpenBLAS and BLIS (OpenMP builds, 2 threads) on the benchmark's GEMM shapes and
# counts their heap blocks per call (bench/blas_probe.cpp). Compare with
# `build-bench/bench/suhmo_bench --gemm-shapes` in the same session (docs/performance.md).
# Needs: apt-get install libopenblas-openmp-dev libblis-openmp-dev
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export OMP_NUM_THREADS=2
ran=0
if [ -f /usr/include/x86_64-linux-gnu/openblas-openmp/cblas.h ]; then
  g++ -O2 -fopenmp -I/usr/include/x86_64-linux-gnu/openblas-openmp "$here/blas_probe.cpp" -o "$tmp/openblas" \
    -L/usr/lib/x86_64-linux-gnu/openblas-openmp -lopenblas -Wl,-rpath,/usr/lib/x86_64-linux-gnu/openblas-openmp
  "$tmp/openblas"
  ran=1
else
  echo "# OpenBLAS: libopenblas-openmp-dev is not installed, skipped" >&2
fi
if [ -f /usr/lib/x86_64-linux-gnu/blis-openmp/libblis.a ]; then
  g++ -O2 -fopenmp -DPROBE_BLIS -I/usr/include/x86_64-linux-gnu/blis-openmp "$here/blas_probe.cpp" -o "$tmp/blis" \
    /usr/lib/x86_64-linux-gnu/blis-openmp/libblis.a -lm -lpthread
  "$tmp/blis"
  ran=1
else
  echo "# BLIS: libblis-openmp-dev is not installed, skipped" >&2
fi
[ "$ran" = 1 ] || { echo "blas_probe.sh: neither OpenBLAS nor BLIS (OpenMP dev packages) is installed" >&2; exit 1; }
