"""package.xml declares every import of the installed package with a rosdep key."""

import ast
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

from paths import ROOT

# the rosdep key of each top-level module the package imports (keys from rosdep's own rules:
# rosdistro's rosdep/base.yaml and rosdep/python.yaml, ROS packages by their names)
ROSDEP_KEY = {
    'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces',
    'ament_index_python': 'ament_index_python', 'nav_msgs': 'nav_msgs',
    'geometry_msgs': 'geometry_msgs', 'sensor_msgs': 'sensor_msgs',
    'visualization_msgs': 'visualization_msgs', 'diagnostic_msgs': 'diagnostic_msgs',
    'std_msgs': 'std_msgs', 'numpy': 'python3-numpy', 'yaml': 'python3-yaml',
    'numba': 'python3-numba', 'fcl': 'python-fcl-pip', 'matplotlib': 'python3-matplotlib',
    'rosbags': 'python3-rosbags-pip', 'hypothesis': 'python3-hypothesis',
    'scipy': 'python3-scipy', 'nav2_msgs': 'nav2_msgs', 'tf2_ros': 'tf2_ros',
    'builtin_interfaces': 'builtin_interfaces',
}
# imports with no rosdep key: installed by requirements-system.txt (or optional peers)
PIP_ONLY = {'octomap': 'octomap-python', 'ompl': None, 'pathfinding3d': None}
# test dependencies that one evaluation module imports, and the package only under an
# ImportError guard (reliability's bad-input figures): a test_depend, not an exec_depend
TEST_ONLY = {'hypothesis': Path('aco_planner/evaluation/fuzz.py')}


def package_imports():
    """Yield (module, file) for every top-level module that aco_planner imports."""
    for path in sorted((ROOT / 'aco_planner').rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module]
            else:
                continue
            for name in names:
                yield name.split('.')[0], path.relative_to(ROOT)


def declared():
    """Return the (tag, key) of every dependency in package.xml."""
    root = ET.parse(ROOT / 'package.xml').getroot()
    return {(e.tag, e.text.strip()) for e in root if e.text and e.tag.endswith('depend')}


def test_every_import_is_declared():
    stdlib = set(sys.stdlib_module_names)
    deps = declared()
    exec_keys = {key for tag, key in deps if tag in ('exec_depend', 'depend')}
    missing = []
    for module, path in package_imports():
        if module in stdlib or module == 'aco_planner':
            continue
        if module in PIP_ONLY:
            continue
        if module in TEST_ONLY:
            assert path == TEST_ONLY[module], f'{path} imports the test dependency {module}'
            assert ('test_depend', ROSDEP_KEY[module]) in deps
            continue
        key = ROSDEP_KEY.get(module)
        if key is None or key not in exec_keys:
            missing.append(f'{path}: {module} (rosdep key {key!r})')
    assert not missing, 'imports without an exec_depend in package.xml:\n' + '\n'.join(
        sorted(set(missing)))


def test_pip_only_imports_are_in_the_system_requirements():
    text = (ROOT / 'requirements-system.txt').read_text()
    for module, pip_name in PIP_ONLY.items():
        if pip_name is not None:
            assert f'{pip_name}==' in text, module
    # and that file installs no ROS package (the system has them)
    lines = [ln.split('#')[0].strip() for ln in text.splitlines()]
    assert not [ln for ln in lines if ln.startswith('ros-') or ln.startswith('rclpy')]


def test_the_checker_sees_an_undeclared_import(tmp_path, monkeypatch):
    fake = tmp_path / 'aco_planner'
    fake.mkdir()
    (fake / 'x.py').write_text('import cv2\n')
    monkeypatch.setattr(sys.modules[__name__], 'ROOT', tmp_path)
    assert [m for m, _ in package_imports()] == ['cv2']
