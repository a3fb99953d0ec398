"""IsPathValid's requests read straight from the C message: the same as rclpy's conversion."""

from aco_planner.ros import path_reader
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest

nav2_srv = pytest.importorskip('nav2_msgs.srv', reason='nav2_msgs: source scripts/ros_env.sh')
IsPathValid = nav2_srv.IsPathValid


def request(n, seed=0, frames=('', 'map', 'odom')):
    rng = np.random.default_rng(seed)
    req = IsPathValid.Request()
    req.path.header.frame_id = 'map'
    for i, p in enumerate(rng.normal(scale=100.0, size=(n, 3))):
        ps = PoseStamped()
        ps.header.frame_id = frames[i % len(frames)]
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = map(float, p)
        ps.pose.orientation.w = 1.0
        req.path.poses.append(ps)
    return req


def test_the_layout_checks_out_on_this_machine():
    fast = path_reader.fast_type(IsPathValid)
    assert fast is not None
    assert fast.Response is IsPathValid.Response


@pytest.mark.parametrize('n', [0, 1, 7, 2000])
def test_reading_the_c_message_equals_rclpys_conversion(n):
    req = request(n, seed=n)
    meta = type(IsPathValid.Request)
    meta.__import_type_support__()
    fast = path_reader._round_trip(meta, req)
    slow = path_reader.path_request(req.path)
    assert fast.frame_id == slow.frame_id == 'map' and not fast.error
    np.testing.assert_array_equal(fast.positions, slow.positions)
    assert fast.frames == slow.frames


def test_poses_without_frames_give_no_frame_list():
    req = request(5, frames=('',))
    meta = type(IsPathValid.Request)
    assert path_reader._round_trip(meta, req).frames is None
    assert path_reader.path_request(req.path).frames is None


def test_another_type_is_not_read_fast():
    from nav_msgs.srv import GetPlan
    assert path_reader.fast_type(GetPlan) is None


def test_a_path_longer_than_the_cap_is_refused_before_it_is_read(monkeypatch):
    monkeypatch.setattr(path_reader, 'MAX_POSES', 5)
    req = request(6)
    meta = type(IsPathValid.Request)
    meta.__import_type_support__()
    for got in (path_reader._round_trip(meta, req), path_reader.path_request(req.path)):
        assert '6 poses, more than 5' in got.error and len(got.positions) == 0
    assert not path_reader._round_trip(meta, request(5)).error
