"""folding_common.responses: the pace of a service's responses and their repeats while the
client's response reader is not matched.

The first tests drive a ResponseDelivery with sends that behave as rclpy's does when rmw
gives up (the RuntimeWarning "failed to send response (timeout)", raised in the sending
thread). The last one is over DDS: a client whose response reader can never match the
estimator's response writer (it asks for transient-local responses, the writer offers
volatile ones), so every send times out in rmw_fastrtps, and the estimator keeps sending
it, gives up after response_keep, logs both, and keeps answering other clients.
"""

import subprocess
import threading
import time
import warnings

import pytest

from folding_common.responses import TIMEOUT_WARNING, ResponseDelivery

# [s] Generous ceiling of the waits for what a delivery thread does.
CEILING = 30.0


class Sends:
    """What a delivery sent, when; the first ``unmatched`` attempts of each response time
    out as rmw_fastrtps's do (rclpy's warning, no write)."""

    def __init__(self, unmatched=0):
        self.unmatched = unmatched
        self.attempts = {}
        self.sent = []
        self.lock = threading.Lock()

    def send(self, name):
        def attempt():
            with self.lock:
                self.attempts[name] = self.attempts.get(name, 0) + 1
                if self.attempts[name] <= self.unmatched:
                    warnings.warn(f'{TIMEOUT_WARNING}: client will not receive response',
                                  RuntimeWarning)
                    return
                self.sent.append((time.monotonic(), name))
        return attempt

    def wait_for(self, count):
        deadline = time.monotonic() + CEILING
        while len(self.sent) < count:
            assert time.monotonic() < deadline, f'{len(self.sent)} of {count} responses sent'
            time.sleep(0.01)


def delivery(**kwargs):
    import rclpy.logging

    return ResponseDelivery(rclpy.logging.get_logger('test_responses'), '/test', **kwargs)


def test_a_burst_goes_out_in_order_at_most_burst_per_window():
    sends, responses = Sends(), delivery(burst=5, window=0.1)
    try:
        for number in range(23):
            responses.deliver(sends.send(number), f'request #{number}')
        sends.wait_for(23)
    finally:
        responses.close()
    times = [t for t, _ in sends.sent]
    assert [name for _, name in sends.sent] == list(range(23))
    # The sixth send after any send is a whole window later (the pace's definition).
    assert all(later - earlier >= 0.1 for earlier, later in zip(times, times[5:]))
    assert responses.counts['sent'] == 23 and responses.counts['paced'] == 18


def test_a_response_whose_reader_is_not_matched_is_sent_again_until_it_goes_out():
    sends, responses = Sends(unmatched=3), delivery()
    try:
        with warnings.catch_warnings(record=True) as shown:
            warnings.simplefilter('always')
            responses.deliver(sends.send('late'), 'request #1')
            sends.wait_for(1)
    finally:
        responses.close()
    # Attempts after 0.1, 0.2 and 0.4 s: the fourth goes out.
    assert sends.attempts == {'late': 4}
    assert responses.counts['sent_again'] == 1
    # The warnings were the delivery's to handle, not to show.
    assert not [w for w in shown if TIMEOUT_WARNING in str(w.message)]


def test_a_response_never_matched_is_given_up_after_keep():
    sends, responses = Sends(unmatched=10**6), delivery(keep=0.5)
    try:
        responses.deliver(sends.send('gone'), 'request #1')
        deadline = time.monotonic() + CEILING
        while not responses.counts['given_up']:
            assert time.monotonic() < deadline, 'the response was not given up'
            time.sleep(0.01)
    finally:
        responses.close()
    # First try, then 0.1 + 0.2 + 0.4 s of pauses: past keep at the fourth.
    assert sends.attempts == {'gone': 4} and not sends.sent


def test_close_with_a_drain_sends_what_waits_at_the_pace():
    sends, responses = Sends(), delivery(burst=5, window=0.1)
    for number in range(12):
        responses.deliver(sends.send(number), f'request #{number}')
    responses.close(drain=CEILING)
    assert [name for _, name in sends.sent] == list(range(12))
    times = [t for t, _ in sends.sent]
    assert all(later - earlier >= 0.1 for earlier, later in zip(times, times[5:]))


