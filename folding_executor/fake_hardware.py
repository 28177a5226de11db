"""The arms' controller on mock hardware, without ROS.

Behaves like ros2_control's joint_trajectory_controller with perfect (mock)
actuators: the commanded state is the state.

- Every trajectory is checked before it is accepted (:func:`validate_trajectory`):
  known, distinct joint names; one finite value per joint in every field;
  ``time_from_start`` strictly increasing; positions within the joint limits,
  given velocities and accelerations within theirs, and the average velocity
  between consecutive points (from the current position to the first) too, which
  also catches a jump commanded without velocities. A rejected trajectory leaves
  the current motion untouched.
- An accepted trajectory replaces the current one. It starts from the current
  state, which becomes its point at ``t = 0``, and is interpolated between points
  as the controller does: quintic when positions, velocities and accelerations
  are given, cubic with positions and velocities, linear with positions only.
  Joints the trajectory does not name hold their positions.
- A trajectory's start time (``header.stamp``; zero: on arrival) places its
  ``time_from_start`` on the controller's clock, as the joint_trajectory_controller
  does: a trajectory that arrives after its start has its past points dropped and
  goes from the current state to the first point still ahead (:func:`points_ahead`).
  A client that replaces a running motion with one that follows it up to a later
  point (a re-planned fold) stamps it, so the time it spends on the way does not
  shift the new motion against the old. A start ahead of the controller's clock
  is taken as the arrival (no client of this cell sends one).
- After the last point the arms hold it; an empty trajectory stops the arms and
  holds them where they are (that is how a cancelled fold stops).
- ``speed_scale`` is the speed override of an industrial arm's teach pendant:
  trajectories run on a clock that advances at this fraction of wall time, so
  at 0.5 every motion takes twice as long along the same path and 0 pauses it.
  It can change at any moment, also in the middle of a motion.
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from folding_common.errors import FoldingCellError, InvalidInputError


class TrajectoryRejected(FoldingCellError):
    """A trajectory the controller refuses; the message is the reason."""


@dataclass(frozen=True)
class JointTrajectoryCommand:
    """A ``trajectory_msgs/JointTrajectory`` as arrays: rows are points.

    ``velocities``/``accelerations`` are None when no point carries them.
    """

    joint_names: tuple
    times: np.ndarray
    positions: np.ndarray
    velocities: Optional[np.ndarray] = None
    accelerations: Optional[np.ndarray] = None


@dataclass(frozen=True)
class ControllerLimits:
    """Per controller joint: position range, velocity and acceleration limits;
    ``tolerance`` is the relative margin a command may exceed them by, and
    ``start_tolerance`` [rad] how far a point at time 0 may be from the current
    position."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    tolerance: float
    start_tolerance: float


@dataclass(frozen=True)
class Status:
    """What the controller reports (``folding_interfaces/msg/ControllerStatus``)."""

    state: str
    message: str


def _check_field(name, values, points, joints):
    if values.shape != (points, joints):
        raise TrajectoryRejected(f'{name}: every point needs {joints} values, one per joint')
    bad = np.argwhere(~np.isfinite(values))
    if bad.size:
        raise TrajectoryRejected(f'point {bad[0][0]}: {name} is not finite')


def _check_limit(name, values, bound, joint_names, tolerance):
    excess = np.abs(values) - bound * (1.0 + tolerance)
    point, joint = np.unravel_index(np.argmax(excess), excess.shape)
    if excess[point, joint] > 0.0:
        raise TrajectoryRejected(
            f'point {point}: {joint_names[joint]} {name} {abs(values[point, joint]):.4g} '
            f'exceeds its limit {bound[joint]:.4g}')


def points_ahead(command, late):
    """``command`` as the controller runs it when it arrives ``late`` [s] after its
    start: the points still ahead, timed from the arrival."""
    ahead = np.asarray(command.times, dtype=float) > late
    fields = {name: None if getattr(command, name) is None else getattr(command, name)[ahead]
              for name in ('positions', 'velocities', 'accelerations')}
    return JointTrajectoryCommand(command.joint_names, command.times[ahead] - late, **fields)


