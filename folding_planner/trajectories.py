"""Folding trajectories (paper Sect. 3.2): the grasped edge's pose along the fold.

``plan_trajectory(eta_t, length, method)`` returns a ``FoldTrajectory`` in the
fold plane of ``FoldTrajectory.msg`` (the model's own frame, see ``model``):
x along the strip, y up from the table (the model's height, so a pose on the
table has ``y = Y_REST``), the grasped edge starting at x = 0 and ending on the
fixed edge x = l, theta the tangent angle there (pi while flat).

Method ``bvp-paper`` (material-aware, the paper's) is a sequence of
equilibrium states of the material ``eta_t``; the phases and their boundary
conditions (with
``theta^- = pi, k^- = 0, x^- = l`` always: the free edge rests at the fixed edge):

forward
    ``k^+ = 0, Hx^+ = 0, y^+ = u`` with ``u`` rising: the gripper lifts the edge
    by a free hinge that carries no horizontal force (for an infinitely
    flexible strip the lifted part hangs vertically: the linear trajectory's
    lifting). It ends when the touchdown point reaches its place in the
    folded state (8).
backward, built first, from the folded state (8) backwards
    every state an equilibrium of the whole strip: the gripper is a free hinge
    at a height ``u``, ``k^+ = 0, y^+ = u``, and one node ``s_j`` of the upper
    layer is held at a place ``x(s_j) = p`` (``pinned_lift_conditions``): the
    model's table is frictionless, and this is the paper's no-slip of the
    upper layer (Sect. 4) as one condition. ``p`` moves from ``x_8(s_j)`` (its
    place in (8)) to ``s_j`` (the place from which the rest laid flat ends on
    the fixed edge) over the first quarter of the rise, ``u`` rises up to the
    forward phase's last height. ``s_j`` is the node that touches first: start
    from the touch point of (8), take the phase's first touch and rebuild until
    they agree to the mesh (``bvp_trajectory_states``; at eta = 1e3 ... 1e6
    on the fold mesh two builds, three at 1e3 and 3e4: one on adaptive steps
    with its peel-off walked again finely, then fine around that first touch).
    Each build rises only until the upper layer has peeled off, the accepted
    one then on to the top. In folding
    order the edge comes down, the upper layer touches first at ``s_j`` (or at
    the node before, with ``s_j`` down too) with ``x(s_j) = s_j`` (d = 0,
    Sect. 4.1) and is laid onto the table, ending exactly in (8).
backward (a) and (b)
    from the end of the forward phase to the backward phase's first state,
    the same conditions at the same height with the place of ``s_j`` moved
    linearly (``connecting_states``): the forward phase's end satisfies them,
    so the whole trajectory is one branch of equilibria of ``eta_t`` with a
    free-hinge gripper, and the poses record the angle the physics gives.
    (a) is labelled up to the first state whose upper layer touches
    (``touch_point``, the simulation's criterion), (b) from there.

Method ``bvp`` is this construction for the more pliable ``design_eta``, with
the held node's place shot so that eta_t's own strip, following the poses from
the flat strip (``simulation``), lands on the fixed edge
(``stable_bvp_trajectory``; README "Trajectories with a stability margin");
``bvp-paper`` is the construction for eta_t itself, whose own strip snaps in
backward (a) from eta = 1e4 on. Baselines ``linear`` and ``circular`` are in
``baselines``.
"""

import math
from concurrent.futures import Future
from dataclasses import dataclass, field, replace

import numpy as np

from folding_common.errors import InvalidInputError, SolverError
from folding_planner import baselines
from folding_planner.simulation import simulate_fold
from folding_planner.strip import model
from folding_planner.strip.continuation import ContinuationStep, follow
from folding_planner.strip.folded_state import fold_from_flat, folded_conditions, lifting_conditions
from folding_planner.strip.fronts import Y_TOUCH, blend, touch_point
from folding_planner.strip.hysteresis import validate_friction
from folding_planner.strip.stability import along
from folding_planner.strip.state_solver import (PointCondition, at_end, at_start, flat_state, fold_mesh,
                                                solve_state)

