#!/usr/bin/env bash
# The arms of mixed-refit-prereg.md (scripts/arms.sh): mixed at params.yaml's defaults with
# M's online refit uncapped (OLD, --model-refit-steps 0) and capped at 32 minibatches (NEW).
#   bash scripts/mixed_refit_arms.sh RUN_DIR        (run from the clone's root)
exec bash "$(dirname "$0")/arms.sh" "${1:?RUN_DIR}" mixed \
  "--model-refit-steps 0" "--model-refit-steps 32"
