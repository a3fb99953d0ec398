"""
The Nav2 action definitions the node serves are Nav2's own (nav2_msgs, jazzy).

On the PyPI wheels they come from ``interfaces/nav2_msgs``, built by
``scripts/build_interfaces.sh``; on a system install from rosdep's nav2_msgs.  Either way a
client built on the other must talk to this node: the RIHS01 type hashes that DDS compares
(fields, names and types) and the error codes' values (constants are not in the hashes) must
be jazzy's.
"""

import json
from pathlib import Path
import subprocess
import sys

from paths import ROOT
import pytest

nav2 = pytest.importorskip('nav2_msgs.action', reason='nav2_msgs: source scripts/ros_env.sh')

# The RIHS01 hashes of nav2_msgs jazzy (rosidl 4.6.6 from Nav2's own jazzy .action files,
# navigation2 branch jazzy at f4108e5; ComputePathToPose's and both results' are also the
# ones a published jazzy build of nav2_msgs has in its generated type-description code).
# The *_Event services' hashes depend on service_msgs only through these.
JAZZY = {
    'ComputePathToPose':
        'RIHS01_b11d50c914791956069419b8f4ad441e3c66fcfbd9461f8e87110b77dc6febe9',
    'ComputePathToPose_Feedback':
        'RIHS01_65f211af92621424a97b9f54224f75c04e748d9b998115a39f6f03a684e01f1b',
    'ComputePathToPose_FeedbackMessage':
        'RIHS01_a086c8f040554ab5883b433bded128a1d1a732d21ca57596b7fdbe7ad2d0b64a',
    'ComputePathToPose_GetResult':
        'RIHS01_386ab12c2f62a441596ef1140b3beca654a957eaac87e769c10de01b0e28208f',
    'ComputePathToPose_GetResult_Request':
        'RIHS01_4b6daec66100272fa48786b26682982c6de4166bd2b1a061e47ccd9a6bd7bbb1',
    'ComputePathToPose_GetResult_Response':
        'RIHS01_f278e880ee5e06bc9498152d76991cc90096b0265f1b1e1234baf23f395ce1d5',
    'ComputePathToPose_Goal':
        'RIHS01_9b2a136db06950716ad4a46b9d01bb628703cad155650c0b8233fb6a2f2783fa',
    'ComputePathToPose_Result':
        'RIHS01_7178b0d4da2f4d4243f3b95db1051384e4fdd2226a14518f04547b13cdfa0253',
    'ComputePathToPose_SendGoal':
        'RIHS01_e800806a220935f225495784663dfdd78b509335309a5127ed1112f6ce6b9dbc',
    'ComputePathToPose_SendGoal_Request':
        'RIHS01_7febfe253154b28fa86ff7badebe59ddfb79829c86485903efd19884a73e178e',
    'ComputePathToPose_SendGoal_Response':
        'RIHS01_5bf8211084a19dc1b677915e75d6752a72c1e0cf0b2beede2f49c578b7865e35',
    'ComputePathThroughPoses':
        'RIHS01_bb3cde2342f7eadfe65ed4dff5253edc37e44ae14a3fcee77272d7fef552440c',
    'ComputePathThroughPoses_Feedback':
        'RIHS01_ee7ba8f81f423e6137f20fcb93da27e9bb7166b7b3c07fedd2bce0ef23b5ff38',
    'ComputePathThroughPoses_FeedbackMessage':
        'RIHS01_b04e85195fb2c41edab60868657632fa95d11e9ae69792ca2a1df9de4fbc5521',
    'ComputePathThroughPoses_GetResult':
        'RIHS01_86b86db67d57ff222084ff1ac42e5357fdf8597973b36000e15e01ad43a9fdf7',
    'ComputePathThroughPoses_GetResult_Request':
        'RIHS01_b44d1f4a9e53c39840aa68d6539c0bd06b63f63c4a60bd554d2edf86aec4de9a',
    'ComputePathThroughPoses_GetResult_Response':
        'RIHS01_70d89be6b071711328338621fab174401490b8f0e347d359866a3aec8c33a327',
    'ComputePathThroughPoses_Goal':
        'RIHS01_ef05acd91e1bfc92608d564d649d666d8bd7ff84fdea0b5a006a1172320d2bae',
    'ComputePathThroughPoses_Result':
        'RIHS01_9b1b12c2ed2f27b2a8e4a657b944180b3ce4cdb6798f4d0eefd9a5b739f233a6',
    'ComputePathThroughPoses_SendGoal':
        'RIHS01_6aac5f4ea44b023b4c4685ee022298a76e8a1671f27ab488adf2ac4efecfca9d',
    'ComputePathThroughPoses_SendGoal_Request':
        'RIHS01_dbdd127d3da1f01300f279d2484bf5a88d77cba10fceca88710bb0377efd1dc3',
    'ComputePathThroughPoses_SendGoal_Response':
        'RIHS01_c13064c3215ec29e84c0eda2f52e242423a7b92d713a9aa685746a2c598061ea',
}
# the error codes, by the action: Nav2 jazzy's values
CODES = ('NONE', 'UNKNOWN', 'INVALID_PLANNER', 'TF_ERROR', 'START_OUTSIDE_MAP',
         'GOAL_OUTSIDE_MAP', 'START_OCCUPIED', 'GOAL_OCCUPIED', 'TIMEOUT', 'NO_VALID_PATH')


def described_hashes(action):
    """Return {type name: RIHS01 hash} of the installed type description of ``action``."""
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory('nav2_msgs'))
    data = json.loads((share / 'action' / f'{action}.json').read_text())
    return {h['type_name'].split('/')[-1]: h['hash_string'] for h in data['type_hashes']
            if h['type_name'].startswith('nav2_msgs/')}


@pytest.mark.parametrize('action', ['ComputePathToPose', 'ComputePathThroughPoses'])
def test_type_hashes_are_nav2_jazzys(action):
    got = described_hashes(action)
    want = {k: v for k, v in JAZZY.items() if k == action or k.startswith(action + '_')}
    assert len(want) == 11
    assert {k: got.get(k) for k in want} == want


def test_error_codes_are_nav2_jazzys():
    to_pose, through = nav2.ComputePathToPose.Result, nav2.ComputePathThroughPoses.Result
    assert [getattr(to_pose, c) for c in CODES] == [0] + list(range(200, 209))
    assert [getattr(through, c) for c in CODES] == [0] + list(range(300, 309))
    assert through.NO_VIAPOINTS_GIVEN == 309
    assert not hasattr(to_pose, 'NO_VIAPOINTS_GIVEN')


def colcon_list(path):
    colcon = Path(sys.executable).parent / 'colcon'
    out = subprocess.run([str(colcon), 'list', '--names-only', '--base-paths', str(path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_a_workspace_with_this_package_builds_no_second_nav2_msgs():
    """Colcon finds aco_planner in the repository, and no package under interfaces/."""
    assert colcon_list(ROOT) == ['aco_planner']
    assert (ROOT / 'interfaces' / 'nav2_msgs' / 'package.xml').is_file()
    assert colcon_list(ROOT / 'interfaces') == []           # interfaces/COLCON_IGNORE
