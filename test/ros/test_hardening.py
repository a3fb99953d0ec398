"""
Hardening, in-process: each row of docs/reliability.md's hostile-input table.

World files that leak, block or exhaust memory; parameters past their bounds; maps past
their caps; a world whose build outlasts the time limit.  No timing: each test asserts what
the node answers and that the world in use stays.
"""

import os
import threading

from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import WorldError
from aco_planner.ros import world_builder, world_inputs
from aco_planner.ros.conversions import points_to_cloud
from nav_msgs.msg import OccupancyGrid
from node_harness import harness_fixture, NodeHarness
import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters
from rclpy.parameter import Parameter

SECRET = 'hunter2-s3cr3t'
LEAKY = {   # files whose contents must never reach a message
    'shadow.yaml': f'root:*:20228:0:99999:7::{SECRET}\ndaemon:*:1:{SECRET}\n',
    'keys.yaml': f'bounds: {{min: [0, 0, 0], max: [1, 1, 1]}}\nresolution: 1\n'
                 f'"{SECRET} x": 1\n{SECRET}: 2\n',
    'syntax.yaml': f'bounds: {{min: [0, 0, 0]\nresolution: : {SECRET}\n',
    'values.yaml': f'bounds: {{min: [0, 0, 0], max: [1, 1, "{SECRET}"]}}\nresolution: 1\n',
    'obstacle.yaml': f'bounds: {{min: [0, 0, 0], max: [1, 1, 1]}}\nresolution: 1\n'
                     f'obstacles: [{{type: "{SECRET}"}}]\n',
    'map.3dmap': f'voxel 3 3 3\n0 0 {SECRET}\n',
    'header.3dmap': f'{SECRET} 3 3 3\n',
}


@pytest.fixture
def harness():
    yield from harness_fixture(
        lambda **params: NodeHarness({'replan_period': 0.0, **params}))


@pytest.mark.parametrize('name', sorted(LEAKY))
def test_a_refused_world_file_is_named_never_quoted(tmp_path, name):
    path = tmp_path / name
    path.write_text(LEAKY[name])
    with pytest.raises(WorldError) as err:
        load_world(path)
    assert str(path) in str(err.value) and SECRET not in str(err.value)


def test_a_yaml_syntax_error_says_line_and_column(tmp_path):
    path = tmp_path / 'syntax.yaml'
    path.write_text(LEAKY['syntax.yaml'])
    with pytest.raises(WorldError, match=r'syntax error at line \d+, column \d+'):
        load_world(path)


def test_unknown_plain_keys_are_named_others_counted(tmp_path):
    path = tmp_path / 'keys.yaml'
    path.write_text(LEAKY['keys.yaml'].replace(f'{SECRET}: 2', 'colour: 2'))
    with pytest.raises(WorldError) as err:
        load_world(path)
    assert "unknown key(s) ['colour']" in str(err.value)
    assert '1 unknown key(s) that are not plain identifiers' in str(err.value)


def test_leaky_files_reach_neither_the_log_nor_diagnostics(harness, tmp_path, capfd):
    h = harness()
    for name in ('shadow.yaml', 'keys.yaml', 'syntax.yaml'):
        path = tmp_path / name
        path.write_text(LEAKY[name])
        res = h.node.set_parameters([Parameter('world_file', value=str(path))])[0]
        assert res.successful and SECRET not in res.reason
        assert h.client.wait_until(lambda p=path: any(
            str(p) in s.message for d in h.client.diagnostics() for s in d.status), 10.0)
        assert h.client.wait_until(
            lambda: h.node.get_parameter('world_file').value == 'paper_terrain', 5.0)
    assert h.node.world_source == 'file'
    messages = ' '.join(s.message + ' '.join(v.value for v in s.values)
                        for d in h.client.diagnostics() for s in d.status)
    assert SECRET not in messages
    out, err = capfd.readouterr()
    assert SECRET not in out + err and 'not loaded' in out + err


@pytest.mark.parametrize('kind', ['device', 'fifo', 'directory', 'sparse'])
def test_only_regular_files_of_bounded_size_are_read(harness, tmp_path, kind):
    if kind == 'device':
        path = '/dev/zero'
    elif kind == 'fifo':
        path = tmp_path / 'world.yaml'
        os.mkfifo(path)
    elif kind == 'directory':
        path = tmp_path / 'dir.yaml'
        path.mkdir()
    else:                                   # 2 GB, sparse: bigger than max_world_file_mb
        path = tmp_path / 'big.3dmap'
        with open(path, 'wb') as f:
            f.truncate(2 * 2 ** 30)
    h = harness(max_world_file_mb=512)
    revision = h.node.world_revision
    res = h.node.set_parameters([Parameter('world_file', value=str(path))])[0]
    why = 'MiB' if kind == 'sparse' else 'not a regular file'
    assert not res.successful and why in res.reason and str(path) in res.reason
    assert h.node.get_parameter('world_file').value == 'paper_terrain'
    assert h.node.world_revision == revision
    with pytest.raises(WorldError, match=why):
        load_world(path)


