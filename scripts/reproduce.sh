#!/usr/bin/env bash
# Reproduction of the paper's Tables 1-3 (Airale et al. 2024) in landmark space, on the shared
# real landmark data: trains every configuration on the train split under a fixed time budget
# per run, over several seeds, evaluates each with `suhmo eval` on the test split at 40 and 80
# frames, and writes docs/results.md from the JSON files.
#
#   scripts/reproduce.sh [--quick] [--budget SECONDS_PER_RUN] [--seeds N] [--jobs J]
#                        [--runs DIR] [--bin SUHMO] [--data DIR] [--report-only] [--fresh]
#
#   full (default)  10 configurations x 3 seeds, 400 s per run, 2 runs at a time with 1 thread
#                   each: 30 x 400 / 2 = 100 min of training + ~10 min of evaluation on 2 cores.
#   --quick         20 s per run, 1 seed, 1 run at a time, reduced evaluation (3 samples, drift
#                   on 4 references; all 105 test windows, since FMD_40 from fewer windows cannot
#                   even tell static from real motion): about 5 minutes. The numbers are a smoke
#                   test of the pipeline, not a reproduction.
#   --report-only   rewrite docs/results.md from the JSON files already in --runs.
#   --no-select     score every run's last checkpoint (default: the snapshot selected on train
#                   references by scripts/select_snapshot.py, when the run kept snapshots)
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
DATA="../shared/data/landmarks"
REPORT_ONLY=0
FRESH=0
SELECT=1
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
  "delta|--variant rnn --delta|Delta-based"
  "l2only|--variant rnn --adversarial=false|L2-only"
  "rnn-nomultiscale|--variant rnn --windows full|SUHMo-RNN w/o multi-scale"
  "transformer-nomultiscale|--variant transformer --windows full|SUHMo-Transformer w/o multi-scale"
  "rnn-onesampled|--variant rnn --joint-d=false|SUHMo-RNN one-sample D"
  "rnn-onesampleg|--variant rnn --pair-g=false|SUHMo-RNN one-sample G"
  "transformer-onesampled|--variant transformer --joint-d=false|SUHMo-Transformer one-sample D"
  "transformer-onesampleg|--variant transformer --pair-g=false|SUHMo-Transformer one-sample G"
)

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
  # GAN quality swings between checkpoints: the model scored is the run's snapshot (cpu preset:
  # every 1000 iterations) that best keeps a face and moves like the data on TRAIN references
  # (scripts/select_snapshot.py; the test split is never looked at), or the last checkpoint
  # when the run has no snapshots (quick mode) or --no-select is given.
  grep -o 'time budget reached at iteration [0-9]*\|done: [0-9]* iterations' "$dir/train.log" | head -1 | grep -o '[0-9][0-9]*' \
    | head -1 > "$dir/reached.txt" || rm -f "$dir/reached.txt"
  local model="$dir"
  if [[ $SELECT -eq 1 && -d "$dir/snapshots" ]]; then
    if /usr/bin/python3 "$REPO/scripts/select_snapshot.py" "$dir" --data "$DATA" --binary "$BIN" --copy-to "$dir/selected" \
        > "$dir/select.log" 2>&1; then
      model="$dir/selected"
    else
      echo "[$name seed $seed] snapshot selection failed (see $dir/select.log); scoring the last checkpoint"
    fi
  fi
  local anchors=()
  # Anchors depend only on the data and the seed: the quick mode computes them once.
  if [[ $QUICK -eq 1 && ! ( "$name" == rnn && "$seed" == 1 ) ]]; then anchors=(--no-anchors); fi
  if ! "$BIN" eval --model "$model" --data "$DATA" --split test "${EVAL_FLAGS[@]}" "${anchors[@]}" --seed "$seed" \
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
CONFIG_TABLE="$(printf '%s\n' "${CONFIGS[@]}")"
export RUNS COMMIT MACHINE CONFIG_TABLE DATA
mkdir -p docs
/usr/bin/python3 - > docs/results.md.tmp <<'PY'
import json, math, os, glob, datetime

