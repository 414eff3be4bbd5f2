#!/usr/bin/env bash
# The sequence variant's rounds again with optimism (README: "Optimism while
# recollecting"): from a variant run's collect, `wmhri iterate --optimism R` (every round's
# dream C paid R for an imagined action M's data never took near there), then train-mdn on
# its last round and the five reporting dream C's (seeds 10-14) in that M, each evaluated
# on the variant's test bank (seed 5000, 10 x 100), with the per-order and hole diagnostics.
#   [PARAMS=FILE] [ENSEMBLE=E] bash scripts/sequence_optimism.sh DIR SEED R OUT
# ENSEMBLE (default 1) is the members of that last M (train-mdn --arch rnn --ensemble E);
# the rounds' M's stay single.
# DIR holds the variant's data/ (images.h5, test-images.h5, vae.h5 and collect's
# transitions.h5: `dvc repro collect generate-test-images` of the README's variant command
# with `-S seed=SEED`); PARAMS (default DIR/params.yaml) is that run's params file (one that
# predates `iterate.optimism` needs the key added). Every command runs from OUT, so a DIR
# that is a clone of another commit lends data, not code. One torch thread, as measured.
set -euo pipefail
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MKL_NUM_THREADS=${MKL_NUM_THREADS:-1}  # as measured
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
W="$ROOT/.venv/bin/wmhri"; PY="$ROOT/.venv/bin/python"
D="$(cd "$1" && pwd)/data"; SEED=$2; R=$3; OUT=$4
P="$(realpath "${PARAMS:-$1/params.yaml}")"
mkdir -p "$OUT"; OUT="$(cd "$OUT" && pwd)"; cd "$OUT"
common=(--images "$D/images.h5" --vae "$D/vae.h5")
"$W" iterate --rounds 4 --out "$OUT/iterate" --episodes 2000 --epsilon 0.1 \
  --imagined-episodes 5000 --epsilon-decay 2500 --first-imagined-episodes 10000 \
  --first-epsilon-decay 5000 --optimism "$R" --params "$P" --seed "$SEED" \
  --transitions "$D/transitions.h5" "${common[@]}" 2> "$OUT/iterate.log"
"$W" train-mdn --components 48 --hidden 128 --epochs 80 --batch-size 64 --lr 0.002 \
  --val-fraction 0.2 --arch rnn --rnn-state 32 --ensemble "${ENSEMBLE:-1}" \
  --transitions "$OUT/iterate/transitions.h5" \
  --seed "$SEED" "${common[@]}" --out "$OUT/mdn.h5" --metrics "$OUT/mdn.json" \
  --plots "$OUT/plots" 2> "$OUT/mdn.log"
for s in 10 11 12 13 14; do
  "$W" train-controller --params "$P" --source dream --seed "$s" --mdn "$OUT/mdn.h5" \
    "${common[@]}" --out "$OUT/dream-$s.h5" --metrics "$OUT/dream-$s.json" \
    --plots "$OUT/plots" 2> "$OUT/dream-$s.log"
  "$W" evaluate --controller "$OUT/dream-$s.h5" --vae "$D/vae.h5" --mdn "$OUT/mdn.h5" \
    --images "$D/test-images.h5" --seed 5000 --out "$OUT/eval-dream-$s.json" 2>> "$OUT/dream-$s.log"
done
mkdir -p "$OUT/diag"  # scripts/sequence_orders.py's names
ln -sf "$D/vae.h5" "$OUT/diag/vae.h5"; ln -sf "$D/test-images.h5" "$OUT/diag/test-images.h5"
ln -sf "$OUT/mdn.h5" "$OUT/diag/m4.h5"
"$PY" "$ROOT/scripts/sequence_orders.py" "$OUT/diag" "$OUT"/dream-1[0-4].h5 > "$OUT/orders.txt"
"$PY" "$ROOT/scripts/sequence_holes.py" "$OUT/diag" "$OUT/dream-10.h5" \
  "$OUT/iterate/transitions.h5" > "$OUT/holes.txt"
echo "wrote $OUT: eval-dream-1[0-4].json, orders.txt, holes.txt"
