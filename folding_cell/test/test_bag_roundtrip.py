"""Record and replay over real DDS between processes.

A source process publishes JointState at 50 Hz into a recorder process
(``folding-cell record``); the bag is replayed (``folding-cell play``) at twice
the speed into a second recorder. The replayed bytes must be the recorded
ones, and the replayed schedule the recorded one divided by the rate, within a
tolerance on the two bags' receive times.
"""

import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from folding_recorder.mcap_bag import read_bag
from folding_recorder.qos_yaml import profiles_from_yaml

pytestmark = pytest.mark.ros

COUNT = 100
PERIOD = 0.02
RATE = 2.0

SOURCE = '''
import sys, time
import rclpy
from rclpy.duration import Duration
from sensor_msgs.msg import JointState
count, period, depth = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
rclpy.init()
node = rclpy.create_node('joint_state_source')
pub = node.create_publisher(JointState, '/joint_states', depth)
while pub.get_subscription_count() == 0:
    time.sleep(0.01)
due = time.monotonic()
k = 0
while k != count:
    msg = JointState(name=['r1_elbow_joint', 'r2_elbow_joint'], position=[float(k), 0.5])
    msg.header.stamp = node.get_clock().now().to_msg()
    pub.publish(msg)
    print(k, flush=True)
    k += 1
    due += period
    time.sleep(max(0.0, due - time.monotonic()))
pub.wait_for_all_acked(Duration(seconds=10))
print('acknowledged', flush=True)
'''

# The source, the recorders and the player exit on their own once done; this
# bounds how long a broken one may hang the test.
PROCESS_TIMEOUT = 60


SPAWNED = []


def spawn(command, **kwargs):
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, **kwargs)
    SPAWNED.append(process)
    return process


@pytest.fixture(autouse=True)
def reaped():
    """Kill what a failed test left running, so it cannot record into the next one."""
    yield
    while SPAWNED:
        process = SPAWNED.pop()
        if process.poll() is None:
            process.kill()
            process.communicate()


def cli(*args):
    return spawn([sys.executable, '-m', 'folding_cli', *args])


def source(count, period=PERIOD, depth=10):
    return spawn([sys.executable, '-c', SOURCE, str(count), str(period), str(depth)])


def stop(process):
    """SIGINT, as Ctrl-C: the recorder closes its bag."""
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=PROCESS_TIMEOUT)
    assert process.returncode == 0, err
    return out


