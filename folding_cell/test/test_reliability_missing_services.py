"""A cell without its planner and estimator: a fold fails fast, naming the
missing service and its node, and nothing moves (real DDS, separate processes)."""

import time

import pytest

from fold_helpers import TWIN, FoldProbe, short_goal
from ros_helpers import start_nodes

pytestmark = pytest.mark.ros

# A hang guard, not a speed requirement: the executor gives up after its
# service_wait (2 s); the figure is printed.
HANG_GUARD = 30.0


@pytest.fixture(scope='module')
def probe():
    import rclpy

    cell = start_nodes('fake_hardware', 'folding_executor', overrides=TWIN)
    rclpy.init()
    probe = FoldProbe('reliability_missing_probe', services=())
    yield probe
    probe.destroy()
    rclpy.shutdown()
    assert not cell.exited(), f'a node stopped: {cell.exited()}'
    cell.stop()


@pytest.mark.parametrize('goal, service, node', [
    (short_goal(eta_t=1e5), '/folding_planner/plan', 'folding_planner'),
    (short_goal(eta_t=0.0, h_m=0.02), '/material_estimator/estimate', 'material_estimator'),
])
def test_a_fold_fails_fast_naming_the_missing_service(probe, goal, service, node):
    from action_msgs.msg import GoalStatus
    from trajectory_msgs.msg import JointTrajectory

    published = []
    probe.node.create_subscription(JointTrajectory, '/dual_arm_controller/joint_trajectory',
                                   published.append, 10)
    sent = time.monotonic()
    status, result = probe.fold(goal, timeout=HANG_GUARD)
    print(f'\n{service} missing: goal answered after {time.monotonic() - sent:.2f} s: {result.message}')
    assert status == GoalStatus.STATUS_ABORTED
    assert service in result.message and f'is the {node} node running?' in result.message
    assert not published
