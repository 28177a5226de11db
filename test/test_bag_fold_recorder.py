"""One bag per fold: FoldRecorder inside a host node, started and stopped from
another thread while the host's MultiThreadedExecutor spins (as the executor's
action callback does around each fold)."""

import threading
import time

import pytest

from folding_recorder.mcap_bag import read_bag

pytestmark = pytest.mark.ros


def test_consecutive_bags_from_one_host_node(tmp_path):
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from sensor_msgs.msg import JointState

    from folding_recorder.recorder import FoldRecorder

    context = rclpy.Context()
    rclpy.init(context=context)
    host = rclpy.create_node('fold_host', context=context)
    source = rclpy.create_node('fold_source', context=context)
    publisher = source.create_publisher(JointState, '/joint_states', 10)
    published = []

    def publish():
        published.append(len(published))
        publisher.publish(JointState(position=[float(published[-1])]))

    source.create_timer(0.02, publish)
    executor = MultiThreadedExecutor(num_threads=3, context=context)
    executor.add_node(host)
    executor.add_node(source)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    recorder = FoldRecorder(host, topics=['/joint_states', '/folding_planner/plan_result'],
                            chunk_size=1024, discovery_period=0.05)
    pause = threading.Event()
    summaries = []
    try:
        for fold in range(2):
            recorder.start(str(tmp_path / f'fold_{fold}.mcap'), custom_data={'fold': fold})
            deadline = time.monotonic() + 60.0
            while '/joint_states' not in recorder.subscribed_topics:
                assert time.monotonic() < deadline, 'the recorder did not subscribe within 60 s'
                pause.wait(0.05)
            # Recording while the source publishes 50 more (1 s at its 50 Hz).
            until = len(published) + 50
            while len(published) < until:
                assert time.monotonic() < deadline, 'the source did not publish within 60 s'
                pause.wait(0.05)
            summaries.append(recorder.stop())
        subscribed = recorder.subscribed_topics
    finally:
        # rclpy 7.1.5's MultiThreadedExecutor.shutdown() destroys its guard
        # condition without waiting for the callbacks already in its thread pool
        # (test_rclpy_shutdown_does_not_wait_for_a_running_callback below), and a
        # callback that then triggers it raises InvalidHandle. No order of rclpy's
        # public calls waits for them: shutdown() joins the pool from ros2/rclpy#1309
        # on (backported to Jazzy as ros2/rclpy#1670, after 7.1.5), the guard's race
        # with a spinning thread is ros2/rclpy#968. With the nodes removed first no new callback starts, and
        # those running (a message written, a publish) end within the pause.
        executor.remove_node(source)
        executor.remove_node(host)
        pause.wait(0.2)
        executor.shutdown()
        spinner.join(timeout=10)
        recorder.destroy()
        host.destroy_node()
        source.destroy_node()
        rclpy.shutdown(context=context)

    assert subscribed == ('/joint_states',)
    bags = [read_bag(summary.path) for summary in summaries]
    counters = [[msg.position[0] for _, msg in bag.decoded('/joint_states')] for bag in bags]
    for fold, (bag, values) in enumerate(zip(bags, counters)):
        assert not bag.truncated
        assert bag.metadata['custom_data'] == {'fold': str(fold)}
        assert len(values) == bag.metadata['message_count'] > 0
        assert values == [values[0] + k for k in range(len(values))]
    assert counters[1][0] > counters[0][-1]
    # The topic with no publisher is in neither bag: no channel without a type.
    assert all(set(bag.topics) == {'/joint_states'} for bag in bags)


