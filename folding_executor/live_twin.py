"""The fake hardware's strip while the arms move, and the camera that watches it.

``strip_twin`` folds the twin after a motion (the fold's outcome). This is the
same strip live: a thread of its own that, ``rate`` times a second, takes the
grasp poses the controller executed since it last ran (``offer``, from the
joint-state tick: a pose and the stamp of its joint state; there only a list
append, no solve) and

1. before the gripper holds the strip (the approach), the strip lies flat;
   it is held from the first of those poses at the flat strip's edge (the
   twin's criterion, ``strip_twin.executed_fold_path``), judged on every
   offered pose, not only on the newest: the gripper is at the edge for
   about 0.3 s of a bvp fold, six camera periods, and a thread held up that
   long on a loaded machine took the gripper past it, the strip then lay
   flat under a lifted gripper for the whole fold (an in-fold estimate at the
   grid's edge, residual 2.8 mm, in a CI-style run). A placement that comes
   after the motion began (``place``) brings the motion's path so far, for
   the same reason;
2. while held, steps it along those poses (``folding_planner.clamped_strip``,
   eq. 9 from the last state), no step longer than ``STEP`` where the
   executed path allows (``path_steps``), so the 100 Hz joint states never
   wait for it and a thread held up on a loaded machine still follows the
   gripper's path, not the chord to its newest pose (below);
3. shows the newest state to the camera (``strip_camera.observe_profile``),
   maps the points into the world frame and hands them to ``publish`` with
   the newest pose's stamp: the frame shows the strip at the instant of that
   joint state. A thread catching up on a long path also shows the state it
   has reached, with that pose's stamp, once per camera period on the way
   (``follow``'s ``show``): the estimator and the closed loop get late frames
   rather than none until the twin has caught up.

The strip's equilibrium depends on the path, not only on the pose: where it
snaps, and whether a state past the snap is found, follow the path the gripper
took. Stepped straight to the newest pose after a hold-up, the twin took the
chord of a curved path: on the firm category's bvp fold (eta_t 1e5) with a
3e5 strip, steps of 1 or 2 of the trajectory's 400 samples give one snap, as
the fold's simulation, but steps of 4 samples two snaps and the strip lost in
the backward phase, of 16 nine snaps, and of 32 (about 3 s of the 36 s fold, a
CI-style hold-up) the strip lost at x = 0.11 m in the forward phase: no camera frames for the
rest of the fold, and a closed-loop fold left open loop ("no in-fold
estimate for 2 s", a fresh-clone make test beside a busy core).

A strip the stepper loses (no state past a snap) is reported once through
``warn`` and no longer shown until the next placement; while it snaps no
frame goes out (the real strip is moving by itself). ``enabled`` switches the
camera off and on (a camera that stops publishing).
"""

import threading
import time

import numpy as np

from folding_common.errors import FoldingCellError
from folding_workcell.strip_camera import observe_profile
from folding_workcell.strip_twin import at_flat_edge, strip_points_in_world
from folding_planner.clamped_strip import ClampedStrip

# Longest step of the twin along the executed path (fraction of l, in the
# clamped strip's pose distance, the angle weighted as the trajectories'
# resampling does): the spacing of the samples a fold is simulated at (a 1 m
# fold's path is 1.72 m in that measure, DEFAULT_SAMPLES = 400 apart: 4.3 mm).
# Idle, the twin's 20 Hz steps are about half of it (2.4 mm on a bvp fold).
STEP = 0.004


def path_steps(last, poses, step, distance):
    """The indices of the poses of ``poses`` (the gripper's path since ``last``, None
    before the first) the strip is stepped to: each at most ``step`` from the one
    before where two poses of the path are not further apart, the newest last.
    ``distance(a, b)`` measures a pose change."""
    chosen = []
    for k in range(len(poses) - 1):
        if last is None or distance(last, poses[k + 1]) > step:
            chosen.append(k)
            last = poses[k]
    chosen.append(len(poses) - 1)
    return chosen


