#!/usr/bin/env bash
# The main job on the bundled real data (datasets/landmarks): install, build, train SUHMo with
# the default (cpu) preset for a few minutes on the train split, generate 400 frames x 4 samples
# from the first frame of a test-split track (an identity never seen in training), and render
# them. Everything lands in runs/demo/. DEMO_SECONDS sets the training time (default 480).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
run=runs/demo
mkdir -p "$run"
if [ -f "$run/model/checkpoint.bin" ]; then resume=(--resume); else resume=(--keep-every 1000); fi
build/suhmo train --out "$run/model" --time-budget "${DEMO_SECONDS:-480}" "${resume[@]}"
reference=$(ls datasets/landmarks/test/*.npy | head -1)
build/suhmo generate --model "$run/model" --reference "$reference" --frames 400 --samples 4 --out "$run/generated.npy"
if build/suhmo render --input "$run/generated.npy" --out "$run/generated.gif" > /dev/null 2>&1; then
  build/suhmo render --input "$run/generated.npy" --out "$run/contact_sheet.png" > /dev/null
  echo "pictures: $run/generated.gif, $run/contact_sheet.png"
fi
