"""
``python -m aco_planner building``: a synthetic building scan, and how fast the planner takes it.

The scan: a 12.8 x 14 x 3.4 m storey of four rooms, as an OctoMap of 5 cm cells would hold
it after a scanner went through the rooms: the floor, the ceiling (a tenth of it seen), the
inner faces of the outer walls, two inner walls 0.1 m thick with two doors (0.9 x 2.1 m)
each, and furniture (a table and a shelf per room) as surfaces; about 230,000 occupied cells,
the free space of the rooms known as free.  It is written as ``building.bt`` (free cells
included, so that ``--unknown-is-occupied`` has a meaning).

Then it measures, with the planning resolution 0.2 m and the robot radius 0.2 m, between a
point of one room and a point of the diagonally opposite one (10.97 m apart):

* ``plan --world building.bt`` in a fresh process: the wall time of the whole command, and the
  load and plan times it reports;
* the node, in process, fed the cells as a ``PointCloud2`` on ``occupied_cells``: the time
  from the cloud's callback to the first GetPlan answer, then the time a second cloud with
  1 % of the cells changed (moved furniture) takes to be taken in and answered, and a third
  with a box added far from the route (its cached graph is kept);
* fresh nodes fed the ``.bt`` as octomap_server publishes it: the centres of its leaves
  (``octomap_point_cloud_centers``, pruned leaves included) and one CUBE_LIST per leaf size
  (``occupied_cells_vis_array``); the path must be the one planned on the cells.
"""

import argparse
import json
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

from ..core.params import PlannerConfig

CELL = 0.05                                        # [m] OctoMap resolution
SIZE = (12.8, 14.0, 3.4)                           # [m]
START = (2.0, 2.0, 1.0)
GOAL = (10.0, 9.5, 1.2)
RESOLUTION, RADIUS = 0.2, 0.2                      # [m] planning grid, robot


def _box_surface(lo, hi):
    """Return the cell indices on the surface of the index box lo..hi (inclusive)."""
    g = np.indices(np.asarray(hi) - lo + 1).reshape(3, -1).T + lo
    on = np.any((g == lo) | (g == hi), axis=1)
    return g[on]


def building_cells(seed: int = 0):
    """Return (occupied cell centres, free cell centres) [m] of the synthetic scan."""
    rng = np.random.default_rng(seed)
    n = np.round(np.asarray(SIZE) / CELL).astype(int)             # 256 x 280 x 68
    occ = np.zeros(n, dtype=bool)
    occ[:, :, 0] = True                                            # floor
    occ[:, :, -1] = rng.random((n[0], n[1])) < 0.1                 # ceiling, a tenth seen
    for face in (np.s_[0, :, 1:-1], np.s_[-1, :, 1:-1], np.s_[:, 0, 1:-1], np.s_[:, -1, 1:-1]):
        occ[face] = True                                           # outer walls, inner faces
    xi, yj = n[0] // 2, int(round(7.0 / CELL))                     # inner walls at x 6.4, y 7
    occ[xi - 1:xi + 1, 1:-1, 1:-1] = True
    occ[1:-1, yj - 1:yj + 1, 1:-1] = True
    door_h = int(round(2.1 / CELL))
    for a, b in ((3.0, 3.9), (10.0, 10.9)):                        # doors in the x = 6.4 wall
        occ[xi - 1:xi + 1, int(a / CELL):int(b / CELL), 1:door_h] = False
    for a, b in ((2.5, 3.4), (9.0, 9.9)):                          # doors in the y = 7 wall
        occ[int(a / CELL):int(b / CELL), yj - 1:yj + 1, 1:door_h] = False
    rooms = [(0.3, 0.3), (6.7, 0.3), (0.3, 7.3), (6.7, 7.3)]
    for ox, oy in rooms:                                           # a table and a shelf
        for lo, hi in (((ox + 2.6, oy + 3.6, 0.05), (ox + 4.2, oy + 4.4, 0.75)),
                       ((ox + 0.1, oy + 5.0, 0.05), (ox + 0.5, oy + 6.2, 1.8))):
            a = np.round(np.asarray(lo) / CELL).astype(int)
            b = np.round(np.asarray(hi) / CELL).astype(int)
            s = _box_surface(a, b)
            occ[tuple(s.T)] = True
    idx = np.argwhere(occ)
    inside = np.zeros_like(occ)
    inside[1:-1, 1:-1, 1:-1] = True
    free = np.argwhere(inside & ~occ)
    return (idx + 0.5) * CELL, (free + 0.5) * CELL