class LiveTwin:
    """``publish(points, stamp)`` gets every frame (world points, rows ``x, y, z``);
    ``warn(text)`` what goes wrong. ``grasp_tolerance`` [m] and ``angle_tolerance``
    [rad] say when the gripper holds the flat edge."""

    def __init__(self, eta_m, length, camera, rate, world_from_table, publish, warn,
                 grasp_tolerance, angle_tolerance, seed=None):
        self.strip = ClampedStrip(eta_m, length)
        self.camera = camera
        self.period = 1.0 / rate
        self.world_from_table = world_from_table
        self.publish = publish
        self.warn = warn
        self.grasp_tolerance = grasp_tolerance
        self.angle_tolerance = angle_tolerance
        self.rng = np.random.default_rng(seed)
        self.enabled = True
        self._lock = threading.Lock()
        self._path = []
        self._placement = None
        self._placed = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='live_twin', daemon=True)
        self.frames = 0

    def start(self):
        self._thread.start()

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5.0)

    def place(self, placement, path=()):
        """A strip laid at ``placement`` (a new fold): flat, not held, unless ``path``,
        the grasp poses of the motion so far, reached its edge."""
        with self._lock:
            self._placement = placement
            self._placed = True
            # their stamps are not kept: no frame shows them
            self._path = [(None, np.asarray(pose, dtype=float)) for pose in path]

    def offer(self, stamp, pose):
        """The newest executed grasp pose ``(x, y, theta)`` (fold plane) and its stamp."""
        with self._lock:
            self._path.append((stamp, np.asarray(pose, dtype=float)))

    def holds_edge(self, pose):
        """Whether the gripper is at the flat strip's edge (it takes hold there)."""
        return at_flat_edge(pose, self.grasp_tolerance, self.angle_tolerance)

    def _run(self):
        placement, holding, lost = None, False, False
        deadline = time.monotonic()
        while not self._stop.wait(max(0.0, deadline - time.monotonic())):
            deadline = max(deadline + self.period, time.monotonic())
            with self._lock:
                placed, path, self._path = self._placed, self._path, []
                if placed:
                    placement, self._placed = self._placement, False
            if placed:
                self.strip.reset()
                holding, lost = False, False
            if placement is None or not path:
                continue
            newest = path[-1]
            if not holding:
                edge = next((k for k, (_, pose) in enumerate(path) if self.holds_edge(pose)), None)
                holding = edge is not None
                path = path[edge:] if holding else []
            if holding and not lost:
                stamps, poses = zip(*path)
                lost = not self.follow(poses, lambda k: self.show(placement, stamps[k], poses[k]))
            if not lost and not self._placed:
                self.show(placement, *newest)

    def show(self, placement, stamp, pose):
        """One camera frame of the strip as it is, held at ``pose`` at ``stamp``: none
        while it snaps, none of a pose without a stamp, none with the camera off."""
        if self.strip.snapping or stamp is None or not self.enabled:
            return
        state = self.strip.state
        points = observe_profile(state.s, state.x, state.y, pose[:2], self.camera, self.rng)
        self.publish(strip_points_in_world(self.world_from_table, placement, points[:, 0], points[:, 1]),
                     stamp)
        self.frames += 1

    def follow(self, poses, show=None):
        """Step the held strip along ``poses`` (``path_steps``); False when it is lost.
        ``show(k)``, when given, is called after a step to ``poses[k]`` that ends a
        camera period since the last call (a thread catching up still sends frames).
        A placement that comes meanwhile ends the walk: no frame of the last strip
        goes out after the next one is placed."""
        frame = time.monotonic() + self.period
        steps = path_steps(self.strip.pose, poses, STEP * self.strip.length, self.strip.distance)
        for k in steps:
            if self._placed:
                # a new strip: the rest of the last one's path is nobody's
                return True
            try:
                self.strip.step_to(poses[k])
            except FoldingCellError as reason:
                self.warn(f'strip twin lost at x = {poses[k][0]:.3f}, y = {poses[k][1]:.3f} m: {reason}; '
                          'no camera frames until the next strip')
                return False
            if show is not None and k != steps[-1] and time.monotonic() >= frame:
                show(k)
                frame = time.monotonic() + self.period
        return True
