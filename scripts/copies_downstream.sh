#!/usr/bin/env bash
# A trained photo V read through K test-time copies, through the rest of the pipeline, in
# RUN_DIR (a clone of main whose params.yaml holds the V's recipe and seed): data/vae.h5 is
# scripts/set_copies.py's copy of VAE with copies K, and data/metrics/vae.json the metrics
# train-vae --copies K would have written (its probe read with the copies); then the stages'
# own commands, as dvc.yaml runs them: collect, train-mdn, and C's matrix seeds for each of
# SOURCES (train-controller --params params.yaml), each evaluated on the test bank by `wmhri
# evaluate --source S --train-seed N --json` (10 x 100 episodes, seed 5000). One thread.
# Writes t0 first and status DONE last, as scripts/vseeds_report.py reads a run.
#   bash scripts/copies_downstream.sh RUN_DIR VAE TRAIN_BANK VAE_METRICS TEST_BANK K "SOURCES"
set -euo pipefail
run=${1:?RUN_DIR} vae=${2:?VAE} bank=${3:?TRAIN_BANK} metrics=${4:?VAE_METRICS}
test_bank=${5:?TEST_BANK} k=${6:?K} sources=${7:?SOURCES}
export OMP_NUM_THREADS=1
here=$(cd "$(dirname "$0")" && pwd)
cd "$run"
date +%s > t0
sleep 1
mkdir -p data/metrics
cp "$bank" data/images.h5
cp "$test_bank" data/test-images.h5
python "$here/set_copies.py" "$vae" "$k" data/vae.h5
python - "$metrics" <<'PY'
import json, sys
from wmhri.env import ImageBank
from wmhri.vision import load_vae, probe_predictions, validation_metrics
vae, _ = load_vae("data/vae.h5")
train, val = ImageBank.load("data/images.h5", split=0), ImageBank.load("data/images.h5", split=1)
report = json.load(open(sys.argv[1]))
predicted = probe_predictions(vae, val.images, train.images, train.states)
report |= validation_metrics(vae, val.images, val.states, predicted)
json.dump(report, open("data/metrics/vae.json", "w"), indent=2)
PY
seed=$(python -c "import yaml; print(yaml.safe_load(open('params.yaml'))['seed'])")
echo "collect" > status
wmhri collect --task pickplace --seed "$seed" > log-collect 2>&1
echo "train-mdn" > status
wmhri train-mdn --seed "$seed" > log-mdn 2>&1
for source in $sources; do
  for n in 10 11 12 13 14; do
    echo "$source $n" > status
    extra=$([ "$source" = dream ] && echo "--transitions data/transitions.h5" || true)
    # shellcheck disable=SC2086  # the flags are words
    wmhri train-controller --params params.yaml --source "$source" --seed "$n" $extra \
      > "log-$source-$n" 2>&1
    wmhri evaluate --source "$source" --train-seed "$n" --json > "eval-$source-$n.json" \
      2>> "log-$source-$n"
  done
done
echo DONE > status
