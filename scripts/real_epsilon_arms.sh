#!/usr/bin/env bash
# The arms of real-epsilon-avoid-prereg.md in one data draw's clone (after its `dvc repro
# train-vae generate-test-images`): real-trained C with epsilon over 200 episodes (OLD) and
# over 50 (NEW), both at params.yaml's exploration (avoid), seeds 10..14, interleaved seed by
# seed, one thread; each C evaluated on the draw's test bank (10 x 100 episodes, seed 5000).
#   bash scripts/real_epsilon_arms.sh RUN_DIR        (run from the clone's root)
set -euo pipefail
run=${1:?RUN_DIR}
mkdir -p "$run"
export OMP_NUM_THREADS=1
for seed in 10 11 12 13 14; do
  for arm in old new; do
    decay=$([ "$arm" = old ] && echo 200 || echo 50)
    dir="$run/real-$arm"
    mkdir -p "$dir"
    start=$(date +%s.%N)
    wmhri train-controller --params params.yaml --source real --seed "$seed" \
      --epsilon-decay "$decay" --out "$dir/real-$seed.h5" \
      --metrics "$dir/real-$seed.json" --plots "$dir/plots-$seed" > "$dir/log-$seed" 2>&1
    end=$(date +%s.%N)
    echo "real-$arm $seed $(echo "$end - $start" | bc)" >> "$run/times"
    wmhri evaluate --controller "$dir/real-$seed.h5" --seed 5000 --json \
      > "$dir/eval-$seed.json" 2>> "$dir/log-$seed"
  done
done
touch "$run/finished"
