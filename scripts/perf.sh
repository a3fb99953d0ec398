#!/usr/bin/env bash
# The performance figures of docs/performance.md: load and plan times, lengths over 10 seeds, and
# the effect of each departure from the paper.  A measurement, not part of the tests.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/bootstrap.sh"
cd "$ROOT"
"$PY" -m aco_planner perf --world config/worlds/paper_terrain.yaml "$@"
"$PY" -m aco_planner perf --world config/worlds/paper_terrain.yaml --ablation "$@"
