"""The node as deployed: colcon build, the installed executable, a rosbag2 of /plan."""

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

from aco_planner.ros.conversions import path_points
from aco_planner.ros.ros_client import MSG_TYPES, NodeProcess, PlanClient, ros_env, write_bag
from bag_reader import read_bag
import numpy as np
from paths import ROOT
import pytest
import rclpy
from rclpy.context import Context

VENV_BIN = Path(sys.executable).parent


@pytest.fixture(scope='module')
def installed(tmp_path_factory):
    """Build the package with colcon in a temporary workspace; return its install prefix."""
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / 'aco_planner'
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', 'out', '__pycache__', '*.egg-info'))
    env = dict(os.environ, PATH=f'{VENV_BIN}:{os.environ.get("PATH", "")}')
    out = subprocess.run([str(VENV_BIN / 'colcon'), 'build', '--base-paths', 'src'], cwd=ws,
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    prefix = ws / 'install' / 'aco_planner'
    # the first start after an install compiles the planner's loops into the install's cache
    # (about a minute here); done once, so that every test's node starts as a user's does
    warm = subprocess.run([sys.executable, '-c', 'from aco_planner.core.warmup import '
                           'warm_up; warm_up()'], cwd=ws, env=installed_env(prefix),
                          capture_output=True, text=True, timeout=600)
    assert warm.returncode == 0, warm.stdout + warm.stderr
    return prefix


def installed_env(prefix):
    env = ros_env()
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env['PYTHONPATH'] = str(site)
    env['AMENT_PREFIX_PATH'] = f'{prefix}:{sys.prefix}'
    return env


def test_colcon_installs_executable_and_share_files(installed):
    assert os.access(installed / 'lib' / 'aco_planner' / 'aco_planner_node', os.X_OK)
    share = installed / 'share' / 'aco_planner'
    for rel in ('package.xml', 'config/aco_planner.yaml', 'config/worlds/paper_terrain.yaml',
                'msg_examples/get_plan_request.yaml', 'msg_examples/occupied_cells.yaml',
                'launch/aco_planner.launch.xml', 'rviz/aco_planner.rviz'):
        assert (share / rel).is_file(), rel
    index = installed / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'aco_planner'
    assert index.is_file()


@pytest.fixture
def client():
    ctx = Context()
    rclpy.init(context=ctx)
    c = PlanClient(record=('/plan', '/diagnostics'), context=ctx)
    yield c
    if c.close():                 # (else its handles are left to the exit)
        rclpy.shutdown(context=ctx)


def test_installed_executable_with_params_file_and_rosbag(installed, client, tmp_path):
    """ros2 run aco_planner aco_planner_node --ros-args --params-file ..., as a process."""
    exe = installed / 'lib' / 'aco_planner' / 'aco_planner_node'
    params = installed / 'share' / 'aco_planner' / 'config' / 'aco_planner.yaml'
    node = NodeProcess(['--params-file', str(params)], command=[str(exe)],
                       log_path=tmp_path / 'node.log', env=installed_env(installed))
    with node:
        assert client.wait_for_service(60.0), (tmp_path / 'node.log').read_text()
        path, _ = client.call([0, 10, 0], [20, 8, 0])
        assert path is not None and len(path.poses) >= 2
        assert client.wait_for('/plan', 1, 10.0) and client.wait_for('/diagnostics', 1, 10.0)
        code, _ = node.stop()
    assert code == 0
    # record the live /plan (raw CDR as received) into a rosbag2 (MCAP) and read it back
    bag = tmp_path / 'plan_bag'
    write_bag(bag, {'/plan': client.received['/plan']}, MSG_TYPES)
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.mcap'))
    (msg,) = read_bag(bag)['/plan']
    recorded = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                         for p in msg.poses])
    np.testing.assert_array_equal(recorded, path_points(path))
    assert msg.header.frame_id == 'map'