runs = os.environ["RUNS"]
settings = dict(l.strip().split("=", 1) for l in open(os.path.join(runs, "settings.txt")) if "=" in l)
quick = settings.get("quick") == "1"
configs = [l.split("|") for l in os.environ["CONFIG_TABLE"].splitlines() if l.strip()]
label = {c[0]: c[2] for c in configs}
flags = {c[0]: c[1] for c in configs}

results = {}  # name -> list of eval JSONs (one per seed)
for name, _, _ in configs:
    for path in sorted(glob.glob(os.path.join(runs, name, "seed*", "eval.json"))):
        with open(path) as f:
            j = json.load(f)
        reached = os.path.join(os.path.dirname(path), "reached.txt")  # iterations trained (written by run_one)
        j["reached"] = int(open(reached).read()) if os.path.exists(reached) else j["source"]["iteration"]
        results.setdefault(name, []).append(j)

def horizon(j, frames):
    for h in j["horizons"]:
        if h["frames"] == frames:
            return h
    return None

def values(name, getter):
    out = []
    for j in results.get(name, []):
        try:
            v = getter(j)
        except (KeyError, TypeError, IndexError):
            v = None
        if v is not None and isinstance(v, (int, float)) and math.isfinite(v):
            out.append(float(v))
    return out

def stats(vs):
    if not vs:
        return None
    m = sum(vs) / len(vs)
    s = math.sqrt(sum((v - m) ** 2 for v in vs) / (len(vs) - 1)) if len(vs) > 1 else 0.0
    return m, s, len(vs)

def fmt(st, digits=2):
    if st is None:
        return "n/a"
    m, s, n = st
    return f"{m:.{digits}f} ± {s:.{digits}f}" if n > 1 else f"{m:.{digits}f}"

def score(frames, key):
    return lambda j: horizon(j, frames)["scores"][key]

def cell(name, frames, key, digits=2):
    return fmt(stats(values(name, score(frames, key))), digits)

def mean_of(name, getter):
    st = stats(values(name, getter))
    return st

wall_last = settings.get("wall_minutes")
wall_total = settings.get("wall_minutes_total", wall_last)
sittings = "" if wall_total == wall_last else f" over several sittings (finished runs are kept), the last one {wall_last} min"

any_json = next((js[0] for js in results.values() if js), None)
out = []
P = out.append
P("# Results: SUHMo and baselines in landmark space (paper Tables 1-3)")
P("")
if quick:
    P("> **Quick mode** (`scripts/reproduce.sh --quick`): tiny training budgets "
      f"({settings.get('budget')} s per run), {settings.get('seeds')} seed, reduced evaluation. These numbers only show "
      "that the pipeline runs end to end. They are **not a reproduction** and support no conclusion about the methods. "
      "Run `scripts/reproduce.sh` (about 2 hours on 2 cores) for the real tables.")
    P("")
P("Generated by `scripts/reproduce.sh` from the `suhmo eval --json` files in "
  f"`{os.path.relpath(runs, os.getcwd())}` on {datetime.date.today().isoformat()}.")
P("")
P("**The metrics are landmark-space analogues, not the paper's metrics.** FLD (Fréchet Landmark Distance) stands in for "
  "FID, FMD_τ (Fréchet Motion Distance over τ-frame windows) for FVD_τ, t-FMD_40 (Fréchet distance of motion maps) for "
  "t-FID_40: InceptionV3/I3D weights and the authors' reference statistics are not available here (docs/metrics.md). "
  "The numbers are therefore not comparable with the paper's; compare rows with each other and with the anchors below. "
  "Lower is better for every Fréchet metric.")
P("")
P("## Setup")
P("")
P(f"- Data: `{os.environ['DATA']}` (real 68-point landmark tracks; train split for training and for fitting the metric "
  "PCA bases, test split, unseen identities, for scoring). One dataset: the paper's CONFER and VoxCeleb2 columns are "
  "replaced by this one.")
P(f"- Training budget: {settings.get('budget')} s of training per run (`suhmo train --time-budget`, wall clock, "
  f"1 thread per run, {settings.get('jobs')} run(s) at a time), `--preset cpu` (hidden 64, batch 16, lr 5e-4 / 2e-4, anchor input, burn-in 360, 24 velocity modes, "
  f"velocity moment matching 3, mean reversion 0.01, LSTM sequence discriminators, a snapshot every 1000 iterations; "
  f"docs/training.md), seeds 1..{settings.get('seeds')}. Total wall time {wall_total} min{sittings}.")
