#!/usr/bin/env bash
# Decision-time planning on the sequence task (README: "Uncertainty-aware imagination and
# planning"): each reporting seed's dream-only and real-trained C from
# scripts/sequence_iterate.sh, evaluated on the test bank (evaluation seed 5000, 10 x 100)
# alone and with a depth-2 expectimax in the rnn M (K = 8 next latents per branch), whose
# tree carries M's h. Writes plan-<source>-<seed>.json beside the script's own
# <source>-<seed>-eval.json (C alone) and prints both.
#   bash scripts/plan_sequence.sh [DIR]
set -euo pipefail
W="$(cd "$(dirname "$0")/.." && pwd)/.venv/bin/wmhri"
D=${1:-/tmp/wmhri-sequence}; cd "$D"
for s in 10 11 12 13 14; do
  for src in dream real; do
    [ -f "$src-$s-eval.json" ] || "$W" evaluate --controller "$src-$s.h5" --vae vae.h5 \
      --images test-images.h5 --mdn m4.h5 --out "$src-$s-eval.json"
    "$W" evaluate --controller "$src-$s.h5" --vae vae.h5 --images test-images.h5 --mdn m4.h5 \
      --plan 2 --plan-samples 8 --out "plan-$src-$s.json"
  done
done
python3 - <<'PY'
import json, statistics as st
for src in ("dream", "real"):
    for name, pattern in (("C alone", "{}-{}-eval.json"), ("C + depth-2 plan", "plan-{}-{}.json")):
        r = [json.load(open(pattern.format(src, s)))["success_rate"] for s in range(10, 15)]
        print(f"| {src} | {name} | {', '.join(f'{100 * x:.1f}' for x in r)} | "
              f"{100 * st.mean(r):.1f} ± {100 * st.stdev(r):.1f}% | {100 * min(r):.1f}% |")
PY
