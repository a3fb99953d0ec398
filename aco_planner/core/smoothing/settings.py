"""The smoothing's settings: the final path's shortcut, its turn radius and its spacing."""

from dataclasses import dataclass

from ..schema import param as _p, Section


@dataclass(frozen=True)
class SmoothingSettings(Section):
    """How the final path is shortened, rounded and sampled."""

    title = 'Smoothing'

    shortcut: bool = _p(True, 'shorten the final path by exact line-of-sight shortcuts with '
                        'the robot radius (the result then leaves the layered graph; the '
                        'paper preset turns it off)')
    min_turn_radius: float = _p(0.0, 'smallest turn radius of the path [m]: each corner becomes '
                                'a circular arc at least this wide, collision-free with the '
                                'robot radius; where one does not fit (a tight passage) it is '
                                'as wide as fits and the result says the smallest achieved, '
                                'turn_radius_min (0: corners kept; beyond the paper)',
                                lo=0.0, hi=1e6)
    path_spacing: float = _p(-1.0, 'largest distance between two poses of the dense path [m] '
                             '(what the node publishes and answers): the corners kept, each '
                             'segment cut into equal pieces no longer than this; -1: the '
                             "world's resolution; 0: the corners only", lo=-1.0, hi=1e6)

    def __post_init__(self):
        """Validate the fields; ``path_spacing`` is -1 or at least 0."""
        super().__post_init__()
        if -1.0 < self.path_spacing < 0.0:
            raise ValueError(f'path_spacing must be -1 (the resolution) or >= 0, got '
                             f'{self.path_spacing}')
