"""Folding trajectories (paper Sect. 3.2): the grasped edge's pose along the fold.

``plan_trajectory(eta_t, length, method)`` returns a ``FoldTrajectory`` in the
fold plane of ``FoldTrajectory.msg`` (the model's own frame, see ``model``):
x along the strip, y up from the table (the model's height, so a pose on the
table has ``y = Y_REST``), the grasped edge starting at x = 0 and ending on the
fixed edge x = l, theta the tangent angle there (pi while flat).

Method ``bvp`` (material-aware) is a sequence of equilibrium states of the
material ``eta_t``; the phases and their boundary conditions (with
``theta^- = pi, k^- = 0, x^- = l`` always: the free edge rests at the fixed edge):

forward
    ``k^+ = 0, Hx^+ = 0, y^+ = u`` with ``u`` rising: the gripper lifts the edge
    by a free hinge that carries no horizontal force (for an infinitely
    flexible strip the lifted part hangs vertically: the linear trajectory's
    lifting). It ends when the touchdown point reaches its place in the
    folded state (8).
backward (b), built first, from the folded state (8) backwards
    the touch point ``s_c`` (where the grasped half lands on the other one in
    (8)) does not slip: the sub-strip ``[s_c, l]`` is clamped there as in (8)
    (``x, y, theta`` at ``s_c``) and, as in the forward phase, its edge is
    held by a free hinge with no horizontal force, ``k^+ = 0, Hx^+ = 0,
    y^+ = u``; ``[0, s_c]`` keeps its folded shape. Run backwards (u rising from
    the table) until the sub-strip has lifted off up to the touch point: that
    is the first touch of the fold.
backward (a)
    from the end of the forward phase to the first touch, the touchdown point
    fixed: the gripper pose is interpolated linearly between the two states and
    the strip follows it clamped (eq. 9), so every sample is a state of
    ``eta_t``; where this family folds the strip snaps (``connecting_states``).

Because (b) is the folded state (8) unrolled, the trajectory ends in (8) with
the grasped edge on the fixed edge. The material of the trajectory itself,
though, snaps in (a) onto the table before the touch point of (b), so its
simulated d is not exactly zero (see README.md). Baselines ``linear`` and
``circular`` are in ``baselines``.
"""

from dataclasses import dataclass, field

import numpy as np

from folding_planner import model
from folding_planner.continuation import LimitPointError, follow
from folding_planner.errors import InvalidInputError, SolverError
from folding_planner.folded_state import grasp_conditions, lifting_conditions, solve_folded_state
from folding_planner.state_solver import StripState, at_end, at_start, flat_state

PHASES = ('forward', 'backward_a', 'backward_b')
METHODS = ('bvp', 'linear', 'circular')
# A point is on the table while its height is within this of the float height.
Y_TOUCH = 1.5 * model.Y_REST
DEFAULT_SAMPLES = 400
# Resampling spaces poses along position and (scaled by this times l) angle.
ANGLE_WEIGHT = 0.1
# Before the first touch the upper layer is at least this high past the touch point.
LIFTED = 3.0 * model.Y_REST


@dataclass
class FoldTrajectory:
    """Grasped-edge poses of a fold, one phase label per sample (FoldTrajectory.msg)."""
    eta_t: float
    length: float
    method: str
    model_version: str
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    phase: list
    states: list = field(default_factory=list, repr=False)
    state_phases: list = field(default_factory=list, repr=False)

    def __len__(self):
        return len(self.x)


def lift_off_point(state):
    """Arc length where the strip first leaves the table, counted from ``s = 0``."""
    above = np.nonzero(state.y > Y_TOUCH)[0]
    return state.s[above[0]] if above.size else state.s[-1]


def _pose(state):
    return state.x[-1], state.y[-1], state.theta[-1]


def touch_point_of_folded(folded):
    """Node ``j_c`` where the upper layer of the folded state (8) comes down onto the table."""
    apex = int(np.argmax(folded.y))
    resting = np.nonzero(folded.y[apex:] <= Y_TOUCH)[0]
    return apex + int(resting[0])


def _embed(base, j, sub_Y):
    """Full-strip state: ``base`` on ``[0, s_j]``, the sub-strip state on ``[s_j, l]``."""
    return StripState(s=base.s, Y=np.concatenate([base.Y[:, :j], sub_Y], axis=1), eta=base.eta,
                      length=base.length, residual=base.residual)


def _sub_strip(state, j):
    return StripState(s=state.s[j:], Y=state.Y[:, j:].copy(), eta=state.eta, length=state.length,
                      residual=state.residual)


def backward_b_states(folded, j):
    """Phase (b), from the folded state (8) backwards: the upper layer lifted off.

    The sub-strip ``[s_c, l]`` is clamped at the touch point as in (8) (it
    does not slip) and its edge held by a free hinge with no horizontal force
    at a rising height, ``k^+ = 0, Hx^+ = 0, y^+ = u``, until no node past two
    contact lengths from ``s_c`` is lower than ``LIFTED`` (the upper layer
    clearly off the lower one: the state before the first touch). ``[0, s_c]``
    keeps its folded shape. Returned in folding order, embedded in the strip.
    """
    length, eta = folded.length, folded.eta
    x_c, y_c, th_c = folded.x[j], folded.y[j], folded.theta[j]

    def conditions(height):
        return [at_start(model.X, x_c), at_start(model.Y, y_c), at_start(model.THETA, th_c),
                at_end(model.K, 0.0), at_end(model.HX, 0.0), at_end(model.Y, height)]

    clear = folded.s[j] + 2.0 * model.contact_length_scale(eta)

    def lifted_off(state):
        return bool(np.all(state.y[state.s > clear] > LIFTED))

    steps = follow(conditions, _sub_strip(folded, j), folded.y[-1],
                   length - folded.s[j] + 0.2 * length, eta, name=f'backward (b) eta = {eta:g}',
                   step=0.02 * length, max_step=0.08 * length, fast_iterations=6, stop=lifted_off)
    if not lifted_off(steps[-1].state):
        raise SolverError(f'eta = {eta:g}: the upper layer of the folded state never lifts off',
                          state='backward (b)')
    return [_embed(folded, j, step.state.Y) for step in reversed(steps)]