def test_a_world_file_is_read_off_the_executor(harness, tmp_path, monkeypatch):
    """While a world file is built, the parameter services answer; then it is used."""
    release = threading.Event()
    real = world_inputs.Planner

    def slow(*args, **kwargs):
        assert release.wait(30.0)
        return real(*args, **kwargs)
    h = harness()
    monkeypatch.setattr(world_inputs, 'Planner', slow)
    revision = h.node.world_revision
    assert h.node.set_parameters([Parameter('world_file', value='one_box')])[0].successful
    client = h.client.node.create_client(GetParameters, '/aco_planner/get_parameters')
    assert client.wait_for_service(10.0)
    got = client.call_async(GetParameters.Request(names=['world_file']))
    assert h.client.wait_until(got.done, 10.0)         # answered while the build waits
    assert got.result().values[0].string_value == 'one_box'
    assert h.node.world_revision == revision and h.node.world_inputs.loading
    release.set()
    h.wait_world(revision, 30.0)
    assert h.node.world.spec.source.endswith('one_box.yaml')


def test_a_world_file_s_planner_is_made_ready_on_the_builder_s_thread(harness, monkeypatch):
    """A world file's large-map loops and clearance trees are ready before its first plan."""
    from aco_planner.ros import world_builder
    seen = []
    real = world_builder.warm_for

    def warm_for(planner):
        seen.append((planner, threading.current_thread().name,
                     planner.clearance.report._parts is None))
        return real(planner)
    h = harness()
    monkeypatch.setattr(world_builder, 'warm_for', warm_for)
    revision = h.node.world_revision
    assert h.node.set_parameters([Parameter('world_file', value='one_box')])[0].successful
    h.wait_world(revision, 30.0)
    planner = h.node.world_inputs.planners._planner.planner
    assert [s[0] for s in seen] == [planner]
    assert seen[0][1] != threading.main_thread().name        # (off the executor)
    assert planner.clearance.report._parts is not None        # (built with the world)


@pytest.mark.parametrize('name, value, why', [
    ('robot_radius', 1e6, 'out of range'),                  # the descriptor's range
    ('robot_radius', 40.0, 'diagonal of the planning volume'),
    ('bounds_max', [1e9, 1e9, 1e9], 'bounds_max must be <='),
    ('bounds_max', [1e6, 1e6, 1e6], 'grid points the planner addresses'),
    ('resolution', 1e-4, 'grid points the planner addresses'),
    ('replan_period', 1e9, 'out of range'),
    ('max_points_per_cloud', 10 ** 12, 'out of range'),
    ('clearance', 1e9, 'out of range'),
])
def test_parameters_past_their_bounds_are_refused_and_kept(harness, name, value, why):
    h = harness(world_file='', max_memory_mb=4096)
    before = h.node.get_parameter(name).value
    res = h.node.set_parameters([Parameter(name, value=value)])[0]
    assert not res.successful and why in res.reason, res.reason
    after = h.node.get_parameter(name).value
    assert (list(after) if isinstance(before, (list, tuple)) or hasattr(before, 'tolist')
            else after) == (list(before) if hasattr(before, 'tolist') or isinstance(
                before, (list, tuple)) else before)


def test_a_robot_wider_than_the_volume_is_refused_in_a_file(tmp_path):
    path = tmp_path / 'wide.yaml'
    path.write_text('bounds: {min: [0, 0, 0], max: [2, 2, 2]}\nresolution: 1\n'
                    'robot_radius: 100\n')
    with pytest.raises(WorldError, match="'robot_radius': must be <= the diagonal"):
        load_world(path)


def _grid(width, height, resolution, occupied):
    msg = OccupancyGrid()
    msg.header.frame_id = 'map'
    msg.info.width, msg.info.height, msg.info.resolution = width, height, resolution
    msg.info.origin.orientation.w = 1.0
    data = np.zeros(width * height, dtype=np.int8)
    data[occupied] = 100
    msg.data = data.tolist()
    return msg


def test_occupancy_grids_past_their_caps_are_dropped(harness):
    h = harness(world_file='')
    rng = np.random.default_rng(0)
    scattered = _grid(1000, 1000, 0.02, rng.choice(10 ** 6, 500_000, replace=False))
    h.publish_and_wait('map', OccupancyGrid, scattered)
    assert h.node.world_source == 'none'               # 250 k runs > max_markers_per_array
    h.node.set_parameters([Parameter('max_map_cells', value=10_000)])
    h.publish_and_wait('map', OccupancyGrid, _grid(200, 100, 0.1, [5]))
    assert h.node.world_source == 'none'               # 20 000 cells > max_map_cells
    h.publish_and_wait('map', OccupancyGrid, _grid(100, 100, 0.1, [5]))
    assert h.node.world_source == 'map'


def test_a_plan_on_a_world_still_being_built_answers_timeout(harness, monkeypatch):
    release = threading.Event()
    real = world_builder.Planner

    def slow(*args, **kwargs):
        assert release.wait(30.0)
        return real(*args, **kwargs)
    h = harness(world_file='', max_planning_time=0.2)
    monkeypatch.setattr(world_builder, 'Planner', slow)
    h.publish_and_wait('occupied_cells', type(points_to_cloud([[5, 5, 5]], 'map')),
                       points_to_cloud([[5, 5, 5]], 'map'))
    empty, diag = h.plan([0, 10, 0], [20, 8, 0])
    assert not empty.poses and diag['error_code'] == 'TIMEOUT' and 'still being built' in \
        diag['reason']
    release.set()
    path, diag = h.plan([0, 10, 0], [20, 8, 0])
    assert path.poses and diag['status'] in ('EXACT', 'OPTIMAL', 'FEASIBLE', 'TIMEOUT')
