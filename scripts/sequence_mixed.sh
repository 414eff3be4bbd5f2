#!/usr/bin/env bash
# Mixed learning with the recurrent M on the sequence task (README: "Tasks where the world
# model matters"): C acts in the real env reading [z, h] and, between real steps, learns from
# rollouts imagined in the trained rnn M from the real [z, h] it saw. Beside it, at the same
# real budget, the real-trained C on the same [z, h], at its own replay ratio (1) and at
# mixed's gradient updates per real step (7: 1 real + 6 imagined), so imagination is
# compared with as many updates on real data alone.
# Reporting seeds 10-14, test bank, evaluation seed 5000 (10 x 100). DIR holds images.h5,
# test-images.h5, vae.h5 and the rnn M m4.h5 (scripts/sequence_iterate.sh's names).
#   [ARMS="mixed real real-r7"] bash scripts/sequence_mixed.sh [DIR] [EPISODES]
# The defaults are the reporting protocol; a tuning run overrides them, e.g.:
#   SEEDS="0 1 2 3 4" BANK=tune-images.h5 EVAL_SEED=1000 EXTRA="--epsilon-end 0.05" TAG=e05 \
#     ARMS=real bash scripts/sequence_mixed.sh DIR 10000
# (BANK a bank with a seed of its own, for tuning; EXTRA more train-controller options;
# TAG prefixes every file, so runs with different EXTRA do not overwrite each other.)
set -euo pipefail
W="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/wmhri"
D=${1:-/tmp/wmhri-sequence}; N=${2:-500}; ARMS=${ARMS:-mixed real real-r7}; cd "$D"
SEEDS=${SEEDS:-10 11 12 13 14}; BANK=${BANK:-test-images.h5}; EVAL_SEED=${EVAL_SEED:-5000}
TAG=${TAG:-}; read -r -a extra_opts <<< "${EXTRA:-}"
common=(--task sequence --arch rnn --episodes "$N" --epsilon-decay $((N / 2))
  --images images.h5 --vae vae.h5 --mdn m4.h5 --plots plots)
for s in $SEEDS; do
  for arm in $ARMS; do
    case $arm in
      mixed) extra=(--source mixed --imagine-until 1.0) ;;  # a trained M: no young-M stop
      real) extra=(--source real) ;;
      real-r7) extra=(--source real --replay-ratio 7) ;;
      *) echo "unknown arm $arm (ARMS: mixed, real, real-r7)" >&2; exit 2 ;;
    esac
    f="$TAG$arm$N-$s"
    "$W" train-controller --seed "$s" "${common[@]}" "${extra[@]}" ${extra_opts[@]+"${extra_opts[@]}"} \
      --out "$f.h5" --metrics "$f.json"
    "$W" evaluate --controller "$f.h5" --vae vae.h5 --images "$BANK" --mdn m4.h5 \
      --seed "$EVAL_SEED" --out "$f-eval.json"
  done
done
N="$N" ARMS="$ARMS" SEEDS="$SEEDS" TAG="$TAG" "$(dirname "$W")/python" - <<'PY'
import json, os
import numpy as np
from wmhri.report import t_interval
n, tag, seeds = os.environ["N"], os.environ["TAG"], os.environ["SEEDS"].split()
for src in os.environ["ARMS"].split():
    ok = np.array([json.load(open(f"{tag}{src}{n}-{s}-eval.json"))["success_rate"] for s in seeds])
    train = [json.load(open(f"{tag}{src}{n}-{s}.json")) for s in seeds]
    lo, hi = t_interval(ok)
    print(f"| {tag}{src} ({n} real episodes) | {', '.join(f'{100 * x:.1f}' for x in ok)} | "
          f"{100 * ok.mean():.1f} ± {100 * ok.std(ddof=1):.1f}% | [{100 * max(lo, 0):.1f}, "
          f"{100 * min(hi, 1):.1f}]% | {100 * ok.min():.1f}% | "
          f"{', '.join(str(t['episodes_to_solve']) for t in train)} | "
          f"{sum(t['real_steps'] for t in train) // len(train)} |")
PY
