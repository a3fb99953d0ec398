"""The layering's settings: which graph the ants step through, and its Allowed sets."""

from dataclasses import dataclass

from ..schema import param as _p, Section


@dataclass(frozen=True)
class LayeringSettings(Section):
    """The planes or the geodesic layering, the Allowed window, the corridor."""

    title = 'Layering'

    max_lateral_step: int = _p(2, 'Allowed-set window: the lateral offset in cells from one '
                               'plane to the next (-1: the whole plane, as the paper reads)',
                               lo=-1, hi=100000)
    sweep_axis: str = _p('auto', 'axis perpendicular to the planes: x (the paper), y, z, or auto '
                         '(the axis along which start and goal differ most)',
                         choices=('auto', 'x', 'y', 'z'))
    layering: str = _p('auto', 'the layers the ants step through: planes (the paper: the planes '
                       'perpendicular to sweep_axis, routes monotone along it), geodesic (every '
                       'step strictly closer to the goal by the geodesic distance over the free '
                       'grid: admits every route) or auto (the planes where they are cheap: '
                       'their Allowed sets built, or the world grid small against the route '
                       'and not all voxels; geodesic when the planes are not tried or hold no '
                       'path)',
                       choices=('auto', 'planes', 'geodesic'))
    geodesic_slack: float = _p(0.02, 'geodesic layering: keep the grid points on routes at most '
                               'this fraction longer than the shortest grid route', lo=0.0,
                               hi=10.0)
    geodesic_extra: float = _p(0.5, 'geodesic layering: keep at most the routes this many '
                               'cells longer than the shortest grid route, whatever '
                               'geodesic_slack allows (0: no limit); the corridor is then as wide '
                               'for a long route as for a short one, so that a plan costs in '
                               'proportion to the route (beyond the paper)', lo=0.0,
                               hi=100000.0)
    geodesic_tube: float = _p(3.0, 'geodesic layering: where the corridor holds more points '
                              'than a tube of this radius in cells around the shortest grid '
                              'route and its line of sight (and more than 2^17), keep only '
                              'the tube, searched at once where the tube itself holds more '
                              'than 2^17 points, so that a long route over open ground costs '
                              'in proportion to its length; the exact optimum is then the '
                              "tube's graph's, and the result's tube says so (0: always the "
                              'whole corridor; beyond the paper)', lo=0.0, hi=100000.0)
    region_margin: int = _p(4, 'geodesic layering: grid cells around the start-goal box of the '
                            'first region (doubled while the region holds no route; grown to '
                            'hold every route no longer than the best)', lo=0, hi=100000)
    prune_dead_ends: bool = _p(True, 'drop from the Allowed sets the points from which the goal '
                               'cannot be reached (beyond the paper: no ant dead-ends)')