def test_rclpy_shutdown_does_not_wait_for_a_running_callback():
    """What the pause above stands in for: rclpy 7.1.5's Executor.shutdown() skips its
    wait for running callbacks (it tests ``not self._is_shutdown`` right after setting
    it) and MultiThreadedExecutor does not join its pool, so shutdown() returns, its
    guard condition destroyed, while a callback still runs. When this fails rclpy
    waits (ros2/rclpy#1309, #1670): shut the executor down, then destroy the nodes,
    without the pause."""
    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('shutdown_probe', context=context)
    running, release, finished, returned = (threading.Event() for _ in range(4))

    def callback():
        running.set()
        # [s] A ceiling only: released as soon as shutdown() has been seen returning.
        release.wait(60.0)
        finished.set()

    timer = node.create_timer(0.01, callback)
    executor = MultiThreadedExecutor(num_threads=2, context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    stopper = threading.Thread(target=lambda: (executor.shutdown(), returned.set()), daemon=True)
    try:
        # [s] Ceilings of a loaded machine's scheduling of a 10 ms timer and of a return
        # that waits for nothing.
        assert running.wait(60.0), 'the timer never ran'
        timer.cancel()
        executor.remove_node(node)
        stopper.start()
        assert returned.wait(30.0), 'shutdown() waited for the running callback'
        assert not finished.is_set()
    finally:
        release.set()
        stopper.join(timeout=60)
        spinner.join(timeout=10)
        node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.fixture
def host_and_source():
    """A host node (its MultiThreadedExecutor spinning, as the executor's) and a
    source node in another context (another DDS participant, as another
    process), and a maker of FoldRecorders in the host."""
    import rclpy
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    from folding_recorder.recorder import FoldRecorder

    contexts = rclpy.Context(), rclpy.Context()
    for context in contexts:
        rclpy.init(context=context)
    host = rclpy.create_node('fold_host', context=contexts[0])
    source = rclpy.create_node('fold_source', context=contexts[1])
    executors = (MultiThreadedExecutor(num_threads=3, context=contexts[0]),
                 SingleThreadedExecutor(context=contexts[1]))
    spinners = []
    for executor, node in zip(executors, (host, source)):
        executor.add_node(node)
        spinners.append(threading.Thread(target=executor.spin, daemon=True))
        spinners[-1].start()
    recorders = []

    def make_recorder(**options):
        recorders.append(FoldRecorder(host, **options))
        return recorders[-1]

    yield host, source, make_recorder
    # The order of test_consecutive_bags_from_one_host_node's teardown (rclpy 7.1.5's
    # shutdown does not wait for running callbacks, ros2/rclpy#1309): without the pause
    # a callback still running triggered the destroyed guard (InvalidHandle in the spin
    # thread, an idle make test).
    for executor, node in zip(executors, (host, source)):
        executor.remove_node(node)
    threading.Event().wait(0.2)
    for executor in executors:
        executor.shutdown()
    for spinner in spinners:
        spinner.join(timeout=10)
    for recorder in recorders:
        recorder.destroy()
    for node, context in zip((host, source), contexts):
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_a_message_the_host_received_is_in_the_bag_once_written(host_and_source, tmp_path):
    # Issue 16: the executor closed a fold's bag as soon as its own subscription
    # had the fold outcome, and the bag could miss it: the recorder's
    # subscription gets the message separately and later. Here the publisher
    # appears only after the bag started and the recorder looks for publishers
    # every 2 s, so the host has the message long before the recorder has
    # even subscribed; stopping then lost it (the bag was empty). wait_written
    # holds the bag open until the recorder has written what the host received.
    from folding_common.qos import LATCHED
    from folding_interfaces.msg import FoldOutcome

    host, source, make_recorder = host_and_source
    topic = '/fold_host_test/outcome'
    received = threading.Event()
    host.create_subscription(FoldOutcome, topic, lambda _msg: received.set(), LATCHED)
    recorder = make_recorder(topics=[topic], discovery_period=2.0)
    recorder.start(str(tmp_path / 'fold.mcap'))
    source.create_publisher(FoldOutcome, topic, LATCHED).publish(FoldOutcome(displacement=0.0042))
    assert received.wait(60.0), 'the host never received the outcome'
    assert recorder.wait_written(topic, 1, timeout=60.0), 'the recorder never wrote the outcome'
    summary = recorder.stop()
    assert not recorder.wait_written(topic, 1, timeout=0.1)
    outcomes = read_bag(summary.path).decoded(topic)
    assert [msg.displacement for _, msg in outcomes] == [0.0042]


def test_a_fold_bag_holds_what_a_latched_topic_publishes_at_its_start_not_before(host_and_source,
                                                                                 tmp_path):
    # Issue 16: a plan from the library is published milliseconds after the fold's
    # bag starts, before the recorder's subscription (made at that start) is
    # matched to the planner's publisher; published volatile, it was lost (a
    # demo's bag without its plan; a volatile publisher here: never written
    # within 60 s). Latched, the subscription gets it from the publisher's
    # history once matched. A fold's recorder (history=False) leaves out what
    # that history holds from before the start: an earlier fold's plan (with
    # history: both).
    from folding_common.qos import LATCHED
    from folding_interfaces.msg import FoldTrajectory

    host, source, make_recorder = host_and_source
    topic = '/fold_host_test/plan_result'
    publisher = source.create_publisher(FoldTrajectory, topic, LATCHED)
    publisher.publish(FoldTrajectory(eta_t=7.2e4, method='bvp'))
    recorder = make_recorder(topics=[topic], discovery_period=0.05, history=False)
    pause = threading.Event()
    # The host's graph must know the publisher for the start to subscribe.
    for _ in range(1200):
        if host.get_publishers_info_by_topic(topic):
            break
        pause.wait(0.05)
    recorder.start(str(tmp_path / 'fold.mcap'))
    assert topic in recorder.subscribed_topics
    publisher.publish(FoldTrajectory(eta_t=1e5, method='bvp'))
    assert recorder.wait_written(topic, 1, timeout=60.0), 'the recorder never wrote the plan'
    summary = recorder.stop()
    assert [msg.eta_t for _, msg in read_bag(summary.path).decoded(topic)] == [1e5]
