"""Build script of the aco_planner ament_python package."""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'aco_planner'


def tree(directory):
    """Return data_files entries that install ``directory`` under share/aco_planner."""
    entries = {}
    for path in glob(os.path.join(directory, '**', '*'), recursive=True):
        if os.path.isfile(path):
            dest = os.path.join('share', package_name, os.path.dirname(path))
            entries.setdefault(dest, []).append(path)
    return sorted(entries.items())


setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ] + tree('config') + tree('msg_examples') + tree('launch') + tree('rviz'),
    install_requires=['setuptools', 'numpy', 'pyyaml', 'python-fcl', 'scipy', 'numba',
                      'octomap-python'],
    extras_require={'test': ['pytest', 'scikit-fuzzy'],
                    'bench': ['ompl', 'pathfinding3d', 'matplotlib']},
    zip_safe=True,
    maintainer='aco_planner developers',
    maintainer_email='aco_planner@example.com',
    description='3D path planning with fuzzy ant colony optimisation, as a ROS 2 node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'aco_planner = aco_planner.cli:main',
            'aco_planner_node = aco_planner.ros.entry:main',
        ],
    },
)
