#!/usr/bin/env bash
# The arms of avoid-default-prereg.md in one data draw's clone (after its `dvc repro
# train-vae generate-test-images`): OLD (--explore untried) and NEW (--explore avoid) for
# real, mixed and baseline, seeds 10..14, interleaved seed by seed, one thread; each C
# evaluated on the draw's test bank (10 x 100 episodes, seed 5000).
#   bash scripts/avoid_arms.sh RUN_DIR        (run from the clone's root)
set -euo pipefail
run=${1:?RUN_DIR}
mkdir -p "$run"
export OMP_NUM_THREADS=1
for source in real mixed baseline; do
  for seed in 10 11 12 13 14; do
    for arm in old new; do
      explore=$([ "$arm" = old ] && echo untried || echo avoid)
      dir="$run/$source-$arm"
      mkdir -p "$dir"
      start=$(date +%s.%N)
      wmhri train-controller --params params.yaml --source "$source" --seed "$seed" \
        --explore "$explore" --out "$dir/$source-$seed.h5" \
        --metrics "$dir/$source-$seed.json" --plots "$dir/plots-$seed" > "$dir/log-$seed" 2>&1
      end=$(date +%s.%N)
      echo "$source-$arm $seed $(echo "$end - $start" | bc)" >> "$run/times"
      wmhri evaluate --controller "$dir/$source-$seed.h5" --seed 5000 --json \
        > "$dir/eval-$seed.json" 2>> "$dir/log-$seed"
    done
  done
done
touch "$run/finished"
