"""Replaying a fold's joint trajectory into a fresh fake cell reproduces its /joint_states.

A fake cell (the ``fake_hardware`` node, its own process) executes a joint
trajectory while a recorder process records the trajectory and
``/joint_states``. A second, fresh fake cell then gets only the trajectory,
replayed from the bag, and a second recorder records its ``/joint_states``.
Aligned in time where the motion is halfway, both joint paths must agree
within the interpolation error of sampling them at the joint-state rate.
"""

import signal
import time

import numpy as np
import pytest

from folding_cli.bringup import node_command
from folding_recorder.errors import BagError
from folding_recorder.mcap_bag import read_bag
from folding_recorder.report import joint_series
from test_bag_roundtrip import PROCESS_TIMEOUT, cli, reaped, spawn, stop  # noqa: F401 (fixture)

pytestmark = pytest.mark.ros

TRAJECTORY = '/dual_arm_controller/joint_trajectory'
MOVED = ('r1_shoulder_pan_joint', 'r2_elbow_joint')
SWEEP = 0.3       # [rad] each moved joint travels this far
MOTION_S = 2.0    # [s] over this long
POINTS = 20
# [rad] what sampling both runs at 100 Hz leaves of a piecewise-linear sweep:
# the interpolation error at the few corners of the commanded path.
TOLERANCE = 2e-3


@pytest.fixture
def probe():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('fake_cell_probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def spin_until(node, condition, timeout=PROCESS_TIMEOUT):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() >= deadline:
            return False
        node.executor.spin_once(timeout_sec=0.05)
    return True


def spin_for(node, seconds):
    """Keep the probe's subscriptions served while the cell moves."""
    spin_until(node, lambda: False, timeout=seconds)


def swept(states, start):
    """Whether the last joint state has the moved joints at the end of the sweep."""
    if not states:
        return False
    now = dict(zip(states[-1].name, states[-1].position))
    return all(now[joint] - start[joint] >= SWEEP - 1e-9 for joint in MOVED)


def spin_until_swept(node, states):
    """Spin until the cell has finished the sweep, and a little longer so that the
    bag holds it at rest at the end; waiting by the clock failed on a loaded machine."""
    start = dict(zip(states[-1].name, states[-1].position))
    assert spin_until(node, lambda: swept(states, start)), 'the fake cell did not finish the sweep'
    spin_for(node, 0.5)


def recorder_subscribed(node, topic):
    return any(info.node_name == 'fold_recorder'
               for info in node.get_subscriptions_info_by_topic(topic))


def recorded(path, topic):
    """Messages of ``topic`` in the chunks ``path`` has flushed so far (0 before any)."""
    try:
        return sum(1 for m in read_bag(path).messages if m.channel.topic == topic)
    except (BagError, FileNotFoundError):
        return 0


def fake_cell():
    return spawn(node_command('fake_hardware'))


def shut(process):
    process.send_signal(signal.SIGINT)
    process.communicate(timeout=PROCESS_TIMEOUT)


def trajectory_from(state):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    names = list(state.name)
    start = np.array(state.position)
    msg = JointTrajectory(joint_names=names)
    for i in range(1, POINTS + 1):
        positions = start.copy()
        for joint in MOVED:
            positions[names.index(joint)] += SWEEP * i / POINTS
        t = MOTION_S * i / POINTS
        msg.points.append(JointTrajectoryPoint(
            positions=positions.tolist(),
            time_from_start=Duration(sec=int(t), nanosec=int(round((t % 1) * 1e9)))))
    return msg


def motion(bag):
    """Joint states with times in s from when the first moved joint was halfway.

    Aligning on an interpolated crossing, not on the first sample that moved,
    keeps the joint-state sampling phase out of the comparison.
    """
    times, names, positions = joint_series(bag)
    travelled = positions[:, names.index(MOVED[0])] - positions[0, names.index(MOVED[0])]
    moving = (travelled > 1e-6) & (travelled < SWEEP - 1e-6)
    assert moving.sum() > 2, 'the fake cell did not move'
    seconds = times * 1e-9
    halfway = np.interp(SWEEP / 2, travelled[moving], seconds[moving])
    return seconds - halfway, names, positions


def test_replayed_trajectory_reproduces_joint_states(probe, tmp_path):
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    states = []
    probe.create_subscription(JointState, '/joint_states', states.append, 10)
    command = probe.create_publisher(JointTrajectory, TRAJECTORY, 10)

    fold_path = tmp_path / 'fold.mcap'
    cell = fake_cell()
    recorder = cli('record', '--topics', '/joint_states', TRAJECTORY, '--output', str(fold_path))
    try:
        assert spin_until(probe, lambda: states and recorder_subscribed(probe, '/joint_states'))
        # The recorder subscribes to the command topic once this publisher appears.
        assert spin_until(probe, lambda: command.get_subscription_count() >= 2)
        # Discovery is not delivery: the bag must hold the cell at rest before it moves
        # (on a loaded machine its first joint state was once recorded mid-motion).
        assert spin_until(probe, lambda: recorded(fold_path, '/joint_states') > 0)
        command.publish(trajectory_from(states[-1]))
        spin_until_swept(probe, states)
        stop(recorder)
    finally:
        shut(cell)
    fold = read_bag(fold_path)
    assert fold.summary().topics[TRAJECTORY].message_count == 1

    replay_path = tmp_path / 'replay.mcap'
    states.clear()
    fresh_cell = fake_cell()
    recorder = cli('record', '--topics', '/joint_states', '--output', str(replay_path))
    try:
        assert spin_until(probe, lambda: states and recorder_subscribed(probe, '/joint_states'))
        assert spin_until(probe, lambda: recorded(replay_path, '/joint_states') > 0)
        player = cli('play', str(fold_path), '--topics', TRAJECTORY,
                     '--wait-for-subscribers', '30')
        _, err = player.communicate(timeout=PROCESS_TIMEOUT)
        assert player.returncode == 0, err
        spin_until_swept(probe, states)
        stop(recorder)
    finally:
        shut(fresh_cell)

    t_fold, names, q_fold = motion(fold)
    t_replay, replay_names, q_replay = motion(read_bag(replay_path))
    assert replay_names == names
    np.testing.assert_allclose(q_replay[0], q_fold[0], atol=1e-9)
    for joint in MOVED:
        column = names.index(joint)
        assert q_fold[-1, column] - q_fold[0, column] == pytest.approx(SWEEP, abs=1e-6)
    common = (t_fold >= max(t_fold[0], t_replay[0])) & (t_fold <= min(t_fold[-1], t_replay[-1]))
    assert t_fold[common][-1] - t_fold[common][0] > MOTION_S
    errors = np.abs(np.column_stack([
        np.interp(t_fold[common], t_replay, q_replay[:, column]) - q_fold[common, column]
        for column in range(len(names))]))
    print(f'replay into a fresh fake cell: max joint error {errors.max():.2e} rad over '
          f'{common.sum()} joint states ({names[int(errors.max(axis=0).argmax())]})')
    assert errors.max() < TOLERANCE
