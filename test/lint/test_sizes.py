"""
The package's sizes: modules <= 450 lines, classes <= 300, functions <= 100, parameters <= 12.

A compiled kernel (numba) may have 160 lines.
"""

import ast
from pathlib import Path

from paths import ROOT

PKG = ROOT / 'aco_planner'
MODULE_LINES, CLASS_LINES, FUNCTION_LINES, KERNEL_LINES, PARAMETERS = 450, 300, 100, 160, 12
# what is still over a limit, at its size: it may shrink, never grow (none is, today)
KNOWN = {}


def sizes(path: Path, rel: str):
    """Yield (what, size, limit) of a module, its classes and functions."""
    src = path.read_text()
    yield f'module {rel}', len(src.splitlines()), MODULE_LINES
    for node in ast.walk(ast.parse(src, str(path))):
        if isinstance(node, ast.ClassDef):
            yield f'class {rel}:{node.name}', node.end_lineno - node.lineno + 1, CLASS_LINES
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            compiled = any('njit' in ast.unparse(d) for d in node.decorator_list)
            yield (f'function {rel}:{node.name}', node.end_lineno - node.lineno + 1,
                   KERNEL_LINES if compiled else FUNCTION_LINES)
            a = node.args
            names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
            names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
            if names[:1] in (['self'], ['cls']):
                names = names[1:]
            yield f'parameters {rel}:{node.name}', len(names), PARAMETERS


def over_limits(root: Path = PKG) -> dict:
    """Return what exceeds its limit in the package under ``root``: {what: size}."""
    out = {}
    for path in sorted(root.rglob('*.py')):
        for what, size, limit in sizes(path, str(path.relative_to(root))):
            if size > limit:
                out[what] = size
    return out


def test_nothing_new_is_over_a_limit_and_nothing_known_grew():
    over = over_limits()
    new = {k: v for k, v in over.items() if k not in KNOWN}
    grown = {k: (KNOWN[k], v) for k, v in over.items() if k in KNOWN and v > KNOWN[k]}
    assert not new, f'over the limits: {new}'
    assert not grown, f'grown past their known size (known, now): {grown}'


def test_the_known_list_is_kept_short():
    """An entry back under its limit leaves the list (so that it cannot grow back)."""
    gone = sorted(set(KNOWN) - set(over_limits()))
    assert not gone, f'within the limits now, take them out of KNOWN: {gone}'


def test_the_check_sees_a_long_function(tmp_path):
    body = '\n'.join(f'    x{i} = {i}' for i in range(101))
    (tmp_path / 'm.py').write_text(f'def f(a, b, c, d, e, f, g, h, i, j, k, l, m):\n{body}\n')
    assert over_limits(tmp_path) == {'function m.py:f': 102, 'parameters m.py:f': 13}
