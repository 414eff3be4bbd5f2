#!/usr/bin/env bash
# The arms of input-noise-prereg.md (scripts/arms.sh): real, mixed and baseline with
# `--input-noise 0` (OLD, today's default) and `--input-noise 0.5` (NEW).
#   bash scripts/input_noise_arms.sh RUN_DIR        (run from the clone's root)
exec bash "$(dirname "$0")/arms.sh" "${1:?RUN_DIR}" "real mixed baseline" \
  "--input-noise 0" "--input-noise 0.5"
