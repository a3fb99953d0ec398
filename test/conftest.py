"""Shared fixtures: the bundled world files."""

from pathlib import Path

import pytest

WORLDS = Path(__file__).resolve().parent.parent / 'config' / 'worlds'


@pytest.fixture
def world_path():
    """Return the path of a bundled world by name."""
    def get(name):
        return WORLDS / f'{name}.yaml'
    return get