PHASES = ('forward', 'backward_a', 'backward_b')
METHODS = ('bvp', 'bvp-paper', 'linear', 'circular')
# The material-aware methods: trajectories made of states of a design material.
MATERIAL_AWARE = ('bvp', 'bvp-paper')
DEFAULT_SAMPLES = 400
# Resampling spaces poses along position and (scaled by this times l) angle.
ANGLE_WEIGHT = 0.1
# Rebuilds of the backward phase with the node held at the first touch.
PIN_ITERATIONS = 4
# Fraction of the backward phase's rise over which the held node moves to its flat place.
PIN_RAMP = 0.25
# Rise of the gripper (fraction of l) between two states of the backward phase.
BACKWARD_STEP = 0.0025
# ... within this (fraction of l) of the first touch's height; adaptive steps elsewhere.
TOUCH_WINDOW = 0.06
# Newton options of a trajectory's walks. With the predictor that moves the
# contact fronts (``fronts.blend``) a step converges in 2-4 iterations; one
# that has not after 6 is halved rather than iterated on to 12.
WALK = dict(fast_iterations=6, newton_max_iter=6)
# The ``bvp`` trajectory for eta_t is the paper's construction for a material this
# much more pliable (``design_eta``, README "Trajectories with a stability margin").
DESIGN_FACTOR = 1.5
# ... and the held node's place is shot for eta_t's own landing to this [fraction of l]
# (the bound is 2 mm; each shot is a simulation), in at most this many shots.
TOUCH_TOLERANCE = 1.5e-3
TOUCH_SHOTS = 3
# First rise (fraction of l) of an adaptive walk. From a state at rest (the flat
# strip, (8)) there is no secant, the guess is the state itself, and steps of
# 2 cm to 5 mm failed (12 Newton iterations each) before 2.5 mm was taken.
START_STEP = 0.0025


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
    # The material whose states the poses are (``bvp``: more pliable than eta_t).
    eta_design: float = None
    # Per sample: the stability margin [1/m] of the trajectory's states clamped at their
    # poses (for eta_design) and whether they are stable; the snaps of eta_t's own
    # strip following the poses from the flat strip (``simulation.Snap``).
    stability_margin: list = field(default_factory=list)
    stable: list = field(default_factory=list)
    snaps: list = field(default_factory=list)
    # The friction curvature kappa_f [1/m] of the bending law (H1) eta_t's strip was
    # folded with in the design's touch shot (``bvp``; 0: the ideal elastic strip).
    friction: float = 0.0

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


def pinned_lift_conditions(length, j, x_c, height):
    """Free-hinge gripper at ``height`` with node ``j`` held at ``x = x_c``.

    ``theta^- = pi, k^- = 0, x^- = l, k^+ = 0, y^+ = height, x(s_j) = x_c``.
    The model's table is frictionless, so a layer lying on it can roll; holding
    the touch point's x is the paper's no-slip (Sect. 4) as one condition on the
    whole strip (no interior reaction): the horizontal force ``Hx`` (constant
    along the strip, eq. 5) is the one that keeps it there.
    """
    return [at_start(model.THETA, math.pi), at_start(model.K, 0.0), at_start(model.X, length),
            at_end(model.K, 0.0), at_end(model.Y, height), PointCondition(j, model.X, x_c)]


