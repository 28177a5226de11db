"""The fake hardware's strip: a digital twin that follows the executed grasp path.

The twin has its own true material ``eta_m`` and length. While the arms move,
the grasp frame's world pose (forward kinematics of the executed joints) is
mapped back into the fold plane of the strip's placement (inverse of
``placement``'s mapping):

    x = (p - o) . u,    y = (p - o) . e,    theta = atan2(t . e, t . u),  t = -x_g

The fold starts where the gripper holds the flat strip's edge (the last time the
executed path is at ``x = 0``, on the table, ``theta = pi``); the approach before
it is no part of the fold. That path, resampled evenly along its arc length
as the planner samples a trajectory (``twin_fold_path``), is what
``folding_planner.simulation.simulate_fold`` (eq. 9) folds the twin's material
along; its displacement is the fold's outcome. A twin with internal friction
(``friction``, the friction curvature of its bending law) folds with it, and
the ideal elastic strip of the same eta is folded beside it: the fabric's
outcome and the planner's model on the same executed path.
"""

import math
from dataclasses import dataclass

import numpy as np

from folding_common.errors import InvalidInputError
from folding_planner.simulation import simulate_fold
from folding_planner.strip.model import Y_REST
from folding_planner.trajectories import ANGLE_WEIGHT
from folding_workcell.cell import grasp_poses_of
from folding_workcell.fold_path import distinct_samples, path_parameter
from folding_workcell.placement import strip_axes

# How far [m, in the metric of the path parameter] the twin's resampled path
# may leave the recorded one: a twentieth of the executed path's deviation
# from the plan (0.24-0.43 mm for a bvp fold), so the twin folds the path the
# arms took, not a chord of it.
PATH_TOLERANCE = 2e-5


@dataclass(frozen=True)
class ExecutedFold:
    """The executed path of the grasped edge in the fold plane, shaped like a
    planner trajectory for ``simulate_fold``."""

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    length: float


def fold_plane_pose(world_from_table, placement, pose):
    """``(x, y, theta)`` in the strip's fold plane of a grasp frame's world pose."""
    local = world_from_table.actInv(pose)
    u, _, e = strip_axes(placement.yaw)
    offset = local.translation - np.array([placement.x, placement.y, 0.0])
    tangent = -local.rotation[:, 0]
    return float(offset @ u), float(offset @ e), math.atan2(float(tangent @ e), float(tangent @ u))


def at_flat_edge(pose, position_tolerance, angle_tolerance):
    """Whether a fold-plane gripper ``pose`` ``(x, y, theta)`` is at the flat strip's edge,
    where it takes hold: ``|x|`` and ``y - Y_REST`` within ``position_tolerance``, theta
    within ``angle_tolerance`` of pi (modulo a turn)."""
    x, y, theta = pose
    return (abs(x) <= position_tolerance and y <= Y_REST + position_tolerance
            and abs(math.remainder(theta - math.pi, 2 * math.pi)) <= angle_tolerance)


