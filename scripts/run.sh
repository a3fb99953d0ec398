#!/usr/bin/env bash
# The main job on the bundled default world: plan the paper world, print the result and
# write out/plan.png (the world, the path and the convergence curve).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/bootstrap.sh"
cd "$ROOT"
mkdir -p out
"$PY" -m aco_planner plan --world config/worlds/paper_terrain.yaml --plot out/plan.png "$@"
echo "wrote out/plan.png"