def backward_conditions(folded, j, height, offset=0.0):
    """The backward phase's conditions at the gripper height ``u``, rising to ``height``.

    ``pinned_lift_conditions`` with node ``j`` held at a place that moves, over
    the first ``PIN_RAMP`` of the rise, from ``x_8(s_j)`` (its place in (8)) to
    ``s_j``: the place from which the rest of the strip laid flat ends on the
    fixed edge (Sect. 4.1, d = 0). The two differ by the length the upper layer
    of (8) is arched past ``s_j``, ``x_8(s_j) - s_j = integral of (1 - cos
    theta) over [s_j, l]`` (1 mm at eta = 1e3, nothing for a flat upper layer).
    """
    length = folded.length
    u0, u1 = folded.y[-1], folded.y[-1] + PIN_RAMP * (height - folded.y[-1])
    x8, x_flat = folded.x[j], folded.s[j] + offset

    def conditions(u):
        w = min(1.0, (u - u0) / (u1 - u0))
        return pinned_lift_conditions(length, j, x8 + w * (x_flat - x8), u)

    return conditions


def step_rules(length):
    """``follow`` options of the backward phase: adaptive steps, and steps of ``BACKWARD_STEP``."""
    return (dict(step=START_STEP * length, max_step=0.08 * length, **WALK),
            dict(step=BACKWARD_STEP * length, max_step=BACKWARD_STEP * length, **WALK))


def backward_steps(folded, j, height, touch_height=None, stop=None, resume=None, offset=0.0):
    """The backward phase, from the folded state (8) backwards: the upper layer peeled off.

    Every state is an equilibrium of the whole strip: the gripper, a free hinge,
    rises from the table to ``height``, in steps of ``BACKWARD_STEP`` within
    ``TOUCH_WINDOW`` of ``touch_height`` (where the upper layer leaves the
    table within a few mm of rise, and the simulation interpolates between
    these states) and adaptive steps elsewhere (all of it when
    ``touch_height`` is None), with node ``j`` held (``backward_conditions``).

    ``stop(state) -> bool`` ends the rise at the first state for which it is
    true; ``resume``, the steps of such a stopped build (same ``j`` and
    ``touch_height``), continues it to ``height`` by the same pieces, step
    rules and secant predictor (``carried_secant``), so it ends in the states
    of a build that was not stopped (only the step size starts afresh: the
    same in the touch window, whose steps are fixed). Returns the
    ``ContinuationStep`` list in rising order (t = height, the reverse of
    folding order), from (8) up.
    """
    length, eta = folded.length, folded.eta
    u0 = folded.y[-1]
    conditions = backward_conditions(folded, j, height, offset)
    coarse, fine = step_rules(length)
    if touch_height is None:
        pieces = [(height, coarse)]
    else:
        window = TOUCH_WINDOW * length
        pieces = [(max(u0, touch_height - window), coarse),
                  (min(height, touch_height + window), fine), (height, coarse)]
    steps = list(resume) if resume else [ContinuationStep(u0, folded)]
    bottom = u0
    for top, options in pieces:
        if top > steps[-1].t:
            # A stopped build resumed inside a piece: the walk goes on from its secant.
            if bottom < steps[-1].t:
                options = dict(options, **carried_secant(steps))
            steps += follow(conditions, steps[-1].state, steps[-1].t, top, eta,
                            name=f'backward phase eta = {eta:g}', stop=stop, **options)[1:]
            if stop is not None and stop(steps[-1].state):
                break
        bottom = max(bottom, top)
    return steps


def resolve_peel_off(folded, j, height, steps, offset=0.0):
    """A build on adaptive steps stopped by ``peeled_off``, its last step walked again finely.

    From its last state that touches, in steps of ``BACKWARD_STEP`` up to the
    first that does not: the first touch at the resolution of the touch
    window. That resolution, not the node held, is what moves the first touch
    most: at eta = 1e5 on the 6-node mesh the build holding 405 touches first
    at 399 on adaptive steps and at 396 resolved, as does the build holding 399. So the next
    build holds a node next to the one the iteration converges to, after at
    most 32 fine steps (an adaptive step is at most 8 cm; 2-6 from 1e3 to 1e6)
    instead of a whole fine build.
    """
    if len(steps) < 2 or not peeled_off(steps[-1].state):
        return steps
    touching = steps[:-1]
    fine = step_rules(folded.length)[1]
    return touching + follow(backward_conditions(folded, j, height, offset), touching[-1].state,
                             touching[-1].t, height, folded.eta,
                             name=f'backward phase eta = {folded.eta:g}', stop=peeled_off,
                             **fine, **carried_secant(touching))[1:]