if settings.get("select", "0") == "1":
    P("- Model selection: each run is scored with the snapshot that best keeps a face and moves like the data on 6 "
      "TRAIN references (`scripts/select_snapshot.py`: IOD within 0.7-1.4x, speed within 0.5-2x; the test split is not "
      "looked at). Runs without snapshots (and all runs in quick mode) are scored with their last checkpoint.")
P(f"- Evaluation: `suhmo eval {settings.get('eval_flags')}`: one reference frame per real test window (81 frames at "
  "stride 20), a transformed copy of the reference as partner, metrics over the last 40 generated frames against the "
  "real frames at the same positions of the same windows (as many real as generated 40-frame sequences), diversity "
  "over the samples of each reference, FLD drift per 40-frame block out to 400 frames.")
if any_json:
    p = any_json["protocol"]
    P(f"- References per evaluation: {p['references']} (of {p['test_windows']} test windows), {p['samples']} samples each, "
      f"drift on {p['drift_references']} references.")
P(f"- Commit: `{os.environ['COMMIT']}`")
P(f"- Machine: {os.environ['MACHINE']}")
P("- Cells are mean ± standard deviation over seeds (n-1); a single number means one seed.")
P("")

# Iterations reached in the budget
P("Training iterations reached within the budget, and the iteration of the checkpoint scored (the snapshot selected "
  "on train references, or the last checkpoint), mean over seeds:")
P("")
P("| configuration | `suhmo train` flags | seeds | iterations trained | iteration scored |")
P("|---|---|---|---|---|")
for name, fl, lab in configs:
    st = stats(values(name, lambda j: j["reached"]))
    sc = stats(values(name, lambda j: j["source"]["iteration"]))
    P(f"| {lab} | `{fl}` | {len(results.get(name, []))} | {fmt(st, 0)} | {fmt(sc, 0)} |")
P("")

NI = "not implemented"
P("## Table 1: model comparison (metrics over the last 40 generated frames)")
P("")
P("| Method | FMD_40 @40 | FLD @40 | t-FMD_40 @40 | FMD_40 @80 | FLD @80 | t-FMD_40 @80 |")
P("|---|---|---|---|---|---|---|")
P(f"| HiT-DVAE | {NI} | | | | | |")
P(f"| ACTOR | {NI} | | | | | |")
for name in ["delta", "l2only", "rnn", "transformer"]:
    cells = [cell(name, f, k) for f in (40, 80) for k in ("FMD_40", "FLD", "t-FMD_40")]
    P(f"| {label[name]} | " + " | ".join(cells) + " |")
P("")
P("Motion statistics of the same runs (speed ratio: generated / real mean landmark speed, 1 = real; static share: "
  "generated sequences slower than 10 % of the real median; diversity: mean pairwise distance between samples of one "
  "reference / the same spread between real windows; drift: FLD of the first and the last 40-frame block of 400 frames):")
P("")
P("| Method | speed @40 | static @40 | speed @80 | static @80 | diversity @80 | FLD drift 1st block | FLD drift 10th block |")
P("|---|---|---|---|---|---|---|---|")
for name, _, lab in configs:
    drift_first = stats(values(name, lambda j: j["drift"]["fld"][0]))
    drift_last = stats(values(name, lambda j: j["drift"]["fld"][-1] if len(j["drift"]["fld"]) >= 10 else None))
    div = stats(values(name, lambda j: horizon(j, 80)["diversity"]["ratio"]))
    P(f"| {lab} | {cell(name, 40, 'speed_ratio')} | {cell(name, 40, 'static_share')} | {cell(name, 80, 'speed_ratio')} | "
      f"{cell(name, 80, 'static_share')} | {fmt(div)} | {fmt(drift_first)} | {fmt(drift_last)} |")
P("")

