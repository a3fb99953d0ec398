"""The smoothing's settings: the final path's line-of-sight shortcut."""

from dataclasses import dataclass

from ..schema import param as _p, Section


@dataclass(frozen=True)
class SmoothingSettings(Section):
    """Whether the final path is shortened."""

    title = 'Smoothing'

    shortcut: bool = _p(True, 'shorten the final path by exact line-of-sight shortcuts with '
                        'the robot radius (the result then leaves the layered graph; the '
                        'paper preset turns it off)')
