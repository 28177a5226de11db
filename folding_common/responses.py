"""Service responses that reach the client that asked (rclpy 7.1, rmw_fastrtps, ROS 2 Jazzy).

rmw_fastrtps loses a response the server computed in two ways:

1. **The client's response reader is not matched yet.** ``rmw_send_response`` waits up to the
   response writer's ``max_blocking_time`` (100 ms) for the reader named in the request, then
   returns a timeout without writing; rclpy turns that into the warning "failed to send
   response (timeout)" and the response is gone. Upstream's answer is to send it again once
   the match is complete (ros2/rmw_fastrtps#390, #467; #706 is the symptom). It happens to a
   client that calls right after ``wait_for_service`` on a loaded machine: discovery is
   asymmetric, the client may see the server before the server sees the client's reader.
2. **The response is pushed out of the client's reader.** A service's response writer sends
   every response to every matched client reader; each client picks its own at take time
   (``rmw_take_response`` compares the related sample identity) and takes one sample per
   executor wake-up. With the services' default history (KEEP_LAST, depth 10) a client that
   receives more than 10 responses, for anyone, between two of its takes loses the oldest,
   possibly its own, and neither side is told. Measured: 50 default clients of one process
   calling a cached plan at once, 40-48 of 50 answered with the server sending as fast as it
   could; 50 of 50 with the clients' depth at 100.

3. **The server goes away right after it answered.** The planner's stop answers the
   requests that waited for a plan, and rmw wrote both answers of a stop without a
   timeout; the process ended about 10 ms later and the client got neither. Measured with
   four busy loops on 2 cores: 3 of 31 stops lost them, 0 of 40 when the service was kept
   1 s longer. A reliable writer repairs what a reader missed only while it exists, and
   Fast DDS takes a writer's samples that its reader has not yet handed on out of the
   reader's history when the writer goes away (eProsima/Fast-DDS#1647); a loaded
   client's threads run late. rmw tells a server nothing of a response's
   acknowledgement (rclpy's ``wait_for_all_acked`` is a publisher's), so the wait is a
   time: ``linger``.

:class:`ResponseDelivery` takes the sending over from the executor and answers all three:

- **Pace:** at most ``burst`` responses go out in any ``window`` seconds; the others wait in
  order (the pace only shows in bursts: a lone client's answer goes out at once). ``burst`` is half the default depth, so a client that took none of one window's
  responses still has room for as many again.
- **Send again:** a response that rmw could not send (1) is kept and sent again after 0.1 s,
  0.2 s, ... (doubling, at most 2 s apart) until it goes out or ``keep`` seconds pass. Each
  attempt that finds the reader unmatched blocks in rmw for up to 100 ms, with the GIL held
  (rclpy 7.1 does not release it there): the growing pause bounds what that costs the
  process. Both the late delivery and giving up are logged.
- **Linger:** :meth:`ResponseDelivery.close` returns no sooner than ``linger`` seconds
  after the last response it sent, so the service (and its node) outlives it that long.
  With a drain it first waits for the requests being served (``begin``/``deliver``): a
  callback hands its response to the executor, which sends it only after the callback
  returned, and the planner's stop answered its waiting requests so. Measured (make test,
  idle): one of two answers of a stop was lost, sent after ``close`` had taken the first
  answer's time as the last one and lingered from there.

rclpy 7.1's executor sends a service callback's response with ``srv.send_response(response,
header)`` (``Executor._take_service``); :func:`create_delivering_service` points that at a
:class:`ResponseDelivery`. :class:`DeliveringActionServer` does the same for an action's
result responses.
"""

import collections
import re
import threading
import time
import warnings
from dataclasses import dataclass, field
from typing import Callable

from rclpy.action import ActionServer
from rclpy.qos import qos_profile_services_default
from rclpy.service import Service

from folding_common.params import ParamSpec

