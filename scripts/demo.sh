#!/usr/bin/env bash
# The main job on built-in data: install, build, write the synthetic talking-head dataset,
# train SUHMo for a few minutes on it, generate 400 frames from a test-split reference pose,
# and render them. Everything lands in runs/demo/. Set DEMO_ITERS to train longer.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
run=runs/demo
mkdir -p "$run"
[ -f "$run/data/manifest.csv" ] || build/suhmo synth --out "$run/data" --seed 1
if [ -f "$run/model/checkpoint.bin" ]; then resume=(--resume); else resume=(); fi
build/suhmo train --data "$run/data" --split train --out "$run/model" --iters "${DEMO_ITERS:-600}" "${resume[@]}"
reference=$(ls "$run"/data/test/*.npy 2>/dev/null | head -1 || true)
[ -n "$reference" ] || reference=$(ls "$run"/data/*.npy | head -1)
build/suhmo generate --model "$run/model" --reference "$reference" --frames 400 --samples 4 --out "$run/generated.npy"
if build/suhmo render --input "$run/generated.npy" --out "$run/generated.gif" > /dev/null 2>&1; then
  build/suhmo render --input "$run/generated.npy" --out "$run/contact_sheet.png" > /dev/null
  echo "pictures: $run/generated.gif, $run/contact_sheet.png"
fi
