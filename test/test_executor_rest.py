"""The posture a fold starts from (``joint_states.wait_for_rest``): the executor node in
this process (real rclpy), given joint states with chosen stamps (``on_joint_state``, what it does with each one it reads)
in the order a loaded machine delivers them."""

import dataclasses
import threading
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros

MOVED_JOINT = 'r1_wrist_3_joint'
# [rad] How far the arm is from its last posture at rest when the fold asks: 0.15 s of
# a 1 rad/s swing, what the controller refused in the failure of wait_for_rest's
# docstring ("point 0: average velocity 7.556", 7.556 rad/s x the 0.02 s first sample).
SWING = 0.15
STATE_PERIOD = 0.01  # [s] the fake hardware's 100 Hz joint states


@pytest.fixture
def executor():
    import rclpy

    from folding_executor.node import ExecutorNode

    rclpy.init()
    node = ExecutorNode()
    yield node
    node.destroy_node()
    rclpy.shutdown()


def joint_state(node, q, stamp, moving=0.0):
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import JointState

    velocity = np.zeros_like(q)
    velocity[list(node.cell.joint_names).index(MOVED_JOINT)] = moving
    nanoseconds = int(round(stamp * 1e9))
    msg = JointState(name=list(node.cell.joint_names), position=q.tolist(), velocity=velocity.tolist())
    msg.header.stamp = Time(sec=nanoseconds // 10**9, nanosec=nanoseconds % 10**9)
    return msg


def now(node):
    return node.get_clock().now().nanoseconds * 1e-9


def wait_for_rest(node):
    from folding_executor.joint_states import wait_for_rest

    return wait_for_rest(node.joint_states, node.statuses, node.io, node.params['execution_margin'],
                         node.params['service_wait'])


def test_a_fold_starts_from_a_posture_measured_after_it_began_not_from_an_older_one(executor):
    # The latest state received (just now) is of the arms at rest, but measured before
    # another commander started them; the states measured since then show them moving,
    # then stopped (by the executor) further on.
    node = executor
    before = node.cell.home.copy()
    moved = before.copy()
    moved[list(node.cell.joint_names).index(MOVED_JOINT)] += SWING
    node.on_joint_state(joint_state(node, before, now(node) - SWING))

    answered = threading.Event()

    def deliver_the_later_states():
        # Until the wait has answered, as a controller publishes: a fixed 0.2 s of states
        # ended before a wait held up on a loaded machine (fresh clone beside a busy core)
        # had sent its stop, and every state then predated the stop.
        time.sleep(5 * STATE_PERIOD)
        node.on_joint_state(joint_state(node, moved, now(node), moving=1.0))
        while not answered.wait(STATE_PERIOD):
            node.on_joint_state(joint_state(node, moved, now(node)))

    later = threading.Thread(target=deliver_the_later_states)
    later.start()
    try:
        q = wait_for_rest(node)
    finally:
        answered.set()
        later.join()
    np.testing.assert_allclose(q, moved, atol=1e-12)


def test_a_controller_whose_clock_is_behind_by_more_than_the_timeout_is_named(executor):
    from folding_executor.joint_states import FoldAborted

    node = executor
    timeout = node.params['joint_state_timeout']
    done = threading.Event()

    def deliver_states_stamped_behind():
        while not done.is_set():
            node.on_joint_state(joint_state(node, node.cell.home, now(node) - 2.0 * timeout))
            time.sleep(STATE_PERIOD)

    feeder = threading.Thread(target=deliver_states_stamped_behind)
    feeder.start()
    try:
        with pytest.raises(FoldAborted, match="no /joint_states measured after the fold began.*clock"):
            wait_for_rest(node)
    finally:
        done.set()
        feeder.join()


def test_after_its_stop_a_fold_starts_from_a_posture_measured_after_the_stop(executor):
    from folding_executor.joint_states import wait_for_rest as rest_posture

    # The arms are moving when the fold asks: the executor stops them. A state at rest
    # measured before the stop reached it and delivered late (a paused controller's
    # backlog) is of arms that went on; the posture is the one measured after the stop.
    node = executor
    before = node.cell.home.copy()
    stopped_at = before.copy()
    stopped_at[list(node.cell.joint_names).index(MOVED_JOINT)] += SWING
    stops = []
    send_stop = node.io.stop_arms

    def stop_arms():
        stops.append(now(node))
        send_stop()

    io = dataclasses.replace(node.io, stop_arms=stop_arms)

    def deliver_the_later_states():
        time.sleep(5 * STATE_PERIOD)
        node.on_joint_state(joint_state(node, before, now(node), moving=1.0))
        deadline = time.monotonic() + 10.0
        while not stops and time.monotonic() < deadline:
            time.sleep(STATE_PERIOD)
        node.on_joint_state(joint_state(node, before, stops[0] - STATE_PERIOD))
        time.sleep(10 * STATE_PERIOD)
        for _ in range(20):
            node.on_joint_state(joint_state(node, stopped_at, now(node)))
            time.sleep(STATE_PERIOD)

    later = threading.Thread(target=deliver_the_later_states)
    later.start()
    try:
        q = rest_posture(node.joint_states, node.statuses, io, node.params['execution_margin'],
                         node.params['service_wait'])
    finally:
        later.join()
    assert stops, 'the executor did not stop the moving arms'
    np.testing.assert_allclose(q, stopped_at, atol=1e-12)