# rclpy 7.1 src/rclpy/service.cpp and action_server.cpp: what rmw's RMW_RET_TIMEOUT becomes.
TIMEOUT_WARNING = 'failed to send response (timeout)'
# Half the services' default history: room for as many again in a client that took none.
DEFAULT_BURST = qos_profile_services_default.depth // 2
# [s] A client's executor takes one sample per client per wake-up, foreign ones too, so
# what a client keeps up with falls with its process's clients and the answers' size:
# 50 default clients in one process lost 4 of 500 of the planner's bvp answers (~15 kB
# each) at 5 per 0.1 s, none of its circular ones at 5 per 0.05 s. Twice the window that
# lost some.
DEFAULT_WINDOW = 0.2
# [s] How long an undelivered response is kept: discovery on a loaded machine completes
# within seconds; a client that has not matched after this is taken to be gone.
DEFAULT_KEEP = 30.0
# [s] How long a closing delivery keeps its service after its last response (item 3
# above): the length that lost none of 40 stops under four busy loops.
DEFAULT_LINGER = 1.0
FIRST_RETRY = 0.1   # [s] pause before the first repeat of an unsent response
LONGEST_PAUSE = 2.0  # [s] cap of the doubling pause between repeats

# A node that serves with create_delivering_service lists these with its own parameters.
RESPONSE_PARAMETERS = (
    ParamSpec('response_burst', DEFAULT_BURST,
              'responses sent in any response_window at most (every client reader gets every '
              "response; the services' default history keeps 10)", min=1, max=1000),
    ParamSpec('response_window', DEFAULT_WINDOW, 'the window of response_burst [s]',
              min=0.001, max=10.0),
    ParamSpec('response_keep', DEFAULT_KEEP,
              "how long a response is sent again while the client's reader is not matched [s]",
              min=0.1, max=3600.0),
    ParamSpec('response_linger', DEFAULT_LINGER,
              'how long a stopping node keeps its service after the last response it sent, for '
              'DDS to deliver that response [s]', min=0.0, max=10.0),
)

_capture = threading.local()


def _show_or_capture(showwarning):
    def show(message, category, filename, lineno, file=None, line=None):
        captured = getattr(_capture, 'warnings', None)
        if captured is not None and issubclass(category, RuntimeWarning) \
                and str(message).startswith(TIMEOUT_WARNING):
            captured.append(str(message))
            return
        showwarning(message, category, filename, lineno, file, line)
    show.captures_send_timeouts = True
    return show


def _capture_send_timeouts():
    """Make rmw's send timeout visible to the thread that sent.

    The timeout is only a RuntimeWarning, raised in the sending thread; the default filter
    would show it once per code location. It is shown every time (also rclpy's own action
    server's), and captured instead when a :class:`ResponseDelivery` is sending in this
    thread (a thread-local list: ``warnings.catch_warnings`` is process-wide).
    """
    if getattr(warnings.showwarning, 'captures_send_timeouts', False):
        return
    warnings.filterwarnings('always', message=re.escape(TIMEOUT_WARNING), category=RuntimeWarning)
    warnings.showwarning = _show_or_capture(warnings.showwarning)


def send_timed_out(send):
    """Call ``send()``; True when rmw gave up because the client's reader was not matched."""
    _capture_send_timeouts()
    _capture.warnings = []
    try:
        send()
        return bool(_capture.warnings)
    finally:
        _capture.warnings = None


@dataclass
class _Response:
    send: Callable[[], None]
    what: str
    since: float
    attempts: int = 0
    due: float = field(default=0.0)


