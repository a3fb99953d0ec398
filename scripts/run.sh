#!/usr/bin/env bash
# The main job on the bundled default world: start the node on the paper world with
# config/aco_planner.yaml, send one GetPlan request through ROS, print the answer's summary,
# write out/plan.png (path and convergence) and out/plan_bag (rosbag2, MCAP: /plan and
# /diagnostics), stop the node with SIGINT.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/bootstrap.sh"
source "$ROOT/scripts/ros_env.sh"      # the Nav2 action definitions, built once
cd "$ROOT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 100 ))}"
exec "$PY" -m aco_planner demo --out out "$@"
