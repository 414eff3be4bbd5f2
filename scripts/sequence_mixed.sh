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
set -euo pipefail
W="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/wmhri"
D=${1:-/tmp/wmhri-sequence}; N=${2:-500}; ARMS=${ARMS:-mixed real real-r7}; cd "$D"
common=(--task sequence --arch rnn --episodes "$N" --epsilon-decay $((N / 2))
  --images images.h5 --vae vae.h5 --mdn m4.h5 --plots plots)
for s in 10 11 12 13 14; do
  for arm in $ARMS; do
    case $arm in
      mixed) extra=(--source mixed --imagine-until 1.0) ;;  # a trained M: no young-M stop
      real) extra=(--source real) ;;
      real-r7) extra=(--source real --replay-ratio 7) ;;
      *) echo "unknown arm $arm (ARMS: mixed, real, real-r7)" >&2; exit 2 ;;
    esac
    "$W" train-controller --seed "$s" "${common[@]}" "${extra[@]}" \
      --out "$arm$N-$s.h5" --metrics "$arm$N-$s.json"
    "$W" evaluate --controller "$arm$N-$s.h5" --vae vae.h5 --images test-images.h5 --mdn m4.h5 \
      --out "$arm$N-$s-eval.json"
  done
done
N="$N" ARMS="$ARMS" "$(dirname "$W")/python" - <<'PY'
import json, os
import numpy as np
from wmhri.report import t_interval
n = os.environ["N"]
for src in os.environ["ARMS"].split():
    ok = np.array([json.load(open(f"{src}{n}-{s}-eval.json"))["success_rate"] for s in range(10, 15)])
    train = [json.load(open(f"{src}{n}-{s}.json")) for s in range(10, 15)]
    lo, hi = t_interval(ok)
    print(f"| {src} ({n} real episodes) | {', '.join(f'{100 * x:.1f}' for x in ok)} | "
          f"{100 * ok.mean():.1f} ± {100 * ok.std(ddof=1):.1f}% | [{100 * max(lo, 0):.1f}, "
          f"{100 * min(hi, 1):.1f}]% | {100 * ok.min():.1f}% | "
          f"{', '.join(str(t['episodes_to_solve']) for t in train)} | "
          f"{sum(t['real_steps'] for t in train) // 5} |")
PY
