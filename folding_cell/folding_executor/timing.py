"""Time parametrisation of the fold with Ruckig, keeping the geometric path.

The IK samples ``q_i`` are interpolated by a cubic spline ``q(s)`` over the path
parameter

    s_i = sum_k sqrt(dx_k^2 + dy_k^2 + (rho dtheta_k)^2)

(arc length of the grasped edge in the fold plane, the edge's rotation weighted
by ``rotation_length`` rho so that a turn in place still advances ``s``). Then
only ``s(t)`` is left to choose, a one-DOF motion from rest at 0 to rest at
``S``: Ruckig's state-to-state problem. By the chain rule

    dq/dt     = q' sd
    d2q/dt2   = q'' sd^2 + q' sdd
    d3q/dt3   = q''' sd^3 + 3 q'' sd sdd + q' sddd

so bounds ``|sd| <= V``, ``|sdd| <= A``, ``|sddd| <= Jk`` keep every joint ``j``
within its velocity, acceleration and jerk limits ``v_j, a_j, j_j`` when, with
``d1, d2, d3`` the largest ``|q'|, |q''|, |q'''|`` of joint ``j`` along the path,

    d1 V <= v_j,    d2 V^2 + d1 A <= a_j,    d3 V^3 + 3 d2 V A + d1 Jk <= j_j,

and the grasped edge stays below the speed cap when ``max|p'| V <= v_grasp``.
:func:`path_bounds` picks such ``V, A, Jk``: ``V`` leaves at least half of each
acceleration budget and two thirds of each jerk budget, ``A`` at least a third
of each jerk budget, to the terms linear in ``A`` and ``Jk``. Bounds that hold
along the whole path make the fold slower than time-optimal where the path is
easy, which a quasi-static fold can afford; in exchange ``s(t)`` is Ruckig's
jerk-limited profile and the joints never leave ``q(s)``.
"""

import math
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory
from scipy.interpolate import CubicSpline

from folding_planner.errors import FoldingCellError, InvalidInputError

# Consecutive samples closer than this along s [m] are the same pose: the
# planner repeats a sample where two phases meet.
_SAME_SAMPLE = 1e-9


class TimingError(FoldingCellError):
    """Ruckig found no motion for the given path and limits."""


@dataclass(frozen=True)
class JointLimits:
    """Velocity, acceleration and jerk limit of every joint, in model order."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def from_config(cls, config, joint_names):
        """``config`` maps an arm joint name without its ``r1_``/``r2_`` prefix
        to ``{velocity, acceleration, jerk}`` (``joint_limits`` in cell.yaml)."""
        table = {kind: [] for kind in ('velocity', 'acceleration', 'jerk')}
        for name in joint_names:
            spec = config.get(name.split('_', 1)[1])
            if spec is None:
                raise InvalidInputError(f'cell config: joint_limits has no entry for {name}')
            for kind, values in table.items():
                value = float(spec[kind])
                if not (math.isfinite(value) and value > 0.0):
                    raise InvalidInputError(f'cell config: {kind} limit of {name} must be positive')
                values.append(value)
        return cls(**{kind: np.array(values) for kind, values in table.items()})


@dataclass(frozen=True)
class PathBounds:
    """Bounds ``V, A, Jk`` on the path parameter's derivatives."""

    velocity: float
    acceleration: float
    jerk: float


@dataclass(frozen=True)
class TimedTrajectory:
    """Joint trajectory sampled at ``time``: positions, velocities, accelerations
    (rows = samples, columns = joints in model order)."""

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration(self):
        return float(self.time[-1])


@dataclass(frozen=True)
class TimedPath(TimedTrajectory):
    """A timed fold: also the path parameter ``s(t)``, the spline ``q(s)`` and
    the bounds the profile was planned with."""

    s: np.ndarray
    spline: CubicSpline
    bounds: PathBounds


def path_parameter(x, y, theta, rotation_length):
    """``s_i`` of the module docstring, ``s_0 = 0``."""
    steps = np.sqrt(np.diff(x) ** 2 + np.diff(y) ** 2 + (rotation_length * np.diff(theta)) ** 2)
    return np.concatenate(([0.0], np.cumsum(steps)))