def carried_secant(steps):
    """``follow`` options going on from ``steps`` with the secant through their last two."""
    return dict(before=steps[-2]) if len(steps) >= 2 else {}


def peeled_off(state):
    """Whether the upper layer of a backward-phase state no longer touches the table.

    The phase starts in (8), whose upper layer lies on the table, and peels it
    off as the gripper rises: the first state that does not touch is past the
    first touch (in folding order), and nothing above it is needed to find it.
    """
    return touch_point(state) is None


def forward_states(eta, length, mesh, touchdown):
    """Forward phase: free-hinge lifting from the flat strip until lift-off reaches ``touchdown``.

    The walk's adaptive steps (up to 8 cm) would make where the phase ends, and
    so the backward phase's top, depend on them: its last step is bisected
    down to ``BACKWARD_STEP``, so the phase ends at the first height (to that
    resolution) where lift-off has reached ``touchdown``; the bisection's
    states below it are the phase's too.
    """
    def conditions(height):
        return lifting_conditions(length, height)

    def reached(state):
        return lift_off_point(state) <= touchdown

    name = f'forward phase eta = {eta:g}'
    steps = follow(conditions, flat_state(length, eta, mesh), model.Y_REST, 1.2 * length, eta,
                   name=name, step=START_STEP * length, max_step=0.08 * length, **WALK,
                   stop=reached)
    *walk, top = steps
    below = walk[-1]
    while reached(top.state) and top.t - below.t > BACKWARD_STEP * length:
        height = 0.5 * (below.t + top.t)
        try:
            middle = ContinuationStep(height, solve_state(
                mesh, blend(mesh, below.state.Y, top.state.Y, 0.5), eta, conditions(height),
                name=f'{name} at t = {height:.6g}', length=length,
                max_iter=WALK['newton_max_iter']))
        except SolverError:
            break
        if reached(middle.state):
            top = middle
        else:
            below = middle
            walk.append(middle)
    return [step.state for step in walk + [top]]


def connecting_states(start, end, j):
    """From the end of the forward phase ``start`` to the backward phase's first state ``end``.

    At the gripper height of both, ``pinned_lift_conditions`` with the place of
    node ``j`` moved linearly from ``x`` in ``start`` (which satisfies them: the
    forward phase's gripper is a free hinge) to ``x`` in ``end``. Raises
    ``SolverError`` if the branch from ``start`` does not arrive at ``end``.
    """
    length, eta = start.length, start.eta
    x0, x1, height = start.x[j], end.x[j], end.y[-1]
    steps = follow(lambda tau: pinned_lift_conditions(length, j, x0 + tau * (x1 - x0), height),
                   start, 0.0, 1.0, eta, name=f'backward (a) eta = {eta:g}', step=0.1,
                   max_step=0.25, **WALK)
    gap = float(np.max(np.abs(steps[-1].state.Y[:model.THETA + 1] - end.Y[:model.THETA + 1])))
    if gap > 1e-6 * length:
        raise SolverError(f'eta = {eta:g}: backward (a) arrives on another branch than the '
                          f'backward phase ({gap:.2e} apart)', state='backward (a)')
    return [step.state for step in steps]


def first_touch(states):
    """Index of the first state (in folding order) whose upper layer touches (``touch_point``)."""
    return next(i for i, state in enumerate(states) if touch_point(state) is not None)


def bvp_trajectory_states(eta_t, length):
    """States and phase labels of the paper's material-aware trajectory (``build_states``)."""
    return build_states(eta_t, length)[:2]