def validate_trajectory(command, controller_joints, limits, current_positions, late=0.0):
    """Raise :class:`TrajectoryRejected` with the reason if ``command`` (not empty)
    is not a trajectory the controller may execute from ``current_positions``,
    arriving ``late`` [s] after its start (its points before then are not run);
    else return what the controller runs (:func:`points_ahead`)."""
    names = list(command.joint_names)
    unknown = [name for name in names if name not in controller_joints]
    if unknown:
        raise TrajectoryRejected(f'unknown joints: {", ".join(unknown)}')
    if len(set(names)) != len(names):
        raise TrajectoryRejected('a joint is named twice')
    points = len(command.times)
    times = np.asarray(command.times, dtype=float)
    if not np.all(np.isfinite(times)):
        raise TrajectoryRejected('time_from_start is not finite')
    steps = np.diff(np.concatenate(([0.0], times)))
    if times[0] < 0.0 or np.any(steps[1:] <= 0.0):
        point = 0 if times[0] < 0.0 else int(np.argmax(steps[1:] <= 0.0)) + 1
        raise TrajectoryRejected(f'point {point}: time_from_start not strictly increasing')
    _check_field('positions', command.positions, points, len(names))
    for name in ('velocities', 'accelerations'):
        values = getattr(command, name)
        if values is not None:
            _check_field(name, values, points, len(names))
    index = [controller_joints.index(name) for name in names]
    lower, upper = limits.lower[index], limits.upper[index]
    outside = (command.positions < lower) | (command.positions > upper)
    if np.any(outside):
        point, joint = np.argwhere(outside)[0]
        raise TrajectoryRejected(
            f'point {point}: {names[joint]} position {command.positions[point, joint]:.4f} '
            f'outside its limits [{lower[joint]:.4f}, {upper[joint]:.4f}]')
    velocity, acceleration = limits.velocity[index], limits.acceleration[index]
    if command.velocities is not None:
        _check_limit('velocity', command.velocities, velocity, names, limits.tolerance)
    if command.accelerations is not None:
        _check_limit('acceleration', command.accelerations, acceleration, names, limits.tolerance)
    if late > 0.0:
        if times[-1] <= late:
            raise TrajectoryRejected(f'every point is past: it arrived {late:.3f} s after its start '
                                     f'(header.stamp), its last point is at {times[-1]:.3f} s')
        command = points_ahead(command, late)
        steps = np.diff(np.concatenate(([0.0], command.times)))
    start = np.asarray(current_positions, dtype=float)[index]
    travelled = np.abs(np.diff(np.vstack((start, command.positions)), axis=0))
    if steps[0] == 0.0:
        if np.any(travelled[0] > limits.start_tolerance):
            raise TrajectoryRejected(
                f'point 0: at time 0 but {np.max(travelled[0]):.4f} rad from the current position')
        travelled, steps = travelled[1:], steps[1:]
    _check_limit('average velocity', travelled / steps[:, None], velocity, names, limits.tolerance)
    return command


def hermite_coefficients(p0, v0, a0, p1, v1, a1, duration):
    """Coefficients ``c_0..c_5`` of ``p(t) = sum c_k t^k`` on ``[0, T]`` matching
    position, velocity and acceleration at both ends (quintic Hermite)."""
    T = duration
    dp = p1 - p0
    return np.array([
        p0, v0, 0.5 * a0,
        (20 * dp - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T ** 2) / (2 * T ** 3),
        (-30 * dp + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T ** 2) / (2 * T ** 4),
        (12 * dp - 6 * (v1 + v0) * T + (a1 - a0) * T ** 2) / (2 * T ** 5)])


def segment_coefficients(p0, v0, a0, p1, v1, a1, duration, order):
    """The controller's interpolation of segments: ``order`` 5 (quintic), 3
    (cubic: end accelerations free, ``c_4 = c_5 = 0``) or 1 (linear).

    Works on one segment or on many at once (rows, with ``duration`` a column);
    the result's first axis is the power of ``t``.
    """
    T = duration
    zero = np.zeros_like(p0)
    if order == 5:
        return hermite_coefficients(p0, v0, a0, p1, v1, a1, T)
    if order == 3:
        dp = p1 - p0
        return np.array([p0, v0, (3 * dp - (2 * v0 + v1) * T) / T ** 2,
                         (-2 * dp + (v0 + v1) * T) / T ** 3, zero, zero])
    return np.array([p0, (p1 - p0) / T, zero, zero, zero, zero])


def evaluate_polynomial(coefficients, t):
    """Position, velocity and acceleration of ``sum c_k t^k`` at ``t``."""
    powers = t ** np.arange(6)
    k = np.arange(6)
    position = powers @ coefficients
    velocity = (k[1:] * powers[:-1]) @ coefficients[1:]
    acceleration = (k[2:] * (k[2:] - 1) * powers[:-2]) @ coefficients[2:]
    return position, velocity, acceleration


