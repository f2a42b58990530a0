#!/bin/bash
# suhmo vs the PyTorch peer, back to back in the same run, per (H, B) cell, 2 threads.
#
#   bench/run_vs_torch.sh [--build DIR] [--iters N] [--untimed-iters W] [--H "128 256 512 1024"] [--B "32 120"]
#                         [--generation] [--gemm onednn|eigen] [--force] [--out DIR]
#
# Both sides time the same windows (bench/torch_windows.py replays the peer's window generator),
# the same warm-up and iteration counts. Each side records the CPU time other processes used
# during its timed loop (/proc/stat busy time minus its own getrusage time: the peer's
# foreign_cpu_s); if any run was disturbed, or the machine is loaded before the start, the script
# refuses to report ratios (exit 3). --force reports anyway, marked as NOT VALID (development).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$here/../build-bench
peer=$here/../../shared/bench/torch_suhmo_step.py
iters=10 untimed_iters=3 Hs="128 256 512 1024" Bs="32 120" force=0 generation=0 out="" gemm_args=()
while [ $# -gt 0 ]; do
  case $1 in
    --build) build=$2; shift ;;
    --iters) iters=$2; shift ;;
    --untimed-iters) untimed_iters=$2; shift ;;
    --H) Hs=$2; shift ;;
    --B) Bs=$2; shift ;;
    --force) force=1 ;;
    --generation) generation=1 ;;
    --out) out=$2; shift ;;
    --gemm) gemm_args=(--gemm "$2"); shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
bin=$build/bench/suhmo_bench
[ -x "$bin" ] || { echo "no $bin: build the suhmo_bench target first" >&2; exit 2; }
[ -f "$peer" ] || { echo "no peer script at $peer" >&2; exit 2; }
out=${out:-$(mktemp -d /tmp/suhmo_vs_torch.XXXXXX)}
mkdir -p "$out"
load=$(cut -d' ' -f1 /proc/loadavg)
echo "# $(date -Is)  $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-)  nproc=$(nproc)  load1=$load  out=$out"
if awk -v l="$load" 'BEGIN{exit !(l > 0.3)}'; then
  echo "# machine busy before the start (1-minute load $load > 0.3)" >&2
  [ $force = 1 ] || { echo "refusing to measure: wait for an idle machine (or --force for a development run)" >&2; exit 3; }
fi
export OMP_NUM_THREADS=2
# The machine's fp32 peak (FMA kernel, 2 threads), measured once.
"$bin" --hidden 16 --batch 2 --iters 1 --untimed-iters 0 --threads 2 --quiet --json "$out/peak.jsonl"
peak=$(python3 -c "import json,sys; print(json.loads(open(sys.argv[1]).readline())['peak_gflops'])" "$out/peak.jsonl")
echo "# fp32 peak (FMA kernel, 2 threads): $peak GFLOP/s"
for H in $Hs; do
  for B in $Bs; do
    /usr/bin/python3 "$here/torch_windows.py" $((untimed_iters + iters)) > "$out/windows_${H}_${B}.txt"
    "$bin" --hidden "$H" --batch "$B" --iters "$iters" --untimed-iters "$untimed_iters" --threads 2 --windows "$out/windows_${H}_${B}.txt" \
      --peak-gflops "$peak" "${gemm_args[@]}" --quiet --json "$out/suhmo.jsonl"
    /usr/bin/python3 "$here/run_peer.py" "$peer" "$H" "$B" "$untimed_iters" "$iters" 2 "$out/torch.jsonl"
    echo "# done H=$H B=$B" >&2
  done
done
if [ $generation = 1 ]; then
  for v in rnn transformer; do
    for f in 1 64; do
      "$bin" --generate --variant $v --faces $f --frames 1000 --hidden 256 --threads 2 --quiet --json "$out/generate.jsonl"
    done
  done
  /usr/bin/python3 "$here/torch_generate.py" "$(dirname "$peer")" --H 256 --threads 2 --json "$out/generate.jsonl" > /dev/null
fi
python3 - "$out" "$force" <<'PY'
import json, sys
out, force = sys.argv[1], sys.argv[2] == '1'
S = [json.loads(l) for l in open(f'{out}/suhmo.jsonl')]
P = [json.loads(l) for l in open(f'{out}/torch.jsonl')]
busy = []
def disturbed(r):
    return r['foreign_cpu_s'] > max(0.3, 0.05 * r.get('wall_s', 0) * 2)
print('| H | B | suhmo ms | torch ms | ratio | suhmo GFLOP/s | % peak | RSS suhmo / torch MB | suhmo tape / packed weights MB | allocs/iter | gemm | foreign CPU s (suhmo / torch) |')
print('|---|---|---|---|---|---|---|---|---|---|---|---|')
for s, p in zip(S, P):
    for r, who in ((s, 'suhmo'), (p, 'torch')):
        if disturbed(r): busy.append(f"{who} H={r['H']} B={r['B']} foreign {r['foreign_cpu_s']} s")
    print(f"| {s['H']:.0f} | {s['B']:.0f} | {s['median_ms']:.1f} | {p['median_ms']:.1f} | {s['median_ms'] / p['median_ms']:.3f} | "
          f"{s['gemm_gflops']:.1f} | {100 * s['peak_share']:.1f} | {s['peak_rss_mb']:.0f} / {p['peak_rss_mb']:.0f} | "
          f"{s.get('tape_reserved_mb', float('nan')):.0f} / {s.get('packed_operands_mb', float('nan')) + s.get('onednn_packed_weights_mb', 0):.0f} | "
          f"{s['heap_allocs_per_iter']:.1f} | {s.get('gemm_backend', 'eigen')} | {s['foreign_cpu_s']:.2f} / {p['foreign_cpu_s']:.2f} |")
try:
    G = [json.loads(l) for l in open(f'{out}/generate.jsonl')]
    print('\n| generator | faces | face-frames/s | us/step | last/first 100-frame bucket (or T1000/T100) |')
    print('|---|---|---|---|---|')
    for g in G:
        if g.get('model') == 'torch-peer':
            print(f"| torch peer RNN H={g['H']} | {g['faces']} | {g['face_frames_per_s']:.0f} | {g['us_per_step_T1000']:.1f} | {g['T1000_over_T100']:.2f} |")
        else:
            if disturbed(dict(g, wall_s=g['frames'] * g['us_per_step'] * 1e-6)): busy.append(f"generate {g['variant']} faces={g['faces']}")
            print(f"| suhmo {g['variant']} H={g['H']:.0f} | {g['faces']:.0f} | {g['face_frames_per_s']:.0f} | {g['us_per_step']:.1f} | {g['last_over_first_bucket']:.2f} |")
except FileNotFoundError:
    pass
if busy:
    print('\nDISTURBED runs (other processes used CPU during the timed loop):\n  ' + '\n  '.join(busy))
    if not force:
        print('refusing to report: these figures are NOT VALID; rerun on an idle machine'); sys.exit(3)
    print('--force: figures above are NOT VALID (machine busy)')
PY