def build_states(eta_t, length, offset=0.0, start=None, pin=None):
    """States, phase labels and held node ``(j, touch height)`` of the material-aware
    trajectory (module docstring).

    ``offset`` moves the held node's place from ``s_j`` (``backward_conditions``);
    ``start``, ``forward_start``'s result, and ``pin``, the held node a build of
    the same material accepted, let a rebuild with another offset skip what does
    not change.

    The node held in the backward phase is the one that touches first: start
    from the touch point of (8) and take the backward phase's first touch
    until they agree to the mesh (``PIN_ITERATIONS`` builds at most; the first
    on adaptive steps with its peel-off walked again finely,
    ``resolve_peel_off``, the others fine around the previous first touch: of
    1e3, 3e3, 1e4, 3e4, 6e4, 1e5, 3e5, 1e6 the second build is accepted, at 1e3
    and 3e4 the third). A build rises only until
    the upper layer has peeled off (``peeled_off``), which is all the first
    touch needs; the accepted build then goes on to the forward phase's last
    height as one walk would.

    The first touch ``s*`` lies between two nodes, and the iteration can
    alternate between them (``j -> j + 1 -> j``). A build holding ``j`` is
    accepted when its first touching node is ``j``, or ``j - 1`` with node ``j``
    on the table too. Then, with ``x(s_j) = s_j``, the first touch is off its
    place by

        d = x(s_{j-1}) - s_{j-1} = integral of (1 - cos theta) over [s_{j-1}, s_j]
          ~ h theta^2 / 2

    (0.01 mm at eta = 1e5), and the held node is in contact: the hold is the
    no-slip of the upper layer on the table (Sect. 4) that it stands for. The
    other of the pair, ``j`` held while ``j + 1`` touches first, holds a node
    still in the air, a horizontal force on the free strip that the simulation
    (eq. 9) does not have (at eta = 1e5 on the 6-node mesh, where builds
    holding 396 and 397 alternated, d = 0.28 mm holding 396 and 0.007 mm
    holding 397): it is
    rebuilt holding ``j + 1``. So the first touch lands at its place in (8),
    which is what d = 0 for ``eta_m = eta_t`` needs (Sect. 4.1). Backward (a)
    runs up to that state, backward (b) from there.
    """
    folded, phase_f = forward_start(eta_t, length) if start is None else start
    height = phase_f[-1].y[-1]
    j_first, touch_height = (touch_point_of_folded(folded), None) if pin is None else pin
    for _ in range(PIN_ITERATIONS):
        j, window = j_first, touch_height
        steps = backward_steps(folded, j, height, window, stop=peeled_off, offset=offset)
        if window is None:
            steps = resolve_peel_off(folded, j, height, steps, offset)
        backward = [step.state for step in reversed(steps)]
        touching = backward[first_touch(backward)]
        j_first, touch_height = touch_point(touching), touching.y[-1]
        if window is not None and j - 1 <= j_first <= j and touching.y[j] <= Y_TOUCH:
            break
    backward = [step.state for step in reversed(backward_steps(folded, j, height, window,
                                                                resume=steps, offset=offset))]
    connect = connecting_states(phase_f[-1], backward[0], j)
    backward = connect[1:-1] + backward
    touch = first_touch(backward)
    states = phase_f + backward
    labels = (['forward'] * len(phase_f) + ['backward_a'] * touch
              + ['backward_b'] * (len(backward) - touch))
    return states, labels, (j, window)


def forward_start(eta_t, length):
    """``(folded, forward)``: the folded state (8) on the fold mesh and the forward phase,
    what every build of a trajectory's backward phase starts from."""
    # eta_t is checked by the caller; a design material may lie past ETA_MAX (design_eta)
    folded = fold_from_flat(eta_t, length)
    mesh = fold_mesh(length, eta_t)
    folded = solve_state(mesh, folded.on_mesh(mesh), eta_t, folded_conditions(length),
                         name=f'folded state eta = {eta_t:g} on the fold mesh', length=length)
    return folded, forward_states(eta_t, length, folded.s, lift_off_point(folded))