def moved_furniture(cells, seed: int = 1, share: float = 0.01):
    """Return ``cells`` with about ``share`` of them changed: some dropped, as many added."""
    rng = np.random.default_rng(seed)
    k = int(share * len(cells) / 2)
    keep = np.ones(len(cells), dtype=bool)
    keep[rng.choice(len(cells), k, replace=False)] = False
    # a new box of about k surface cells in the first room
    side = max(int(np.sqrt(k / 6)), 2)
    lo = np.array([180, 60, 1])                    # in the second room, on its floor
    new = (_box_surface(lo, lo + side) + 0.5) * CELL
    return np.vstack([cells[keep], new[:k]])


def _fresh_plan(bt: Path, params=()):
    cmd = [sys.executable, '-m', 'aco_planner', 'plan', '--world', str(bt), '--resolution',
           str(RESOLUTION), '--robot-radius', str(RADIUS), '--start', *map(str, START),
           '--goal', *map(str, GOAL), '--json']
    for name, value in params:
        cmd += [f"--{name.replace('_', '-')}", str(value)]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                         cwd=str(Path(__file__).resolve().parents[2]))
    wall = time.perf_counter() - t0
    res = json.loads(out.stdout)
    return wall, res


def octomap_server_messages(bt: Path):
    """
    Return the ``.bt`` as octomap_server publishes it: (leaf centres, leaves per size, markers).

    The centres are ``octomap_point_cloud_centers`` (one point per occupied leaf, a pruned
    leaf included), the MarkerArray is ``occupied_cells_vis_array`` (one CUBE_LIST per leaf
    size).
    """
    import octomap
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray
    tree = octomap.OcTree(CELL)
    if not tree.readBinary(str(bt).encode()):
        raise OSError(f'{bt}: not read')
    by_size = {}
    for leaf in tree.begin_leafs():
        if tree.isNodeOccupied(leaf):
            by_size.setdefault(round(float(leaf.getSize()), 9), []).append(leaf.getCoordinate())
    markers = MarkerArray()
    for i, (size, pts) in enumerate(sorted(by_size.items())):
        m = Marker(ns='occupied_cells_vis_array', id=i, type=Marker.CUBE_LIST,
                   action=Marker.ADD)
        m.header.frame_id = 'map'
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = size
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in pts]
        markers.markers.append(m)
    centres = np.concatenate([np.asarray(v, dtype=float) for _, v in sorted(by_size.items())])
    return centres, {size: len(v) for size, v in sorted(by_size.items())}, markers


def _topic_node(ctx, params=()):
    """Return a node waiting for a topic world of the scan's volume, resolution and radius."""
    from rclpy.parameter import Parameter
    from ..ros.node import AcoPlannerNode
    return AcoPlannerNode(context=ctx, parameter_overrides=[
        Parameter('world_file', value=''), Parameter('replan_period', value=0.0),
        Parameter('bounds_min', value=[0.0, 0.0, 0.0]), Parameter('bounds_max', value=list(SIZE)),
        Parameter('resolution', value=RESOLUTION), Parameter('robot_radius', value=RADIUS),
        Parameter('cell_size', value=CELL)] + [Parameter(k, value=v) for k, v in params])


