"""Every docstring example of the core runs and prints what it shows."""

import doctest
import importlib

from paths import ROOT
import pytest

CORE = sorted(p.stem for p in (ROOT / 'aco_planner' / 'core')
              .glob('*.py') if p.stem != '__init__')


@pytest.mark.parametrize('name', CORE)
def test_docstring_examples(name):
    module = importlib.import_module(f'aco_planner.core.{name}')
    failed, _ = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert failed == 0
