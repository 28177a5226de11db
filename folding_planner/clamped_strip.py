"""A strip held by a moving gripper: its equilibrium (eq. 9) followed pose by pose.

``simulation.simulate_fold`` folds a material along a whole trajectory known in
advance. A strip whose gripper pose arrives one at a time (the fake hardware's
twin while the arms move; a table of states along a trajectory) is followed
here by ``ClampedStrip.step_to``, from the state at the last pose to the next:

- held at the flat strip's edge and lifted less than ``START_LIFT`` of its
  length, eq. (9) is ill-posed (both clamped ends near the table, the flat
  strip takes any tension); the strip is the free-hinge lift to the gripper's
  height (``folded_state.lifting_conditions``), as ``simulate_fold`` starts;
- at the first pose above it, the clamp is closed as ``simulate_fold`` does:
  the free-hinge lift to that height, then the clamp turned and moved from the
  lifted pose to the gripper's;
- from then on eq. (9), ``grasp_conditions`` at the gripper pose, is continued
  (``continuation.follow``) along the straight line in pose space from the
  last pose to the new one, predicted by the secant through the state before
  (its pose mapped onto that line), so a step between camera frames is one or
  two Newton solves.

Every new state's stability is checked (``stability``, as ``simulate_fold``
does, at the poses as they come: no bisection between them) where its margin
can be small; where the last checks' margin is far from zero and falls slowly,
up to ``MAX_UNCHECKED`` steps go unchecked, and a check that fails after them
finds the first unstable state among them (``_may_skip``, ``_snap_unchecked``:
the snaps of a check at every step). A limit point of the
family or a state that is not stable (the strip snaps) is passed as
``simulate_fold`` passes it: the strip falls, gripper held at the new pose, by the gradient flow
of its energy (``fall``) from the last state before the snap (its discrete
twin pushed along its softest mode, ``simulation``), and comes to rest in a
stable state, polished on the BVP (``_past_snap``), or touches the table (the
state is then the fallen strip's). The count of snaps is ``snaps``; ``snapping``
stays true, and ``state`` the last one before the snap, only while no state past
it is found, at the poses that follow, up to ``SNAP_TRAVEL`` of the gripper's
path.
"""

import math

import numpy as np

from folding_common.errors import SolverError
from folding_planner.strip import fall, model
from folding_planner.strip import strip_energy as se
from folding_planner.strip.continuation import ContinuationStep, LimitPointError, follow
from folding_planner.strip.folded_state import grasp_conditions, lifting_conditions
from folding_planner.strip.stability import BranchPoint, stability
from folding_planner.strip.state_solver import flat_state, fold_mesh
from folding_planner.trajectories import ANGLE_WEIGHT

# Lift (fraction of l) from which the gripper clamps the strip: simulate_fold's
# first start height (simulation.START_LIFTS[0]), for the same reason.
START_LIFT = 0.02
# Smallest step of a continuation between two poses (fraction of the move): a
# step between camera frames that cannot be split further than 1/64 is a limit point.
MIN_STEP = 1.0 / 64.0
# How far the gripper may travel (fraction of l) while a snap finds no state (the
# fall lands at once; its BVP polish may fail a few poses): about 15 of a
# trajectory's 400 samples, 6 cm of a 1 m strip's path.
SNAP_TRAVEL = 0.06
# A secant through the state before is used when the two moves point the same
# way (cosine of the angle between them above this); else the last state is the guess.
SECANT_ALIGNMENT = 0.9
# Stability is checked where the margin can be small (``_may_skip``): a step goes
# unchecked while the margin, extrapolated from the last two checks with twice
# their rate of fall, stays above this fraction of the last one. Near a limit
# point the margin falls as the square root of the distance to it, and a secant
# of two checks before it falls at most half as fast as the margin there, so the
# doubled rate never skips past a zero; at most MAX_UNCHECKED steps in a row.
# A check that fails after unchecked steps finds the first unstable one among
# them and snaps there, as checking every step does.
MARGIN_KEPT = 0.5
MARGIN_RATE_SAFETY = 2.0
MAX_UNCHECKED = 3


