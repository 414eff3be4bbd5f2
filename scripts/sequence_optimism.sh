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
# predates `iterate.optimism`, `mdn.resample`, `mdn.fit_on`, `mdn.balance`,
# `controller.restarts`, `evaluate.plan_reward`/`plan_temperature`/`plan_source` or
# `controller.imagined_reward` needs the key added: 0, bootstrap, train, 0, 1, class/1.0/all
# and class were the behaviour before them). The rounds' M's follow
# the file's mdn section; the last M follows sequence_m.sh's FIT_ON and BALANCE (defaults
# train and 0, whatever the file says). Every command runs from OUT, so a DIR
# that is a clone of another commit lends data, not code. One torch thread, as measured.
set -euo pipefail
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MKL_NUM_THREADS=${MKL_NUM_THREADS:-1}  # as measured
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
W="$ROOT/.venv/bin/wmhri"
DIR="$(cd "$1" && pwd)"; D="$DIR/data"; SEED=$2; R=$3; OUT=$4
P="$(realpath "${PARAMS:-$1/params.yaml}")"
mkdir -p "$OUT"; OUT="$(cd "$OUT" && pwd)"; cd "$OUT"
common=(--images "$D/images.h5" --vae "$D/vae.h5")
"$W" iterate --rounds 4 --out "$OUT/iterate" --episodes 2000 --epsilon 0.1 \
  --imagined-episodes 5000 --epsilon-decay 2500 --first-imagined-episodes 10000 \
  --first-epsilon-decay 5000 --optimism "$R" --params "$P" --seed "$SEED" \
  --transitions "$D/transitions.h5" "${common[@]}" 2> "$OUT/iterate.log"
PARAMS="$P" bash "$ROOT/scripts/sequence_m.sh" "$DIR" "$OUT/iterate/transitions.h5" "$SEED" \
  "${ENSEMBLE:-1}" "$OUT"  # M on the rounds' data, the five C's, their diagnostics
