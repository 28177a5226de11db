"""The in-fold estimator between messages: joint states, the strip's placement,
camera frames in, estimates out (ROS-free; ``node.py`` converts the messages).

A camera frame is the strip's profile as points in the cell's world frame and
the stamp of the image. The gripper's pose at that stamp comes from the joint
states (buffered ``JOINT_STATE_BUFFER`` seconds, interpolated between the two
around the stamp) through the cell's forward kinematics; the holding arm and
the fold plane from the placement the executor latches for each fold. Points
and pose are mapped into the fold plane (``strip_camera.world_to_profile``,
``strip_twin.fold_plane_pose``); points further than ``plane_tolerance``
off the plane are not the strip. ``in_fold_fit`` does the rest.

The pose must be known to a few hundredths of a millimetre. A strip's profile
changes far more with the gripper's pose than with eta: on the firm
trajectory's forward phase (eta 3e5, the fit over the whole phase, offline),
every pose 0.5 mm off across the path moves the estimate by +16 % (in y) to
+19 % (in x), and half a sample (1.5 mm) along it to the grid's edge. So a
frame whose two joint states are more than ``joint_state_gap`` apart is not
used: joint states were lost (a stalled process; a reader's queue that
overflowed) and the pose between them is a guess. Linear interpolation of the
joints is off by about ``a dt^2 / 8``; over the firm forward phase (the
executed joints, 20 Hz frames) it is 0 at the median, where the gripper moves
at constant speed, and at most 0.68 mm over 100 ms, so 0.04 mm over the
default 25 ms (one lost message of the fake hardware's 100 Hz). Measured over
DDS before this rule: the estimator stopped for 1.2 s at a time during the
lift fitted 90 frames at poses interpolated over 0.7 s gaps (up to 12 mm off)
and ended 14.8 % low with the truth outside its range, the residual at the
camera's noise (test_in_fold_ros).
"""

import collections
import threading

import numpy as np

from folding_common.errors import InvalidInputError
from folding_workcell.cell import grasp_poses_of
from folding_workcell.placement import assign_grasps
from folding_workcell.strip_camera import world_to_profile
from folding_workcell.strip_twin import at_flat_edge, fold_plane_pose
from material_estimator.in_fold_fit import FrameRejected, InFoldFit

# Joint states kept for looking up a frame's pose [s]: as long as the clouds the
# estimator holds while busy (camera_queue_depth, 100: 5 s of the camera's 20 Hz),
# so a frame that waited in that queue still finds its pose.
JOINT_STATE_BUFFER = 5.0
# [m] How close the gripper comes to the placed strip's edge (fold plane: x = 0 at the
# table, theta = pi) for the fold to have begun: the fake hardware's grasp_tolerance
# default. The executor's fold path starts at the edge itself; the angle is held to
# this over the timing's rotation_length, as the fake hardware holds it.
EDGE_TOLERANCE = 2e-3


