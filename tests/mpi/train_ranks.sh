#!/usr/bin/env bash
# `suhmo train` on several ranks (ctest mpi_train_ranks, label mpi):
#   tests/mpi/train_ranks.sh SUHMO MPIRUN
# 2 ranks train and checkpoint; the run resumes on 1 rank (no mpirun) and again on 2; a batch
# that does not share out, a variational baseline, ranks with other arguments, and a killed rank
# are refused or end the job with a message, and the last checkpoint stays loadable.
set -euo pipefail
suhmo=$1
mpirun=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mpi=("$mpirun" --allow-run-as-root --oversubscribe)
# Learning rates below the cpu preset's, so that float32 summation differences between 2 ranks and 1
# process are not amplified by the GAN into the size of a real bug within 18 iterations.
unbatched=(--data synthetic --hidden 16 --embed 16 --embed-d 8 --pred-len 8 --lr-g 1e-4 --lr-d 5e-5 --keep-every 0 --threads 1 --quiet)
small=("${unbatched[@]}" --batch 8)
fail() { echo "train_ranks: FAIL: $*" >&2; exit 1; }
rows() { echo $(($(wc -l < "$1/losses.csv") - 1)); }

# 2 ranks, then 1, then 2 again: one run, one log.
"${mpi[@]}" -np 2 "$suhmo" train --out "$work/run" "${small[@]}" --iters 10 --checkpoint-every 5 > "$work/log1" 2>&1 ||
  { cat "$work/log1"; fail "2 ranks did not train"; }
grep -q "data-parallel on 2 ranks: 4 sequences each" "$work/log1" || { cat "$work/log1"; fail "no data-parallel line"; }
[ "$(rows "$work/run")" = 10 ] || fail "2 ranks: $(rows "$work/run") rows in losses.csv, expected 10"
"$suhmo" train --out "$work/run" --resume --iters 14 --threads 1 --quiet > "$work/log2" 2>&1 || { cat "$work/log2"; fail "resume on 1 rank"; }
"${mpi[@]}" -np 2 "$suhmo" train --out "$work/run" --resume --iters 18 --threads 1 --quiet > "$work/log3" 2>&1 ||
  { cat "$work/log3"; fail "resume on 2 ranks"; }
[ "$(rows "$work/run")" = 18 ] || fail "after resuming: $(rows "$work/run") rows, expected 18"
awk -F, 'NR > 1 && $1 != NR - 1 { exit 1 }' "$work/run/losses.csv" || fail "losses.csv rows out of order"

# The same 18 iterations in one process: the same losses up to float32 summation error, which
# the GAN amplifies over the iterations (the strict equivalence test is suhmo_tests_mpi); a missed
# average or a wrong share differs by far more.
"$suhmo" train --out "$work/alone" "${small[@]}" --iters 18 > /dev/null 2>&1 || fail "1 process did not train"
paste -d, "$work/run/losses.csv" "$work/alone/losses.csv" | awk -F, 'NR > 1 {
    for (c = 4; c <= 14; ++c) { d = $c - $(c + 15); if (d < 0) d = -d; s = $c < 0 ? -$c : $c; if (s < 1) s = 1; if (d / s > worst) worst = d / s }
  } END { printf "train_ranks: largest relative difference of 2-rank and 1-process losses over 18 iterations: %.2e\n", worst; exit worst > 1e-2 }' ||
  fail "2 ranks and 1 process differ by more than 1e-2"

# A batch that does not share out into pairs: refused before anything is written.
if "${mpi[@]}" -np 2 "$suhmo" train --out "$work/odd" "${unbatched[@]}" --batch 6 --iters 2 > "$work/log4" 2>&1; then fail "batch 6 on 2 ranks accepted"; fi
grep -q -- "--batch: batch 6 must be divisible by 2 x 2" "$work/log4" || { cat "$work/log4"; fail "no --batch message"; }
[ ! -e "$work/odd/checkpoint.bin" ] || fail "a refused run left a checkpoint"

# A variational baseline on 2 ranks: refused before anything is written (it trains in one process).
if "${mpi[@]}" -np 2 "$suhmo" train --out "$work/actor" "${small[@]}" --variant actor --latent 4 --vae-layers 1 --iters 2 > "$work/log8" 2>&1; then
  fail "--variant actor on 2 ranks accepted"
fi
grep -q -- "--variant actor trains in one process only, not on 2 ranks" "$work/log8" || { cat "$work/log8"; fail "no --variant message"; }
[ ! -e "$work/actor/checkpoint.bin" ] || fail "a refused run left a checkpoint"

# Ranks started with other arguments: refused by every rank, nothing written.
if "${mpi[@]}" -np 1 "$suhmo" train --out "$work/mixed" "${small[@]}" --iters 2 : \
     -np 1 "$suhmo" train --out "$work/mixed" "${small[@]}" --iters 3 > "$work/log5" 2>&1; then
  fail "ranks with other arguments accepted"
fi
grep -q "rank 1 was started with other arguments than rank 0" "$work/log5" || { cat "$work/log5"; fail "no mismatch message"; }
grep -q "a rank refused to start" "$work/log5" || { cat "$work/log5"; fail "rank 0 did not say it refused"; }
[ ! -e "$work/mixed/checkpoint.bin" ] || fail "a refused run left a checkpoint"

# A rank killed during training: the job ends with rank 0's message, the checkpoint loads.
"${mpi[@]}" -np 2 "$suhmo" train --out "$work/killed" "${small[@]}" --iters 100000 --checkpoint-every 3 > "$work/log6" 2>&1 &
job=$!
for _ in $(seq 600); do
  [ -f "$work/killed/losses.csv" ] && [ "$(rows "$work/killed")" -ge 8 ] && break
  sleep 0.1
done
victim=$(pgrep -P "$job" -f "suhmo train" | tail -1 || true)
[ -n "$victim" ] || { kill "$job"; fail "no rank process found under mpirun"; }
kill -KILL "$victim"
status=0
timeout 60 tail --pid="$job" -f /dev/null || { kill -KILL "$job"; fail "the job did not end after a rank was killed"; }
wait "$job" || status=$?
[ "$status" != 0 ] || fail "the job exited 0 after a rank was killed"
grep -q "rank 0 was stopped by a signal: under mpirun this means that a rank died" "$work/log6" || { cat "$work/log6"; fail "no message from rank 0"; }
"$suhmo" train --out "$work/killed" --resume --time-budget 0.1 --threads 1 --quiet > "$work/log7" 2>&1 ||
  { cat "$work/log7"; fail "the killed run's checkpoint does not resume"; }
grep -Eq "resuming .* at iteration [1-9]" "$work/log7" || { cat "$work/log7"; fail "the killed run resumed from no saved iteration"; }
echo "train_ranks: ok"
