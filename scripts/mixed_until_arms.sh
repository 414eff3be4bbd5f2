#!/usr/bin/env bash
# The arms of mixed-until-avoid-prereg.md (scripts/arms.sh): mixed imagining until 0.6 of
# the episodes (OLD, the default then) and to the end (NEW).
#   bash scripts/mixed_until_arms.sh RUN_DIR        (run from the clone's root)
exec bash "$(dirname "$0")/arms.sh" "${1:?RUN_DIR}" mixed \
  "--imagine-until 0.6" "--imagine-until 1.0"