class ResponseDelivery:
    """Sends the responses of one service (or an action's result service); ``logger`` is
    its node's.

    :meth:`deliver` sends at once when the pace allows, else queues; a thread of its own
    sends what waits, when it may (a condition variable: nothing runs while nothing waits).
    """

    def __init__(self, logger, service_name, burst=DEFAULT_BURST, window=DEFAULT_WINDOW,
                 keep=DEFAULT_KEEP, linger=DEFAULT_LINGER):
        if burst < 1 or window <= 0.0 or keep <= 0.0 or linger < 0.0:
            raise ValueError(f'burst >= 1, window > 0, keep > 0 and linger >= 0 (got {burst}, '
                             f'{window}, {keep}, {linger})')
        self._logger = logger
        self.service_name = service_name
        self._burst, self._window, self._keep = int(burst), float(window), float(keep)
        self._linger = float(linger)
        self._sent = collections.deque(maxlen=self._burst)
        self._last_sent = None
        self._serving = 0
        self._waiting = collections.deque()
        self._again = []
        self._wake = threading.Condition()
        self._closed = False
        self.counts = collections.Counter()
        self._thread = threading.Thread(target=self._run, name=f'responses {service_name}',
                                        daemon=True)
        self._thread.start()

    def begin(self):
        """A request is being served: its response comes to :meth:`deliver` (``served``
        True), or :meth:`served` says that none will."""
        with self._wake:
            self._serving += 1

    def served(self):
        """A request counted by :meth:`begin` ends without a response."""
        with self._wake:
            self._serving -= 1
            self._wake.notify_all()

    def deliver(self, send, what, served=False):
        """Send a response (``send()`` writes it); ``what`` names it in the log; ``served``:
        it ends a request counted by :meth:`begin`."""
        with self._wake:
            if served:
                self._serving -= 1
                self._wake.notify_all()
            response = _Response(send, what, time.monotonic())
            if self._waiting or not self._may_send(response.since):
                if self._closed:
                    # No thread sends it later.
                    self.counts['dropped'] += 1
                    self._logger.warning(f'{self.service_name}: response to {what} not sent: '
                                         'the node is stopping')
                    return
                self._waiting.append(response)
                self.counts['paced'] += 1
                self._wake.notify()
                return
            self._attempt(response, response.since)

    def close(self, drain=0.0):
        """Stop sending (before the service is destroyed). The responses waiting for their
        turn are sent, at the pace, for up to ``drain`` seconds; what still waits then is
        dropped (logged), and so is a response that arrives later and may not go at once.
        Returns ``linger`` seconds after the last response sent at the earliest (module
        docstring, item 3)."""
        with self._wake:
            if drain > 0.0:
                self._wake.wait_for(lambda: not self._waiting and self._serving <= 0, drain)
            self._closed = True
            left = len(self._waiting) + len(self._again)
            self._wake.notify()
        self._thread.join()
        if left:
            self._logger.warning(f'{self.service_name}: {left} response(s) not sent before the stop')
        with self._wake:
            last_sent = self._last_sent
        if last_sent is not None:
            time.sleep(max(0.0, last_sent + self._linger - time.monotonic()))

    def _may_send(self, now):
        return len(self._sent) < self._burst or now - self._sent[0] >= self._window

    def _attempt(self, response, now):
        """One try, with the lock held (attempts are serial: rmw's send is not thread-safe
        for one service in every implementation)."""
        response.attempts += 1
        try:
            timed_out = send_timed_out(response.send)
        except Exception as exc:  # a destroyed service or a gone client: nothing to send to
            self._logger.warning(f'{self.service_name}: response to {response.what} not sent: '
                                 f'{type(exc).__name__}: {exc}')
            self.counts['failed'] += 1
            return
        if not timed_out:
            # When the write returned: the pace counts from when a response was out.
            self._last_sent = time.monotonic()
            self._sent.append(self._last_sent)
            self.counts['sent'] += 1
            if response.attempts > 1:
                self.counts['sent_again'] += 1
                self._logger.info(
                    f'{self.service_name}: response to {response.what} delivered at attempt '
                    f'{response.attempts}, {now - response.since:.2f} s after the first (the '
                    "client's response reader matched late)")
            return
        if now - response.since >= self._keep:
            self.counts['given_up'] += 1
            self._logger.warning(
                f'{self.service_name}: response to {response.what} given up after '
                f'{response.attempts} attempts in {now - response.since:.1f} s: the '
                "client's response reader never matched (client gone?)")
            return
        if response.attempts == 1:
            self._logger.info(f"{self.service_name}: the client's response reader for "
                              f'{response.what} is not matched yet; sending it again')
        response.due = now + min(LONGEST_PAUSE, FIRST_RETRY * 2 ** (response.attempts - 1))
        self._again.append(response)
        self._wake.notify()

    def _next(self, now):
        """The response to send now (oldest due repeat first, then the oldest waiting one),
        or the time to look again (None: when woken)."""
        if not self._waiting and not self._again:
            return None, None
        if not self._may_send(now):
            return None, self._sent[0] + self._window
        due = [r for r in self._again if r.due <= now]
        if due:
            response = min(due, key=lambda r: r.since)
            self._again.remove(response)
            return response, None
        if self._waiting:
            return self._waiting.popleft(), None
        return None, min((r.due for r in self._again), default=None)

    def _run(self):
        with self._wake:
            while not self._closed:
                now = time.monotonic()
                response, wake_at = self._next(now)
                if response is not None:
                    self._attempt(response, now)
                    self._wake.notify_all()  # a close() draining what waits
                    continue
                self._wake.wait(None if wake_at is None else max(0.0, wake_at - now))


