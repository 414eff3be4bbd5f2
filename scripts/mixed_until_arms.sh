#!/usr/bin/env bash
# The arms of mixed-until-avoid-prereg.md in one data draw's clone (after its `dvc repro
# train-vae generate-test-images`): mixed at params.yaml's defaults (imagination until 0.6
# of the episodes; OLD) and imagining to the end (--imagine-until 1.0; NEW), seeds 10..14,
# interleaved seed by seed, one thread; each C evaluated on the draw's test bank.
#   bash scripts/mixed_until_arms.sh RUN_DIR        (run from the clone's root)
set -euo pipefail
run=${1:?RUN_DIR}
mkdir -p "$run"
export OMP_NUM_THREADS=1
for seed in 10 11 12 13 14; do
  for arm in old new; do
    until=$([ "$arm" = old ] && echo 0.6 || echo 1.0)
    dir="$run/mixed-$arm"
    mkdir -p "$dir"
    start=$(date +%s.%N)
    wmhri train-controller --params params.yaml --source mixed --seed "$seed" \
      --imagine-until "$until" --out "$dir/mixed-$seed.h5" \
      --metrics "$dir/mixed-$seed.json" --plots "$dir/plots-$seed" > "$dir/log-$seed" 2>&1
    end=$(date +%s.%N)
    echo "mixed-$arm $seed $(echo "$end - $start" | bc)" >> "$run/times"
    wmhri evaluate --controller "$dir/mixed-$seed.h5" --seed 5000 --json \
      > "$dir/eval-$seed.json" 2>> "$dir/log-$seed"
  done
done
touch "$run/finished"
