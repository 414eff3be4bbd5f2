#!/usr/bin/env bash
# The arms of real-epsilon-avoid-prereg.md (scripts/arms.sh): real-trained C with epsilon
# over 200 episodes (OLD) and over 50 (NEW), both at params.yaml's exploration (avoid).
#   bash scripts/real_epsilon_arms.sh RUN_DIR        (run from the clone's root)
exec bash "$(dirname "$0")/arms.sh" "${1:?RUN_DIR}" real \
  "--epsilon-decay 200" "--epsilon-decay 50"
