#!/usr/bin/env bash
# Build, once, the Nav2 action definitions the node serves (interfaces/nav2_msgs: nav2_msgs'
# ComputePathToPose and ComputePathThroughPoses as Nav2 jazzy defines them) against the ROS 2
# PyPI wheels of .venv, and print the shell lines that put them on the paths.  Reused while
# a stamp of what it builds from (the definitions, the pinned requirements, the Python) holds.
# Where a nav2_msgs is installed already (ROS 2 from apt: rosdep's nav2_msgs), nothing is
# built and nothing printed: a system install never gets a second nav2_msgs.
# Used through scripts/ros_env.sh (source it); progress goes to stderr.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/bootstrap.sh" >&2
BASE="$VENV/aco_interfaces"
PREFIX="$BASE/install/nav2_msgs"

found="$("$PY" -c 'import os, nav2_msgs; print(os.path.dirname(nav2_msgs.__file__))' \
         2>/dev/null || true)"
if [ -n "$found" ] && [ "${found#"$PREFIX"/}" = "$found" ]; then
  echo "using the installed nav2_msgs ($found)" >&2
  exit 0
fi

want="$( (cd "$ROOT" && find interfaces -type f | LC_ALL=C sort | xargs sha256sum;
          sha256sum requirements.txt; "$PY" -VV) | sha256sum | cut -d' ' -f1)"
stamp="$BASE/.stamp"
if [ "$(cat "$stamp" 2>/dev/null || true)" != "$want" ]; then
  echo "building the Nav2 action definitions into $BASE (once)" >&2
  # the build's tools: cmake, a C/C++ compiler, the Python headers (Debian's packages)
  py_h="$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')/Python.h"
  if ! command -v cmake >/dev/null || ! command -v g++ >/dev/null || [ ! -f "$py_h" ]; then
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
      apt-get update -qq && apt-get install -y -qq cmake g++ python3-dev >/dev/null
    else
      echo "error: building interfaces/nav2_msgs needs cmake, g++ and $py_h" \
           "(Debian: apt-get install cmake g++ python3-dev)" >&2
      exit 1
    fi
  fi
  t0=$(date +%s%N)
  rm -rf "$BASE"
  mkdir -p "$BASE/src"
  cp -r "$ROOT/interfaces/nav2_msgs" "$BASE/src/"
  py_include="$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
  np_include="$("$PY" -c 'import numpy; print(numpy.get_include())')"
  if ! (cd "$BASE" && PATH="$VENV/bin:$PATH" "$VENV/bin/colcon" build \
          --base-paths src --event-handlers console_direct- \
          --cmake-args -DPython3_EXECUTABLE="$PY" -DBUILD_TESTING=OFF \
          -DCMAKE_PROJECT_INCLUDE="$ROOT/interfaces/cmake/wheels_include_dirs.cmake" \
          -DACO_PYTHON_INCLUDE="$py_include" -DACO_NUMPY_INCLUDE="$np_include" \
          > "$BASE/build.log" 2>&1); then
    tail -40 "$BASE/build.log" >&2
    echo "error: building interfaces/nav2_msgs failed (whole log: $BASE/build.log)" >&2
    exit 1
  fi
  echo "$want" > "$stamp"
  echo "built in $(( ($(date +%s%N) - t0) / 1000000 )) ms" >&2
fi

site="$(echo "$PREFIX"/lib/python3*/site-packages)"
cat <<ENV
case ":\${AMENT_PREFIX_PATH:-}:" in *":$PREFIX:"*) ;; *)
  export AMENT_PREFIX_PATH="$PREFIX\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}";; esac
case ":\${PYTHONPATH:-}:" in *":$site:"*) ;; *)
  export PYTHONPATH="$site\${PYTHONPATH:+:\$PYTHONPATH}";; esac
case ":\${LD_LIBRARY_PATH:-}:" in *":$PREFIX/lib:"*) ;; *)
  export LD_LIBRARY_PATH="$PREFIX/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}";; esac
ENV