def positions(bag):
    return [msg.position[0] for _, msg in bag.decoded('/joint_states')]


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A bag of COUNT joint states recorded from a source process."""
    path = tmp_path_factory.mktemp('roundtrip') / 'source.mcap'
    recorder = cli('record', '--topics', '/joint_states', '--output', str(path))
    publisher = source(COUNT)
    publisher.communicate(timeout=PROCESS_TIMEOUT)
    assert publisher.returncode == 0
    # The source exits once the recorder acknowledged every sample; give the
    # recorder's executor a moment to take the last ones from its queue.
    threading.Event().wait(1.0)
    stop(recorder)
    return read_bag(path)


def test_recorder_process_writes_every_message_with_its_qos(recorded):
    assert not recorded.truncated
    assert recorded.metadata['message_count'] == COUNT
    assert positions(recorded) == [float(k) for k in range(COUNT)]
    offered = profiles_from_yaml(recorded.topics['/joint_states'].offered_qos_profiles)
    assert [p['reliability'] for p in offered] == ['reliable']
    assert recorded.topics['/joint_states'].type == 'sensor_msgs/msg/JointState'
    assert recorded.topics['/joint_states'].type_hash.startswith('RIHS01_')
    log_times = np.array([m.log_time for m in recorded.messages])
    assert np.all(np.diff(log_times) > 0)


def test_stop_writes_what_the_queue_still_holds(tmp_path):
    """Messages the recorder's subscription has acknowledged but no executor has
    taken yet are in the bag: nothing that reached the recorder before its stop
    is lost. The host node stops spinning once subscribed, so at stop its
    queue holds (nearly) the whole burst."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from folding_recorder.recorder import FoldRecorder

    burst = 500
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('fold_recorder', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        recorder = FoldRecorder(node, ['/joint_states'], queue_depth=burst)
        # A publisher history that keeps every sample until acknowledged.
        publisher = source(burst, period=0.0, depth=burst)
        recorder.start(str(tmp_path / 'queued.mcap'))
        deadline = time.monotonic() + PROCESS_TIMEOUT
        while not recorder.subscribed_topics:
            assert time.monotonic() < deadline, 'no publisher of /joint_states appeared'
            executor.spin_once(timeout_sec=0.05)
        for line in publisher.stdout:
            if line.startswith('acknowledged'):
                break
        summary = recorder.stop()
        publisher.communicate(timeout=PROCESS_TIMEOUT)
        assert publisher.returncode == 0
        recorder.destroy()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert summary.message_count == burst
    assert positions(read_bag(summary.path)) == [float(k) for k in range(burst)]


def test_replay_reproduces_bytes_and_schedule(recorded, tmp_path):
    replayed_path = tmp_path / 'replayed.mcap'
    recorder = cli('record', '--topics', '/joint_states', '--output', str(replayed_path))
    player = cli('play', recorded.path, '--rate', str(RATE), '--wait-for-subscribers', '30',
                 '--json')
    out, err = player.communicate(timeout=PROCESS_TIMEOUT)
    assert player.returncode == 0, err
    assert f'"published": {COUNT}' in out
    threading.Event().wait(1.0)
    stop(recorder)
    replayed = read_bag(replayed_path)

    assert [m.data for m in replayed.messages] == [m.data for m in recorded.messages]
    recorded_times = np.array([m.log_time for m in recorded.messages], dtype=float)
    replayed_times = np.array([m.log_time for m in replayed.messages], dtype=float)
    # Each message's offset from its place in the recorded schedule divided by
    # the rate; the constant part is the transport latency, not timing.
    replay_errors = schedule_errors_ms(
        replayed_times - replayed_times[0], (recorded_times - recorded_times[0]) / RATE)
    # The source kept a 50 Hz schedule the same way: how well it did on this
    # (shared, loaded) machine is the yardstick for the player.
    source_errors = schedule_errors_ms(
        recorded_times - recorded_times[0], np.arange(COUNT) * PERIOD * 1e9)
    span_error = abs(replayed.duration_s - recorded.duration_s / RATE)
    print(f'replay timing: median error {np.median(replay_errors):.2f} ms, 95th percentile '
          f'{np.percentile(replay_errors, 95):.2f} ms (source: {np.median(source_errors):.2f}, '
          f'{np.percentile(source_errors, 95):.2f} ms), span error {span_error * 1e3:.2f} ms '
          f'over {replayed.duration_s:.3f} s')
    # Floors from the source's 50 Hz schedule: a typical message within a tenth
    # of its period, none later than one period (20 ms), or twice what the
    # source itself managed on this machine, whichever is looser.
    period_ms = PERIOD * 1e3
    worst_allowed_ms = max(period_ms, 2 * np.percentile(source_errors, 95))
    assert np.median(replay_errors) < max(0.1 * period_ms, 2 * np.median(source_errors))
    assert np.percentile(replay_errors, 95) < worst_allowed_ms
    # No drift: the player keeps the schedule, it does not add up delays.
    assert span_error * 1e3 < worst_allowed_ms


def schedule_errors_ms(times, schedule):
    """|offset from the schedule| per message [ms], the common latency removed."""
    offsets = np.asarray(times) - np.asarray(schedule)
    return np.abs(offsets - np.median(offsets)) * 1e-6


def test_replay_selects_topics_and_loops(tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from folding_interfaces.msg import FoldOutcome
    from folding_recorder.mcap_bag import BagWriter
    from folding_recorder.player import BagPlayer
    from folding_recorder.qos_yaml import profiles_to_yaml

    per_pass = 20
    writer = BagWriter(str(tmp_path / 'two_topics.mcap'), 1024)
    qos = profiles_to_yaml([QoSProfile(depth=10)])
    joints = writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', qos)
    outcome = writer.add_topic('/fake_hardware/fold_outcome',
                               'folding_interfaces/msg/FoldOutcome', qos)
    for k in range(per_pass):
        writer.write(joints, serialize_message(JointState(position=[float(k)])), 10_000_000 * k + 1)
        writer.write(outcome, serialize_message(FoldOutcome(displacement=float(k))),
                     10_000_000 * k + 2)
    bag = read_bag(writer.close().path)

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('replay_probe', context=context)
    received = {'/joint_states': [], '/fake_hardware/fold_outcome': []}
    node.create_subscription(JointState, '/joint_states',
                             lambda m: received['/joint_states'].append(m.position[0]), 100)
    node.create_subscription(FoldOutcome, '/fake_hardware/fold_outcome',
                             lambda m: received['/fake_hardware/fold_outcome'].append(m), 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        player = BagPlayer(node, bag, topics=['/joint_states'], rate=4.0, loop=True)
        assert player.wait_for_subscribers(30.0)
        stop_after = 2 * per_pass + per_pass // 2
        published = []

        def stop_when_enough(index):
            published.append(index)
            if len(published) == stop_after:
                player.stop()

        result = player.play(stop_when_enough)
        assert player.wait_for_acks(10.0)
        pause = threading.Event()
        for _ in range(100):
            if len(received['/joint_states']) >= result.published:
                break
            pause.wait(0.05)
    finally:
        executor.shutdown()
        # Entities are destroyed only once no thread builds a wait set of them.
        spinner.join(timeout=10)
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert result.published == stop_after
    assert result.passes == 2 and result.interrupted
    assert received['/joint_states'] == [float(k % per_pass) for k in range(stop_after)]
    assert received['/fake_hardware/fold_outcome'] == []


def test_record_for_a_duration_closes_the_bag_itself(tmp_path):
    import json

    path = tmp_path / 'timed.mcap'
    recorder = cli('record', '--topics', '/joint_states', '/never_published', '--output',
                   str(path), '--duration', '2', '--json')
    publisher = source(-1)
    out, err = recorder.communicate(timeout=PROCESS_TIMEOUT)
    publisher.kill()
    publisher.communicate(timeout=PROCESS_TIMEOUT)
    assert recorder.returncode == 0, err
    result = json.loads(out)
    bag = read_bag(path)
    assert not bag.truncated
    assert result['message_count'] == bag.metadata['message_count'] == len(bag.messages) > 0
    assert result['not_published'] == ['/never_published']
    assert positions(bag) == [positions(bag)[0] + k for k in range(len(bag.messages))]