P("## Table 2: FMD over sub-sequence lengths, with and without the multi-scale discriminator (40 frames)")
P("")
P("| Method | FMD_10 | FMD_20 | FMD_40 |")
P("|---|---|---|---|")
for name in ["rnn", "rnn-nomultiscale", "transformer", "transformer-nomultiscale"]:
    lab = label[name].replace("SUHMo-RNN w/o", "w/o").replace("SUHMo-Transformer w/o", "w/o")
    P(f"| {lab} | {cell(name, 40, 'FMD_10')} | {cell(name, 40, 'FMD_20')} | {cell(name, 40, 'FMD_40')} |")
P("")
P("\"w/o multi-scale\" is `--windows full`: the sequence discriminators see one window covering the whole training sequence.")
P("")

P("## Table 3: two-samples strategy ablation (40 frames)")
P("")
P("| Ablation | RNN FMD_40 | RNN FLD | RNN t-FMD_40 | Transformer FMD_40 | Transformer FLD | Transformer t-FMD_40 |")
P("|---|---|---|---|---|---|---|")
for abl, rn, tn in [("Full", "rnn", "transformer"), ("One-sample D", "rnn-onesampled", "transformer-onesampled"),
                    ("One-sample G", "rnn-onesampleg", "transformer-onesampleg")]:
    cells = [cell(n, 40, k) for n in (rn, tn) for k in ("FMD_40", "FLD", "t-FMD_40")]
    P(f"| {abl} | " + " | ".join(cells) + " |")
P("")
P("One-sample D: the joint pair discriminator is replaced by a second marginal one. One-sample G: no pair mixing in the "
  "generator (its samples from one reference are then identical, so its diversity is 0 by construction).")
P("")

# Anchors
P("## Per seed")
P("")
P("FMD_40 @40 of every run, and the iteration of the checkpoint scored, so the spread behind each mean ± std is visible:")
P("")
n_seeds = max((len(js) for js in results.values()), default=0)
P("| configuration | " + " | ".join(f"seed {i + 1}" for i in range(n_seeds)) + " |")
P("|---|" + "---|" * n_seeds)
for name, _, _ in configs:
    row = []
    for j in results.get(name, []):
        try:
            row.append(f"{horizon(j, 40)['scores']['FMD_40']:.2f} (it. {j['source']['iteration']})")
        except (KeyError, TypeError):
            row.append("n/a")
    row += [""] * (n_seeds - len(row))
    P(f"| {label[name]} | " + " | ".join(row) + " |")
P("")
P("## Anchors")
P("")
P("A metric value means little alone. **Protocol anchors** are scored exactly like a model (same real test windows, "
  "same number N of sequences): `real-train` is N real 40-frame windows from the train split (real motion of other "
  "identities), `static-reference` repeats each reference frame 40 times (a model that never moves). For the dynamics "
  "metrics (FMD_τ, t-FMD_40) real-train is the floor and static-reference the level a model must beat. For FLD it is "
  "the reverse: the references come from the very test windows they are compared with, so keeping the reference face "
  "unchanged gives FLD ≈ 1-2, while real-train pays the train/test identity gap; a model's FLD measures how much it "
  "deforms the reference face.")
P("")
if any_json:
    P("| Protocol anchor | horizon | FLD | FMD_10 | FMD_20 | FMD_40 | t-FMD_40 | speed | static |")
    P("|---|---|---|---|---|---|---|---|---|")
    for name, _, _ in configs:
        js = results.get(name, [])
        if js:
            break
    for frames in (40, 80):
        for an in ("real-train", "static-reference"):
            vs = {k: stats([horizon(j, frames)["protocol_anchors"][an][k] for j in js
                            if horizon(j, frames) and an in horizon(j, frames)["protocol_anchors"]
                            and horizon(j, frames)["protocol_anchors"][an][k] is not None])
                  for k in ("FLD", "FMD_10", "FMD_20", "FMD_40", "t-FMD_40", "speed_ratio", "static_share")}
            P(f"| {an} | {frames} | " + " | ".join(fmt(vs[k]) for k in ("FLD", "FMD_10", "FMD_20", "FMD_40", "t-FMD_40", "speed_ratio", "static_share")) + " |")
    P("")