def test_after_close_a_response_that_may_not_go_at_once_is_dropped_not_queued():
    # One response per CEILING: the second and third wait, the fourth comes after close.
    sends, responses = Sends(), delivery(burst=1, window=CEILING)
    for number in range(3):
        responses.deliver(sends.send(number), f'request #{number}')
    responses.close()
    responses.deliver(sends.send(3), 'request #3')
    assert [name for _, name in sends.sent] == [0]
    assert responses.counts['paced'] == 2 and responses.counts['dropped'] == 1


def test_close_keeps_the_service_linger_seconds_after_the_last_response_it_sent():
    sends, responses = Sends(), delivery(linger=0.5)
    responses.deliver(sends.send('last'), 'request #1')
    sends.wait_for(1)
    responses.close()
    closed = time.monotonic()
    assert closed - sends.sent[0][0] >= 0.5


def test_close_with_a_drain_waits_for_a_request_being_served_and_lingers_after_its_response():
    # The planner's stop: the waiting request's callback has returned "stopped", and the
    # executor sends its response only after close() began.
    sends, responses = Sends(), delivery(linger=0.5)
    responses.begin()
    late = threading.Timer(0.3, lambda: responses.deliver(sends.send('late'), 'request #1', served=True))
    late.start()
    responses.close(drain=CEILING)
    closed = time.monotonic()
    late.join()
    assert [name for _, name in sends.sent] == ['late']
    assert closed - sends.sent[0][0] >= 0.5


def test_a_request_that_ends_without_a_response_does_not_hold_the_close():
    responses = delivery(linger=CEILING)
    responses.begin()
    responses.served()
    started = time.monotonic()
    responses.close(drain=CEILING)
    assert time.monotonic() - started < CEILING


def test_close_with_nothing_sent_does_not_linger():
    # A linger of the whole ceiling: a close that waited for it would not return before.
    responses = delivery(linger=CEILING)
    started = time.monotonic()
    responses.close()
    assert time.monotonic() - started < CEILING


@pytest.mark.ros
def test_the_estimator_keeps_sending_to_an_unmatched_reader_gives_up_and_keeps_serving(tmp_path):
    import rclpy
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile

    from folding_cli.bringup import node_command
    from folding_interfaces.srv import EstimateMaterial

    log = tmp_path / 'estimator.log'
    with open(log, 'w') as output:
        estimator = subprocess.Popen(
            node_command('material_estimator', overrides=[('response_keep', '2.0')]),
            stdout=output, stderr=subprocess.STDOUT, start_new_session=True)
    rclpy.init()
    node = rclpy.create_node('unmatched_reader_probe')
    try:
        good = node.create_client(EstimateMaterial, '/material_estimator/estimate')
        assert good.wait_for_service(timeout_sec=60.0), 'no /material_estimator/estimate'
        # Its request writer matches the estimator's request reader (transient-local offers
        # more than volatile asks); its response reader asks more than the writer offers.
        unmatched = node.create_client(EstimateMaterial, '/material_estimator/estimate',
                                       qos_profile=QoSProfile(
                                           depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
        request = EstimateMaterial.Request(h_m=0.022)
        # No wait_for_service can see this client ready: its request is sent (again every
        # 2 s) until the estimator has received one.
        deadline = time.monotonic() + CEILING
        sent = []
        while 'is not matched yet' not in log.read_text():
            assert time.monotonic() < deadline, f'the estimator got no request:\n{log.read_text()}'
            if not sent or time.monotonic() - sent[-1][0] > 2.0:
                sent.append((time.monotonic(), unmatched.call_async(request)))
            rclpy.spin_once(node, timeout_sec=0.1)
        while 'given up' not in log.read_text():
            assert time.monotonic() < deadline, f'no "given up" in the log:\n{log.read_text()}'
            rclpy.spin_once(node, timeout_sec=0.1)
        answered = good.call_async(request)
        rclpy.spin_until_future_complete(node, answered, timeout_sec=CEILING)
        assert answered.done() and answered.result().success, 'the estimator stopped serving'
        assert not any(future.done() for _, future in sent)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        estimator.send_signal(subprocess.signal.SIGINT)
        estimator.wait(timeout=CEILING)
    text = log.read_text()
    print(f'\n{text}')
    assert 'is not matched yet; sending it again' in text
    assert estimator.returncode == 0
