#!/usr/bin/env bash
# One more M on a sequence draw's final data, and the five reporting dream C's in it (README:
# "Why the held-out draw missed"): train-mdn --arch rnn with seed SEED and E members (1: the
# single M) on TRANSITIONS, the dream C's seeds 10-14, each evaluated on the draw's test bank
# (seed 5000, 10 x 100), the per-order and hole diagnostics, and summary.json.
#   [PARAMS=FILE] [RESAMPLE=bootstrap|none] [FIT_ON=train|all] [BALANCE=B] [REUSE_M=1] \
#     bash scripts/sequence_m.sh DIR TRANSITIONS SEED E OUT
# DIR holds the draw's data/ (images.h5, test-images.h5, vae.h5); PARAMS (default
# DIR/params.yaml) is its params file, as for scripts/sequence_optimism.sh, which ends by
# calling this on its rounds' data (TRANSITIONS: OUT/iterate/transitions.h5). RESAMPLE is
# what the E members fit (train-mdn --resample; default bootstrap); FIT_ON is train-mdn's
# --fit-on (default train; all: refit on every episode); BALANCE is train-mdn's --balance
# (default 0: the reward classes as observed); REUSE_M=1 keeps an OUT/mdn.h5 that is there
# (its C's again, say with another budget; summary.json then records that M's own seed,
# members, resample, fit_on and balance, not SEED, E and the variables). Every command runs
# from OUT. One torch thread, as measured.
set -euo pipefail
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} MKL_NUM_THREADS=${MKL_NUM_THREADS:-1}  # as measured
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
W="$ROOT/.venv/bin/wmhri"; PY="$ROOT/.venv/bin/python"
D="$(cd "$1" && pwd)/data"; P="$(realpath "${PARAMS:-$1/params.yaml}")"; TR="$(realpath "$2")"
SEED=$3; E=$4; OUT=$5
mkdir -p "$OUT"; OUT="$(cd "$OUT" && pwd)"; cd "$OUT"
common=(--images "$D/images.h5" --vae "$D/vae.h5")
"$W" check-params "$P"  # an older params file fails here, not after M's training
"$PY" - "$P" <<'BUDGET'  # a params file without the variant's budgets trains 1,000-episode C's
import sys

import yaml

dream = yaml.safe_load(open(sys.argv[1]))["controller"]["sources"]["dream"]
episodes, decay = dream["episodes"], dream["epsilon_decay"]
print(f"dream C's: {episodes} imagined episodes, epsilon over {decay} (the variant's: 10000, 5000)")
BUDGET
if [[ "${REUSE_M:-0}" != 1 || ! -f "$OUT/mdn.h5" ]]; then
  "$W" train-mdn --components 48 --hidden 128 --epochs 80 --batch-size 64 --lr 0.002 \
    --val-fraction 0.2 --fit-on "${FIT_ON:-train}" --balance "${BALANCE:-0}" \
    --arch rnn --rnn-state 32 --ensemble "$E" \
    --resample "${RESAMPLE:-bootstrap}" --transitions "$TR" --seed "$SEED" "${common[@]}" \
    --out "$OUT/mdn.h5" --metrics "$OUT/mdn.json" --plots "$OUT/plots" 2> "$OUT/mdn.log"
fi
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
"$PY" "$ROOT/scripts/sequence_holes.py" "$OUT/diag" "$OUT/dream-10.h5" "$TR" > "$OUT/holes.txt"
"$PY" - "$ROOT/scripts" "$OUT" > "$OUT/summary.json" <<'PY'
import json
import sys
from pathlib import Path

sys.path.insert(0, sys.argv[1])
from optimism_summary import dream_summary

from wmhri.model import load_mdn

out = Path(sys.argv[2])
p = load_mdn(out / "mdn.h5")[1].params  # what the M in OUT was trained with
summary = {"mdn_seed": p["seed"], "members": p["ensemble"], "resample": p["resample"]}
summary["fit_on"] = p.get("fit_on", "train")  # an M from before fit_on fitted its split
summary["balance"] = p.get("balance", 0.0)  # and weighed every step alike
print(json.dumps(summary | {"dream": dream_summary(out)}, indent=2))
PY
echo "wrote $OUT: eval-dream-1[0-4].json, orders.txt, holes.txt, summary.json"