anchor_json = next((j for js in results.values() for j in js if j.get("anchors")), None)
if anchor_json:
    P("**Metric anchors** (`compute_anchors`, metrics/anchors.hpp): transformations of all real train windows scored "
      "against all test windows (a larger N than the protocol, so the absolute values differ a little from the rows above).")
    P("")
    P("| Anchor | FLD | FMD_10 | FMD_20 | FMD_40 | t-FMD_40 | speed | static | FLD drift 1st..last block |")
    P("|---|---|---|---|---|---|---|---|---|")
    for an, r in anchor_json["anchors"].items():
        d = r.get("drift") or []
        dr = f"{d[0]:.2f}..{d[-1]:.2f}" if d else "n/a"
        vals = [r.get(k) for k in ("FLD", "FMD_10", "FMD_20", "FMD_40", "t-FMD_40", "speed_ratio", "static_share")]
        P(f"| {an} | " + " | ".join("n/a" if v is None else f"{v:.2f}" for v in vals) + f" | {dr} |")
    P("")

# Reading: the paper's claims checked against the numbers, mechanically.
P("## Reading: the paper's conclusions against these numbers")
P("")
P("Each line compares means over seeds; \"inconclusive\" means the difference is smaller than the combined standard "
  "deviation of the two rows (or only one seed each and the difference is within 10 %).")
P("")
def claim(text, a, b, frames, key, lower_is_better=True):
    sa = stats(values(a, score(frames, key)))
    sb = stats(values(b, score(frames, key)))
    if sa is None or sb is None:
        P(f"- {text}: **no data**")
        return
    (ma, da, na), (mb, db, nb) = sa, sb
    better = ma < mb if lower_is_better else ma > mb
    spread = math.sqrt(da * da + db * db)
    if (na > 1 or nb > 1) and abs(ma - mb) <= spread:
        verdict = "inconclusive"
    elif na == 1 and nb == 1 and abs(ma - mb) <= 0.1 * max(abs(ma), abs(mb)):
        verdict = "inconclusive"
    else:
        verdict = "holds" if better else "does not hold"
    P(f"- {text} ({key} @{frames}: {ma:.2f} vs {mb:.2f}): **{verdict}**")

claim("SUHMo-RNN has better dynamics than L2-only", "rnn", "l2only", 40, "FMD_40")
claim("SUHMo-RNN has better dynamics than L2-only at 80 frames", "rnn", "l2only", 80, "FMD_40")
claim("SUHMo-RNN beats L2-only on t-FMD_40", "rnn", "l2only", 40, "t-FMD_40")
claim("SUHMo-RNN has better dynamics than Delta-based", "rnn", "delta", 40, "FMD_40")
claim("SUHMo-RNN has better frame realism than Delta-based", "rnn", "delta", 40, "FLD")
claim("SUHMo-Transformer has better dynamics than L2-only", "transformer", "l2only", 40, "FMD_40")
claim("SUHMo-Transformer has better dynamics than Delta-based", "transformer", "delta", 40, "FMD_40")
claim("SUHMo-RNN is at least as good as SUHMo-Transformer on FMD_40", "rnn", "transformer", 40, "FMD_40")
claim("L2-only moves less than SUHMo-RNN (lower speed ratio)", "l2only", "rnn", 40, "speed_ratio")
claim("Multi-scale D helps short-range dynamics, RNN (FMD_10)", "rnn", "rnn-nomultiscale", 40, "FMD_10")
claim("Multi-scale D helps short-range dynamics, RNN (FMD_20)", "rnn", "rnn-nomultiscale", 40, "FMD_20")
claim("Multi-scale D helps short-range dynamics, Transformer (FMD_10)", "transformer", "transformer-nomultiscale", 40, "FMD_10")
claim("Multi-scale D helps short-range dynamics, Transformer (FMD_20)", "transformer", "transformer-nomultiscale", 40, "FMD_20")
claim("One-sample D hurts the RNN on FMD_40", "rnn", "rnn-onesampled", 40, "FMD_40")
claim("One-sample D hurts the Transformer on FLD", "transformer", "transformer-onesampled", 40, "FLD")
claim("One-sample G hurts the RNN on FMD_40", "rnn", "rnn-onesampleg", 40, "FMD_40")
claim("One-sample G hurts the RNN on FLD", "rnn", "rnn-onesampleg", 40, "FLD")
claim("One-sample G hurts the Transformer on FMD_40", "transformer", "transformer-onesampleg", 40, "FMD_40")
claim("One-sample G hurts the Transformer on FLD", "transformer", "transformer-onesampleg", 40, "FLD")
# Against the anchors: is SUHMo better than not moving at all?
for name in ("rnn", "transformer"):
    st = stats(values(name, score(40, "FMD_40")))
    still = stats(values(name, lambda j: horizon(j, 40)["protocol_anchors"]["static-reference"]["FMD_40"]))
    floor = stats(values(name, lambda j: horizon(j, 40)["protocol_anchors"]["real-train"]["FMD_40"]))
    if st and still and floor:
        where = "below" if st[0] < still[0] else "not below"
        P(f"- {label[name]} FMD_40 @40 {st[0]:.2f} is **{where}** the static-reference anchor ({still[0]:.2f}); the "
          f"real-train floor is {floor[0]:.2f}.")