def path_arc(x, y, theta, length):
    """Arc length along a path of poses, position and (scaled by ``ANGLE_WEIGHT`` l) angle."""
    x, y, theta = map(np.asarray, (x, y, theta))
    ds = np.hypot(np.hypot(np.diff(x), np.diff(y)), ANGLE_WEIGHT * length * np.diff(theta))
    return np.concatenate([[0.0], np.cumsum(ds)])


def state_sample_coordinates(trajectory):
    """The (fractional) sample index of each of a material-aware trajectory's states."""
    poses = np.array([_pose(state) for state in trajectory.states]).T
    arc = path_arc(*poses, trajectory.length)
    return arc / arc[-1] * (len(trajectory) - 1)


def resample_poses(x, y, theta, labels, samples, length):
    """Poses at ``samples`` points equally spaced along the path (``path_arc``)."""
    x, y, theta = map(np.asarray, (x, y, theta))
    arc = path_arc(x, y, theta, length)
    targets = np.linspace(0.0, arc[-1], samples)
    idx = np.clip(np.searchsorted(arc, targets, side='right') - 1, 0, len(labels) - 1)
    return (np.interp(targets, arc, x), np.interp(targets, arc, y), np.interp(targets, arc, theta),
            [labels[i] for i in idx])


def design_eta(eta_t, method):
    """The material whose states a material-aware trajectory for ``eta_t`` is made of: for
    ``bvp`` ``DESIGN_FACTOR`` eta_t, past ``model.ETA_MAX`` for the most pliable eta_t (the
    model is solved there as well; only the materials it folds are held to the range)."""
    return eta_t if method == 'bvp-paper' else DESIGN_FACTOR * eta_t


def state_stability(trajectory):
    """``(margins, stable)`` per sample: the stability of the trajectory's own states
    (equilibria of ``eta_design``) clamped at their poses, as a strip of that material
    led through them feels it (``stability.along``), interpolated between states."""
    margins = np.array([check.margin for check in along(trajectory.states)])
    t = state_sample_coordinates(trajectory)
    per_sample = np.interp(np.arange(len(trajectory)), t, margins)
    return [float(m) for m in per_sample], [bool(m > 0.0) for m in per_sample]


def own_material_snaps(trajectory, result=None):
    """The snaps of eta_t's own strip following the poses from the flat strip
    (``simulation.simulate_fold``, or its ``result`` when at hand)."""
    return (simulate_fold(trajectory, trajectory.eta_t) if result is None else result).snaps


def _trajectory(eta_t, length, method, samples, states, labels, eta_design):
    if states:
        x, y, theta = (np.array([_pose(s)[i] for s in states]) for i in range(3))
    else:
        x, y, theta, labels = getattr(baselines, f'{method}_poses')(length)
    x, y, theta, phase = resample_poses(x, y, theta, labels, samples, length)
    return FoldTrajectory(eta_t=eta_t, length=length, method=method,
                          model_version=model.MODEL_VERSION, x=x, y=y, theta=theta, phase=phase,
                          states=states, state_phases=labels if states else [],
                          eta_design=eta_design)


class _AtOnce:
    """An executor that runs each job at once in the calling thread (``stable_bvp_trajectory``
    without a pool)."""

    @staticmethod
    def submit(job, *args):
        done = Future()
        try:
            done.set_result(job(*args))
        except BaseException as exc:  # the job's own error, raised by result() as a pool's is
            done.set_exception(exc)
        return done


def design_build(eta_design, length, offset, start=None, pin=None):
    """One shot's build (``build_states``), a job of ``stable_bvp_trajectory``:
    ``(states, labels, pin, start)``, ``start`` (``forward_start``) made when None."""
    start = forward_start(eta_design, length) if start is None else start
    states, labels, pin = build_states(eta_design, length, offset, start, pin)
    return states, labels, pin, start