def piecewise_derivative_bounds(spline):
    """Largest ``|f'|, |f''|, |f'''|`` of a cubic spline per output column, exactly.

    On a piece ``f(h) = c0 h^3 + c1 h^2 + c2 h + c3``, ``h in [0, dh]``: ``f''`` is
    linear (extremes at the ends), ``f'''= 6 c0`` constant, and ``f'`` quadratic,
    so its extremes are at the ends or at ``h* = -c1 / (3 c0)`` inside the piece.
    Returns three arrays shaped like one spline value.
    """
    c0, c1, c2, _ = spline.c
    dh = np.diff(spline.x).reshape((-1,) + (1,) * (c0.ndim - 1))
    first_end = 3 * c0 * dh ** 2 + 2 * c1 * dh + c2
    with np.errstate(divide='ignore', invalid='ignore'):
        vertex = np.where(c0 != 0.0, -c1 / (3 * c0), 0.0)
    inside = (vertex > 0.0) & (vertex < dh)
    first_vertex = np.where(inside, 3 * c0 * vertex ** 2 + 2 * c1 * vertex + c2, 0.0)
    first = np.max(np.abs(np.stack((c2, first_end, first_vertex))), axis=(0, 1))
    second = np.max(np.abs(np.stack((2 * c1, 6 * c0 * dh + 2 * c1))), axis=(0, 1))
    third = np.max(np.abs(6 * c0), axis=0)
    return first, second, third


def largest_speed(spline):
    """Largest ``|p'(s)|`` of a vector-valued cubic spline, exactly.

    On a piece ``p'(h) = P h^2 + Q h + R``; ``|p'|^2`` is a quartic in ``h``
    whose extremes are at the piece's ends or at the real roots in the piece of
    ``4 P.P h^3 + 6 P.Q h^2 + 2 (Q.Q + 2 P.R) h + 2 Q.R``.
    """
    derivative = spline.derivative()
    candidates = list(spline.x)
    for piece, dh in enumerate(np.diff(spline.x)):
        p, q, r = derivative.c[:, piece]
        roots = np.roots([4 * p @ p, 6 * p @ q, 2 * (q @ q + 2 * p @ r), 2 * q @ r])
        real = roots[np.abs(roots.imag) < 1e-12].real
        candidates.extend(spline.x[piece] + real[(real > 0.0) & (real < dh)])
    return float(np.max(np.linalg.norm(derivative(np.array(candidates)), axis=1)))


def path_bounds(d1, d2, d3, limits, grasp_speed_bound):
    """``V, A, Jk`` satisfying the inequalities of the module docstring.

    ``d1, d2, d3`` are per joint; a joint that does not move along the path
    (``d1 = d2 = d3 = 0``) constrains nothing. ``grasp_speed_bound`` is
    ``v_grasp / max|p'|``.
    """
    v, a, j = limits.velocity, limits.acceleration, limits.jerk
    with np.errstate(divide='ignore', over='ignore'):
        velocity = min(grasp_speed_bound,
                       np.min(v / d1), np.min(np.sqrt(a / (2 * d2))), np.min(np.cbrt(j / (3 * d3))))
        acceleration = min(np.min((a - d2 * velocity ** 2) / d1),
                           np.min(j / (9 * d2 * velocity)))
        jerk = np.min((j - d3 * velocity ** 3 - 3 * d2 * velocity * acceleration) / d1)
    return PathBounds(float(velocity), float(acceleration), float(jerk))


def distinct_samples(s):
    """Mask of the samples that advance ``s`` (a repeated sample carries no motion)."""
    return np.concatenate(([True], np.diff(s) > _SAME_SAMPLE))


def plan_path_profile(length, bounds):
    """Ruckig's jerk-limited motion of ``s`` from rest at 0 to rest at ``length``."""
    parameters = InputParameter(1)
    parameters.current_position = [0.0]
    parameters.current_velocity = [0.0]
    parameters.current_acceleration = [0.0]
    parameters.target_position = [length]
    parameters.target_velocity = [0.0]
    parameters.target_acceleration = [0.0]
    parameters.max_velocity = [bounds.velocity]
    parameters.max_acceleration = [bounds.acceleration]
    parameters.max_jerk = [bounds.jerk]
    profile = Trajectory(1)
    result = Ruckig(1).calculate(parameters, profile)
    if result not in (Result.Working, Result.Finished):
        raise TimingError(f'Ruckig found no profile along the fold path ({result}; bounds {bounds})')
    return profile


