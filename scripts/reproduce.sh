#!/usr/bin/env bash
# Reproduction of the paper's Tables 1-3 (Airale et al. 2024) in landmark space, on the real
# landmark data bundled in datasets/landmarks: trains every configuration on the train split under a fixed time budget
# per run, over several seeds, evaluates each with `suhmo eval` on the test split at 40 and 80
# frames, and writes docs/results.md from the JSON files.
#
#   scripts/reproduce.sh [--quick] [--budget SECONDS_PER_RUN] [--seeds N] [--jobs J]
#                        [--runs DIR] [--bin SUHMO] [--data DIR] [--report-only] [--fresh]
#
#   full (default)  12 configurations x 3 seeds, 400 s per run, 2 runs at a time with 1 thread
#                   each: 36 x 400 / 2 = 120 min of training + ~12 min of evaluation on 2 cores.
#   --quick         20 s per run, 1 seed, 1 run at a time, reduced evaluation (3 samples, drift
#                   on 4 references; all 105 test windows, since FMD_40 from fewer windows cannot
#                   even tell static from real motion): about 5 minutes. The numbers are a smoke
#                   test of the pipeline, not a reproduction.
#   --only A,B      train and evaluate only these configurations (names from CONFIGS below, e.g.
#                   rnn,transformer,actor,hitdvae,delta,l2only); the report covers every configuration with results.
#   --report-only   rewrite docs/results.md from the JSON files already in --runs.
#   --no-select     score every run's last checkpoint (default: the snapshot `suhmo train`
#                   selected on its validation split, RUN/best, when the run kept snapshots)
#   --fresh         delete --runs first (otherwise finished runs, i.e. those with an eval JSON,
#                   are kept and the rest are retrained from scratch).
#
# The budget is `suhmo train --time-budget` (wall-clock seconds of training, 1 OpenMP thread per
# run): on a machine shared with other work a run gets fewer iterations, so results.md reports
# the iterations every run reached. The training preset is the default `--preset cpu`.
set -euo pipefail
REPO="$(cd "$(dirname "$0")/.." && pwd)"
cd "$REPO"

QUICK=0
BUDGET=""
SEEDS=""
JOBS=""
RUNS=""
BIN="${SUHMO_BIN:-$REPO/build/suhmo}"
DATA="$REPO/datasets/landmarks"
REPORT_ONLY=0
FRESH=0
SELECT=1
ONLY=""
die() { echo "reproduce.sh: error: $*" >&2; exit 2; }
need_value() { [[ $# -ge 2 && -n "$2" ]] || die "$1 needs a value"; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) QUICK=1; shift ;;
    --budget) need_value "$@"; BUDGET="$2"; shift 2 ;;
    --seeds) need_value "$@"; SEEDS="$2"; shift 2 ;;
    --jobs) need_value "$@"; JOBS="$2"; shift 2 ;;
    --runs) need_value "$@"; RUNS="$2"; shift 2 ;;
    --bin) need_value "$@"; BIN="$2"; shift 2 ;;
    --data) need_value "$@"; DATA="$2"; shift 2 ;;
    --only) need_value "$@"; ONLY="$2"; shift 2 ;;
    --report-only) REPORT_ONLY=1; shift ;;
    --fresh) FRESH=1; shift ;;
    --no-select) SELECT=0; shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
if [[ $QUICK -eq 1 ]]; then
  : "${BUDGET:=20}" "${SEEDS:=1}" "${JOBS:=1}" "${RUNS:=$REPO/runs/reproduce-quick}"
  EVAL_FLAGS=(--frames 40,80 --samples 3 --drift-references 4 --drift-frames 400)
else
  : "${BUDGET:=400}" "${SEEDS:=3}" "${JOBS:=2}" "${RUNS:=$REPO/runs/reproduce}"
  EVAL_FLAGS=(--frames 40,80 --samples 4 --drift-references 16 --drift-frames 400)
