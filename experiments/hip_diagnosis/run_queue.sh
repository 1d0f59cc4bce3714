#!/bin/bash
# Train the given experiment configs one after another on core 1 (the hip-learning diagnosis).
#   bash experiments/hip_diagnosis/run_queue.sh NAME [NAME ...]   (NAME.yaml in this folder)
# Each goes to runs/hip_diag/NAME (log in runs/hip_diag/NAME.log), trained with
# `python -m amputee_gym.training.ppo` (Python from $PY, default .venv/bin/python). A run with a model.zip is skipped.
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
mkdir -p runs/hip_diag
for n in "$@"; do
  if [ -f runs/hip_diag/$n/model.zip ]; then echo "skip $n (done)"; continue; fi
  echo "$(date +%T) start $n"
  nice -n 10 taskset -c 1 $PY -m amputee_gym.training.ppo --config experiments/hip_diagnosis/$n.yaml \
      --out runs/hip_diag/$n --overwrite --no-progress --no-tensorboard > runs/hip_diag/$n.log 2>&1
  echo "$(date +%T) end $n rc=$?"
done
