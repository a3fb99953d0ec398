"""
The launch file and the RViz config name what the package really installs and serves.

``launch`` and RViz are not on PyPI, so ``ros2 launch`` itself is not run here: the files are
parsed and every name in them is checked against the package.
"""

import re
import xml.etree.ElementTree as ET

from aco_planner.core.params import PlannerConfig, schema
from aco_planner.ros.node_config import NodeConfig
from paths import ROOT
import pytest
import yaml

SHARE = re.compile(r'\$\(find-pkg-share aco_planner\)/(\S+)')


def console_scripts():
    text = (ROOT / 'setup.py').read_text()
    return dict(re.findall(r"'(\w+) = ([\w.]+:\w+)'", text))


def test_launch_file_starts_the_installed_node_with_real_parameters():
    root = ET.parse(ROOT / 'launch' / 'aco_planner.launch.xml').getroot()
    assert root.tag == 'launch'
    args = {a.get('name'): a.get('default') for a in root.findall('arg')}
    assert {'params_file', 'world_file'} <= set(args)
    nodes = [n for n in root.iter('node') if n.get('pkg') == 'aco_planner']
    assert {n.get('exec') for n in nodes} <= set(console_scripts())
    assert {n.get('name') for n in nodes} == {'aco_planner'}
    node = nodes[-1]
    # the params file named by default is the one setup.py installs, and it is the schema's
    rel = SHARE.match(args['params_file']).group(1)
    assert (ROOT / rel).is_file()
    params = yaml.safe_load((ROOT / rel).read_text())
    assert node.get('name') in params
    names = {n for cls in (PlannerConfig, NodeConfig) for n, *_ in schema(cls)}
    for n in nodes:
        for p in n.findall('param'):
            if p.get('from') is not None:
                assert p.get('from') == '$(var params_file)'
            else:
                assert p.get('name') in names, p.get('name')


# what the launch file runs for each combination of its arguments: its conditions use only
# $(var NAME), $(equals A B) and $(not-equals A B), evaluated here as launch defines them
_SUBST = re.compile(r'\$\((var|equals|not-equals) ([^()]*)\)')


def _evaluate(text, values):
    while True:
        m = _SUBST.search(text)
        if m is None:
            return text
        kind, body = m.group(1), m.group(2).split()
        if kind == 'var':
            out = values[body[0]]
        else:
            same = body[0] == body[1]
            out = str(same if kind == 'equals' else not same).lower()
        text = text[:m.start()] + out + text[m.end():]


def would_run(**given):
    """Return [(pkg, {param name: value}, has params file)] that the launch file starts."""
    root = ET.parse(ROOT / 'launch' / 'aco_planner.launch.xml').getroot()
    values = {a.get('name'): a.get('default') for a in root.findall('arg')}
    values.update(given)
    started = []

    def holds(element):
        cond = element.get('if')
        return cond is None or _evaluate(cond, values) in ('true', '1')

    def visit(parent):
        for e in parent:
            if e.tag == 'group' and holds(e):
                visit(e)
            elif e.tag == 'node' and holds(e):
                params = {p.get('name'): _evaluate(p.get('value'), values)
                          for p in e.findall('param') if p.get('name')}
                started.append((e.get('pkg'), params,
                                any(p.get('from') for p in e.findall('param'))))
    visit(root)
    return started


@pytest.mark.parametrize('given, world', [
    ({}, None),                                      # the params file's world_file stands
    ({'world_file': 'one_box'}, 'one_box'),
    ({'world_file': "''"}, "''"),                    # no world: launch reads '' as empty
    ({'params_file': '/tmp/my.yaml'}, None),
    ({'params_file': '/tmp/my.yaml', 'world_file': '/maps/Complex.3dmap'},
     '/maps/Complex.3dmap'),
])
@pytest.mark.parametrize('managed', [None, 'true', 'false'])
@pytest.mark.parametrize('rviz', ['false', 'true'])
def test_what_the_launch_file_runs(given, world, rviz, managed):
    extra = {} if managed is None else {'managed': managed}
    started = would_run(rviz=rviz, **given, **extra)
    planners = [s for s in started if s[0] == 'aco_planner']
    assert len(planners) == 1                        # exactly one planner node
    _, params, from_file = planners[0]
    assert from_file
    assert params.get('world_file') == world          # set only when the argument is given
    assert params.get('managed') == managed           # the same for managed
    # RViz, when asked for, comes first: without rviz2 the launch stops before the planner
    assert [s[0] for s in started] == (['rviz2', 'aco_planner'] if rviz == 'true'
                                       else ['aco_planner'])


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
            services = {node.resolve_service_name(s.srv_name) for s in node.services}
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    assert {'/plan', '/aco_planner/markers', '/diagnostics', '/aco_planner/convergence'} <= pubs
    assert {'/goal_pose', '/start_pose', '/occupied_cells', '/obstacles', '/map'} <= subs
    assert '/aco_planner/make_plan' in services
