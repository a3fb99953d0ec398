"""
The launch file and the RViz config name what the package really installs and serves.

``launch`` and RViz are not on PyPI, so ``ros2 launch`` itself is not run here: the files are
parsed and every name in them is checked against the package.
"""

from pathlib import Path
import re
import xml.etree.ElementTree as ET

from aco_planner.core.params import NodeConfig, PlannerConfig, schema
import yaml

ROOT = Path(__file__).resolve().parent.parent
SHARE = re.compile(r'\$\(find-pkg-share aco_planner\)/(\S+)')


def console_scripts():
    text = (ROOT / 'setup.py').read_text()
    return dict(re.findall(r"'(\w+) = ([\w.]+:\w+)'", text))


def test_launch_file_starts_the_installed_node_with_real_parameters():
    root = ET.parse(ROOT / 'launch' / 'aco_planner.launch.xml').getroot()
    assert root.tag == 'launch'
    args = {a.get('name'): a.get('default') for a in root.findall('arg')}
    assert {'params_file', 'world_file'} <= set(args)
    node = next(n for n in root.findall('node') if n.get('pkg') == 'aco_planner')
    assert node.get('exec') in console_scripts()
    assert node.get('name') == 'aco_planner'
    # the params file named by default is the one setup.py installs, and it is the schema's
    rel = SHARE.match(args['params_file']).group(1)
    assert (ROOT / rel).is_file()
    params = yaml.safe_load((ROOT / rel).read_text())
    assert node.get('name') in params
    names = {n for cls in (PlannerConfig, NodeConfig) for n, *_ in schema(cls)}
    for p in node.findall('param'):
        if p.get('from') is not None:
            assert p.get('from') == '$(var params_file)'
        else:
            assert p.get('name') in names, p.get('name')
    assert args['world_file'] == NodeConfig().world_file


def test_rviz_config_shows_the_node_topics():
    cfg = yaml.safe_load((ROOT / 'rviz' / 'aco_planner.rviz').read_text())
    manager = cfg['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == NodeConfig().frame_id
    topics = {d['Class']: d['Topic']['Value'] for d in manager['Displays'] if 'Topic' in d}
    assert topics['rviz_default_plugins/Path'] == '/plan'
    assert topics['rviz_default_plugins/MarkerArray'] == '/aco_planner/markers'
    assert topics['rviz_default_plugins/Pose'] == '/goal_pose'
    goal_tool = next(t for t in manager['Tools'] if t['Class'] == 'rviz_default_plugins/SetGoal')
    assert goal_tool['Topic']['Value'] == '/goal_pose'
    # the launch file points RViz at this file
    launch = (ROOT / 'launch' / 'aco_planner.launch.xml').read_text()
    assert '$(find-pkg-share aco_planner)/rviz/aco_planner.rviz' in launch


def test_node_serves_the_topics_the_files_name():
    """The running node's own publishers, subscriptions and service, by their full names."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from aco_planner.ros.node import AcoPlannerNode
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = AcoPlannerNode(context=ctx, parameter_overrides=[
            Parameter('world_file', value=''), Parameter('replan_period', value=0.0)])
        try:
            pubs = {p.topic_name for p in node.publishers}
            subs = {s.topic_name for s in node.subscriptions}
            services = {name for name, _ in node.get_service_names_and_types_by_node(
                node.get_name(), node.get_namespace())}
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    assert {'/plan', '/aco_planner/markers', '/diagnostics', '/aco_planner/convergence'} <= pubs
    assert {'/goal_pose', '/start_pose', '/occupied_cells', '/obstacles', '/map'} <= subs
    assert '/aco_planner/make_plan' in services
