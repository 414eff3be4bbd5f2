#!/usr/bin/env bash
# Issue 14's speed target, side by side: the default mixed command at 645f2bf (the
# issue's "27 s" reference), the default mixed command now and the MC-dropout gate now,
# one thread, seed 3, each timed in turn within each round.
#
#   bash scripts/time_gated.sh OLD NOW [ROUNDS] [OUT] [BEFORE]
#
# OLD: a clone at 645f2bf whose `dvc repro train-vae` has run; NOW: a clone of this commit
# after `dvc repro` (its data/vae.h5 and data/images.h5). Both need a .venv (a link to
# one made by `make setup` will do: PYTHONPATH picks each clone's code). Prints and
# appends "name seconds" lines to OUT/times.txt (default /tmp/time_gated). BEFORE, if
# given: a clone of another commit with the same data, whose gate is timed too (a change's
# before and after, in the same rounds; after the new gate in odd rounds, before it in even).
# NOW_GATE, if set: more options for NOW's gate only (e.g. "--model-refit-steps 8").
set -euo pipefail
old=$(realpath "$1") now=$(realpath "$2") rounds=${3:-2} out=${4:-/tmp/time_gated}
before=${5:+$(realpath "$5")}
mkdir -p "$out"
export OMP_NUM_THREADS=1
gate=(--model-ensemble 5 --gate-quantile 0.9 --imagine-until 1.0 --imagine-epsilon 0.3
  --model-uncertainty dropout)
old_cmd=(train-controller --source mixed --episodes 150 --epsilon-decay 30 --hidden 64
  --gamma 0.9 --lr 0.003 --batch-size 256 --replay-ratio 1.0 --epsilon-end 0.0
  --target-every 100 --temperature 1.0 --parallel 32 --imagined-per-real 6
  --model-epochs 10 --seed 3)
now_cmd=(train-controller --params params.yaml --source mixed --seed 3)

timed() {  # name clone tag args...
  local name=$1 dir=$2 tag=$3 start end
  shift 3
  start=$(date +%s.%N)
  (cd "$dir" && PYTHONPATH="$dir" "$dir/.venv/bin/wmhri" "$@" --out "$out/$tag.h5" \
    --metrics "$out/$tag.json" --plots "$out" >/dev/null 2>&1)
  end=$(date +%s.%N)
  echo "$name $(echo "$end - $start" | bc)" | tee -a "$out/times.txt"
}

for round in $(seq "$rounds"); do
  timed old-default "$old" "old-$round" "${old_cmd[@]}"
  timed default "$now" "default-$round" "${now_cmd[@]}"
  if [[ -n $before && $((round % 2)) -eq 0 ]]; then  # even rounds: the gate before first
    timed gated-before "$before" "before-$round" "${now_cmd[@]}" "${gate[@]}"
  fi
  timed gated "$now" "gated-$round" "${now_cmd[@]}" "${gate[@]}" ${NOW_GATE:-}
  if [[ -n $before && $((round % 2)) -eq 1 ]]; then
    timed gated-before "$before" "before-$round" "${now_cmd[@]}" "${gate[@]}"
  fi
done