def forward_states(eta, length, mesh, touchdown):
    """Forward phase: free-hinge lifting from the flat strip until lift-off reaches ``touchdown``."""
    flat = flat_state(length, eta, mesh)
    steps = follow(lambda height: lifting_conditions(length, height), flat, model.Y_REST,
                   1.2 * length, eta, name=f'forward phase eta = {eta:g}', step=0.02 * length,
                   max_step=0.08 * length, fast_iterations=6,
                   stop=lambda state: lift_off_point(state) <= touchdown)
    return [step.state for step in steps]


def connecting_states(eta, length, start, end):
    """Phase (a), first part: clamped (eq. 9) on the straight pose path ``start`` -> ``end``.

    Returns ``(states, jump)``. The family may fold (a limit point: the strip
    snaps, Fig. 10 of the paper, the T-Mech 2020 static instability); then the
    branch through ``end`` is followed backwards, and where the two branches
    overlap the strip jumps at the pose where the first one ends; ``jump`` is
    the index of the first state after it (None without a snap). Branches that
    do not overlap raise ``LimitPointError``.
    """
    p0, p1 = np.array(_pose(start)), np.array(_pose(end))

    def conditions(t):
        return grasp_conditions(length, *(p0 + t * (p1 - p0)))

    name = f'backward (a) eta = {eta:g}'
    options = dict(step=0.1, max_step=0.2, min_step=1e-4, newton_max_iter=8)
    try:
        steps = follow(conditions, start, 0.0, 1.0, eta, name=name, **options)
        return [step.state for step in steps], None
    except LimitPointError as exc:
        t_fold, before = exc.t, exc.steps
    after = follow(conditions, end, 1.0, t_fold, eta, name=name + ' (branch after the snap)',
                   **options)
    states = [step.state for step in before] + [step.state for step in reversed(after)]
    return states, len(before)


def bvp_trajectory_states(eta_t, length):
    """States and phase labels of the material-aware trajectory (module docstring)."""
    folded = solve_folded_state(eta_t, length)
    phase_b = backward_b_states(folded, touch_point_of_folded(folded))
    phase_f = forward_states(eta_t, length, folded.s, lift_off_point(folded))
    connect, _ = connecting_states(eta_t, length, phase_f[-1], phase_b[0])
    phase_a = connect[1:-1]
    states = phase_f + phase_a + phase_b
    labels = ['forward'] * len(phase_f) + ['backward_a'] * len(phase_a) + ['backward_b'] * len(phase_b)
    return states, labels


def resample_poses(x, y, theta, labels, samples, length):
    """Poses at ``samples`` points equally spaced along the path (position and angle)."""
    x, y, theta = map(np.asarray, (x, y, theta))
    ds = np.hypot(np.hypot(np.diff(x), np.diff(y)), ANGLE_WEIGHT * length * np.diff(theta))
    arc = np.concatenate([[0.0], np.cumsum(ds)])
    targets = np.linspace(0.0, arc[-1], samples)
    idx = np.clip(np.searchsorted(arc, targets, side='right') - 1, 0, len(labels) - 1)
    return (np.interp(targets, arc, x), np.interp(targets, arc, y), np.interp(targets, arc, theta),
            [labels[i] for i in idx])


def plan_trajectory(eta_t, length=1.0, method='bvp', samples=None):
    """The folding trajectory for a material ``eta_t`` [1/m^3] and strip ``length`` [m].

    ``method`` is ``bvp`` (material-aware), ``linear`` or ``circular`` (material
    independent: ``eta_t`` is only recorded). ``samples`` poses, equally spaced
    along the path (default ``DEFAULT_SAMPLES``).
    """
    from folding_planner import baselines

    eta_t = model.validate_eta(eta_t, 'eta_t')
    length = model.validate_length(length)
    if method not in METHODS:
        raise InvalidInputError(f'method must be one of {", ".join(METHODS)}, got {method!r}')
    samples = DEFAULT_SAMPLES if samples is None else int(samples)
    if samples < 10:
        raise InvalidInputError(f'samples must be at least 10, got {samples}')
    states, labels = [], []
    if method == 'bvp':
        states, labels = bvp_trajectory_states(eta_t, length)
        x, y, theta = (np.array([_pose(s)[i] for s in states]) for i in range(3))
    else:
        x, y, theta, labels = getattr(baselines, f'{method}_poses')(length)
    x, y, theta, phase = resample_poses(x, y, theta, labels, samples, length)
    return FoldTrajectory(eta_t=eta_t, length=length, method=method,
                          model_version=model.MODEL_VERSION, x=x, y=y, theta=theta, phase=phase,
                          states=states, state_phases=labels if states else [])
