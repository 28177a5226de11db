"""Faults during a fold, over real DDS against the whole cell (separate
processes): one fold at a time, a paused arm controller (stale /joint_states),
arms slower than the plan (the pendant's speed override: path tolerance), and
the next fold working after each without restarting anything. Every fold here
is recorded (record_bags), so the bag per fold is checked on the way."""

import os
import signal
import time

import pytest

from fold_helpers import TWIN, FoldProbe, short_goal, spin_until
from ros_helpers import start_nodes

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def bag_dir(tmp_path_factory):
    return str(tmp_path_factory.mktemp('bags'))


@pytest.fixture(scope='module')
def cell(bag_dir):
    processes = start_nodes(
        'fake_hardware', 'folding_planner', 'folding_executor',
        overrides={**TWIN, 'folding_executor': [('record_bags', 'true'), ('bag_dir', bag_dir)]})
    yield processes
    assert not processes.exited(), f'a node stopped during the tests: {processes.exited()}'
    processes.stop()


@pytest.fixture(scope='module')
def probe(cell):
    import rclpy

    rclpy.init()
    probe = FoldProbe('reliability_faults_probe')
    yield probe
    probe.destroy()
    rclpy.shutdown()


def succeeded(probe, goal=None):
    from action_msgs.msg import GoalStatus

    status, result = probe.fold(goal or short_goal())
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    return result


def send_and_wait_for_phase(probe, phase):
    phases = []
    handle = probe.send(short_goal(), phases)
    assert handle.accepted
    spin_until(probe.node, lambda: phase in phases, 60, f'phase {phase}')
    return handle


def test_a_fold_is_recorded_in_one_readable_bag(probe, bag_dir):
    from folding_recorder.mcap_bag import read_bag

    result = succeeded(probe)
    assert os.path.dirname(result.bag_path) == bag_dir
    bag = read_bag(result.bag_path)
    assert not bag.truncated
    bag.require_topics(['/joint_states', '/dual_arm_controller/joint_trajectory'])
    trajectories = [msg for _, msg in bag.decoded('/dual_arm_controller/joint_trajectory')]
    states = [msg for _, msg in bag.decoded('/joint_states')]
    # The fold's own trajectory (one point per timed sample, hundreds; a stop is an
    # empty trajectory), and joint states over its whole duration (100 Hz, 90 % kept).
    assert len(trajectories) == 1 and len(trajectories[0].points) > 100
    assert len(states) >= 90 * result.duration


def test_a_second_goal_while_one_runs_is_rejected(probe):
    from action_msgs.msg import GoalStatus

    first = send_and_wait_for_phase(probe, 'approach')
    second = probe.send(short_goal())
    assert not second.accepted
    status, result = probe.result(first)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message


def test_a_paused_arm_controller_aborts_the_fold_and_the_next_one_works(probe, cell, bag_dir):
    from action_msgs.msg import GoalStatus

    handle = send_and_wait_for_phase(probe, 'forward')
    hardware = cell.processes['fake_hardware'].pid
    os.kill(hardware, signal.SIGSTOP)
    stopped = time.monotonic()
    try:
        status, result = probe.result(handle, timeout=30)
        latency = time.monotonic() - stopped
    finally:
        os.kill(hardware, signal.SIGCONT)
    print(f'\nabort latency on stale /joint_states (SIGSTOP to result, joint_state_timeout 1 s): '
          f'{latency:.2f} s')
    assert status == GoalStatus.STATUS_ABORTED
    assert '/joint_states stale' in result.message and 'arms stopped' in result.message
    # The aborted fold's bag is closed and returned too.
    assert os.path.dirname(result.bag_path) == bag_dir
    succeeded(probe)


def set_parameter(node, name, value):
    """Set a float parameter of fake_hardware as ``ros2 param set`` does."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from ros_helpers import call

    client = node.create_client(SetParameters, '/fake_hardware/set_parameters')
    assert client.wait_for_service(timeout_sec=10)
    try:
        response = call(node, client, SetParameters.Request(parameters=[Parameter(
            name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))]))
    finally:
        node.destroy_client(client)
    return response.results[0]


def set_speed_scale(node, value):
    return set_parameter(node, 'speed_scale', value)


def test_the_speed_override_is_refused_out_of_range_and_other_parameters_at_run_time(probe):
    outcome = set_speed_scale(probe.node, 1.5)
    assert not outcome.successful and 'out of range' in outcome.reason
    outcome = set_parameter(probe.node, 'eta_m', 2e4)
    assert not outcome.successful and 'read at start only' in outcome.reason


def test_arms_slower_than_the_plan_abort_on_path_tolerance_and_the_next_fold_works(probe):
    from action_msgs.msg import GoalStatus

    assert set_speed_scale(probe.node, 0.5).successful
    try:
        status, result = probe.fold(short_goal())
    finally:
        assert set_speed_scale(probe.node, 1.0).successful
    assert status == GoalStatus.STATUS_ABORTED
    assert 'path tolerance exceeded' in result.message and 'rad from the planned trajectory' in result.message
    print(f'\nspeed_scale 0.5: {result.message}')
    succeeded(probe)