def _node_times(cells, bt=None, params=()):
    """Feed the node the cells as a cloud, plan, then a changed cloud; return the times."""
    import rclpy
    from rclpy.context import Context
    from nav_msgs.srv import GetPlan
    from ..ros.conversions import points_to_cloud
    from ..ros.ros_client import use_ros_env
    use_ros_env()
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = _topic_node(ctx, params)
        first = points_to_cloud(cells, 'map')
        second = points_to_cloud(moved_furniture(cells), 'map')
        req = GetPlan.Request()
        req.start.header.frame_id = req.goal.header.frame_id = 'map'
        (req.start.pose.position.x, req.start.pose.position.y,
         req.start.pose.position.z) = START
        req.goal.pose.position.x, req.goal.pose.position.y, req.goal.pose.position.z = GOAL
        req.goal.pose.orientation.w = 1.0
        t0 = time.perf_counter()
        node.on_cloud(first)
        taken = time.perf_counter() - t0
        res = node.make_plan(req, GetPlan.Response())
        answered = time.perf_counter() - t0
        rev = node.world_revision
        t1 = time.perf_counter()
        node.on_cloud(second)
        second_taken = time.perf_counter() - t1
        assert node.world_revision == rev + 1
        res2 = node.make_plan(req, GetPlan.Response())
        replanned = time.perf_counter() - t1
        # a third: a box of cells put in the far corner of the second room, away from the
        # route's region: the cached graph is kept
        corner = (_box_surface(np.array([246, 4, 1]), np.array([252, 10, 8])) + 0.5) * CELL
        third = points_to_cloud(np.vstack([moved_furniture(cells), corner]), 'map')
        t2 = time.perf_counter()
        node.on_cloud(third)
        third_taken = time.perf_counter() - t2
        res3 = node.make_plan(req, GetPlan.Response())
        third_answered = time.perf_counter() - t2
        kept = len(node.planner().cached_graphs())
        node.flush()
        node.destroy_node()
        out = {'first_cloud_taken_s': taken, 'first_answer_s': answered,
               'first_poses': len(res.plan.poses), 'second_cloud_taken_s': second_taken,
               'second_answer_s': replanned, 'second_poses': len(res2.plan.poses),
               'third_cloud_taken_s': third_taken, 'third_answer_s': third_answered,
               'third_poses': len(res3.plan.poses), 'third_graphs_kept': kept}
        if bt is not None:
            out.update(_octomap_server_times(ctx, bt, req, params))
        return out
    finally:
        rclpy.try_shutdown(context=ctx)


def _octomap_server_times(ctx, bt, req, params=()):
    """Feed fresh nodes the .bt as octomap_server's cloud and its markers; time the answers."""
    from nav_msgs.srv import GetPlan
    from ..ros.conversions import path_points, points_to_cloud
    centres, per_size, markers = octomap_server_messages(bt)
    out = {'octomap_leaves': {f'{size:g}': n for size, n in per_size.items()}}
    for name, feed in (('cloud', lambda node: node.on_cloud(points_to_cloud(centres, 'map'))),
                       ('markers', lambda node: node.on_markers(markers))):
        node = _topic_node(ctx, params)
        t0 = time.perf_counter()
        feed(node)
        taken = time.perf_counter() - t0
        res = node.make_plan(req, GetPlan.Response())
        answered = time.perf_counter() - t0
        pts = path_points(res.plan) if res.plan.poses else np.zeros((0, 3))
        out[f'octomap_{name}_taken_s'] = taken
        out[f'octomap_{name}_answer_s'] = answered
        out[f'octomap_{name}_length'] = (float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
                                         if len(pts) else None)
        node.flush()
        node.destroy_node()
    return out


