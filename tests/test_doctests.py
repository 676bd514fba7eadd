"""Docstring examples run as tests, so they cannot drift from the code."""

import doctest
import importlib

import pytest

MODULES = ["tvsmc.forcing.time_varying", "tvsmc.forcing.exponential", "tvsmc.control.gsmc", "tvsmc.plants.two_link",
           "tvsmc.trajectories"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    failed, attempted = doctest.testmod(mod, optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert failed == 0
    assert attempted > 0
