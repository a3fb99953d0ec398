"""Shared fixtures (the bundled world files), the ROS environment, the order of the tests."""

import os

from paths import WORLDS
import pytest


@pytest.fixture
def world_path():
    """Return the path of a bundled world by name."""
    def get(name):
        return WORLDS / f'{name}.yaml'
    return get


def _ros_environment():
    """Keep DDS discovery on this machine and away from other test runs."""
    import random
    import sys
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(100, 199)))
    # loopback UDP, not Fast DDS's shared memory: the tests kill node processes, and a peer
    # killed while it held a shared-memory port's lock was seen to block a client's destroy
    # for good, inside the middleware and with the GIL held (no Python-level timeout helps)
    os.environ.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')


_ros_environment()


def pytest_sessionstart(session):
    """Compile the planner's loops once, before any test's time limit starts counting."""
    from aco_planner.core.warmup import warm_up
    warm_up()


def pytest_collection_modifyitems(session, config, items):
    """
    Run the linters first.

    flake8 checks files in a pool of forked processes, and a fork of a process whose DDS
    threads are running (any test that started a node in-process) can deadlock.
    """
    items.sort(key=lambda item: item.get_closest_marker('linter') is None)