def delivery_settings(params):
    """The keyword arguments of :func:`create_delivering_service` from declared parameters."""
    return {'burst': params['response_burst'], 'window': params['response_window'],
            'keep': params['response_keep'], 'linger': params['response_linger']}


def create_delivering_service(node, srv_type, srv_name, callback, *,
                              qos_profile=qos_profile_services_default, callback_group=None,
                              burst=DEFAULT_BURST, window=DEFAULT_WINDOW, keep=DEFAULT_KEEP,
                              linger=DEFAULT_LINGER):
    """``node.create_service(...)`` whose responses are sent by a :class:`ResponseDelivery`
    (returned as the service's ``delivery``; close it before destroying the node)."""
    delivery = ResponseDelivery(node.get_logger(), node.resolve_service_name(srv_name), burst,
                                window, keep, linger)

    def serve(request, response):
        delivery.begin()
        try:
            return callback(request, response)
        except BaseException:
            delivery.served()  # the executor sends nothing
            raise

    service = node.create_service(srv_type, srv_name, serve, qos_profile=qos_profile,
                                  callback_group=callback_group)

    def send_response(response, header):
        delivery.deliver(lambda: Service.send_response(service, response, header),
                         f'request #{header.request_id.sequence_number}', served=True)

    # The executor sends what the callback returned through this attribute.
    service.send_response = send_response
    service.delivery = delivery
    return service


class DeliveringActionServer(ActionServer):
    """An ``ActionServer`` whose result responses are sent by a :class:`ResponseDelivery`.

    rclpy 7.1 sends a result with ``_send_result_response(request_header, future)``, a done
    callback of the goal's result future (a get_result request that arrives before the
    end) or called at once (one that arrives after); this class sends it through
    ``self.result_delivery``. The goal and cancel responses are sent inside rclpy's request
    handlers and stay as they are: a client that misses an acceptance finds its goal in
    the status topic (``folding_cli.fold_client.send_goal``).
    """

    def __init__(self, node, action_type, action_name, execute_callback, **kwargs):
        super().__init__(node, action_type, action_name, execute_callback, **kwargs)
        self.result_delivery = ResponseDelivery(
            node.get_logger(), f'{node.resolve_topic_name(action_name)} result')

    def _send_result_response(self, request_header, future):
        result = future.result()
        self.result_delivery.deliver(
            lambda: self._handle.send_result_response(request_header, result),
            f'the result request #{request_header.sequence_number}')

    def destroy(self):
        self.result_delivery.close()
        super().destroy()
