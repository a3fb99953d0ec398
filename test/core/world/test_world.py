"""World files: the bundled worlds load; every malformed field is named in the error."""

from aco_planner.core.world.files import load_world
from aco_planner.core.world.spec import Box, parse_world, Sphere, Terrain, Voxels, WorldError
import numpy as np
import pytest
import yaml

BASE = {'bounds': {'min': [0, 0, 0], 'max': [4, 4, 4]}, 'resolution': 1.0}


def with_(**changes):
    """Return a copy of BASE with top-level keys changed."""
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    d.update(changes)
    return d


@pytest.mark.parametrize('name', ['paper_terrain', 'empty', 'one_box', 'wall_hole',
                                  'sealed_goal', 'mixed'])
def test_bundled_worlds_load(world_path, name):
    spec = load_world(world_path(name))
    assert spec.source.endswith(f'{name}.yaml')
    assert spec.start is not None and spec.goal is not None


def test_paper_world_matches_the_issue(world_path):
    spec = load_world(world_path('paper_terrain'))
    assert spec.bounds_min == (0, 0, 0) and spec.bounds_max == (20, 20, 20)
    assert spec.start == (0, 10, 0) and spec.goal == (20, 8, 0)
    (terrain,) = spec.obstacles
    assert isinstance(terrain, Terrain) and len(terrain.peaks) == 8
    # h = sum height * exp(-r^2 / (2 sigma^2)), floored below 0.5
    assert terrain.height(5.0, 10.0) == pytest.approx(
        6.0 + 2 * 7.0 * np.exp(-(25 + 9) / (2 * 2.5 ** 2)) + 6 * np.exp(-(100 + 1) / 8)
        + 4 * np.exp(-(1 + 36) / 8) + 4 * np.exp(-(9 + 49) / 8) + 4 * np.exp(-(64 + 49) / 8)
        + 5 * np.exp(-(121 + 36) / 8), rel=1e-9)
    assert terrain.height(0.0, 10.0) == 0.0          # 0.27 < floor 0.5 -> 0


def test_every_obstacle_type_parses():
    spec = parse_world(with_(obstacles=[
        {'type': 'box', 'center': [1, 1, 1], 'size': [1, 2, 3], 'rpy': [0, 0, 1]},
        {'type': 'sphere', 'center': [2, 2, 2], 'radius': 0.5},
        {'type': 'cylinder', 'center': [3, 3, 1], 'radius': 0.5, 'height': 2},
        {'type': 'terrain', 'peaks': [{'center': [1, 1], 'height': 2, 'sigma': 1}]},
        {'type': 'voxels', 'size': 0.5, 'centers': [[1, 1, 1], [1.5, 1, 1]]},
    ]))
    kinds = [type(o) for o in spec.obstacles]
    assert kinds[:2] == [Box, Sphere] and kinds[-1] is Voxels
    assert spec.obstacles[-1].centers.shape == (2, 3)