fi
[[ "$BUDGET" =~ ^[0-9]+([.][0-9]+)?$ ]] && awk "BEGIN{exit !($BUDGET > 0)}" || die "--budget must be a positive number of seconds, got '$BUDGET'"
[[ "$SEEDS" =~ ^[1-9][0-9]*$ ]] || die "--seeds must be a positive integer, got '$SEEDS'"
[[ "$JOBS" =~ ^[1-9][0-9]*$ ]] || die "--jobs must be a positive integer, got '$JOBS'"
[[ -d "$DATA" && -f "$DATA/manifest.csv" ]] || die "no dataset at $DATA (expected manifest.csv with train/test splits)"
if [[ $REPORT_ONLY -eq 0 ]]; then
  [[ -x "$BIN" ]] || die "no suhmo binary at $BIN (build it, or pass --bin / SUHMO_BIN)"
  "$BIN" --help | grep -q '^  eval ' || die "$BIN has no 'eval' command (rebuild it)"
fi

# name | train flags | label. Table 1 rows, then the ablations (Tables 2 and 3).
CONFIGS=(
  "rnn|--variant rnn|SUHMo-RNN"
  "transformer|--variant transformer|SUHMo-Transformer"
  "actor|--variant actor|ACTOR"
  "hitdvae|--variant hitdvae|HiT-DVAE"
  "delta|--variant rnn --delta|Delta-based"
  "l2only|--variant rnn --adversarial=false|L2-only"
  "rnn-nomultiscale|--variant rnn --windows full|SUHMo-RNN w/o multi-scale"
  "transformer-nomultiscale|--variant transformer --windows full|SUHMo-Transformer w/o multi-scale"
  "rnn-onesampled|--variant rnn --joint-d=false|SUHMo-RNN one-sample D"
  "rnn-onesampleg|--variant rnn --pair-g=false|SUHMo-RNN one-sample G"
  "transformer-onesampled|--variant transformer --joint-d=false|SUHMo-Transformer one-sample D"
  "transformer-onesampleg|--variant transformer --pair-g=false|SUHMo-Transformer one-sample G"
)