def sample_times(duration, sample_period):
    """``0, T, 2T, ...`` and the end time itself."""
    times = np.arange(0.0, duration, sample_period)
    return np.append(times, duration) if duration - times[-1] > 1e-9 else times


def time_fold_path(q, x, y, theta, limits, grasp_speed_max, rotation_length, sample_period):
    """Time the joint path ``q`` (one row per fold sample ``(x, y, theta)``).

    Returns a :class:`TimedPath` sampled every ``sample_period`` seconds whose
    joints follow ``q(s)`` (module docstring) and meet ``limits``, with the
    grasped edge no faster than ``grasp_speed_max`` [m/s].
    """
    for name, value in (('grasp_speed_max', grasp_speed_max), ('rotation_length', rotation_length),
                        ('sample_period', sample_period)):
        if not (math.isfinite(value) and value > 0.0):
            raise InvalidInputError(f'timing: {name} must be positive, got {value}')
    s = path_parameter(x, y, theta, rotation_length)
    keep = distinct_samples(s)
    if np.count_nonzero(keep) < 2:
        raise InvalidInputError('timing: the fold path does not move')
    s = s[keep]
    spline = CubicSpline(s, np.asarray(q, dtype=float)[keep])
    d1, d2, d3 = piecewise_derivative_bounds(spline)
    edge_rate = largest_speed(CubicSpline(s, np.column_stack((x, y))[keep]))
    bounds = path_bounds(d1, d2, d3, limits, grasp_speed_max / edge_rate)
    profile = plan_path_profile(float(s[-1]), bounds)
    times = sample_times(profile.duration, sample_period)
    states = np.array([[value[0] for value in profile.at_time(t)] for t in times])
    position = np.clip(states[:, 0], 0.0, s[-1])
    rate, acceleration = states[:, 1:2], states[:, 2:3]
    slope, curvature = spline(position, 1), spline(position, 2)
    return TimedPath(time=times, q=spline(position), qd=slope * rate,
                     qdd=curvature * rate ** 2 + slope * acceleration,
                     s=position, spline=spline, bounds=bounds)


def time_joint_motion(q_from, q_to, limits, sample_period):
    """Ruckig's jerk-limited, phase-synchronised motion from rest at ``q_from``
    to rest at ``q_to`` (the move onto the fold's first sample)."""
    dofs = len(q_from)
    parameters = InputParameter(dofs)
    parameters.current_position = list(map(float, q_from))
    parameters.current_velocity = [0.0] * dofs
    parameters.current_acceleration = [0.0] * dofs
    parameters.target_position = list(map(float, q_to))
    parameters.target_velocity = [0.0] * dofs
    parameters.target_acceleration = [0.0] * dofs
    parameters.max_velocity = list(limits.velocity)
    parameters.max_acceleration = list(limits.acceleration)
    parameters.max_jerk = list(limits.jerk)
    parameters.synchronization = Synchronization.Phase
    motion = Trajectory(dofs)
    result = Ruckig(dofs).calculate(parameters, motion)
    if result not in (Result.Working, Result.Finished):
        raise TimingError(f'Ruckig found no joint motion to the fold start ({result})')
    times = sample_times(max(motion.duration, sample_period), sample_period)
    states = np.array([motion.at_time(t) for t in times])
    return TimedTrajectory(time=times, q=states[:, 0], qd=states[:, 1], qdd=states[:, 2])


def append_trajectory(first, second):
    """``second`` started where ``first`` ends (its first sample, the shared
    state, dropped)."""
    return TimedTrajectory(
        time=np.concatenate((first.time, first.duration + second.time[1:])),
        q=np.vstack((first.q, second.q[1:])),
        qd=np.vstack((first.qd, second.qd[1:])),
        qdd=np.vstack((first.qdd, second.qdd[1:])))