def _stream_times(cells, seconds, clients, period=1.0, params=()):
    """
    Measure the node on a changing scan: a cloud every ``period`` s, GetPlan from ``clients``.

    Cloud k is the scan with about 1 % of its cells changed (:func:`moved_furniture` with seed
    k, so consecutive clouds differ by about 1 %), handed to the node's callback in a thread
    of its own, as an executor would; every client calls GetPlan again as soon as it has an
    answer.  Every path is checked against the clouds of the revisions before and after its
    call (it must be clear of one of them, with the robot radius).  Returns the figures.
    """
    import threading
    import rclpy
    from rclpy.context import Context
    from nav_msgs.srv import GetPlan
    from ..core.collision.voxelgrid import VoxelGrid
    from ..ros.conversions import points_to_cloud
    from ..ros.ros_client import use_ros_env
    use_ros_env()
    n_clouds = int(np.ceil(seconds / period)) + 1
    scans = [cells] + [moved_furniture(cells, seed=k) for k in range(1, n_clouds)]
    msgs = [points_to_cloud(c, 'map') for c in scans]
    grids = [VoxelGrid.from_centers(c, CELL) for c in scans]
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = _topic_node(ctx, params)
        node.on_cloud(msgs[0])
        scan_of = {node.world_revision: 0}
        stop = threading.Event()
        taken = []

        def feed():
            t0 = time.perf_counter()
            for k in range(1, n_clouds):
                if stop.wait(max(t0 + k * period - time.perf_counter(), 0.0)):
                    return
                t = time.perf_counter()
                node.on_cloud(msgs[k])
                taken.append(time.perf_counter() - t)
                scan_of[node.world_revision] = k

        rows, lock = [], threading.Lock()

        def client():
            req = GetPlan.Request()
            req.start.header.frame_id = req.goal.header.frame_id = 'map'
            (req.start.pose.position.x, req.start.pose.position.y,
             req.start.pose.position.z) = START
            (req.goal.pose.position.x, req.goal.pose.position.y,
             req.goal.pose.position.z) = GOAL
            req.goal.pose.orientation.w = 1.0
            while not stop.is_set():
                before = node.world_revision
                t = time.perf_counter()
                res = node.make_plan(req, GetPlan.Response())
                dt = time.perf_counter() - t
                after = node.world_revision
                pts = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                                for p in res.plan.poses])
                clear = None
                if len(pts) > 1:
                    clear = any(bool(grids[scan_of[r]].segments_free(pts[:-1], pts[1:],
                                                                     RADIUS).all())
                                for r in {before, after} if r in scan_of)
                with lock:
                    rows.append((dt, len(pts) > 1, clear, before != after))

        feeder = threading.Thread(target=feed)
        workers = [threading.Thread(target=client) for _ in range(clients)]
        feeder.start()
        for w in workers:
            w.start()
        time.sleep(seconds)
        stop.set()
        feeder.join()
        for w in workers:
            w.join()
        node.flush()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    times = np.array([r[0] for r in rows])
    return {'stream_seconds': seconds, 'stream_clients': clients, 'stream_clouds': len(taken) + 1,
            'stream_plans': len(rows), 'stream_paths': sum(r[1] for r in rows),
            'stream_paths_clear': sum(bool(r[2]) for r in rows),
            'stream_plan_s': {'median': float(np.median(times)),
                              'p95': float(np.percentile(times, 95)), 'max': float(times.max())},
            'stream_cloud_taken_s': {'median': float(np.median(taken)) if taken else None,
                                     'max': float(max(taken)) if taken else None}}


