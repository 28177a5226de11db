"""Test-wide settings: an isolated ROS domain and cache per test session.

Every pytest session picks its own ROS_DOMAIN_ID before rclpy is imported, so
concurrent sessions (and a cell an operator runs) never see each other's nodes;
the nodes the tests start as separate processes inherit it.
"""

import os
import random
import tempfile

import pytest

os.environ['ROS_DOMAIN_ID'] = os.environ.get('FOLDING_TEST_DOMAIN_ID') or str(random.randint(1, 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('MPLBACKEND', 'Agg')
# Trajectory library and h_m curve caches of this session only: a test never
# answers from a file an earlier run (or an operator) left behind.
os.environ['FOLDING_CELL_CACHE'] = tempfile.mkdtemp(prefix='folding-cell-test-cache-')


def pytest_configure(config):
    config.addinivalue_line('markers', 'slow: long-running test (runs in CI; skip locally with -m "not slow")')
    config.addinivalue_line('markers', 'ros: starts ROS 2 nodes as separate processes over DDS')


@pytest.fixture(scope='session')
def ros_domain_id():
    return int(os.environ['ROS_DOMAIN_ID'])


@pytest.fixture(scope='session')
def config():
    """The cell's YAML (config/cell.yaml), read once for the executor tests."""
    from folding_executor.cell import load_cell_config

    return load_cell_config()


@pytest.fixture(scope='session')
def cell(config):
    """The composed dual-arm cell (Pinocchio model and URDF) of ``config``."""
    from folding_executor.cell import build_cell

    return build_cell(config)
