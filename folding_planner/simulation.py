"""Fold simulation (paper Sect. 4.1, eq. 9): a material follows a given trajectory.

The grasped edge is clamped to the trajectory's pose ``u = (u_x, u_y, u_theta)``::

    theta^- = pi,  k^- = 0,  x^- = l,     theta^+ = u_theta,  x^+ = u_x,  y^+ = u_y     (9)

and the strip of ``eta_m`` is continued along the poses (linear between
samples) from the flat strip until the upper layer touches the lower one: a
point ``s*`` past the turn of the fold (the first point heading back, +x, in the
air) comes down to the table height. Sect. 4: the upper layer does not slip, so
the rest of the strip ``[s*, l]`` is laid down flat from ``x(s*)`` and the edge
lands at ``x(s*) + (l - s*)``. The displacement is

    d = x(s*) + (l - s*) - l = x(s*) - s*

negative when the edge lands short of the fixed edge ``x = l``. The touch is
located between two continuation steps by bisection.

Every material is simulated alike, the trajectory's own included: from the
flat strip along the poses, on the fold mesh of the material
(``state_solver.fold_mesh``). Every state's stability is computed
(``stability``, with the gripper holding its pose); the steps are kept short
where the margin falls. Where the states lose stability (the margin crosses
zero, or the continuation cannot go on: a fold of the branch) the path
parameter is bisected to 0.01 samples, and the strip snaps: it falls,
gripper held, by its overdamped motion (``fall``) into the stable state that
motion reaches, and the simulation goes on from there. A fall that brings the
upper layer down is the fold's first touch. Each snap is reported (``Snap``).

With internal friction (``friction``, the friction curvature ``kappa_f = M0 / B`` of
the bending law (H1), ``strip.hysteresis``) a state depends on the way it was
reached, and the fold is the sequence of incremental problems (H3) along the
same poses from the same start (``strip.incremental``): quasi-static steps in
the discrete energy with every node's slip carried along, a snap where no
state is near (the frictional fall), the touch bisected. ``friction = 0`` is
the elastic simulation above, the same code.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from folding_common.errors import InvalidInputError, SolverError
from folding_planner.strip import fall as strip_fall
from folding_planner.strip import incremental, model
from folding_planner.strip import strip_energy as se
from folding_planner.strip.continuation import LimitPointError, follow
from folding_planner.strip.folded_state import grasp_conditions, lifting_conditions
from folding_planner.strip.hysteresis import BendingFriction, friction_moment, validate_friction
from folding_planner.strip.fronts import Y_TOUCH, blend, touch_point
from folding_planner.strip.stability import (BranchPoint, clamp_conditions, locate_loss_of_stability, of_fall,
                                       stability)
from folding_planner.strip.state_solver import flat_state, fold_mesh, solve_state

# Below a lift of START_LIFTS[0] (fraction of l) both clamped ends are nearly at
# the table and eq. (9) is ill-posed (the flat strip takes any tension): the
# simulation starts from the free-hinge lift to that height. Where turning the
# clamp from the free hinge's angle to the trajectory's passes a limit point
# (the linear trajectory holds the edge nearly flat while pushing it in), it
# starts at the next height.
START_LIFTS = (0.02, 0.15, 0.3)
# A simulation that snaps more often than this is reported, not followed on.
MAX_SNAPS = 40
BISECTIONS = 6
# Continuation steps [samples]: the first, the largest, and the smallest before a
# step that keeps failing is a fold of the branch.
STEP, MAX_STEP, MIN_STEP = 2.0, 12.0, 0.05
# Where the margin falls, a step may take at most this share of what is left of it
# (linearly extrapolated), so that no unstable stretch is stepped over.
MARGIN_SHARE = 0.5
# A fall that moves no node further than this [fraction of l] to a stable state is
# not a snap but a relaxation between the two discretisations (``_snap``).
SNAP_TRAVEL = 0.01
# The gripper's creep while the discrete strip is still held [samples]: first step,
# largest step, and the resolution the step where it falls is bisected to.
CREEP_START = 0.05
CREEP_MAX = 0.4
CREEP_RESOLUTION = 0.05
# A strip held this far [samples] past where the collocation's branch lost it did
# not snap (``_snap``); the walk goes on from it, at most MAX_RESYNCS times (the
# circular trajectory's start at eta = 1e6, where the BVP on the fold mesh folds
# every sample or two and the discrete strip, 700 per m stiff, is held).
CREEP_LIMIT = 2.0
MAX_RESYNCS = 150
# First step of a relaxation from a held equilibrium [m] (``fall.flow``).
RELAX_TAU = 0.1
# The gripper's step [samples] while the BVP does not take a landing (``_landing``).
LANDING_CREEP = 0.25
# Falls from one limit point before giving up (a landing that is not stable is
# pushed off again along its unstable mode).
MAX_FALLS = 4
# With friction (``incremental.follow``): the free-hinge lift to the start in steps of
# this [fraction of l], the clamp closed in quarters, the poses in steps of one
# sample up to FRICTION_MAX_STEP, halved down to FRICTION_MIN_STEP before the strip
# snaps. A sample moves the gripper by about 4 mm of a 1 m strip's path; d moved by
# 0.8 mm from steps of up to 2 samples to 1, by 0.01 mm from 1 to 0.5 (denim, 40 per m).
FRICTION_LIFT_STEP = 0.005
FRICTION_MAX_STEP = 1.0
FRICTION_MIN_STEP = 1.0 / 16.0


@dataclass
class Snap:
    """One snap of a simulation: where the states lost stability and where the strip fell.

    ``sample`` is the (fractional) sample index where the strip fell (the limit
    point, to 0.01 samples, or past it by a creep of the discrete strip, to 0.05),
    ``path_parameter`` the same as a fraction of the path, ``energy_released``
    the fall's energy drop per weight per length [m^2] (times ``rho_A b g`` a
    work [J]), ``max_travel`` the largest distance a material point moved [m];
    ``landed`` is ``'touch'`` (the fall brought the upper layer down: the fold's
    first touch) or ``'rest'`` (a stable state, from which the fold goes on), with
    the landing's lift-off point ``landing_lift_off`` (arc length where it leaves the
    table) [m] and its highest point ``landing_height`` [m].
    """
    sample: float
    path_parameter: float
    energy_released: float
    max_travel: float
    landed: str
    landing_lift_off: float
    landing_height: float


@dataclass
class FoldSimulation:
    """Result of eq. (9) along a trajectory: the displacement and the states on the way."""
    eta_m: float
    length: float
    displacement: float
    touched: bool
    touch_s: float
    touch_x: float
    t: list = field(repr=False)
    states: list = field(repr=False)
    jumps: list = field(default_factory=list)
    stability_margin: list = field(default_factory=list, repr=False)
    snaps: list = field(default_factory=list)
    # With friction: kappa_f [1/m] and per state the slip angle of each interior node.
    friction: float = 0.0
    slips: list = field(default_factory=list, repr=False)

    @property
    def stable(self):
        """Per state of ``states``: whether it is stable (its margin is positive)."""
        return [m > 0.0 for m in self.stability_margin]

    def per_sample(self):
        """``(samples, margins)``: the margin at each whole sample from the start to the last
        equilibrium, interpolated between the states of one branch (a snap starts a new one;
        a sample between a limit point and its landing takes the landing's)."""
        t = np.asarray(self.t, dtype=float)
        m = np.asarray(self.stability_margin, dtype=float)
        t, m = t[np.isfinite(m)], m[np.isfinite(m)]
        samples = np.arange(math.ceil(t[0]), math.floor(t[-1]) + 1)
        cuts = [int(np.searchsorted(t, snap.sample, side='left')) for snap in self.snaps
                if snap.landed == 'rest']
        margins = np.interp(samples, t, m)
        for cut in cuts:
            if 0 < cut < t.size:
                inside = (samples > t[cut - 1]) & (samples < t[cut])
                margins[inside] = m[cut]
        return samples, margins


def _poses(trajectory):
    x, y, theta = (np.asarray(getattr(trajectory, name), dtype=float) for name in ('x', 'y', 'theta'))
    if not (x.ndim == 1 and x.size >= 2 and x.shape == y.shape == theta.shape):
        raise InvalidInputError('a trajectory needs x, y, theta arrays of equal length >= 2')
    if not np.all(np.isfinite(x) & np.isfinite(y) & np.isfinite(theta)):
        raise InvalidInputError('trajectory poses must be finite')
    if np.any(y <= 0):
        raise InvalidInputError('trajectory heights must be above the table (y > 0)')
    return x, y, theta


def pose_at(x, y, theta, t):
    """Pose at continuous sample index ``t`` (linear between samples)."""
    i = min(int(math.floor(t)), x.size - 2)
    w = t - i
    return ((1 - w) * x[i] + w * x[i + 1], (1 - w) * y[i] + w * y[i + 1],
            (1 - w) * theta[i] + w * theta[i + 1])


def _start_state(length, eta, mesh, poses, i0):
    """Eq. (9) at sample ``i0``: the free-hinge lift of the flat strip to its height, then
    the clamp moved from that lifted pose to the sample's pose."""
    height = poses[1][i0]
    lift = follow(lambda h: lifting_conditions(length, h), flat_state(length, eta, mesh),
                  model.Y_REST, height, eta, name=f'simulation start eta = {eta:g}',
                  step=0.5 * (height - model.Y_REST))
    lifted = lift[-1].state
    p0 = np.array([lifted.x[-1], lifted.y[-1], lifted.theta[-1]])
    p1 = np.array(pose_at(*poses, i0))
    steps = follow(lambda t: grasp_conditions(length, *(p0 + t * (p1 - p0))), lifted, 0.0, 1.0, eta,
                   name=f'simulation start eta = {eta:g}', step=0.25, max_step=0.5)
    return steps[-1].state


def _start(length, eta, mesh, poses):
    """``(sample, state)`` where the simulation starts: the first sample at each of
    ``START_LIFTS`` in turn until ``_start_state`` finds a state there."""
    error = None
    for lift in START_LIFTS:
        lifted = np.nonzero(poses[1] - model.Y_REST >= lift * length)[0]
        if lifted.size == 0:
            break
        try:
            return float(lifted[0]), _start_state(length, eta, mesh, poses, int(lifted[0]))
        except SolverError as exc:
            error = exc
    if error is None:
        raise InvalidInputError('the trajectory never lifts the grasped edge off the table')
    raise error


def _margin_limit(points):
    """The next step's cap (``MARGIN_SHARE`` of the margin left, linearly extrapolated
    from the last two ``BranchPoint``), or ``MAX_STEP`` where the margin does not fall."""
    if len(points) < 2:
        return MAX_STEP
    a, b = points[-2], points[-1]
    slope = (b.stability.margin - a.stability.margin) / (b.t - a.t)
    if slope >= 0.0:
        return MAX_STEP
    return MARGIN_SHARE * b.stability.margin / -slope


def _walk(branch, conditions, eta, t_end):
    """Continue the stable ``branch`` (``BranchPoint`` list) along the poses until a state
    touches, loses stability or the path ends; the new points are appended to it.

    Returns the ``BranchPoint`` past a fold (no state) when the continuation stalls
    there, else None (the last point touches, is unstable, or is at the end).
    """
    base = len(branch)

    def stop(new):
        if touch_point(new) is not None:
            # the walk ends here and the touch is bisected (``_bisect_touch``), which
            # gives the state it reports its stability
            branch.append(BranchPoint(None, new))
            return True
        branch.append(BranchPoint(None, new, stability(new, clamp_conditions(new),
                                                       branch[-1].stability, branch[-1].state)))
        return not branch[-1].stable

    def step_limit(steps):
        branch[-1].t = steps[-1].t
        return _margin_limit(branch)

    try:
        steps = follow(conditions, branch[-1].state, branch[-1].t, t_end, eta,
                       name=f'simulation eta = {eta:g}', step=STEP, max_step=MAX_STEP,
                       min_step=MIN_STEP, stop=stop, step_limit=step_limit)
        past_fold = None
    except LimitPointError as exc:
        steps, past_fold = exc.steps, BranchPoint(exc.t + 2.0 * MIN_STEP, None)
    for point, step in zip(branch[base:], steps[1:]):
        point.t = step.t
    return past_fold


def _landing(fall, t, poses, length, t_end):
    """``(t, point, fall)``: the collocation state at rest where ``fall`` ended, at pose
    ``t``, with its stability, and the last fall that led there (``point`` None when
    that fall ended in the touch).

    A landing that is not stable is pushed off again along its softest mode. Where
    Newton on the BVP does not reach the landing from the discrete strip (a strip about
    to touch, whose contact fronts the two discretisations put a node apart), the
    gripper moves on by ``LANDING_CREEP`` samples with the discrete strip, until it
    touches or the BVP takes it.
    """
    for _ in range(MAX_FALLS):
        conditions = grasp_conditions(length, *pose_at(*poses, t))
        try:
            state = strip_fall.polish(fall, conditions, name=f'landing at t = {t:.4g}')
        except SolverError:
            if t >= t_end:
                raise
            t = min(t + LANDING_CREEP, t_end)
            held = strip_fall.positions_to_state(fall.end, fall.s, fall.eta, length, fall.tensions)
            fall = strip_fall.flow(held, se.position_conditions(
                grasp_conditions(length, *pose_at(*poses, t)), held.nodes), tau_start=RELAX_TAU)
            if fall.touched:
                return t, None, fall
            continue
        point = BranchPoint(t, state, stability(state))
        if point.stable:
            return t, point, fall
        fall = strip_fall.flow(state, se.position_conditions(conditions, state.nodes),
                               push=strip_fall.fall_push(point, None, length))
        if fall.touched:
            return t, None, fall
    raise SolverError(f'simulation of eta = {fall.eta:g}: the strip finds no stable state '
                      f'after a snap at sample {t:.4g}', state='simulation')


def _snap(poses, length, stable, unstable, before, t_end):
    """The strip's fall past the limit point bracketed by ``stable`` and ``unstable``.

    The energy's discretisation (``strip_energy``) and the collocation's differ
    by a few tenths of a sample on where a state turns unstable (and by about a
    node on where the strip leaves the table). So the gripper is held at the
    pose of ``unstable`` and the strip, started from ``stable`` pushed along its
    softest mode (``fall.fall_push``), relaxes by its flow; where the discrete strip is
    still held there (its equilibrium stable, no node moved by ``SNAP_TRAVEL``)
    the gripper creeps on by steps of ``CREEP_START`` samples, doubling up to
    ``CREEP_MAX``, each a short relaxation from the last equilibrium, until the
    discrete strip loses its equilibrium; that step is bisected to
    ``CREEP_RESOLUTION`` and the strip falls from its last held equilibrium.
    Returns ``(t, fall, landing, last)``: the sample where it fell, the ``Fall``,
    the ``BranchPoint`` it came to rest on (None after a touch) and the last flow
    on the way there (``_landing``). A strip still
    held ``CREEP_LIMIT`` samples on did not snap: the collocation's walk had left
    its branch (onto another one across a fold, which its predictor can reach);
    the fall is then None and the walk goes on from the held strip, polished.
    """
    def conditions_at(t):
        return se.position_conditions(grasp_conditions(length, *pose_at(*poses, t)),
                                      stable.state.nodes)

    def held_after(fall, conditions, previous):
        """The fall's end as a held equilibrium (``(state, stability)``), or None when the
        strip fell (it touched, moved far, or rests on a saddle)."""
        if fall.touched or fall.left or fall.max_travel > SNAP_TRAVEL * length:
            return None
        check = of_fall(fall, conditions, previous)
        if not check.stable:
            return None
        return strip_fall.positions_to_state(fall.end, fall.s, fall.eta, length,
                                             fall.tensions), check

    t = unstable.t
    conditions = conditions_at(t)
    fall = strip_fall.flow(strip_fall.twin_start(stable, length), conditions,
                           push=strip_fall.fall_push(stable, before, length))
    held = held_after(fall, conditions, stable.stability)
    if held is not None:
        t_held, dt = t, CREEP_START
        while True:
            if t_held >= min(unstable.t + CREEP_LIMIT, t_end):
                # the strip is held on: the collocation branch had left it
                state = strip_fall.polish(relaxed if t_held > unstable.t else fall,
                                          grasp_conditions(length, *pose_at(*poses, t_held)),
                                          name=f'held strip at t = {t_held:.4g}')
                return t_held, None, BranchPoint(t_held, state, stability(state)), None
            t = min(t_held + dt, t_end)
            relaxed = strip_fall.flow(held[0], conditions_at(t), tau_start=RELAX_TAU,
                                      travel_limit=SNAP_TRAVEL * length)
            next_held = held_after(relaxed, conditions_at(t), held[1])
            if next_held is None:
                break
            t_held, held, dt = t, next_held, min(2.0 * dt, CREEP_MAX)
        while t - t_held > CREEP_RESOLUTION:
            tm = 0.5 * (t_held + t)
            relaxed = strip_fall.flow(held[0], conditions_at(tm), tau_start=RELAX_TAU,
                                      travel_limit=SNAP_TRAVEL * length)
            next_held = held_after(relaxed, conditions_at(tm), held[1])
            if next_held is None:
                t = tm
            else:
                t_held, held = tm, next_held
        state, check = held
        point = BranchPoint(t_held, state, check)
        fall = strip_fall.flow(state, conditions_at(t), push=strip_fall.fall_push(point, None, length))
    if fall.touched:
        return t, fall, None, fall
    t_landed, landing, last = _landing(fall, t, poses, length, t_end)
    return t, fall, landing, last


def _snap_record(t, fall, landing, last, t_end, start_state):
    """The ``Snap`` of a ``fall`` at sample ``t``: its energy drop, the travel from the
    stable state to where the strip came to rest (``landing``) or touched (``last``)."""
    end = last.end if landing is None else se.positions(landing.state)
    landed = strip_fall.positions_to_state(end, fall.s, fall.eta, fall.s[-1], last.tensions)
    above = np.nonzero(landed.y > Y_TOUCH)[0]
    return Snap(sample=float(t), path_parameter=float(t / t_end),
                energy_released=fall.energy_released,
                max_travel=float(np.max(np.hypot(*(end - se.positions(start_state))))),
                landed='touch' if landing is None else 'rest',
                landing_lift_off=float(landed.s[above[0]]) if above.size else float(landed.s[-1]),
                landing_height=float(np.max(landed.y)))


def simulate_fold(trajectory, eta_m, friction=0.0):
    """Fold a strip of ``eta_m`` [1/m^3] along ``trajectory`` (any object with ``x, y, theta``
    arrays and ``length``); returns a ``FoldSimulation`` with the displacement ``d`` [m].

    ``friction``: the friction curvature ``kappa_f = M0 / B`` [1/m] of the bending law
    (H1) (``strip.hysteresis``); 0 is the ideal elastic strip."""
    eta = model.validate_eta(eta_m, 'eta_m')
    length = model.validate_length(getattr(trajectory, 'length', float('nan')))
    friction = validate_friction(friction)
    poses = _poses(trajectory)
    if friction:
        return _simulate_with_friction(poses, eta, length, friction)
    mesh = fold_mesh(length, eta)
    t_end = float(poses[0].size - 1)

    def conditions(tau):
        return grasp_conditions(length, *pose_at(*poses, tau))

    def solve(tau, guess):
        return solve_state(mesh, guess, eta, conditions(tau), name=f'simulation t = {tau:.4g}',
                           length=length)

    t, state = _start(length, eta, mesh, poses)
    branch = [BranchPoint(t, state, stability(state))]
    points, snaps, falling_touch, resyncs = [], [], None, 0
    while True:
        past_fold = _walk(branch, conditions, eta, t_end) if branch[-1].stable else None
        last = branch[-1]
        if touch_point(last.state) is not None or (past_fold is None and last.stable):
            points += branch
            break
        if len(snaps) == MAX_SNAPS:
            raise SolverError(f'simulation of eta = {eta:g}: the strip snaps more than '
                              f'{MAX_SNAPS} times (the last at sample {last.t:.4g}); no d',
                              state='simulation')
        if resyncs == MAX_RESYNCS:
            raise SolverError(f'simulation of eta = {eta:g}: the BVP loses the strip more than '
                              f'{MAX_RESYNCS} times (the last at sample {last.t:.4g}); no d',
                              state='simulation')
        unstable = past_fold if past_fold is not None else branch.pop()
        if branch:
            stable, unstable = locate_loss_of_stability(solve, branch[-1], unstable)
            if stable is not branch[-1]:
                branch.append(stable)
            before = branch[-2] if len(branch) > 1 else None
        else:
            # the start itself is unstable: the strip falls from there
            stable, before = unstable, None
            branch = [unstable]
        points += branch
        t_fall, fall, landing, last = _snap(poses, length, stable, unstable, before, t_end)
        if fall is None:
            branch, resyncs = [landing], resyncs + 1
            continue
        snaps.append(_snap_record(t_fall, fall, landing, last, t_end, stable.state))
        if landing is None:
            falling_touch = BranchPoint(t_fall, strip_fall.positions_to_state(
                last.end, last.s, last.eta, length, last.tensions))
            break
        branch = [landing]
    if falling_touch is not None:
        points.append(falling_touch)
    elif len(branch) > 1 and touch_point(branch[-1].state) is not None:
        points[-1] = _bisect_touch(conditions, branch[-2], branch[-1], eta, mesh, length)
    final = points[-1].state
    j = touch_point(final)
    touched = j is not None
    if j is None:
        j = mesh.size - 1
    return FoldSimulation(
        eta_m=eta, length=length, displacement=float(final.x[j] - mesh[j]),
        touched=touched, touch_s=float(mesh[j]),
        touch_x=float(final.x[j]), t=[p.t for p in points], states=[p.state for p in points],
        jumps=[snap.sample for snap in snaps],
        stability_margin=[math.nan if p.stability is None else p.stability.margin for p in points],
        snaps=snaps)


def _bisect_touch(conditions, before, after, eta, mesh, length):
    """The first state that touches, located between ``before`` (no touch) and ``after``
    (touch), both ``BranchPoint``; the guess is the mean of the two. Only the state
    found is reported, so only its stability is computed (its twin followed from
    ``before``'s)."""
    stable = before
    for _ in range(BISECTIONS):
        tm = 0.5 * (before.t + after.t)
        try:
            middle = solve_state(mesh, blend(mesh, before.state.Y, after.state.Y, 0.5), eta,
                                 conditions(tm), name=f'touch bisection t = {tm:.4g}',
                                 length=length)
        except SolverError:
            break
        if touch_point(middle) is None:
            before = BranchPoint(tm, middle)
        else:
            after = BranchPoint(tm, middle)
    after.stability = stability(after.state, clamp_conditions(after.state), stable.stability,
                                stable.state)
    return after


def _frictional_start(law, mesh, eta, length, poses):
    """``(sample, path points)`` where the frictional fold starts, as ``_start``: the flat
    strip lifted by a free hinge to the first sample at each of ``START_LIFTS`` in turn,
    then the clamp moved from the lifted pose to that sample's, step by step with
    friction (``incremental.follow``)."""
    error = None
    for lift in START_LIFTS:
        lifted = np.nonzero(poses[1] - model.Y_REST >= lift * length)[0]
        if lifted.size == 0:
            break
        i0 = int(lifted[0])
        try:
            height = poses[1][i0]
            rise = incremental.follow(
                incremental.flat_strip(mesh, length), law, mesh, eta, length,
                lambda h: se.position_conditions(lifting_conditions(length, h), mesh.size),
                lambda h: np.array([0.0, h]), model.Y_REST, height,
                step=FRICTION_LIFT_STEP * length, min_step=FRICTION_LIFT_STEP * length / 16.0,
                stop_on_touch=False)
            top = rise[-1].strip
            angle = strip_fall.positions_to_state(top.p, mesh, eta, length, top.tension).theta[-1]
            p0 = np.array([top.p[0, -1], top.p[1, -1], angle])
            p1 = np.array(pose_at(*poses, i0))
            clamp = incremental.follow(
                top, law, mesh, eta, length,
                lambda t: se.position_conditions(grasp_conditions(length, *(p0 + t * (p1 - p0))),
                                                 mesh.size),
                lambda t: (p0 + t * (p1 - p0))[:2], 0.0, 1.0, step=0.25, min_step=1.0 / 64.0,
                stop_on_touch=False)
            if any(point.fall is not None for point in rise[1:] + clamp[1:]):
                raise SolverError(f'frictional simulation of eta = {eta:g}: the strip snaps while '
                                  f'the clamp closes at sample {i0}', state='simulation')
            return float(i0), clamp[-1].strip
        except SolverError as exc:
            error = exc
    if error is None:
        raise InvalidInputError('the trajectory never lifts the grasped edge off the table')
    raise error


def _simulate_with_friction(poses, eta, length, kappa_f):
    """Eq. (9) with the bending law (H1): the fold as incremental problems (H3) along the
    poses (``incremental.follow``) from the start (``_frictional_start``) to the touch."""
    mesh = fold_mesh(length, eta)
    law = BendingFriction(m0=friction_moment(kappa_f, eta), eta=eta, s=mesh)
    t_end = float(poses[0].size - 1)
    t0, start = _frictional_start(law, mesh, eta, length, poses)
    points = incremental.follow(
        start, law, mesh, eta, length,
        lambda t: se.position_conditions(grasp_conditions(length, *pose_at(*poses, t)), mesh.size),
        lambda t: np.array(pose_at(*poses, t)[:2]), t0, t_end, step=1.0,
        min_step=FRICTION_MIN_STEP, max_step=FRICTION_MAX_STEP)
    states = [strip_fall.positions_to_state(point.strip.p, mesh, eta, length, point.strip.tension)
              for point in points]
    snaps = []
    for before, point, state in zip(points, points[1:], states[1:]):
        if point.fall is None or point.fall.max_travel <= incremental.SNAP_TRAVEL * length:
            continue
        above = np.nonzero(state.y > Y_TOUCH)[0]
        snaps.append(Snap(sample=float(point.t), path_parameter=float(point.t / t_end),
                          energy_released=point.fall.energy_released,
                          max_travel=float(np.max(np.hypot(*(point.strip.p - before.strip.p)))),
                          landed='touch' if point.fall.touched else 'rest',
                          landing_lift_off=float(mesh[above[0]]) if above.size else float(mesh[-1]),
                          landing_height=float(np.max(state.y))))
    final = states[-1]
    j = touch_point(final)
    touched = j is not None
    if j is None:
        j = mesh.size - 1
    return FoldSimulation(
        eta_m=eta, length=length, displacement=float(final.x[j] - mesh[j]), touched=touched,
        touch_s=float(mesh[j]), touch_x=float(final.x[j]), t=[p.t for p in points], states=states,
        jumps=[snap.sample for snap in snaps], stability_margin=[math.nan] * len(points),
        snaps=snaps, friction=kappa_f, slips=[p.strip.slip for p in points])