class ClampedStrip:
    """The equilibrium of a strip of ``eta`` [1/m^3] and ``length`` [m] at the gripper's poses.

    ``mesh`` defaults to the fold mesh of the material (``state_solver.fold_mesh``),
    the simulation's. ``state`` is the current ``StripState``; ``clamped``
    whether eq. (9) holds it (the lift passed ``START_LIFT``).
    """

    def __init__(self, eta, length, mesh=None):
        self.eta = model.validate_eta(eta)
        self.length = model.validate_length(length)
        self.mesh = fold_mesh(self.length, self.eta) if mesh is None else np.asarray(mesh, dtype=float)
        self.reset()

    def reset(self):
        """The strip lying flat, not held."""
        self.state = flat_state(self.length, self.eta, self.mesh)
        self.clamped = False
        self.pose = None
        self._before = None
        self._lift_before = None
        self._snapped_from = None
        self._stability = None
        self._clear_checks()
        self.snaps = 0

    def _clear_checks(self):
        """No stability check yet on this piece of the branch."""
        # (path travel, margin) of the last two checks; the state of the last; the
        # steps accepted since, unchecked: (start pose, state there, pose, state, secant before)
        self._checks = []
        self._checked_state = None
        self._unchecked = []
        self._travel = 0.0

    @property
    def snapping(self):
        """Whether the strip snapped and no state past the snap was found yet."""
        return self._snapped_from is not None

    def step_to(self, pose):
        """The equilibrium at gripper pose ``(x, y, theta)`` (fold plane), from the last one.

        Raises ``SolverError`` when no state is found (the strip is then reset
        by the caller, or the pose refused).
        """
        pose = np.asarray(pose, dtype=float)
        if not self.clamped and pose[1] - model.Y_REST < START_LIFT * self.length:
            self._lift(max(pose[1], model.Y_REST))
        elif not self.clamped:
            self._clamp(pose)
        elif self.snapping:
            self._land(pose)
        elif self.distance(self.pose, pose) > 0.0:
            self._follow(pose)
        return self.state

    def distance(self, a, b):
        """Length of a pose change, the angle weighted as ``trajectories.resample_poses`` does."""
        return math.hypot(math.hypot(b[0] - a[0], b[1] - a[1]), ANGLE_WEIGHT * self.length * (b[2] - a[2]))

    def _lift(self, height):
        """The free-hinge lift to ``height`` from the current free-hinge state."""
        start = self.state.y[-1]
        if abs(height - start) <= 1e-12:
            return
        if height <= model.Y_REST:
            self.state, self._lift_before = flat_state(self.length, self.eta, self.mesh), None
            return
        # The secant through the lift's state before, when the gripper rises (or sinks)
        # on: near the flat strip Newton needs 8 iterations a solve from the last state
        # alone (0.64 s for 40 frames of a 3e5 strip's lift, 0.07 s with the secant).
        before = self._lift_before
        if before is not None and (start - before.t) * (height - start) <= 0.0:
            before = None
        steps = follow(lambda h: lifting_conditions(self.length, h), self.state, start, height,
                       self.eta, name=f'lift eta = {self.eta:g}', step=abs(height - start), before=before)
        self.state, self._lift_before = steps[-1].state, steps[-2]

    def _clamp(self, pose):
        """Close the clamp at ``pose``: lift on a free hinge to its height, then move
        the clamp from the lifted pose to ``pose``."""
        self._lift(pose[1])
        lifted = self.state
        start = np.array([lifted.x[-1], lifted.y[-1], lifted.theta[-1]])
        self.state = follow(lambda t: grasp_conditions(self.length, *(start + t * (pose - start))), lifted,
                            0.0, 1.0, self.eta, name=f'clamp eta = {self.eta:g}', step=0.25,
                            max_step=0.5)[-1].state
        self.clamped, self.pose, self._before = True, pose, None
        self._clear_checks()

    def _may_skip(self, travel):
        """Whether the step that ends at path ``travel`` may go unchecked (``MARGIN_KEPT``)."""
        if len(self._checks) < 2 or len(self._unchecked) >= MAX_UNCHECKED:
            return False
        (t1, m1), (t2, m2) = self._checks
        if m2 <= 0.0 or t2 <= t1:
            return False
        fall_rate = max(0.0, (m1 - m2) / (t2 - t1))
        return m2 - MARGIN_RATE_SAFETY * fall_rate * (travel - t2) > MARGIN_KEPT * m2

    def _first_unstable(self):
        """The index in ``_unchecked`` of the first step whose state is not stable, or None."""
        previous, previous_state = self._stability, self._checked_state
        for k, (_, _, _, state, _) in enumerate(self._unchecked):
            check = stability(state, previous=previous, previous_state=previous_state)
            if not check.stable:
                return k
            previous, previous_state = check, state
        return None

    def _snap_unchecked(self, pose):
        """Snap where a check of every step would have, at the first unstable unchecked
        step, if there is one, and step on along the poses after it to ``pose``;
        whether it did."""
        k = self._first_unstable()
        if k is None:
            return False
        start, last, at, _, before = self._unchecked[k]
        later = [step[2] for step in self._unchecked[k + 1:]] + [pose]
        self.pose, self._before = start, before
        self._clear_checks()
        self._snap(start, last, at)
        for following in later:
            self.step_to(following)
        return True

    def _follow(self, pose):
        """Eq. (9) continued from ``self.pose`` to ``pose`` along the straight line between them."""
        start, move = self.pose, pose - self.pose
        before = None
        if self._before is not None:
            back_pose, back_state = self._before
            back = start - back_pose
            length = self.distance(np.zeros(3), move)
            cosine = float(back @ move) / max(np.linalg.norm(back) * np.linalg.norm(move), 1e-300)
            if cosine > SECANT_ALIGNMENT:
                before = ContinuationStep(-self.distance(back_pose, start) / length, back_state)
        last = self.state
        try:
            new = follow(lambda t: grasp_conditions(self.length, *(start + t * move)), last, 0.0, 1.0,
                         self.eta, name=f'clamped strip eta = {self.eta:g}', step=1.0, max_step=1.0,
                         min_step=MIN_STEP, before=before)[-1].state
        except LimitPointError as snap:
            if not self._snap_unchecked(pose):
                self._snap(start + snap.t * move, snap.last_state, pose)
            return
        travel = self._travel + self.distance(start, pose)
        if self._may_skip(travel):
            self._unchecked.append((start, last, pose, new, self._before))
        else:
            check = stability(new, previous=self._stability, previous_state=last if self._checked_state is None else self._checked_state)
            if not check.stable:
                # the branch goes on through states the strip cannot hold: it snaps here
                if not self._snap_unchecked(pose):
                    self._snap(start, last, pose)
                return
            self._stability, self._checked_state, self._unchecked = check, new, []
            self._checks = self._checks[-1:] + [(travel, check.margin)]
        self.state, self._travel = new, travel
        self._before = (start, last)
        self.pose = pose

    def _snap(self, snap_pose, before, pose):
        self.snaps += 1
        self._snapped_from = (snap_pose, before)
        self.state = before
        self._land(pose)

    def _land(self, pose):
        """The state past the snap at ``pose``, if there is one yet (module docstring)."""
        snap_pose, before = self._snapped_from
        try:
            self.state = _past_snap(before, pose, self.eta, self.length)
        except SolverError:
            travel = self.distance(snap_pose, pose)
            if travel > SNAP_TRAVEL * self.length:
                raise SolverError(f'clamped strip eta = {self.eta:g}: no state {travel:.3f} m past the snap '
                                  f'at x = {snap_pose[0]:.4f}, y = {snap_pose[1]:.4f} m', state='clamped strip') from None
            return
        self._snapped_from, self._before, self.pose = None, None, pose
        self._stability = None
        self._clear_checks()


def _past_snap(last, pose, eta, length):
    """The state past a snap at ``pose``: the strip's fall from ``last`` (module docstring)."""
    point = BranchPoint(0.0, last, stability(last))
    conditions = grasp_conditions(length, *pose)
    fallen = fall.flow(fall.twin_start(point, length), se.position_conditions(conditions, last.nodes),
                       push=fall.fall_push(point, None, length))
    if fallen.touched:
        return fall.positions_to_state(fallen.end, fallen.s, eta, length, fallen.tensions)
    return fall.polish(fallen, conditions, name=f'clamped strip eta = {eta:g} past a snap')
