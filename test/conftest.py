"""Test-wide settings: the cell's pytest plugin, and what only this project's tests use.

``folding_cell.testing`` isolates the session (a private ROS domain held for the
session, localhost discovery, a cache of its own) before any test module is
imported, and gives the fixtures that bring the cell up on the fake hardware;
the nodes the tests start as separate processes inherit the session's
environment.
"""

import os

import pytest

from folding_workcell.cell import build_cell, load_cell_config

pytest_plugins = ['folding_cell.testing']

# Figures drawn by the tests go to files, never to a window.
os.environ.setdefault('MPLBACKEND', 'Agg')


# The modules that take longest, longest first, each with its time in a one-process
# run of `make test` (pytest --durations, idle machine, 2e5a268; the README's
# "Development" gives the whole list). pytest-xdist hands modules to its workers in
# the order collected: these go first, so that no worker is left with a long one
# while the other has finished.
LONGEST_MODULES = (
    'test_closed_loop_ros.py',  # 310 s: five 35 s folds of the 1 m strip, the in-fold tables 80 s
    'test_reliability_soak.py',  # 185 s: 25 folds in a row
    'test_reliability_faults.py',  # 75 s
    'test_bag_fold_outcome.py',  # 55 s: folds, then their bags
    'test_fold_any_material.py',  # 50 s: a fold of the 1 m strip
    'test_command_stop.py',  # 45 s: nine commands stopped by signals
    'test_in_fold.py',  # 40 s
    'test_hysteresis.py',  # 35 s
    'test_bag_fold_recorder.py',  # 30 s
    'test_service_load.py',  # 28 s
)


def pytest_configure(config):
    config.addinivalue_line('markers', 'slow: long-running test (runs in CI; skip locally with -m "not slow")')


def pytest_collection_modifyitems(items):
    """The longest modules first (LONGEST_MODULES), the others in their order."""
    rank = {name: position for position, name in enumerate(LONGEST_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@pytest.fixture(scope='session')
def config():
    """The cell's YAML (config/cell.yaml), read once for the executor tests."""
    return load_cell_config()


@pytest.fixture(scope='session')
def cell(config):
    """The composed dual-arm cell (Pinocchio model and URDF) of ``config``."""
    return build_cell(config)
