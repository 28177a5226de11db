"""The in-fold estimator's table: the strip's profile for a grid of eta along a trajectory.

A fold of a category runs that category's ``bvp`` trajectory (``eta_t``). At
a gripper pose on its forward phase the strip of a material ``eta`` is the
equilibrium of eq. (9) at that pose; the camera sees its profile. So for each
trajectory the table holds, at every sample of the forward phase and for every
``eta`` of a log-spaced grid, the profile ``(x(s), y(s))`` at ``PROFILE_POINTS``
arc lengths: the states of ``folding_planner.clamped_strip.ClampedStrip``
stepped along the trajectory's poses, as the fake hardware's twin steps along
the executed ones (so the two agree to the executed path's deviation from the
plan, 0.02 mm median and 0.24 mm at most over a bvp fold's forward phase).

Rows start at the first sample where the strip is clamped (``START_LIFT``:
below it eq. (9) is ill-posed and every eta lies flat alike). A material whose
state cannot be followed to a sample (a snap in the forward phase; none of
the grid along Table 1's four trajectories has one) has NaN there.

Two interpolations, both checked against direct solves (tests): between
samples (linear in the pose along the trajectory) and between grid points
(linear in ``log eta``: 0.07 mm at the middle of a step of 1.78, so
``GRID_POINTS`` over two decades is far below the camera's noise).

Tables are cached on disk per trajectory (``eta_t``, length, model version,
grid) like the trajectory library, written to a temporary name and renamed.
"""

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from folding_common.errors import SolverError
from folding_common.paths import built_once, cache_dir
from folding_planner.clamped_strip import ClampedStrip, START_LIFT
from folding_planner.library import TrajectoryLibrary
from folding_planner.strip.model import MODEL_VERSION, Y_REST
from folding_planner.trajectories import ANGLE_WEIGHT

# The grid of materials: Table 1's fabrics (5.2e4 ... 4.7e5) and a half decade
# beyond on either side, so an estimate outside every category still has a
# bracket.
GRID_ETA = (1.0e4, 1.0e6)
GRID_POINTS = 15
# Arc-length points of a stored profile: 2.5 mm apart on a 1 m strip, a sixth
# of the tightest radius in a forward phase at eta = 1e6 (the bending length,
# 1 cm): linear interpolation between them is off by h^2 / (8 R) = 0.08 mm.
PROFILE_POINTS = 401


@dataclass(frozen=True)
class TrajectoryTable:
    """Profiles of a grid of materials along one trajectory's forward phase.

    ``poses[i]`` is the trajectory's sample ``first_sample + i`` as
    ``(x, y, theta)``; ``profiles[e, i]`` the profile of ``eta[e]`` there,
    rows ``(x, y)`` at the arc lengths ``s`` (float32).
    """

    eta_t: float
    length: float
    first_sample: int
    poses: np.ndarray
    eta: np.ndarray
    s: np.ndarray
    profiles: np.ndarray

    @property
    def rows(self):
        return len(self.poses)

    def locate(self, pose):
        """``(row, w, distance)``: the nearest point to ``pose`` on the polyline through
        ``poses`` (the angle weighted as ``trajectories.resample_poses`` does), between
        rows ``row`` and ``row + 1`` at fraction ``w``, and its distance [m]."""
        weight = np.array([1.0, 1.0, ANGLE_WEIGHT * self.length])
        vertices = self.poses * weight
        point = np.asarray(pose, dtype=float) * weight
        start, segment = vertices[:-1], np.diff(vertices, axis=0)
        length2 = np.einsum('kd,kd->k', segment, segment)
        with np.errstate(invalid='ignore', divide='ignore'):
            w = np.clip(np.einsum('kd,kd->k', point - start, segment) / length2, 0.0, 1.0)
        w = np.nan_to_num(w)
        distance = np.linalg.norm(start + w[:, None] * segment - point, axis=1)
        row = int(np.argmin(distance))
        return row, float(w[row]), float(distance[row])

    def profiles_at(self, row, w):
        """Every grid material's profile at fraction ``w`` between rows ``row`` and
        ``row + 1``, shape ``(eta, s, 2)``, float64."""
        first = self.profiles[:, row].astype(float)
        return first if w <= 0.0 else (1.0 - w) * first + w * self.profiles[:, row + 1]


