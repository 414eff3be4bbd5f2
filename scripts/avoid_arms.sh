#!/usr/bin/env bash
# The arms of avoid-default-prereg.md (scripts/arms.sh): real, mixed and baseline with
# `--explore untried` (OLD) and `--explore avoid` (NEW).
#   bash scripts/avoid_arms.sh RUN_DIR        (run from the clone's root)
exec bash "$(dirname "$0")/arms.sh" "${1:?RUN_DIR}" "real mixed baseline" \
  "--explore untried" "--explore avoid"