BAD = [
    (with_(bounds={'min': [0, 0, 0], 'max': [4, 4]}), 'bounds.max'),
    (with_(bounds={'min': [0, 0, 0], 'max': [4, 0, 4]}), 'bounds.max[1]'),
    (with_(bounds={'min': [0, 0, 0], 'max': [4, 4, float('nan')]}), 'bounds.max[2]'),
    (with_(resolution=0), 'resolution'),
    (with_(resolution='fine'), 'resolution'),
    (with_(robot_radius=-1), 'robot_radius'),
    (with_(robot_radius=float('inf')), 'robot_radius'),
    (with_(start=[9, 0, 0]), 'start'),
    (with_(goal=[1, 1]), 'goal'),
    (with_(colour='red'), '<root>'),
    (with_(frame_id=''), 'frame_id'),
    (with_(obstacles={'type': 'box'}), 'obstacles'),
    (with_(obstacles=[{'type': 'cone'}]), 'obstacles[0].type'),
    (with_(obstacles=[{'type': 'box', 'center': [1, 1, 1]}]), 'obstacles[0]'),
    (with_(obstacles=[{'type': 'box', 'center': [1, 1, 1], 'size': [1, -1, 1]}]),
     'obstacles[0].size[1]'),
    (with_(obstacles=[{'type': 'sphere', 'center': [1, 1, 1], 'radius': 1, 'r': 2}]),
     'obstacles[0]'),
    (with_(obstacles=[{'type': 'sphere', 'center': [1, True, 1], 'radius': 1}]),
     'obstacles[0].center[1]'),
    (with_(obstacles=[{'type': 'cylinder', 'center': [1, 1, 1], 'radius': 1, 'height': 0}]),
     'obstacles[0].height'),
    (with_(obstacles=[{'type': 'terrain',
                       'peaks': [{'center': [1, 1], 'height': 1, 'sigma': 0}]}]),
     'obstacles[0].peaks[0].sigma'),
    (with_(obstacles=[{'type': 'terrain',
                       'peaks': [{'center': [1, 1], 'height': 1, 'sigma': 1e-200}]}]),
     'obstacles[0].peaks[0].sigma'),
    (with_(obstacles=[{'type': 'terrain',
                       'peaks': [{'center': [1, 1], 'height': -2, 'sigma': 1}]}]),
     'obstacles[0].peaks[0].height'),
    (with_(obstacles=[{'type': 'terrain',
                       'peaks': [{'center': [1, float('nan')], 'height': 1, 'sigma': 1}]}]),
     'obstacles[0].peaks[0].center[1]'),
    (with_(obstacles=[{'type': 'terrain',
                       'peaks': [{'center': [1, 1], 'height': 1e308, 'sigma': 1e3}] * 2}]),
     'obstacles[0].peaks'),
    (with_(obstacles=[{'type': 'terrain', 'floor': float('nan'),
                       'peaks': [{'center': [1, 1], 'height': 1, 'sigma': 1}]}]),
     'obstacles[0].floor'),
    (with_(obstacles=[{'type': 'voxels', 'size': 1, 'centers': [[1, 1]]}]),
     'obstacles[0].centers[0]'),
]


@pytest.mark.parametrize('data, field', BAD)
def test_malformed_fields_are_named(tmp_path, data, field):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(WorldError) as err:
        load_world(path)
    msg = str(err.value)
    assert str(path) in msg
    assert f"field '{field}'" in msg


@pytest.mark.parametrize('text, why', [
    ('', 'empty'),
    ('bounds: [unclosed', 'not valid YAML'),
    ('!!python/object/apply:os.system ["true"]', 'not valid YAML'),
])
def test_unreadable_files(tmp_path, text, why):
    path = tmp_path / 'w.yaml'
    path.write_text(text)
    with pytest.raises(WorldError, match=why):
        load_world(path)


def test_missing_file_names_the_file(tmp_path):
    with pytest.raises(WorldError, match='nope.yaml: cannot read'):
        load_world(tmp_path / 'nope.yaml')


def test_changed_cells_are_none_unless_both_worlds_are_cells_of_one_size():
    # the node compares two topic worlds cell by cell only when both are voxel cells; a
    # world of boxes (an occupancy grid's runs) beside one of cells is no error
    from aco_planner.core.world.spec import Box, Voxels
    from aco_planner.core.world.mapfiles import changed_cells
    cells = Voxels(np.array([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]]), 1.0)
    moved = Voxels(np.array([[0.5, 0.5, 0.5], [2.5, 0.5, 0.5]]), 1.0)
    box = Box((1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    assert changed_cells([box], [cells]) is None
    assert changed_cells([cells], [box]) is None
    assert changed_cells([box], [box]) is None
    assert changed_cells([cells], [Voxels(cells.centers, 0.5)]) is None
    got = changed_cells([cells], [moved])
    assert sorted(map(tuple, np.asarray(got).tolist())) == [(1.5, 0.5, 0.5), (2.5, 0.5, 0.5)]