class InFoldSession:
    """``cell``/``config`` as the executor's; ``categories`` the estimator's;
    ``fit_options`` the keyword arguments of :class:`InFoldFit` but the tables;
    ``joint_state_gap`` [s] the longest time between the two joint states a
    frame's pose is interpolated from (module docstring)."""

    def __init__(self, cell, config, categories, fit_options, plane_tolerance, joint_state_gap):
        self.cell = cell
        self.config = config
        self.categories = categories
        self.fit_options = fit_options
        self.plane_tolerance = plane_tolerance
        self.joint_state_gap = joint_state_gap
        self.data = cell.model.createData()
        self.states = collections.deque()
        self.lock = threading.Lock()
        self.placement = None
        self.arm = None
        self.fit = None
        self.tables = {}
        self.frames_rejected = 0
        self.placed_at = None
        # stamp of the first joint state after the placement with the gripper at the strip's edge
        self.held_from = None
        self.angle_tolerance = EDGE_TOLERANCE / config['timing']['rotation_length']

    def add_tables(self, length, tables):
        """The tables of the categories' trajectories for strips of ``length``."""
        with self.lock:
            self.tables[round(length, 6)] = tables
            if self.placement is not None and round(self.placement.length, 6) == round(length, 6):
                self.fit = InFoldFit(tables, **self.fit_options)

    def place(self, placement, stamp=None):
        """A new fold's strip, placed at ``stamp`` [s] (its arrival; None: not known): the
        estimate starts afresh, and frames stamped before it are not of this fold. A twin
        that lags on a loaded machine still sends the last fold's frames after the next
        placement. A stalled-estimator test beside a busy core ended at +27 % and +73 %
        with the truth outside the range; in the second its frames came up to 6.3 s late,
        the fold's own had reached only sample 58 of the forward phase, and the estimates
        were fitted on two category tables."""
        with self.lock:
            self.placed_at = stamp
            self.held_from = None
            self.placement = placement
            placement_config = self.config['placement']
            self.arm = assign_grasps(placement, self.cell, placement_config['two_arm_width'],
                                     placement_config['single_arm'])[0].arm
            tables = self.tables.get(round(placement.length, 6))
            self.fit = InFoldFit(tables, **self.fit_options) if tables else None
            self.frames_rejected = 0

    def joint_state(self, stamp, q):
        """One joint state (oldest first); until the placed strip is held, whether this one
        holds its edge (:meth:`holds_edge`)."""
        with self.lock:
            q = np.asarray(q, dtype=float)
            self.states.append((stamp, q))
            while self.states and self.states[0][0] < stamp - JOINT_STATE_BUFFER:
                self.states.popleft()
            if (self.held_from is None and self.placement is not None
                    and (self.placed_at is None or stamp >= self.placed_at) and self.holds_edge(q)):
                self.held_from = stamp

    def holds_edge(self, q):
        """Whether the gripper at joints ``q`` is at the placed strip's flat edge
        (``EDGE_TOLERANCE``), where the fold begins.

        Frames of a fold come from then on. Until the camera's source has the new strip,
        it still shows the last one where the gripper left it, with current stamps: a
        lagging fake hardware placed its twin's new strip only after the estimator had
        the placement, and the last fold's strip, held at the end of its forward phase,
        went into the next fold's fit as its first frame (over DDS beside a busy core:
        sample 190 of the pliable trajectory, in a fold on the firm one; the stalled-
        estimator test ended at +19.6 %, the truth outside the range)."""
        grasp = grasp_poses_of(self.cell, q, self.data)[self.arm]
        return at_flat_edge(fold_plane_pose(self.cell.world_from_table, self.placement, grasp),
                            EDGE_TOLERANCE, self.angle_tolerance)

    def has_joint_state(self, stamp):
        """Whether a joint state at or after ``stamp`` has come (the frame's pose is known)."""
        with self.lock:
            return bool(self.states) and self.states[-1][0] >= stamp

    def joints_at(self, stamp):
        """The joints at ``stamp`` (interpolated), or FrameRejected."""
        if not self.states:
            raise FrameRejected('no joint states yet')
        stamps = np.array([s for s, _ in self.states])
        if stamp > stamps[-1] or stamp < stamps[0]:
            raise FrameRejected(f'no joint state at the frame\'s stamp (buffer {stamps[0]:.3f} to '
                                f'{stamps[-1]:.3f} s, frame {stamp:.3f} s)')
        k = int(np.searchsorted(stamps, stamp))
        if k == 0 or stamps[k] == stamp:
            return self.states[k][1]
        (t0, q0), (t1, q1) = self.states[k - 1], self.states[k]
        if t1 - t0 > self.joint_state_gap:
            raise FrameRejected(f'the joint states around the frame\'s stamp are {1e3 * (t1 - t0):.0f} ms '
                                f'apart (in_fold_joint_state_gap {1e3 * self.joint_state_gap:.0f} ms): '
                                'joint states were lost, the pose between them is not known well enough')
        return q0 + (stamp - t0) / (t1 - t0) * (q1 - q0)

    def frame(self, stamp, points):
        """One camera frame (``points`` rows ``x, y, z`` in the world frame): ``(estimate,
        category, gripper pose)``, or FrameRejected (counted in ``frames_rejected``)."""
        with self.lock:
            try:
                return self._frame(stamp, points)
            except FrameRejected:
                self.frames_rejected += 1
                raise

    def _frame(self, stamp, points):
        if self.placement is None:
            raise FrameRejected('no strip placement yet (/folding_executor/strip)')
        if self.fit is None:
            raise FrameRejected(f'the in-fold tables for a {self.placement.length:g} m strip are not ready')
        if self.placed_at is not None and stamp < self.placed_at:
            raise FrameRejected(f'stamped {self.placed_at - stamp:.2f} s before the strip was placed: '
                                "of the fold before (a camera's late frame)")
        if self.held_from is None or stamp < self.held_from:
            raise FrameRejected("stamped before the gripper took the strip's edge: the fold has not "
                                'begun (the camera may still show the last strip)')
        q = self.joints_at(stamp)
        grasp = grasp_poses_of(self.cell, q, self.data)[self.arm]
        pose = np.array(fold_plane_pose(self.cell.world_from_table, self.placement, grasp))
        profile, off_plane = world_to_profile(self.cell.world_from_table, self.placement, points)
        profile = profile[np.abs(off_plane) <= self.plane_tolerance]
        estimate = self.fit.update(profile, pose)
        return estimate, self.category_of(estimate), pose

    def category_of(self, estimate):
        """The category of the estimate with its range, or None outside every one."""
        try:
            return self.categories.classify(estimate.eta, estimate.eta_min, estimate.eta_max)
        except InvalidInputError:
            return None


def table_etas(categories):
    """The trajectories the tables are built along: every category's ``eta_t``."""
    return sorted({category.eta_t for category in categories.categories})
