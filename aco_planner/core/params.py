"""
The one parameter schema of aco_planner: the planner's part, in sections owned by their rooms.

:class:`PlannerConfig` gathers one frozen section per room (:data:`PlannerConfig.SECTIONS`):

``solver``     :class:`~aco_planner.core.solvers.SolverSettings` (which registered solver)
``colony``     :class:`~aco_planner.core.method.settings.ColonySettings` (ACO, fuzzy Q,
               stopping)
``graph``      :class:`~aco_planner.core.layering.settings.LayeringSettings` (the layering,
               its Allowed sets)
``objective``  :class:`~aco_planner.core.objective.ObjectiveSettings` (the cost of a move)
``smoothing``  :class:`~aco_planner.core.smoothing.settings.SmoothingSettings`
``limits``     :class:`~aco_planner.core.budget.LimitSettings` (time, memory, grid points)

Each room reads its own section (``cfg.colony``, ``cfg.graph``, ...).  The settings keep
their flat names: ``PlannerConfig(ants=30, layering='planes')`` routes each to its section,
``cfg.ants`` reads it, ``replace`` and ``to_dict`` take and give flat names, and
:func:`~aco_planner.core.schema.schema` walks the sections' fields: the ROS parameters, the
CLI flags, the config file and docs/parameters.md.  Each field's metadata
(:func:`~aco_planner.core.schema.param`) carries its description and valid range (or
choices); every section validates at construction and raises a ``ValueError`` that names the
bad parameter and value.  The node's own settings,
:class:`~aco_planner.ros.node_config.NodeConfig`, are fields of the same kind.

Presets
-------
``default``
    The best settings measured on the paper world (docs/options.md).
``paper``
    The paper-faithful settings: rho = 0.7, whole-plane Allowed sets, no dead-end pruning,
    no pheromone floor, no elitist deposit, no shortcutting, stop on the iteration count only.
"""

from dataclasses import FrozenInstanceError

from .budget import LimitSettings
from .layering.settings import LayeringSettings
from .method.settings import ColonySettings
from .objective import ObjectiveSettings
from .schema import check_range, param, schema as _schema, validate_fields
from .smoothing.settings import SmoothingSettings
from .solvers import SolverSettings

__all__ = ['check_range', 'param', 'PlannerConfig', 'PRESETS', 'schema', 'validate_fields']


class PlannerConfig:
    """Planning settings, a frozen section per room (module docstring), with validation."""

    SECTIONS = (('solver', SolverSettings), ('colony', ColonySettings),
                ('graph', LayeringSettings), ('objective', ObjectiveSettings),
                ('smoothing', SmoothingSettings), ('limits', LimitSettings))
    OWNER = {n: name for name, cls in SECTIONS for n in cls.names()}
    __slots__ = tuple(name for name, _ in SECTIONS)

    def __init__(self, **settings):
        """Take settings by their flat names, or whole sections by the sections' names."""
        unknown = sorted(k for k in settings
                         if k not in self.OWNER and k not in self.__slots__)
        if unknown:
            raise ValueError(f'unknown setting(s) {unknown}')
        for name, cls in self.SECTIONS:
            own = {k: settings[k] for k in cls.names() if k in settings}
            given = settings.get(name)
            if given is not None and not isinstance(given, cls):
                raise ValueError(f'{name} must be a {cls.__name__}, got {type(given).__name__}')
            section = (given.replace(**own) if own else given) if given is not None \
                else cls(**own)
            object.__setattr__(self, name, section)

    def __getattr__(self, name):
        """Read a setting by its flat name."""
        owner = type(self).OWNER.get(name)
        if owner is None:
            raise AttributeError(f'PlannerConfig has no setting {name!r}')
        return getattr(object.__getattribute__(self, owner), name)

    def __setattr__(self, name, value):
        """Refuse: the settings are frozen (use :meth:`replace`)."""
        raise FrozenInstanceError(f'cannot assign to field {name!r}')

    def __eq__(self, other):
        """Compare section by section."""
        return isinstance(other, PlannerConfig) and self._sections() == other._sections()

    def __hash__(self):
        """Hash the sections."""
        return hash(self._sections())

    def __repr__(self):
        """Show the sections."""
        inner = ', '.join(f'{name}={getattr(self, name)!r}' for name in self.__slots__)
        return f'PlannerConfig({inner})'

    def __reduce__(self):
        """Pickle by the sections."""
        return (_rebuild, (self._sections(),))

    def _sections(self) -> tuple:
        return tuple(object.__getattribute__(self, name) for name in self.__slots__)

    def replace(self, **changes) -> 'PlannerConfig':
        """Return a copy with some settings changed (flat names or sections; validated)."""
        return PlannerConfig(**{**dict(zip(self.__slots__, self._sections())), **changes})

    def to_dict(self) -> dict:
        """Return the settings as a plain dict of their flat names (tuples as lists)."""
        out = {}
        for section in self._sections():
            for name in section.names():
                v = getattr(section, name)
                out[name] = list(v) if isinstance(v, tuple) else v
        return out

    @classmethod
    def preset(cls, name: str = 'default', **changes) -> 'PlannerConfig':
        """Build the settings of a named preset, ``default`` or ``paper``, with changes."""
        if name not in PRESETS:
            raise ValueError(f'preset must be one of {sorted(PRESETS)}, got {name!r}')
        return cls(**{**PRESETS[name], **changes})


def schema(cls=PlannerConfig):
    """Yield (name, default, description, metadata) of every setting of ``cls`` (the planner's)."""
    return _schema(cls)


def _rebuild(sections) -> PlannerConfig:
    return PlannerConfig(**dict(zip(PlannerConfig.__slots__, sections)))


# The defaults are the best settings measured with `python -m aco_planner bench`; `paper`
# switches every departure from the paper off.
PRESETS = {
    'default': {},
    'paper': {'rho': 0.7, 'max_lateral_step': -1, 'prune_dead_ends': False,
              'tau_min_ratio': 0.0, 'elitist_weight': 0.0, 'shortcut': False,
              'local_search': False, 'stop_at_optimum': False,
              'stall_iterations': 0, 'layering': 'planes', 'clearance': 0.0},
}