def poses_only(trajectory):
    """``trajectory`` without its states: what a simulation takes (its poses), sent to a
    worker without the states' 3 MB."""
    return replace(trajectory, states=[], state_phases=[])


def stable_bvp_trajectory(eta_t, length, samples, executor=None, stability=False, friction=0.0):
    """``(trajectory, simulation)``: the ``bvp`` trajectory (README "Trajectories with a
    stability margin") and its own material's simulation along it.

    The paper's construction for ``design_eta`` (more pliable: eta_t and materials
    up to ``DESIGN_FACTOR`` eta_t then come down on the pulled side of the unstable
    band of backward (a)), with the held node's place moved by ``offset`` so that
    eta_t itself, following the poses from the flat strip, lands on the fixed edge:
    a secant (first: unit slope) shooting on its displacement, to
    ``TOUCH_TOLERANCE`` in at most ``TOUCH_SHOTS`` simulations.

    ``executor`` (``concurrent.futures``, two processes: the planner's workers) runs
    each shot's build and simulation, and with ``stability`` the stability of the
    shot's states (``state_stability``) beside its simulation, on the other worker:
    the same jobs as in one process, so the same trajectory, its stability off the
    critical path (the stability of a shot the shooting passes over is cancelled or
    discarded). Without it everything runs here, the stability (with ``stability``)
    of the chosen shot alone. With ``stability`` the trajectory carries its states'
    stability and its own material's snaps (``plan_trajectory``).

    ``friction`` (kappa_f [1/m], ``strip.hysteresis``): the shots fold eta_t's strip
    with that friction (``simulate_fold(..., friction)``), so the edge of a fabric
    of (eta_t, kappa_f) lands on the fixed edge; the design states stay the elastic
    equilibria of ``design_eta`` (a trajectory is poses: the construction only
    places them, and the frictional strip, whose states depend on its way, is
    what follows them).
    """
    eta_design = design_eta(eta_t, 'bvp')
    pool = _AtOnce if executor is None else executor
    shots, pin, start = [], None, None
    offset = 0.0
    for _ in range(TOUCH_SHOTS):
        states, labels, pin, start = pool.submit(design_build, eta_design, length, offset, start,
                                                 pin).result()
        trajectory = _trajectory(eta_t, length, 'bvp', samples, states, labels, eta_design)
        trajectory.friction = friction
        checked = (pool.submit(state_stability, trajectory)
                   if stability and executor is not None else None)
        result = pool.submit(simulate_fold, poses_only(trajectory), eta_t, friction).result()
        shots.append((offset, result.displacement, trajectory, result, checked))
        if abs(result.displacement) <= TOUCH_TOLERANCE * length:
            break
        if len(shots) == 1:
            offset -= result.displacement
        else:
            (o0, d0, *_), (o1, d1, *_) = shots[-2:]
            slope = (d1 - d0) / (o1 - o0) if o1 != o0 else 1.0
            offset = o1 - d1 / (slope if abs(slope) > 0.1 else 1.0)
    chosen = min(shots, key=lambda shot: abs(shot[1]))
    for shot in shots:
        if shot is not chosen and shot[4] is not None:
            shot[4].cancel()
    _, _, trajectory, result, checked = chosen
    if stability:
        trajectory.stability_margin, trajectory.stable = (
            state_stability(trajectory) if checked is None else checked.result())
        trajectory.snaps = own_material_snaps(trajectory, result)
    return trajectory, result


