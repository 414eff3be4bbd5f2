#!/usr/bin/env bash
# The arms of input-noise-fresh-prereg.md (scripts/arms.sh): real, baseline and mixed with
# `--input-noise 0` (OLD) and `--input-noise 0.5` (NEW), then each C's misacted test images.
#   bash scripts/input_noise_fresh_arms.sh RUN_DIR        (run from the clone's root)
set -euo pipefail
run=${1:?RUN_DIR}
bash "$(dirname "$0")/arms.sh" "$run" "real baseline mixed" "--input-noise 0" "--input-noise 0.5"
for dir in "$run"/*-old "$run"/*-new; do
  source=$(basename "$dir"); source=${source%-*}
  OMP_NUM_THREADS=1 python "$(dirname "$0")/misacted_images.py" data/test-images.h5 \
    "$dir/$source"-1{0,1,2,3,4}.h5 > "$dir/misacted.jsonl"
done