def main(argv=None) -> int:
    """Entry point of ``python -m aco_planner building``."""
    parser = argparse.ArgumentParser(prog='aco_planner building',
                                     description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--out', default='out/building', help='output directory')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--no-node', action='store_true', help='skip the node measurement')
    parser.add_argument('--json', action='store_true', help='print the figures as JSON')
    parser.add_argument('--stream', type=float, default=0.0, metavar='SECONDS',
                        help='only the node on a changing scan: a cloud a second with 1 %% of '
                             'its cells changed, GetPlan continuously, for SECONDS')
    parser.add_argument('--clients', type=int, default=1,
                        help='--stream: client threads calling GetPlan (default 1)')
    parser.add_argument('--param', action='append', default=[], metavar='NAME=VALUE',
                        help='a planner parameter other than its default, for the plans of '
                             'the command and of the node (repeatable), e.g. clearance=0.2')
    args = parser.parse_args(argv)
    from .movingai import param_option
    try:
        params = [param_option(p) for p in args.param]
        PlannerConfig(**dict(params))
    except (TypeError, ValueError) as exc:
        parser.error(str(exc))
    if args.stream > 0:
        cells, _ = building_cells(args.seed)
        figures = _stream_times(cells, args.stream, max(args.clients, 1), params=params)
        if args.json:
            print(json.dumps(figures))
        else:
            p, c = figures['stream_plan_s'], figures['stream_cloud_taken_s']
            print(f"{figures['stream_clouds']} clouds ({len(cells)} cells, 1 % changed each) "
                  f"in {args.stream:g} s, {figures['stream_clients']} client(s): "
                  f"{figures['stream_plans']} plans, {figures['stream_paths']} paths, "
                  f"{figures['stream_paths_clear']} clear of their world; plan median "
                  f"{p['median']:.3f} s, p95 {p['p95']:.3f}, max {p['max']:.3f}; cloud taken "
                  f"median {c['median']:.3f} s, max {c['max']:.3f}")
        return 0 if figures['stream_paths_clear'] == figures['stream_plans'] else 1
    from ..core.world.mapfiles import save_octomap
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cells, free = building_cells(args.seed)
    bt = out / 'building.bt'
    save_octomap(cells, CELL, bt, free=free)
    wall, res = _fresh_plan(bt, params)
    figures = {'occupied_cells': len(cells), 'bt_bytes': bt.stat().st_size,
               'fresh_process_wall_s': wall, 'status': res['status'],
               'length': res['length'], 'optimum': res['optimum'],
               'layering': res['layering'], 'planning_time_s': res['planning_time_s'],
               'phase_times_s': res['phase_times_s'], 'region_points': res['region_points']}
    if not args.no_node:
        figures.update(_node_times(cells, bt, params))
    (out / 'building.json').write_text(json.dumps(figures, indent=1))
    if args.json:
        print(json.dumps(figures))
        return 0
    print(f'synthetic scan: {len(cells)} occupied {CELL} m cells in {SIZE[0]} x {SIZE[1]} x '
          f"{SIZE[2]} m, written as {bt} ({figures['bt_bytes']} bytes)")
    print(f'plan --world {bt.name} --resolution {RESOLUTION} --robot-radius {RADIUS}, fresh '
          f"process: {wall:.2f} s wall ({res['status']}, {res['layering']}, "
          f"{res['length']:.3f} m, exact optimum {res['optimum']:.3f} m; planning "
          f"{res['planning_time_s']:.2f} s of it)")
    if not args.no_node:
        print(f"node, cloud of {len(cells)} cells: taken in {figures['first_cloud_taken_s']:.3f}"
              f" s, first GetPlan answered {figures['first_answer_s']:.3f} s after the cloud "
              f"({figures['first_poses']} poses)")
        print('second cloud, 1 % of the cells changed: taken in '
              f"{figures['second_cloud_taken_s']:.3f} s, answered "
              f"{figures['second_answer_s']:.3f} s after it")
        print('third cloud, a box added in a far corner: taken in '
              f"{figures['third_cloud_taken_s']:.3f} s, answered "
              f"{figures['third_answer_s']:.3f} s after it "
              f"({figures['third_graphs_kept']} cached graph kept)")
        leaves = ', '.join(f'{n} of {size} m' for size, n in figures['octomap_leaves'].items())
        for name, what in (('cloud', 'octomap_point_cloud_centers'),
                           ('markers', 'occupied_cells_vis_array')):
            length = figures[f'octomap_{name}_length']
            print(f'the .bt as octomap_server publishes it ({leaves} leaves), {what}: taken in '
                  f"{figures[f'octomap_{name}_taken_s']:.3f} s, answered "
                  f"{figures[f'octomap_{name}_answer_s']:.3f} s after it, "
                  + (f'{length:.3f} m' if length else 'no path'))
    return 0 if res['status'] in ('EXACT', 'TIMEOUT') and res['length'] else 1
