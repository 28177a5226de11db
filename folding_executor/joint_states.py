"""The executor's newest joint state, how long it has watched for a newer one,
and the posture a fold starts from.

:class:`JointStates` keeps the newest ``/joint_states`` of the cell's joints,
with the velocities (measured, or from the change since the last state) and
when it came on the watching loops' running clock (``running_clock``): its age
is how long the executor has watched for a newer one, so a stall of the
executor's own process is not counted against the controller.
:func:`wait_for_rest` waits for the arms at rest before a fold is planned.
"""

import threading
import time
from dataclasses import dataclass

import numpy as np

from folding_common.errors import FoldingCellError

# Joint speed below which the arms are at rest, as a fold's start must be (its
# approach is timed from rest) [rad/s]: over the 0.2-0.35 s from that joint state
# to the controller taking the trajectory (measured, loaded machine) the arms then
# drift under 4 mrad, a fifth of the 20 mrad the controller's check of the first
# point allows the slowest joint (1 rad/s over the 0.02 s sample period).
REST_SPEED = 0.01


class FoldAborted(FoldingCellError):
    """The fold stopped: the joint states or the controller say it cannot go on."""


@dataclass(frozen=True)
class MeasuredState:
    """One joint state: ``received`` on the running clock, ``q`` and ``qd`` (None when
    neither measured nor derivable) in the cell's joint order, ``stamp`` [s]."""

    received: float
    q: np.ndarray
    stamp: float
    qd: object


class JointStates:
    """The newest joint state of ``joint_names``; ``timeout`` [s] of watching
    (``running``, a ``RunningClock``) makes it stale. ``now()`` is the clock of the
    stamps, named in a stale state's message. ``poll()``, when given, hands the
    joint states that came since its last call to :meth:`take` before each answer:
    the node reads them when a watching loop asks (``PolledSubscription``), not
    in a callback per message, so a state is received when the loop first sees it.
    """

    def __init__(self, joint_names, running, timeout, now, poll=None):
        self.joint_names = tuple(joint_names)
        self.running = running
        self.timeout = timeout
        self.now = now
        self.poll = poll if poll is not None else (lambda: None)
        self._lock = threading.Lock()
        self._state = None

    def take(self, names, position, velocity, stamp):
        """A joint state's fields; one that misses a joint of the cell, or whose
        positions do not match its names, is ignored."""
        index = {name: k for k, name in enumerate(names)}
        if not all(name in index for name in self.joint_names):
            return
        if len(position) != len(names):
            return
        q = np.array([position[index[name]] for name in self.joint_names])
        with self._lock:
            last = self._state
            if len(velocity) == len(names):
                qd = np.array([velocity[index[name]] for name in self.joint_names])
            elif last is not None and stamp > last.stamp:
                qd = (q - last.q) / (stamp - last.stamp)
            else:
                qd = None
            self._state = MeasuredState(self.running.now(), q, stamp, qd)

    @property
    def ever_received(self):
        """Whether a joint state of the cell's joints has come since the node started."""
        self.poll()
        with self._lock:
            return self._state is not None

    def fresh(self):
        """The newest :class:`MeasuredState`, or :class:`FoldAborted` when it is older
        than ``timeout`` of watching (or none ever came). The caller's loop ticks
        ``running``."""
        self.poll()
        with self._lock:
            state = self._state
        if state is None:
            raise FoldAborted(f'no /joint_states within joint_state_timeout {self.timeout} s: '
                              'is the arm controller running?')
        age = self.running.now() - state.received
        if age > self.timeout:
            stamped = self.now() - state.stamp
            raise FoldAborted(f'/joint_states stale: none came in {age:.2f} s of watching (joint_state_timeout '
                              f'{self.timeout} s; the last one is stamped {stamped:.2f} s ago); is the arm '
                              'controller running?')
        return state