class FakeController:
    """State of the mock arms and of the trajectory being executed.

    ``sample(now)`` gives the joint state at time ``now`` (seconds on any
    monotonic clock); ``command(trajectory, now, start)`` takes a new trajectory
    whose time 0 is ``start`` on the same clock (None: ``now``). Both
    return the :class:`Status` when it changes, else None. ``speed_scale``
    (0..1) is the pendant's speed override.
    """

    def __init__(self, joint_names, limits, initial_positions):
        self.joint_names = list(joint_names)
        self.limits = limits
        zeros = np.zeros(len(self.joint_names))
        self._hold = (np.array(initial_positions, dtype=float), zeros, zeros)
        self._segments = None
        self.status = Status('idle', 'holding the initial posture')
        self.speed_scale = 1.0
        self._wall = None
        self._time = 0.0

    def _trajectory_time(self, now):
        """The trajectories' clock at wall time ``now``: it runs at ``speed_scale``
        (equal to ``now`` while the override stays at 1)."""
        if self._wall is None:
            self._time = now
        else:
            self._time += max(now - self._wall, 0.0) * self.speed_scale
        self._wall = now
        return self._time

    def command(self, trajectory, now, start=None):
        """Accept or reject ``trajectory`` (a :class:`JointTrajectoryCommand`) starting
        at wall time ``start`` (None: ``now``, its arrival)."""
        # The wall time since its start, on the trajectories' clock (the override).
        late = 0.0 if start is None else max(now - start, 0.0) * self.speed_scale
        now = self._trajectory_time(now)
        position, velocity, acceleration = self._state_at(now)[0]
        if len(trajectory.times) == 0:
            self._hold = (position, np.zeros_like(position), np.zeros_like(position))
            self._segments = None
            return self._report('holding', 'stopped by an empty trajectory: holding position')
        try:
            trajectory = validate_trajectory(trajectory, self.joint_names, self.limits, position, late)
        except TrajectoryRejected as reason:
            return Status('rejected', str(reason))
        self._segments = self._plan_segments(trajectory, now, position, velocity, acceleration)
        return self._report('executing', f'executing {len(trajectory.times)} points '
                                         f'over {trajectory.times[-1]:.3f} s')

    def _plan_segments(self, trajectory, now, position, velocity, acceleration):
        """Polynomial pieces from the current state through every point:
        ``(start times, durations, coefficients[piece, power, joint], end state)``."""
        index = [self.joint_names.index(name) for name in trajectory.joint_names]
        order = 1 if trajectory.velocities is None else 3 if trajectory.accelerations is None else 5
        points = len(trajectory.times)
        zero = np.zeros_like(position)
        states = []
        # Joints the trajectory does not name stay where they are, at rest.
        for current, unnamed, given in ((position, position, trajectory.positions),
                                        (velocity, zero, trajectory.velocities),
                                        (acceleration, zero, trajectory.accelerations)):
            full = np.tile(unnamed, (points, 1))
            if given is not None:
                full[:, index] = given
            states.append(np.vstack((current, full)))
        times = np.concatenate(([0.0], trajectory.times))
        durations = np.diff(times)
        moving = durations > 0.0
        coefficients = segment_coefficients(
            *(state[:-1][moving] for state in states), *(state[1:][moving] for state in states),
            durations[moving][:, None], order)
        end = (states[0][-1], zero, zero)
        return now + times[:-1][moving], durations[moving], np.moveaxis(coefficients, 0, 1), end

    def sample(self, now):
        """``((position, velocity, acceleration), status change or None)`` at wall
        time ``now``; rates are per wall-clock second, i.e. slowed by the override."""
        (position, velocity, acceleration), change = self._state_at(self._trajectory_time(now))
        scale = self.speed_scale
        return (position, velocity * scale, acceleration * scale ** 2), change

    def _state_at(self, now):
        """State and status change at ``now`` on the trajectories' clock."""
        if self._segments is None:
            return self._hold, None
        starts, durations, coefficients, end_state = self._segments
        piece = int(np.searchsorted(starts + durations, now, side='right'))
        if piece >= len(starts):
            self._hold = end_state
            self._segments = None
            return self._hold, self._report('done', 'trajectory finished: holding its last point')
        local = min(max(now - starts[piece], 0.0), durations[piece])
        return evaluate_polynomial(coefficients[piece], local), None

    def _report(self, state, message):
        self.status = Status(state, message)
        return self.status


def limits_from_cell(cell, joint_limits, tolerance, start_tolerance):
    """Controller limits from the cell model (positions) and its configured
    velocity and acceleration limits (a ``folding_workcell.cell.JointLimits``)."""
    for name, value in (('tolerance', tolerance), ('start_tolerance', start_tolerance)):
        if not (math.isfinite(value) and value >= 0.0):
            raise InvalidInputError(f'controller limits: {name} must be a non-negative number')
    return ControllerLimits(lower=cell.model.lowerPositionLimit.copy(),
                            upper=cell.model.upperPositionLimit.copy(),
                            velocity=joint_limits.velocity.copy(),
                            acceleration=joint_limits.acceleration.copy(),
                            tolerance=tolerance, start_tolerance=start_tolerance)
