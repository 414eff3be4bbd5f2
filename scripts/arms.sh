#!/usr/bin/env bash
# Two arms of a pre-registered comparison in one data draw's clone (after its `dvc repro
# train-vae generate-test-images`): for each source, `wmhri train-controller --params
# params.yaml --source S --seed N` with OLD's flags and with NEW's, seeds 10..14, the arms
# interleaved seed by seed, one thread; each C evaluated with `wmhri evaluate --json` on the
# draw's test bank (10 x 100 episodes, seed 5000). Writes RUN_DIR/SOURCE-{old,new}/ with
# SOURCE-N.h5, SOURCE-N.json (metrics), eval-N.json and log-N; RUN_DIR/times ("SOURCE-ARM
# SEED SECONDS" lines); and RUN_DIR/finished at the end. OLD_VAE and NEW_VAE (default
# data/vae.h5) give each arm its V, for training and evaluating alike.
#   bash scripts/arms.sh RUN_DIR "SOURCES" "OLD FLAGS" "NEW FLAGS"   (from the clone's root)
set -euo pipefail
run=${1:?RUN_DIR} sources=${2:?SOURCES} old=${3:?OLD FLAGS} new=${4:?NEW FLAGS}
mkdir -p "$run"
export OMP_NUM_THREADS=1
for source in $sources; do
  for seed in 10 11 12 13 14; do
    for arm in old new; do
      flags=$([ "$arm" = old ] && echo "$old" || echo "$new")
      vae=$([ "$arm" = old ] && echo "${OLD_VAE:-data/vae.h5}" || echo "${NEW_VAE:-data/vae.h5}")
      dir="$run/$source-$arm"
      mkdir -p "$dir"
      start=$(date +%s.%N)
      # shellcheck disable=SC2086  # the flags are words
      wmhri train-controller --params params.yaml --source "$source" --seed "$seed" $flags \
        --vae "$vae" \
        --out "$dir/$source-$seed.h5" --metrics "$dir/$source-$seed.json" \
        --plots "$dir/plots-$seed" > "$dir/log-$seed" 2>&1
      end=$(date +%s.%N)
      echo "$source-$arm $seed $(echo "$end - $start" | bc)" >> "$run/times"
      wmhri evaluate --controller "$dir/$source-$seed.h5" --vae "$vae" --seed 5000 --json \
        > "$dir/eval-$seed.json" 2>> "$dir/log-$seed"
    done
  done
done
touch "$run/finished"