worse_than_static = []
for name, _, lab in configs:
    st = stats(values(name, score(40, "FMD_40")))
    still = stats(values(name, lambda j: horizon(j, 40)["protocol_anchors"]["static-reference"]["FMD_40"]))
    if st and still and st[0] >= still[0]:
        worse_than_static.append(lab)
if worse_than_static:
    P(f"- {len(worse_than_static)} of {len(configs)} configurations do not beat a static face on FMD_40 @40 "
      f"({', '.join(worse_than_static)}). Comparisons between models that have not yet learned to move better than "
      "not moving at all say nothing about the paper's claims; the verdicts above are mechanical.")
for name in ("rnn", "transformer"):
    first = stats(values(name, lambda j: j["drift"]["fld"][0]))
    last = stats(values(name, lambda j: j["drift"]["fld"][-1]))
    if first and last:
        P(f"- Drift, {label[name]}: FLD {first[0]:.2f} in the first 40-frame block, {last[0]:.2f} in the last "
          f"(paper: very little drift).")
P("")
P("## Caveats that apply to every number above")
P("")
its = [st[0] for st in (stats(values(n, lambda j: j["reached"])) for n, _, _ in configs) if st]
it_range = f"{min(its):.0f}-{max(its):.0f}" if its else "n/a"
P(f"- Budget: {settings.get('budget')} s on one thread gave {it_range} iterations at batch 16 (see the iterations "
  "table), against the paper's ~60-90k iterations at batch 120 on a GPU. These are early-training models; a method "
  "that needs long training to shine (an adversarial one more than L2-only) is disadvantaged. A fixed time budget "
  "also gives cheaper methods more iterations (L2-only trains no discriminator).")
P("- One small dataset (28 train / 10 test tracks of real, heterogeneous clips), not CONFER or VoxCeleb2.")
P("- N ≈ 100 test windows per evaluation: a Fréchet distance in k dimensions from N samples is biased upwards by "
  "about k²/N (k = 16 for FMD/t-FMD, 32 for FLD), which is why the protocol anchors (same N) are the yardstick.")
P("- FLD scores single frames: here it measures how much a model deforms the reference face, not its motion. "
  "FMD_τ and t-FMD_40 are the dynamics metrics.")
P(f"- Standard deviations over {settings.get('seeds')} seed(s) are crude; differences inside them are reported as "
  "inconclusive (with one seed there is no standard deviation at all).")
P("- The time budget is wall clock: on a machine shared with other jobs, runs get fewer iterations.")
P("- HiT-DVAE and ACTOR are not implemented (a later issue); their rows are placeholders.")
P("")
P("NOTES_PLACEHOLDER")
print("\n".join(out))
PY
NOTES_FILE="$RUNS/notes.md"
if [[ -f "$NOTES_FILE" ]]; then
  /usr/bin/python3 -c 'import sys; t=open(sys.argv[1]).read(); n=open(sys.argv[2]).read().rstrip("\n"); open(sys.argv[1],"w").write(t.replace("NOTES_PLACEHOLDER", n))' docs/results.md.tmp "$NOTES_FILE"
else
  sed -i 's/^NOTES_PLACEHOLDER$//' docs/results.md.tmp
fi
mv docs/results.md.tmp docs/results.md
echo "reproduce: wrote docs/results.md"