def executed_fold_path(x, y, theta, table_height, position_tolerance, angle_tolerance):
    """The samples from the last one where the gripper holds the flat strip's
    edge: ``|x| <= tol``, ``y <= table_height + tol``, ``|theta - pi| <= tol``
    (``theta`` unwrapped first: atan2 may give ``-pi`` for ``pi``)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    theta = np.unwrap(np.asarray(theta, dtype=float))
    theta += 2 * math.pi * round((math.pi - theta[0]) / (2 * math.pi))
    at_edge = np.flatnonzero((np.abs(x) <= position_tolerance) & (y <= table_height + position_tolerance)
                             & (np.abs(theta - math.pi) <= angle_tolerance))
    if at_edge.size == 0:
        raise InvalidInputError('the gripper never held the flat strip at its edge')
    start = at_edge[-1]
    return x[start:], y[start:], theta[start:]


def resample_fold_path(x, y, theta, samples, rotation_length, tolerance=PATH_TOLERANCE):
    """``samples`` poses evenly spaced along the path parameter ``s`` of
    ``fold_path.path_parameter`` with the angle weighted by ``rotation_length``
    (linear between the recorded poses), and the recorded poses needed to keep
    the polyline through them within ``tolerance`` of the recorded path.

    Even samples cut a sharp turn of the path: 400 of them along a bvp fold
    leave its path by up to 0.7 mm where the gripper turns down to the first
    touch, more than the executed path's whole deviation from the plan. So,
    while some recorded pose is further than ``tolerance`` (in the metric of
    ``s``) from the polyline at its own ``s``, the furthest such pose of each
    piece of the polyline is added to it (Douglas and Peucker's refinement
    on top of the even samples): a few dozen poses more, all near the turns.
    """
    s = path_parameter(x, y, theta, rotation_length)
    keep = distinct_samples(s)
    if np.count_nonzero(keep) < 2:
        raise InvalidInputError('the executed fold path does not move')
    s = s[keep]
    recorded = np.array([np.asarray(values, dtype=float)[keep] for values in (x, y, theta)])
    weight = np.array([[1.0], [1.0], [rotation_length]])
    grid = np.linspace(0.0, s[-1], samples)
    while True:
        poses = np.array([np.interp(grid, s, values) for values in recorded])
        chord = np.array([np.interp(s, grid, values) for values in poses])
        error = np.sqrt((((chord - recorded) * weight) ** 2).sum(axis=0))
        far = np.flatnonzero(error > tolerance)
        if far.size == 0:
            return tuple(poses)
        piece = np.searchsorted(grid, s[far], side='right')
        order = np.lexsort((-error[far], piece))
        worst, piece = far[order], piece[order]
        first_of_piece = np.concatenate(([True], np.diff(piece) != 0))
        grid = np.union1d(grid, s[worst[first_of_piece]])


def twin_fold_path(x, y, theta, length, samples, rotation_length, grasp_tolerance):
    """The path the twin folds along, from fold-plane poses of the grasp frame.

    From where the gripper holds the flat strip's edge (``executed_fold_path``;
    the angle's tolerance is the position's over ``rotation_length``, the same
    tolerance in the path parameter of the timing), resampled evenly
    (``resample_fold_path``) with the planner's weight of the angle,
    ``ANGLE_WEIGHT * length`` (``trajectories.resample_poses``): the
    simulation's steps are counted in samples, so a planned path given to the
    twin is folded on the plan's own samples, whatever the strip's length.
    """
    held = executed_fold_path(x, y, theta, Y_REST, grasp_tolerance, grasp_tolerance / rotation_length)
    return ExecutedFold(*resample_fold_path(*held, samples, ANGLE_WEIGHT * length), length=length)


def fold_plane_path(cell, placement, arm, q_rows):
    """``(x, y, theta)`` arrays of ``arm``'s grasp frame in the fold plane, one per
    row of joint positions (in ``cell.joint_names`` order): the executed path."""
    data = cell.model.createData()
    poses = [fold_plane_pose(cell.world_from_table, placement, grasp_poses_of(cell, q, data)[arm])
             for q in q_rows]
    return tuple(np.array(values) for values in zip(*poses))


def simulate_executed_fold(path, eta_m, friction=0.0):
    """Eq. (9) along the executed path: the twin's ``FoldSimulation``; with
    ``friction``, the friction curvature ``kappa_f`` [1/m] of its bending law
    (``folding_planner.strip.hysteresis``)."""
    return simulate_fold(path, eta_m, friction=friction)


@dataclass(frozen=True)
class TwinFold:
    """What folding the twin gives the fake hardware: small and picklable (it comes back
    from a worker process), the strip's shape at the end in the fold plane. With
    friction, ``elastic`` is the displacement the ideal elastic strip of the same eta
    has on the same path (None without friction, or when it never touched)."""

    touched: bool
    displacement: float
    x: np.ndarray
    y: np.ndarray
    elastic: float = None


def fold_twin(poses, length, eta_m, samples, rotation_length, grasp_tolerance, friction=0.0):
    """The twin folded (eq. 9) along the recorded grasp ``poses`` (fold-plane
    ``(x, y, theta)`` rows), on :func:`twin_fold_path`, with the friction curvature
    ``friction`` [1/m] (0: the ideal elastic strip); with friction also the elastic
    strip, for the planner's model beside the fabric's.

    The fake hardware runs it in a worker process: seconds of Python numerics would
    otherwise hold the GIL its 100 Hz controller loop needs."""
    path = twin_fold_path(*np.array(poses).T, length, samples, rotation_length, grasp_tolerance)
    simulation = simulate_executed_fold(path, eta_m, friction)
    elastic = None
    if friction:
        ideal = simulate_executed_fold(path, eta_m)
        elastic = float(ideal.displacement) if ideal.touched else None
    final = simulation.states[-1]
    return TwinFold(bool(simulation.touched), float(simulation.displacement),
                    np.asarray(final.x, dtype=float), np.asarray(final.y, dtype=float), elastic)


def strip_points_in_world(world_from_table, placement, x, y):
    """World points of a strip shape given in the fold plane, along the strip's
    centre line (for a marker)."""
    u, _, e = strip_axes(placement.yaw)
    origin = np.array([placement.x, placement.y, 0.0])
    table_points = origin + np.outer(x, u) + np.outer(y, e)
    return table_points @ world_from_table.rotation.T + world_from_table.translation
