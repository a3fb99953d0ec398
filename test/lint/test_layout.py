"""The folders show the architecture: imports run evaluation -> ros -> core, never back."""

import ast
from pathlib import Path

from paths import ROOT
import pytest

PKG = ROOT / 'aco_planner'
LAYERS = {'core': 0, 'ros': 1, 'evaluation': 2}
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'nav_msgs', 'geometry_msgs', 'sensor_msgs',
               'visualization_msgs', 'diagnostic_msgs', 'std_msgs')


def imports_of(path: Path, root: Path = PKG.parent):
    """Yield (absolute module name, line) of every import in ``path``, relative ones resolved."""
    rel = path.relative_to(root).with_suffix('')
    package = list(rel.parts[:-1])
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                mod = '.'.join(base + ([node.module] if node.module else []))
                if node.module is None:
                    for alias in node.names:
                        yield f'{mod}.{alias.name}', node.lineno
                    continue
            else:
                mod = node.module
            yield mod, node.lineno


def layer_of(module: str):
    parts = module.split('.')
    if parts[0] != 'aco_planner' or len(parts) < 2:
        return None
    return parts[1] if parts[1] in LAYERS else 'top'


def modules():
    return sorted(p for p in PKG.rglob('*.py'))


def test_every_module_lives_in_a_layer():
    top = sorted(p.name for p in PKG.glob('*.py'))
    assert top == ['__init__.py', '__main__.py', 'cli.py']
    for sub in LAYERS:
        assert (PKG / sub / '__init__.py').is_file()


@pytest.mark.parametrize('path', modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_run_one_way(path):
    own = layer_of('.'.join(path.relative_to(PKG.parent).with_suffix('').parts))
    for mod, line in imports_of(path):
        target = layer_of(mod)
        if own in LAYERS and target == 'top':
            pytest.fail(f'{path.name}:{line} imports the top level {mod}')
        if own in LAYERS and target in LAYERS:
            assert LAYERS[target] <= LAYERS[own], \
                f'{path.relative_to(PKG)}:{line}: {own} imports {mod} ({target})'
        if own == 'core':
            assert mod.split('.')[0] not in ROS_MODULES, \
                f'{path.relative_to(PKG)}:{line}: the core imports {mod}'


# the core's rooms, lowest first: a room imports only rooms of its rank or below
CORE_RANKS = {'compiled': 0, 'blocks': 0, 'schema': 0, 'problem': 0, 'result': 0, 'world': 1,
              'collision': 2, 'grid': 3, 'budget': 3, 'objective': 3, 'search': 4, 'method': 5,
              'layering': 6, 'validity': 3,
              'smoothing': 7, 'solvers': 7, 'params': 8, 'planner': 8, 'warmup': 8}


def room_of(module: str):
    """Return the core room of a module name (its subpackage, or a top-level module)."""
    parts = module.split('.')
    if parts[:2] != ['aco_planner', 'core'] or len(parts) < 3:
        return None
    return parts[2]


def test_the_core_is_in_rooms():
    """Every core module lives in a room that CORE_RANKS orders (no stray module)."""
    core = PKG / 'core'
    rooms = {p.stem for p in core.glob('*.py') if p.stem != '__init__'}
    rooms |= {p.name for p in core.iterdir() if (p / '__init__.py').is_file()}
    assert rooms == set(CORE_RANKS)


@pytest.mark.parametrize('path', sorted((PKG / 'core').rglob('*.py')),
                         ids=lambda p: str(p.relative_to(PKG)))
def test_core_rooms_import_downwards(path):
    """Keep the rooms in order: world, collision, grid, search, method, layering, smoothing."""
    own = room_of('.'.join(path.relative_to(PKG.parent).with_suffix('').parts))
    if own is None or own == '__init__':
        return
    for mod, line in imports_of(path):
        target = room_of(mod)
        if target is not None and target != '__init__':
            assert CORE_RANKS[target] <= CORE_RANKS[own], \
                f'{path.relative_to(PKG)}:{line}: {own} imports {mod} ({target})'


def test_the_checker_sees_a_wrong_import(tmp_path):
    """A core module importing the node is caught (the test above can fail)."""
    fake = tmp_path / 'aco_planner' / 'core' / 'planner.py'
    fake.parent.mkdir(parents=True)
    fake.write_text('from ..ros.node import main\nfrom . import aco\nimport rclpy\n')
    found = [m for m, _ in imports_of(fake, tmp_path)]
    assert found == ['aco_planner.ros.node', 'aco_planner.core.aco', 'rclpy']
    assert [layer_of(m) for m in found] == ['ros', 'core', None]


def test_no_import_cycles():
    """The package's modules import each other without a cycle (function-level imports too)."""
    graph = {}
    for path in modules():
        name = '.'.join(path.relative_to(PKG.parent).with_suffix('').parts)
        name = name[:-len('.__init__')] if name.endswith('.__init__') else name
        graph[name] = {m for m, _ in imports_of(path) if m.startswith('aco_planner.')}
    known = set(graph)
    for name in graph:
        graph[name] = {m if m in known else m.rsplit('.', 1)[0] for m in graph[name]} & known
        graph[name].discard(name)
        graph[name].discard('aco_planner')          # the package's own __init__ re-exports
    state = {}

    def visit(node, trail):
        state[node] = 'open'
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 'open':
                pytest.fail('import cycle: ' + ' -> '.join(trail + [node, nxt]))
            if nxt not in state:
                visit(nxt, trail + [node])
        state[node] = 'done'
    for name in sorted(graph):
        if name not in state:
            visit(name, [])


def private_imports(path: Path, root: Path = ROOT):
    """Yield (module, name, line) of every private name ``path`` imports from the package."""
    rel = path.relative_to(root).with_suffix('')
    package = list(rel.parts[:-1])
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            mod = '.'.join(base + ([node.module] if node.module else []))
            for alias in node.names:
                if (mod.startswith('aco_planner') and alias.name.startswith('_')
                        and not alias.name.startswith('__')):
                    yield mod, alias.name, node.lineno


@pytest.mark.parametrize('path', modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_no_private_name_crosses_a_module(path):
    """A name with a leading underscore stays in its module: what others use is public."""
    found = list(private_imports(path))
    assert not found, f'{path.relative_to(PKG)} imports private names: {found}'


def test_the_private_import_check_can_fail(tmp_path):
    fake = tmp_path / 'aco_planner' / 'core' / 'planner.py'
    fake.parent.mkdir(parents=True)
    fake.write_text('from .shortcut import _dedupe, path_length\nfrom os import _exit\n')
    assert list(private_imports(fake, tmp_path)) == [('aco_planner.core.shortcut', '_dedupe', 1)]