def wait_for_rest(states, statuses, io, margin, discovery):
    """The joints a fold starts from: a fresh joint state of arms at rest
    (every joint slower than ``REST_SPEED``) measured after this call began
    (its stamp not earlier), waited for up to ``states.timeout``; while no joint
    state has come since the node started, up to ``discovery`` (``service_wait``)
    instead.

    Before the first joint state the controller is being discovered, like the
    services a fold calls: a node started with the cell meets the controller
    up to 6 s later on a loaded machine, and a fold sent as soon as the
    executor's action server was found was refused after ``joint_state_timeout``
    (1 s) with the controller publishing all along. The 1 s is for a stream
    that stops, not for one that has not been found yet.

    The latest joint state received can be older than what the arms have done
    since: on a loaded machine, a fold goal sent right after another commander
    had started the arms (the client saw its ``executing`` status) was planned
    from the posture at rest before that, and the controller refused it 0.15 s
    after the other motion began ("point 0: r1_wrist_3_joint average velocity
    7.556 exceeds its limit 2"). A state measured after the call began shows
    every motion begun before the goal came. The controller's stamps are
    compared with ``io.now()``: the cell's clocks agree (one machine, or
    synchronized as ROS expects); one behind by more than the timeout is named.

    Arms that still move, or a controller whose latest status (``statuses``, a
    ``MessageLog``) is ``executing`` (a trajectory holding still for a while: a
    state at rest then says nothing of the next), are stopped and waited for up
    to ``margin`` (``execution_margin``, the controller's allowance for being
    late): only this node commands them, so they are on a trajectory whose stop
    has not reached the controller yet. A stop published while the controller
    was paused (SIGSTOP) is lost by the transport and repaired by reliable
    delivery, which holds back the stops after it too: measured 0.44 s and
    more than 1 s after the controller resumed, on its old trajectory
    meanwhile. A fold planned from a posture the arms have left is rejected.
    Once the stop is sent, only a state measured after it (its stamp not
    earlier) says where the stop left the arms: one measured before it and
    delivered late is of arms that went on.
    The waits count the running time (``states.running``)."""
    timeout = states.timeout
    asked = io.now()
    started = states.running.tick()
    deadline = started + timeout
    moving = stopped = stop_stamp = None
    while True:
        now = states.running.tick()
        try:
            state = states.fresh()
        except FoldAborted:
            if not states.ever_received:
                if now > started + max(timeout, discovery):
                    raise FoldAborted(f'no /joint_states came within service_wait {discovery:g} s of the '
                                      'fold: is the arm controller running?') from None
            elif now > deadline:
                raise
        else:
            if stopped is not None and state.stamp < stop_stamp:
                if now > deadline:
                    raise FoldAborted(f'no /joint_states measured after the stop within execution_margin '
                                      f'{margin:g} s: a fold starts from rest')
            elif state.stamp < asked:
                if now > deadline:
                    raise FoldAborted(
                        f'no /joint_states measured after the fold began within joint_state_timeout '
                        f'{timeout} s (the latest is stamped {asked - state.stamp:.3f} s before): is the arm '
                        "controller's clock behind this node's?")
            elif state.qd is not None:
                joint = int(np.argmax(np.abs(state.qd)))
                still = abs(state.qd[joint]) < REST_SPEED
                status = statuses.latest()
                executing = status is not None and status.state == 'executing'
                if still and not executing:
                    if stopped is not None:
                        io.log.info(f'the arms are at rest {time.monotonic() - stopped:.2f} s after the stop')
                    return state.q
                moving = ('the controller is executing a trajectory (the arms still for now)' if still else
                          f'the arms are moving ({states.joint_names[joint]} at {state.qd[joint]:.3g} rad/s)')
                if stopped is None:
                    io.log.warning(f'{moving} at the start of a fold: stopping them')
                    stop_stamp = io.now()
                    io.stop_arms()
                    stopped = time.monotonic()
                    deadline = now + margin
            if now > deadline:
                if stopped is None:
                    raise FoldAborted(f'no joint velocities in /joint_states within joint_state_timeout '
                                      f'{timeout} s: a fold starts from rest')
                raise FoldAborted(f'{moving} execution_margin {margin:g} s after a stop; a fold starts '
                                  'from rest')
        time.sleep(0.01)
