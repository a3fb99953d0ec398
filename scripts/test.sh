#!/usr/bin/env bash
# The test suite: ament linters, the core's unit tests, the command line.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# the tests run the benchmark's small case too, so they install its optional peers
export ACO_PLANNER_REQUIREMENTS=requirements-bench.txt
source "$ROOT/scripts/bootstrap.sh"
source "$ROOT/scripts/ros_env.sh"      # the Nav2 action definitions, built once
cd "$ROOT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 100 ))}"
exec "$PY" -m pytest -q -rs test "$@"