def test_python_m_node_takes_a_bare_params_file(client, tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('aco_planner:\n  ros__parameters:\n    world_file: one_box\n'
                      '    variant: exact\n    replan_period: 0.0\n')
    with NodeProcess(log_path=tmp_path / 'node.log',
                     command=[sys.executable, '-m', 'aco_planner', 'node', '--params-file',
                              str(params)]) as node:
        assert client.wait_for_service(60.0), (tmp_path / 'node.log').read_text()
        path, _ = client.call([0, 3, 3], [8, 3, 3])
        pts = path_points(path)
        # one_box's optimum 4 + 4 sqrt(2), shortened by line of sight; at least the line, 8
        length = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
        assert 8.0 - 1e-9 <= length <= 4 + 4 * np.sqrt(2) + 1e-9
        code, _ = node.stop()
    assert code == 0


def test_demo_command(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'aco_planner', 'demo', '--out', str(tmp_path),
                          '--paper-seeds', '2'],
                         cwd=ROOT, env=ros_env(), capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'status EXACT' in out.stdout and 'exit code 0' in out.stdout
    # the picture's third panel: the paper preset's two variants, run in the demo's process
    assert 'paper preset, improved: median best' in out.stdout
    assert 'paper preset, conventional: median best' in out.stdout
    assert (tmp_path / 'plan.png').read_bytes()[:4] == b'\x89PNG'
    assert '/plan' in read_bag(tmp_path / 'plan_bag')


SIGNALS = {'SIGINT': (signal.SIGINT,), 'SIGINT twice': (signal.SIGINT, signal.SIGINT),
           'SIGTERM': (signal.SIGTERM,)}


@pytest.mark.parametrize('when', ['starting', 'idle', 'planning'])
@pytest.mark.parametrize('name', sorted(SIGNALS))
def test_signals_end_the_installed_node_cleanly(installed, client, tmp_path, name, when):
    """
    A Ctrl-C (SIGINT; twice, as a terminal's group and then launch send it) or a SIGTERM.

    Sent while the node is being built (its loops are compiled, its debug line is in the log:
    the service, the parameters and the world come next), once it serves, or while it plans
    (a plan of up to 30 s is running: its debug line is in the log): exit code 0, no
    traceback, no ERROR line.  (A signal during the imports before that ends the start with
    exit code 0 too: ``aco_planner/ros/entry.py``.)
    """
    exe = installed / 'lib' / 'aco_planner' / 'aco_planner_node'
    log = tmp_path / 'node.log'
    node = NodeProcess(['-p', 'world_file:=one_box', '-p', 'replan_period:=0.0',
                        '-p', 'stall_iterations:=0', '-p', 'iterations:=1000000',
                        '-p', 'stop_at_optimum:=false',
                        '-p', 'max_planning_time:=30.0', '--log-level', 'aco_planner:=debug'],
                       command=[str(exe)], log_path=log, env=installed_env(installed))
    with node:
        if when == 'starting':
            assert client.wait_until(lambda: 'planner loops compiled' in log.read_text(), 60.0)
        else:
            assert client.wait_for_service(60.0), log.read_text()
        if when == 'planning':
            req = client_request([0, 3, 3], [8, 3, 3])
            # a request sent just after discovery can be lost (the service's reader not yet
            # matched to this client's writer): sent again until the node says it plans
            for _ in range(6):
                client.client.call_async(req)
                if client.wait_until(lambda: 'planning ' in log.read_text(), 5.0):
                    break
            assert 'planning ' in log.read_text(), log.read_text()
        for sig in SIGNALS[name]:
            node.proc.send_signal(sig)
        code = node.proc.wait(timeout=30)
    text = log.read_text()
    assert code == 0, text
    assert 'Traceback' not in text and '[ERROR]' not in text, text


def test_a_signal_abandons_the_compile_of_the_loops(installed, tmp_path):
    """
    SIGINT during the compile of the planner's loops ends the process with exit code 0.

    An empty numba cache makes the compile a minute and more here; the signal is sent once
    the log says that the compile runs (its notice, 2 s into it), and the process must end
    at once, not after the compile.
    """
    exe = installed / 'lib' / 'aco_planner' / 'aco_planner_node'
    env = dict(installed_env(installed), NUMBA_CACHE_DIR=str(tmp_path / 'numba'))
    log = tmp_path / 'node.log'
    node = NodeProcess(['-p', 'world_file:=one_box'], command=[str(exe)], log_path=log,
                       env=env)
    with node:
        for _ in range(600):                  # the imports, then 2 s of the compile
            if node.proc.poll() is not None or (
                    log.exists() and "compiling the planner's loops" in log.read_text()):
                break
            time.sleep(0.1)
        text = log.read_text() if log.exists() else ''
        assert node.proc.poll() is None, text
        assert "compiling the planner's loops" in text, text    # not silent meanwhile
        node.proc.send_signal(signal.SIGINT)
        code = node.proc.wait(timeout=30)
    text = log.read_text()
    assert code == 0, text
    assert 'Traceback' not in text and 'planner loops compiled' not in text, text


def test_a_long_compile_is_announced_once_and_a_short_one_not(monkeypatch):
    import threading
    from aco_planner.ros import main
    said, release = [], threading.Event()

    def slow():
        assert release.wait(30.0)             # compiles until the notice has been given
        return 42.0
    monkeypatch.setattr(main, 'COMPILE_NOTICE_S', 0.2)
    monkeypatch.setattr(main, 'warm_up', slow)
    stop = main.StopRequest()
    assert main.compile_loops(stop, lambda: (said.append(1), release.set())) == 42.0
    assert said == [1]
    monkeypatch.setattr(main, 'warm_up', lambda: 0.5)
    assert main.compile_loops(stop, lambda: said.append(2)) == 0.5
    assert said == [1]


def client_request(start, goal):
    from nav_msgs.srv import GetPlan
    req = GetPlan.Request()
    for pose, p in ((req.start, start), (req.goal, goal)):
        pose.header.frame_id = 'map'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, p)
    req.goal.pose.orientation.w = 1.0
    return req
