"""A pytest plugin: the cell on its fake hardware for a user's own integration tests.

Enable it in a ``conftest.py`` (or at the top of a test file)::

    pytest_plugins = ['folding_cell.testing']

or on the command line with ``pytest -p folding_cell.testing``.

The session: at start-up the plugin takes a private ROS domain (a free
``ROS_DOMAIN_ID`` of 1-100, held with a lock file until the session's process
ends, so concurrent sessions on one machine and an operator's cell on domain 0
never see each other's nodes; ``FOLDING_TEST_DOMAIN_ID=N`` asks for N), keeps
discovery on this machine (the cell's Fast DDS profile, as ``scripts/env.sh``
does) and gives the session a cache directory of its own (the trajectory
library and the h_m curve), removed at the end: a test never answers from a
file an earlier run or an operator left behind. The nodes, started as
separate processes, inherit all three. Under pytest-xdist every worker is a
session with a domain of its own, and the workers share the controller's cache.

The fixtures (module scope unless said otherwise):

``cell_nodes``
    the node names to start; default all four (``fake_hardware``,
    ``folding_planner``, ``material_estimator``, ``folding_executor``).
    Override it in a test module to start fewer.
``cell_parameters``
    ``{node: {parameter: value}}`` given to the nodes at start (``-p``);
    default none. Override it to set, e.g., the fake hardware's true material
    (``eta_m``) or its twin strip's length (``strip_length``).
``cell_processes``
    the running node processes (``folding_cli.bringup.CellProcesses``), one
    process per node over real DDS, the fake hardware being the mock arm: a
    joint trajectory controller that folds a digital twin of the strip.
    Guarantees at the module's end: no node stopped before it, every node
    exited with code 0 on SIGINT, and no process of any node (a worker
    included) is left running (checked in /proc; a leftover is killed and
    reported as an error).
``cell_client``
    a :class:`~folding_cell.client.CellClient` on the private domain, its
    servers discovered: ``plan()``, ``estimate()``, ``fold()`` / ``send()``
    (ExecuteFold), ``joint_states``, ``outcomes``.
``folding_cell`` (per test)
    the same client, in a known state for the test: every node still
    running, the fake hardware publishing joint states, the joint states and
    outcomes received so far forgotten. After the test, a fold it left
    running is cancelled and waited for, so the next test starts with the
    arms stopped and no goal active.
``strip_placement`` (per test)
    a new ``folding_interfaces/StripPlacement``: the cell's default placement
    (``config/cell.yaml``), as long as the fake hardware's twin strip when
    ``cell_parameters`` sets ``strip_length``. A test may change it freely.
``ros_domain_id`` (session)
    the session's ROS domain.

This module imports no test code of the project: it is product code, above
every node package.
"""

import fcntl
import os
import random
import shutil
import tempfile

import pytest
import rclpy

from folding_cli.fold_client import default_placement
from folding_common.paths import config_path
from folding_cell.client import (ESTIMATOR, PLANNER, CellClient, parameter_overrides, start_nodes,
                                 stop_and_check)
from folding_interfaces.msg import StripPlacement

# Domains a session may take: 0 is the operator's default, and 101 to 232 are
# left to other software on this host.
TEST_DOMAINS = range(1, 101)
NODES = ('fake_hardware', 'folding_planner', 'material_estimator', 'folding_executor')
# The cell's Fast DDS profile (UDP on the loopback interface, no shared memory; its
# comments say why), installed with the package's config/.
FASTDDS_PROFILE = config_path('fastdds_localhost_udp.xml')
# [s] How long a test waits for the fake hardware's first joint state.
FIRST_STATE_WAIT = 60.0
# The key of the controller's cache directory in an xdist worker's input.
WORKER_CACHE = 'folding_cell_cache'

_session = {}


def reserve_domain(requested):
    """The session's ROS domain: ``requested`` (FOLDING_TEST_DOMAIN_ID) or the first free
    one of TEST_DOMAINS in a random order, held with an exclusive lock on a file of
    the machine's temporary directory until the session's process ends (killed too).

    A random pick alone gives two concurrent sessions the same domain once in 100,
    and then one session's probe counts the other's subscriptions as its own.
    """
    candidates = [int(requested)] if requested else random.sample(TEST_DOMAINS, len(TEST_DOMAINS))
    for domain in candidates:
        lock = open(os.path.join(tempfile.gettempdir(), f'folding-cell-test-domain-{domain}.lock'), 'w')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        return domain, lock
    raise pytest.UsageError(f'ROS domain {requested} is taken by another test session'
                            if requested else 'every test ROS domain (1-100) is taken by another session')