def grid(lo=GRID_ETA[0], hi=GRID_ETA[1], points=GRID_POINTS):
    return np.logspace(math.log10(lo), math.log10(hi), points)


def forward_samples(trajectory):
    """Number of leading samples of a trajectory labelled ``forward``."""
    phase = list(trajectory.phase)
    return next((i for i, label in enumerate(phase) if label != 'forward'), len(phase))


def build_table(trajectory, etas=None, points=PROFILE_POINTS, progress=None):
    """The table of ``trajectory`` (a planner ``FoldTrajectory``) for the materials ``etas``."""
    etas = grid() if etas is None else np.asarray(etas, dtype=float)
    length = float(trajectory.length)
    poses = np.column_stack((trajectory.x, trajectory.y, trajectory.theta))[:forward_samples(trajectory)]
    lifted = np.flatnonzero(poses[:, 1] - Y_REST >= START_LIFT * length)
    if lifted.size < 2:
        raise SolverError('the forward phase never lifts the strip far enough to clamp it',
                          state='in-fold table')
    first = int(lifted[0])
    s = np.linspace(0.0, length, points)
    profiles = np.full((len(etas), len(poses) - first, points, 2), np.nan, dtype=np.float32)
    for k, eta in enumerate(etas):
        strip = ClampedStrip(eta, length)
        try:
            for i, pose in enumerate(poses):
                state = strip.step_to(pose)
                if i >= first and not strip.snapping:
                    profiles[k, i - first] = state(s)[:2].T
        except SolverError:
            pass
        if progress is not None:
            progress(k + 1, len(etas))
    return TrajectoryTable(eta_t=float(trajectory.eta_t), length=length, first_sample=first,
                           poses=poses[first:], eta=etas, s=s, profiles=profiles)


def _table_path(eta_t, length, etas, points):
    key = (f'bvp_eta{eta_t:.5e}_L{length:.4f}_{MODEL_VERSION}_grid{etas[0]:.3e}-{etas[-1]:.3e}'
           f'x{len(etas)}_s{points}')
    return os.path.join(cache_dir('in_fold_tables'), key + '.npz')


def store_table(table, path):
    tmp = f'{path}.{os.getpid()}.tmp.npz'
    meta = {'eta_t': table.eta_t, 'length': table.length, 'first_sample': table.first_sample}
    np.savez(tmp, meta=json.dumps(meta), poses=table.poses, eta=table.eta, s=table.s,
             profiles=table.profiles)
    os.replace(tmp, path)


def load_table(path):
    """The stored table, or None when there is none (or it is unreadable)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data['meta']))
            return TrajectoryTable(eta_t=meta['eta_t'], length=meta['length'],
                                   first_sample=meta['first_sample'], poses=np.array(data['poses']),
                                   eta=np.array(data['eta']), s=np.array(data['s']),
                                   profiles=np.array(data['profiles']))
    except (OSError, KeyError, ValueError):
        return None


def trajectory_table(eta_t, length, etas=None, points=PROFILE_POINTS, library=None, progress=None,
                     wait=True):
    """The table of the ``bvp`` trajectory of ``eta_t`` for a strip of ``length``: from the
    disk cache, else built (the trajectory from the library, planned if missing) and stored.
    A table another process is building is waited for; with ``wait`` False the answer is
    then None."""
    etas = grid() if etas is None else np.asarray(etas, dtype=float)
    path = _table_path(eta_t, length, etas, points)

    def build_and_store():
        trajectory, _ = (library or TrajectoryLibrary.default()).plan(eta_t, length, 'bvp')
        table = build_table(trajectory, etas, points, progress)
        store_table(table, path)
        return table

    return built_once(path, lambda: load_table(path), build_and_store, wait)[0]


def trajectory_tables(eta_ts, length, progress=None):
    """The tables of the trajectories of ``eta_ts`` (:func:`trajectory_table` each), the
    ones no other process is building first: processes that need the same tables at once
    (two test workers, an estimator and a demo) build them between them, not one after
    the other. ``progress(eta_t)`` is called once per table, before it is first looked for."""
    tables = {}
    for wait in (False, True):
        for eta_t in eta_ts:
            if eta_t not in tables:
                if progress is not None and not wait:
                    progress(eta_t)
                table = trajectory_table(eta_t, length, wait=wait)
                if table is not None:
                    tables[eta_t] = table
    return [tables[eta_t] for eta_t in eta_ts]