def plan_trajectory(eta_t, length=1.0, method='bvp', samples=None, stability=True, executor=None,
                    friction=0.0):
    """The folding trajectory for a material ``eta_t`` [1/m^3] and strip ``length`` [m].

    ``method`` is ``bvp`` (material-aware, with a stability margin:
    ``stable_bvp_trajectory``), ``bvp-paper`` (the paper's construction for
    ``eta_t`` itself), ``linear`` or ``circular`` (material independent: ``eta_t``
    is only recorded). ``samples`` poses, equally spaced along the path (default
    ``DEFAULT_SAMPLES``). Unless ``stability`` is False a material-aware trajectory
    carries the stability of its states per sample (``state_stability``) and the
    snaps of eta_t's own strip following it (``own_material_snaps``; ``bvp`` has
    that simulation from its design). ``executor``, a pool of two processes, runs a
    ``bvp`` trajectory's jobs there, its stability beside its own material's
    simulation (``stable_bvp_trajectory``; the same trajectory). ``friction``
    (kappa_f [1/m], ``bvp`` only) designs it for eta_t's strip with that friction.
    """
    eta_t = model.validate_eta(eta_t, 'eta_t')
    length = model.validate_length(length)
    if method not in METHODS:
        raise InvalidInputError(f'method must be one of {", ".join(METHODS)}, got {method!r}')
    friction = validate_friction(friction)
    if friction and method != 'bvp':
        raise InvalidInputError(f'friction shapes the bvp design only (its touch shot); {method} '
                                f'is the same for every friction')
    samples = DEFAULT_SAMPLES if samples is None else int(samples)
    if samples < 10:
        raise InvalidInputError(f'samples must be at least 10, got {samples}')
    if method == 'bvp':
        return stable_bvp_trajectory(eta_t, length, samples, executor, stability, friction)[0]
    if method == 'bvp-paper':
        states, labels = bvp_trajectory_states(eta_t, length)
        trajectory = _trajectory(eta_t, length, method, samples, states, labels, eta_t)
    else:
        trajectory = _trajectory(eta_t, length, method, samples, [], [], None)
    if method == 'bvp-paper' and stability:
        trajectory.stability_margin, trajectory.stable = state_stability(trajectory)
        trajectory.snaps = own_material_snaps(trajectory)
    return trajectory


def backward_family_margins(trajectory, offsets, every=3):
    """The stability margins of the backward phase's family around a ``bvp-paper``
    trajectory: the measurement behind README "Trajectories with a stability margin".

    A backward state has a free-hinge gripper at a height ``u`` and the node ``s_j``
    that touches first held at ``x = s_j`` (``pinned_lift_conditions``); the gripper's
    angle is no design freedom where the bending length is short (a moment at the
    gripper bends only its last centimetres). The family at each height is the held
    node's place ``s_j + offset``: every state of it, clamped at its pose, is a
    state eta_t's strip can be led through. Every ``every``-th state of backward (a)
    is continued in the offset; returns ``(heights, margins)``, ``margins[i, k]``
    at ``offsets[k]`` (NaN where the family does not reach).
    """
    states, labels = trajectory.states, trajectory.state_phases
    j = touch_point(states[labels.index('backward_b')])
    first_down = next(i for i, state in enumerate(states)
                      if labels[i] == 'backward_a' and state.y[-1] < states[i - 1].y[-1] - 1e-9)
    chosen = [i for i in range(first_down, labels.index('backward_b')) if labels[i] == 'backward_a']
    heights, margins = [], []
    offsets = np.asarray(offsets, dtype=float)
    for i in chosen[::every]:
        state = states[i]
        u, place = state.y[-1], state.s[j]
        values = {}
        for target in (offsets.max(), offsets.min()):
            try:
                steps = follow(lambda p: pinned_lift_conditions(state.length, j, p, u), state,
                               state.x[j], place + target, state.eta, name='backward family',
                               step=0.004, max_step=0.01, min_step=1e-5)
            except SolverError as exc:
                steps = getattr(exc, 'steps', [])
            for step, check in zip(steps, along([step.state for step in steps])):
                values[step.t - place] = check.margin
        keys = np.array(sorted(values))
        row = np.interp(offsets, keys, [values[k] for k in keys])
        row[(offsets < keys.min() - 1e-9) | (offsets > keys.max() + 1e-9)] = np.nan
        heights.append(u)
        margins.append(row)
    return np.array(heights), np.array(margins)
