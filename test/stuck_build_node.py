"""
The node with a world build that never ends (a test seam for the shutdown tests).

Every planner built on the builder's thread for a topic world (``precompute=False``) waits
forever, as a build stuck in a compiled loop would; world files build as usual.
"""

from pathlib import Path
import sys
import threading

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))   # run as a script, from test/

from aco_planner.ros import world_builder  # noqa: E402
from aco_planner.ros.main import main  # noqa: E402

_real = world_builder.Planner


def _stuck(spec, config=None, *, precompute=True, **kwargs):
    if not precompute:
        threading.Event().wait()
    return _real(spec, config, precompute=precompute, **kwargs)


world_builder.Planner = _stuck

if __name__ == '__main__':
    sys.exit(main())
