#!/usr/bin/env bash
# The sequence task by World Models' iterative procedure (README: "Tasks where the world
# model matters"), in a scratch folder: V, the paper's collector, an rnn M and a dream C;
# then 4 rounds of recollect -> train-mdn -> dream C; then dream-only C with the reporting
# seeds 10-14 and the real-trained reference, on a test bank. About 30 minutes on 2 cores.
#   bash scripts/sequence_iterate.sh [DIR]
set -euo pipefail
W="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/wmhri"
D=${1:-/tmp/wmhri-sequence}; mkdir -p "$D"; cd "$D"
common=(--images images.h5 --vae vae.h5)
dream() { "$W" train-controller --source dream --task sequence --arch rnn --episodes "$1" \
  --epsilon-decay "$2" --seed "$3" "${common[@]}" --mdn "$4" --out "$5" --metrics "$5.json" --plots plots; }
"$W" generate-images --task sequence --per-state 150 --out images.h5 --plot images.png
"$W" generate-images --task sequence --per-state 150 --seed 7919 --role test --out test-images.h5 --plot test.png
"$W" train-vae --images images.h5 --out vae.h5 --metrics vae.json --plots plots
"$W" collect --task sequence "${common[@]}" --episodes 3000 --epsilon-floor 0.1 --out tr0.h5 --metrics tr0.json
"$W" train-mdn --arch rnn --transitions tr0.h5 "${common[@]}" --out m0.h5 --metrics m0.json --plots plots
dream 10000 5000 0 m0.h5 c0.h5
for k in 1 2 3 4; do
  "$W" recollect --controller "c$((k - 1)).h5" --mdn "m$((k - 1)).h5" --transitions "tr$((k - 1)).h5" \
    --out "tr$k.h5" --episodes 2000 --epsilon 0.1 --seed "$k" "${common[@]}"
  "$W" train-mdn --arch rnn --transitions "tr$k.h5" "${common[@]}" --out "m$k.h5" --metrics "m$k.json" --plots plots
  dream 5000 2500 0 "m$k.h5" "c$k.h5"
  "$W" evaluate --controller "c$k.h5" --vae vae.h5 --images images.h5 --mdn "m$k.h5" --seed 1000 --runs 5 --out "e$k.json"
done
for s in 10 11 12 13 14; do  # reported: the test bank, evaluation seed 5000 (10 x 100)
  dream 10000 5000 "$s" m4.h5 "dream-$s.h5"  # the budget chosen on tuning seeds 1-2
  "$W" evaluate --controller "dream-$s.h5" --vae vae.h5 --images test-images.h5 --mdn m4.h5 --out "dream-$s-eval.json"
  "$W" train-controller --source real --task sequence --arch rnn --episodes 5000 --epsilon-decay 2500 \
    --seed "$s" "${common[@]}" --mdn m4.h5 --out "real-$s.h5" --metrics "real-$s.h5.json" --plots plots
  "$W" evaluate --controller "real-$s.h5" --vae vae.h5 --images test-images.h5 --mdn m4.h5 --out "real-$s-eval.json"
done
