"""
One planning request, apart from the settings: where from, where to, how close is enough.

A :class:`Problem` is what :meth:`~aco_planner.core.planner.Planner.solve` answers with the
settings of a :class:`~aco_planner.core.params.PlannerConfig`, as OMPL's ``ProblemDefinition``
stands beside a planner's parameters: a request (a ``GetPlan`` call, a CLI run) makes a
problem and leaves the validated settings as they are.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence


@dataclass(frozen=True)
class Problem:
    """
    A start, a goal and the goal's tolerance.

    Attributes
    ----------
    start, goal : sequence of 3 floats or None
        [m]; None: the world's own.  Not checked here: the planner answers a bad one with
        INVALID_START / INVALID_GOAL (outside the bounds, not 3 finite numbers) or
        START_OCCUPIED / GOAL_OCCUPIED, never an exception.
    goal_tolerance : float
        [m], 3D: when the goal is occupied, the nearest free grid point within this distance
        stands in for it (0: an occupied goal is GOAL_OCCUPIED).

    """

    start: Optional[Sequence[float]] = None
    goal: Optional[Sequence[float]] = None
    goal_tolerance: float = 0.0

    def __post_init__(self):
        """Check the tolerance: a finite number >= 0."""
        tol = self.goal_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (
                math.isfinite(tol) and tol >= 0):
            raise ValueError(f'goal_tolerance must be a finite number >= 0 [m], got {tol!r}')
        object.__setattr__(self, 'goal_tolerance', float(tol))
