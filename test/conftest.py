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


# The modules that take longest, longest first, each with its time (pytest --durations,
# summed per module, `make test` on two workers, 2e5a268 + the cache's build lock; the
# in-fold and closed-loop modules were one then, 343 s). pytest-xdist hands each worker
# one module and one to follow, then the next free worker the next, in this order
# (--no-loadscope-reorder: its own order is by the number of tests): the long ones
# first, so no worker is left with one while the others have finished.
LONGEST_MODULES = (
    'test_closed_loop_ros.py',  # ~190 s: four 35 s folds of the 1 m strip, the in-fold tables
    'test_reliability_soak.py',  # 186 s: 25 folds in a row
    'test_in_fold_ros.py',  # ~150 s: four folds' forward phases, the in-fold tables
    'test_in_fold.py',  # 87 s
    'test_reliability_faults.py',  # 67 s
    'test_fold_any_material.py',  # 56 s: a fold of the 1 m strip
    'test_hysteresis.py',  # 53 s
    'test_bag_fold_outcome.py',  # 53 s: folds, then their bags
    'test_fake_hardware_twin.py',  # 39 s
    'test_simulation.py',  # 32 s
    'test_command_stop.py',  # 31 s: nine commands stopped by signals
    'test_executor_ros.py',  # 28 s
)


def pytest_configure(config):
    config.addinivalue_line('markers', 'slow: long-running test (runs in CI; skip locally with -m "not slow")')
    config.addinivalue_line('markers', 'alone: measures what the machine gives the clients; '
                                       '`make test` runs it after the others, on its own')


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
