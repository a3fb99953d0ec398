#!/usr/bin/env bash
# The reproduction of the paper's Table 2 and the benchmark against A*, Theta*, RRT* and
# BIT* (long: not part of the tests).  Installs the optional peers (requirements-bench.txt).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ACO_PLANNER_REQUIREMENTS=requirements-bench.txt
source "$ROOT/scripts/bootstrap.sh"
cd "$ROOT"
"$PY" -m aco_planner reproduce --seeds 10 --sweep --out docs/reproduce
"$PY" -m aco_planner bench --out docs/bench "$@"
