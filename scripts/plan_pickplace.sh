#!/usr/bin/env bash
# Decision-time planning on the default pipeline's pickplace controllers (README:
# "Uncertainty-aware imagination and planning"): each reporting seed's real and dream C,
# evaluated as the report does (test bank, evaluation seed 5000, 10 x 100) with a depth-2
# expectimax in the pipeline's M (K = 8), beside data/metrics/evaluate/<source>-<seed>.json
# (C alone). Needs `dvc repro` first; writes /tmp/wmhri-plan-pickplace/<source>-<seed>.json.
#   bash scripts/plan_pickplace.sh
set -euo pipefail
cd "$(dirname "$0")/.."
W=.venv/bin/wmhri; D=/tmp/wmhri-plan-pickplace; mkdir -p "$D"
for src in real dream; do
  for s in 10 11 12 13 14; do
    "$W" evaluate --controller "data/controllers/$src-$s.h5" --images data/test-images.h5 \
      --own-images data/images.h5 --plan 2 --plan-samples 8 --out "$D/$src-$s.json" > /dev/null
  done
done
.venv/bin/python - "$D" <<'PY'
import json, statistics as st, sys
for src in ("real", "dream"):
    for name, path in (("C alone", "data/metrics/evaluate/{}-{}.json"),
                       ("C + depth-2 plan", sys.argv[1] + "/{}-{}.json")):
        r = [json.load(open(path.format(src, s)))["success_rate"] for s in range(10, 15)]
        print(f"| {src} | {name} | {', '.join(f'{100 * x:.1f}' for x in r)} | "
              f"{100 * st.mean(r):.1f} ± {100 * st.stdev(r):.1f}% | {100 * min(r):.1f}% |")
PY
