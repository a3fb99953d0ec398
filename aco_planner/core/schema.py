"""
The parameter schema's machinery: fields that carry their description and range, validated.

A setting is a field of a frozen dataclass made with :func:`param` (its default, description,
and valid range or choices); a :class:`Section` is such a dataclass, validated at
construction (:func:`validate_fields` raises a ``ValueError`` that names the field and the
value).  Each room of the core owns the section of its settings (the colony's, the
layering's, the objective's, ...); :class:`~aco_planner.core.params.PlannerConfig` gathers
them, and :func:`schema` walks every field of a section or of such a gathering: the ROS
parameters, the CLI flags, the config file and docs/parameters.md are made from it.
"""

from dataclasses import field, fields, replace
import math


def param(default, description, *, lo=None, hi=None, lo_open=False, hi_open=False, choices=None):
    """Return a schema field: its default, description and valid range or choices."""
    return field(default=default, metadata={
        'description': description, 'lo': lo, 'hi': hi, 'lo_open': lo_open,
        'hi_open': hi_open, 'choices': choices})


class Section:
    """Settings of one room: a frozen dataclass of :func:`param` fields, validated."""

    title = ''                   # the section's heading in docs/parameters.md

    def __post_init__(self):
        """Validate every field against its type and range or choices."""
        validate_fields(self)

    def replace(self, **changes):
        """Return a copy with some fields changed (validated)."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Return the settings as a plain dict (tuples as lists)."""
        return {f.name: list(v) if isinstance(v, tuple) else v
                for f in fields(self) for v in (getattr(self, f.name),)}

    @classmethod
    def names(cls) -> tuple:
        """Return the names of the section's settings, in order."""
        return tuple(f.name for f in fields(cls))


def validate_fields(cfg):
    """Check and normalise every field of a schema dataclass; raise ValueError naming it."""
    for f in fields(cfg):
        value = getattr(cfg, f.name)
        meta = f.metadata
        if isinstance(f.default, tuple):
            try:
                value = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise ValueError(f'{f.name} must be 3 numbers, got {_shown(value)}') from None
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f'{f.name} must be 3 finite numbers, got {list(value)}')
            if f.name.startswith('fuzzy_') and not (
                    0.0 <= value[0] <= value[1] <= value[2] <= 1.0 and value[0] < value[2]):
                raise ValueError(f'{f.name} must be 3 fractions 0 <= f0 <= f1 <= f2 <= 1 '
                                 f'with f0 < f2, got {list(value)}')
            for v in value:
                check_range(f.name, v, meta)
            object.__setattr__(cfg, f.name, value)
        elif isinstance(f.default, bool):
            if not isinstance(value, bool):
                raise ValueError(f'{f.name} must be true or false, got {_shown(value)}')
        elif isinstance(f.default, str):
            if not isinstance(value, str):
                raise ValueError(f'{f.name} must be a string, got {_shown(value)}')
            if meta['choices'] is not None and value not in meta['choices']:
                raise ValueError(f'{f.name} must be one of {list(meta["choices"])}, '
                                 f'got {_shown(value)}')
        elif isinstance(f.default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f'{f.name} must be an integer, got {_shown(value)}')
            check_range(f.name, value, meta)
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{f.name} must be a number, got {_shown(value)}')
            if not math.isfinite(value):
                raise ValueError(f'{f.name} must be finite, got {_shown(value)}')
            object.__setattr__(cfg, f.name, float(value))
            check_range(f.name, float(value), meta)


def _shown(value, most=60) -> str:
    """Return ``repr(value)``, cut to ``most`` characters (a refused value is echoed short)."""
    text = repr(value)
    return text if len(text) <= most else text[:most - 3] + '...'


def check_range(name, value, meta):
    """Raise ValueError when ``value`` lies outside the range in ``meta``."""
    lo, hi = meta.get('lo'), meta.get('hi')
    if lo is not None and (value <= lo if meta.get('lo_open') else value < lo):
        raise ValueError(f'{name} must be {">" if meta.get("lo_open") else ">="} {lo}, '
                         f'got {_shown(value)}')
    if hi is not None and (value >= hi if meta.get('hi_open') else value > hi):
        raise ValueError(f'{name} must be {"<" if meta.get("hi_open") else "<="} {hi}, '
                         f'got {_shown(value)}')


def schema(cls):
    """
    Yield (name, default, description, metadata) for every setting of ``cls``.

    ``cls`` a schema dataclass, or a gathering of sections (a ``SECTIONS`` attribute of
    (name, section class) pairs): then every section's settings in turn.
    """
    if hasattr(cls, 'SECTIONS'):
        for _, section in cls.SECTIONS:
            yield from schema(section)
        return
    for f in fields(cls):
        yield f.name, f.default, f.metadata['description'], f.metadata
