#!/usr/bin/env bash
# The slope continuation for hip_level: eight PPO stages, each fine-tuned from the one
# before (experiments/configs/hip_slope_continuation/stageK.yaml -> runs/hip_slope_continuation_K),
# from 2.0-2.5 degrees down to level ground, then each stage's evaluation at its lowest
# slope. About 32 min on 2 cores. Extra arguments go to every train/ppo.py call.
set -euo pipefail
cd "$(dirname "$0")/.."
prev=""
for k in 0 1 2 3 4 5 6 7; do
  init=()
  [ -n "$prev" ] && init=(--init-from "$prev")
  .venv/bin/python train/ppo.py --config "experiments/configs/hip_slope_continuation/stage$k.yaml" "${init[@]}" "$@"
  prev="runs/hip_slope_continuation_$k"
done
for k in 0 1 2 3 4 5 6 7; do
  .venv/bin/python train/evaluate.py "runs/hip_slope_continuation_$k" --episodes 20
done