def pytest_configure(config):
    """Isolate the session (the module docstring) before its tests run, so that every
    rclpy context and every node process of the session sees it: before any test module
    is imported when a conftest.py or ``-p`` names the plugin, while its module is
    collected when a test file does."""
    config.addinivalue_line('markers', 'ros: starts ROS 2 nodes as separate processes over DDS')
    if _session:
        return  # already isolated: the plugin named twice (conftest and -p)
    domain, lock = reserve_domain(os.environ.get('FOLDING_TEST_DOMAIN_ID'))
    _session.update(domain=domain, lock=lock)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    # scripts/env.sh's rule, for a session started without it: the cell's profile unless
    # a discovery range or a profile was chosen; a profile of the caller's with the
    # LOCALHOST range.
    if (not os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')
            and not os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') and os.path.exists(FASTDDS_PROFILE)):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = FASTDDS_PROFILE
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    shared = getattr(config, 'workerinput', {}).get(WORKER_CACHE)
    _session.update(cache=shared or tempfile.mkdtemp(prefix='folding-cell-test-cache-'), owns_cache=not shared)
    os.environ['FOLDING_CELL_CACHE'] = _session['cache']


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    """pytest-xdist: a worker shares the controller's cache (its entries are written
    under a temporary name and renamed, so concurrent writers are safe), so a table
    one worker built is not built again by the other; its domain is its own."""
    node.workerinput[WORKER_CACHE] = _session['cache']


def pytest_unconfigure(config):
    """Give the domain back and remove the session's cache (every node has stopped);
    an xdist worker leaves the shared cache to the controller."""
    if not _session:
        return
    if _session['owns_cache']:
        shutil.rmtree(_session['cache'], ignore_errors=True)
    _session['lock'].close()
    _session.clear()


@pytest.fixture(scope='session')
def ros_domain_id():
    """The session's private ROS domain (an int)."""
    return int(os.environ['ROS_DOMAIN_ID'])


@pytest.fixture(scope='module')
def cell_nodes():
    """Names of the nodes :func:`cell_processes` starts; override to start fewer."""
    return NODES


@pytest.fixture(scope='module')
def cell_parameters():
    """``{node: {parameter: value}}`` the nodes start with; override to set them."""
    return {}


@pytest.fixture(scope='module')
def cell_processes(cell_nodes, cell_parameters):
    """The cell's nodes, each a process, for the module; checked at its end: no node
    stopped early, every exit code 0, no process left running."""
    processes = start_nodes(*cell_nodes, overrides=cell_parameters)
    try:
        yield processes
    finally:
        exited = processes.exited()
        codes, leftovers = stop_and_check(processes)
    assert not exited, f'a node stopped before the end of the module: {exited}'
    assert all(code == 0 for code in codes.values()), f'a node did not stop cleanly: {codes}'
    assert not leftovers, f'processes left running after the stop: {leftovers}'


@pytest.fixture(scope='module')
def cell_client(cell_processes, cell_nodes):
    """A :class:`CellClient` of the running cell, its servers discovered. It uses rclpy's
    default context, initialised here unless the test module already did."""
    owner = not rclpy.ok()
    if owner:
        rclpy.init()
    try:
        services = [service for node, service in
                    (('folding_planner', PLANNER), ('material_estimator', ESTIMATOR)) if node in cell_nodes]
        client = CellClient('folding_cell_test_client', services=services,
                            action='folding_executor' in cell_nodes)
        if 'fake_hardware' in cell_nodes:
            client.wait_for_joint_state(FIRST_STATE_WAIT)
        try:
            yield client
        finally:
            client.destroy()
    finally:
        if owner:
            rclpy.shutdown()


@pytest.fixture
def folding_cell(cell_client, cell_processes, cell_nodes):
    """The cell's client, in a known state for this test (the module docstring); after
    it, no fold left running."""
    assert not cell_processes.exited(), f'a node has stopped: {cell_processes.exited()}'
    if 'fake_hardware' in cell_nodes:
        cell_client.wait_for_joint_state(FIRST_STATE_WAIT)
    cell_client.reset()
    yield cell_client
    cell_client.cancel_running()
    assert not cell_processes.exited(), f'a node stopped during the test: {cell_processes.exited()}'


@pytest.fixture
def strip_placement(cell_parameters):
    """A new StripPlacement for this test: the cell's default, of the twin strip's length."""
    placement = {name: float(value) for name, value in default_placement().items()}
    twin = dict(parameter_overrides(cell_parameters).get('fake_hardware', ()))
    if 'strip_length' in twin:
        placement['length'] = float(twin['strip_length'])
    return StripPlacement(**placement)