ALL_CONFIGS=("${CONFIGS[@]}")
if [[ -n "$ONLY" ]]; then
  for wanted in ${ONLY//,/ }; do
    found=0
    for c in "${CONFIGS[@]}"; do [[ "${c%%|*}" == "$wanted" ]] && found=1; done
    [[ $found -eq 1 ]] || die "--only: no configuration '$wanted' (see CONFIGS in $0)"
  done
  SELECTED=()
  for c in "${CONFIGS[@]}"; do [[ ",$ONLY," == *",${c%%|*},"* ]] && SELECTED+=("$c"); done
  CONFIGS=("${SELECTED[@]}")
fi

run_one() {  # name flags seed
  local name="$1" flags="$2" seed="$3"
  local dir="$RUNS/$name/seed$seed"
  if [[ -f "$dir/eval.json" ]]; then echo "[$name seed $seed] done already"; return 0; fi
  rm -rf "$dir"
  mkdir -p "$dir"
  local t0=$SECONDS
  # shellcheck disable=SC2086
  if ! "$BIN" train --data "$DATA" --split train --out "$dir" $flags --seed "$seed" --threads 1 --quiet \
      --time-budget "$BUDGET" > "$dir/train.log" 2>&1; then
    echo "[$name seed $seed] training FAILED (see $dir/train.log)"; tail -3 "$dir/train.log"; return 0
  fi
  # GAN quality swings between checkpoints: the model scored is the snapshot (cpu preset: every
  # 1000 iterations) that `suhmo train` selected on its validation split, identities held out of
  # the train split (the test split is never looked at), or the last checkpoint when the run has
  # no selection (quick mode) or --no-select is given.
  grep -o 'time budget reached at iteration [0-9]*\|done: [0-9]* iterations' "$dir/train.log" | head -1 | grep -o '[0-9][0-9]*' \
    | head -1 > "$dir/reached.txt" || rm -f "$dir/reached.txt"
  local which=(--checkpoint last)
  if [[ $SELECT -eq 1 && -f "$dir/best/checkpoint.bin" ]]; then which=(--checkpoint best); fi
  local anchors=()
  # Anchors depend only on the data and the seed: the quick mode computes them once.
  if [[ $QUICK -eq 1 && ! ( "$name" == rnn && "$seed" == 1 ) ]]; then anchors=(--no-anchors); fi
  if ! "$BIN" eval --model "$dir" "${which[@]}" --data "$DATA" --split test "${EVAL_FLAGS[@]}" "${anchors[@]}" --seed "$seed" \
      --threads 1 --json "$dir/eval.json.tmp" > "$dir/eval.log" 2>&1; then
    echo "[$name seed $seed] evaluation FAILED (see $dir/eval.log)"; tail -3 "$dir/eval.log"; return 0
  fi
  mv "$dir/eval.json.tmp" "$dir/eval.json"
  echo "[$name seed $seed] $(grep -o 'time budget reached at iteration [0-9]*\|done: [0-9]* iterations' "$dir/train.log" | head -1), $((SECONDS - t0)) s"
}

if [[ $REPORT_ONLY -eq 0 ]]; then
  [[ $FRESH -eq 1 ]] && rm -rf "$RUNS"
  mkdir -p "$RUNS"
  echo "reproduce: ${#CONFIGS[@]} configurations x $SEEDS seed(s), ${BUDGET}s per run, $JOBS at a time -> $RUNS"
  START=$SECONDS
  for seed in $(seq 1 "$SEEDS"); do
    for c in "${CONFIGS[@]}"; do
      IFS='|' read -r name flags _ <<< "$c"
      while [[ $(jobs -rp | wc -l) -ge $JOBS ]]; do wait -n || true; done
      run_one "$name" "$flags" "$seed" &
    done
  done
  wait
  echo "reproduce: all runs finished in $(( (SECONDS - START) / 60 )) min"
  # Finished runs are kept between sittings, so the total wall time is the sum over sittings.
  PREVIOUS=0
  if [[ -f "$RUNS/settings.txt" ]]; then
    PREVIOUS=$(sed -n 's/^wall_minutes_total=//p' "$RUNS/settings.txt")
    [[ -n "$PREVIOUS" ]] || PREVIOUS=$(sed -n 's/^wall_minutes=//p' "$RUNS/settings.txt")
    [[ -n "$PREVIOUS" ]] || PREVIOUS=0
  fi
  {
    echo "quick=$QUICK"
    echo "budget=$BUDGET"
    echo "seeds=$SEEDS"
    echo "jobs=$JOBS"
    echo "eval_flags=${EVAL_FLAGS[*]}"
    echo "select=$SELECT"
    echo "wall_minutes=$(( (SECONDS - START) / 60 ))"
    echo "wall_minutes_total=$(( PREVIOUS + (SECONDS - START) / 60 ))"
  } > "$RUNS/settings.txt.new"
  mv "$RUNS/settings.txt.new" "$RUNS/settings.txt"
fi
[[ -f "$RUNS/settings.txt" ]] || die "$RUNS/settings.txt missing: run the reproduction first"

COMMIT="$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- . 2>/dev/null || echo ' (working tree has uncommitted changes)')"
MACHINE="$(uname -sm), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), load average at report time: $(cut -d' ' -f1-3 /proc/loadavg)"
CONFIG_TABLE="$(printf '%s\n' "${ALL_CONFIGS[@]}")"
export RUNS COMMIT MACHINE CONFIG_TABLE DATA
mkdir -p docs
/usr/bin/python3 "$REPO/scripts/report_results.py" > docs/results.md.tmp
NOTES_FILE="$RUNS/notes.md"
if [[ -f "$NOTES_FILE" ]]; then
  /usr/bin/python3 -c 'import sys; t=open(sys.argv[1]).read(); n=open(sys.argv[2]).read().rstrip("\n"); open(sys.argv[1],"w").write(t.replace("NOTES_PLACEHOLDER", n))' docs/results.md.tmp "$NOTES_FILE"
else
  sed -i 's/^NOTES_PLACEHOLDER$//' docs/results.md.tmp
fi
mv docs/results.md.tmp docs/results.md
echo "reproduce: wrote docs/results.md"
