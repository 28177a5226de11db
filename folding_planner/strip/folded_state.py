"""The folded state (eq. 8), its maximal height h_m and the h_m(eta) curve (Fig. 3, 4).

Eq. (8)::

    theta^- = pi,  k^- = 0,  x^- = l,      k^+ = 0,  x^+ = l,  y^+ = 0

with the paper's ``y^+ = 0`` ("the grasped edge lies on the table") represented
by the float height ``y^+ = Y_REST`` (see ``model``). Both ends lie at the fixed
edge ``x = l``, both without moment; the grasped half lies on top of the other
(the model has no self-contact: both layers are carried by the table's
contact force, at the same float height).

A crude guess of this state makes Newton (or ``solve_bvp``) fail: the contact
layer is stiff. The state is reached by continuation along a physical process
from the flat strip (``fold_from_flat``): the grasped edge is lifted by a free
hinge, carried clamped over the fold line onto the fixed edge (the BCs of
eq. 9), then released (``theta^+`` replaced by ``k^+ = 0``). A
neighbouring state (another eta) is a warm start: Newton directly, or a short
continuation in ``log eta`` if the step is too large.

With internal friction (the bending law (H1) of ``hysteresis``) the folded state
depends on the way it was reached, so the same process is followed as a
sequence of incremental problems (H3) (``incremental.follow``) on the fold mesh:
``frictional_fold``, its height ``frictional_folded_height`` = h_m(eta, kappa_f),
and its inverse ``eta_with_friction``, the eta whose free fold with friction
``kappa_f`` has a given h_m (the paper's identification of eta from h_m, Sect.
3, with friction).
"""

import math

import numpy as np

from folding_common.errors import SolverError
from folding_planner.strip import incremental, model
from folding_planner.strip import strip_energy as se
from folding_planner.strip.continuation import follow
from folding_planner.strip.fall import positions_to_state
from folding_planner.strip.hysteresis import BendingFriction, friction_moment
from folding_planner.strip.fronts import advance, blend
from folding_planner.strip.state_solver import (at_end, at_start, flat_state, fold_mesh,
                                          interpolate, log_eta_tangent, solve_state,
                                          uniform_mesh)


def folded_conditions(length):
    """Eq. (8) as point conditions."""
    return [at_start(model.THETA, math.pi), at_start(model.K, 0.0), at_start(model.X, length),
            at_end(model.K, 0.0), at_end(model.X, length), at_end(model.Y, model.Y_REST)]


def lifting_conditions(length, height):
    """Forward lifting: the grasped edge held at ``height`` by a free hinge (``k^+ = 0``)
    that carries no horizontal force (``Hx^+ = 0``)."""
    return [at_start(model.THETA, math.pi), at_start(model.K, 0.0), at_start(model.X, length),
            at_end(model.K, 0.0), at_end(model.HX, 0.0), at_end(model.Y, height)]


def grasp_conditions(length, x, y, theta):
    """Eq. (9): the free edge rests at the fixed edge, the grasped edge is clamped at a pose."""
    return [at_start(model.THETA, math.pi), at_start(model.K, 0.0), at_start(model.X, length),
            at_end(model.X, x), at_end(model.Y, y), at_end(model.THETA, theta)]


def laying_pose(length, start, t):
    """Pose at ``t`` in [0, 1] of the clamped laying-down arc about the fold line.

    The grasped edge swings from its lifted pose ``start = (x, y, theta)`` over
    the fold line ``(l / 2, Y_REST)`` down onto the fixed edge, radius and
    angle interpolated linearly, ending at ``(l, Y_REST, 0)``.
    """
    cx, cy = 0.5 * length, model.Y_REST
    r0 = math.hypot(start[0] - cx, start[1] - cy)
    a0 = math.atan2(start[1] - cy, start[0] - cx)
    r = r0 + t * (0.5 * length - r0)
    a = a0 * (1.0 - t)
    return cx + r * math.cos(a), cy + r * math.sin(a), start[2] * (1.0 - t)


# The process is followed for a material of eta * l^3 = 1e3 at most (smooth,
# resolved on the coarsest mesh); stiffer targets are folded directly, more
# pliable ones reached from it by continuation in eta.
PROCESS_ETA_L3 = 1e3
PROCESS_NODES = 101


def fold_from_flat(eta, length):
    """Continuation flat -> lifted -> folded, release of the clamp, then eta.

    Lift the grasped edge by a free hinge to half the length, swing it clamped
    over the fold line onto the fixed edge (eq. 9 along ``laying_pose``),
    replace the clamp angle by ``k^+ = 0`` (eq. 8), and continue that state in
    ``log eta`` up to the target.
    """
    eta_process = eta if eta * length ** 3 <= PROCESS_ETA_L3 else PROCESS_ETA_L3 / length ** 3
    state = flat_state(length, eta_process, np.linspace(0.0, length, PROCESS_NODES))
    lift = follow(lambda height: lifting_conditions(length, height), state, model.Y_REST,
                  0.5 * length, eta_process, name=f'lifting eta = {eta_process:g}', step=0.05 * length)
    lifted = lift[-1].state
    start = (lifted.x[-1], lifted.y[-1], lifted.theta[-1])
    lay = follow(lambda t: grasp_conditions(length, *laying_pose(length, start, t)), lifted,
                 0.0, 1.0, eta_process, name=f'laying down eta = {eta_process:g}', step=0.05,
                 max_step=0.2)
    clamped = lay[-1].state
    mesh = uniform_mesh(length, eta_process)
    folded = solve_state(mesh, clamped.on_mesh(mesh), eta_process, folded_conditions(length),
                         name=f'folded state eta = {eta_process:g}', length=length)
    return continue_in_eta(folded, eta)


def continue_in_eta(state, eta, max_factor=4.0, min_factor=1.01):
    """Folded states from ``state`` to ``eta`` by steps in ``log eta`` (eq. 8 throughout).

    Each step solves on the mesh its own eta needs, from the secant
    extrapolation (in ``log eta``) of the last two states (the first from the
    tangent, ``log_eta_tangent``), both moving the contact fronts
    (``fronts.blend``, ``fronts.advance``: a warm start then takes 2-3 Newton
    steps instead of 3-4); a failed step is
    halved, a step that cannot be made smaller than ``min_factor`` is reported.
    """
    length = state.length
    target = math.log(eta)
    current, previous, tangent = state, None, None
    step = min(math.log(max_factor), abs(target - math.log(state.eta)))
    while abs(target - math.log(current.eta)) > 1e-12:
        log_now = math.log(current.eta)
        log_next = log_now + math.copysign(min(step, abs(target - log_now)), target - log_now)
        eta_next = eta if abs(log_next - target) < 1e-12 else math.exp(log_next)
        mesh = uniform_mesh(length, eta_next)
        if previous is None:
            if tangent is None:
                tangent = log_eta_tangent(current, folded_conditions(length))
            advanced = advance(current.s, current.Y, tangent, log_next - log_now)
            guess = interpolate(current.s, advanced, mesh)
        else:
            log_previous = math.log(previous.eta)
            guess = blend(mesh, previous.on_mesh(mesh), current.on_mesh(mesh),
                          (log_next - log_previous) / (log_now - log_previous))
        try:
            new = solve_state(mesh, guess, eta_next, folded_conditions(length),
                              name=f'folded state eta = {eta_next:g}', length=length, max_iter=12,
                              keep_factorization=eta_next == eta)
        except SolverError as exc:
            step *= 0.5
            if step < math.log(min_factor):
                raise SolverError(f'folded state: continuation in eta stalls at eta = '
                                  f'{current.eta:g} on the way to {eta:g}: {exc}',
                                  state='folded', residual=exc.residual) from None
            continue
        previous, current = current, new
        if new.iterations <= 5:
            step = min(1.5 * step, math.log(max_factor))
    return current


def solve_folded_state(eta, length=1.0, warm_start=None):
    """The folded state (8) of a strip of weight-to-stiffness ratio ``eta`` [1/m^3].

    ``warm_start`` is a solved folded state of the same length (another eta),
    e.g. the previous point of an h_m(eta) sweep. Returns a ``StripState``.
    """
    eta = model.validate_eta(eta)
    length = model.validate_length(length)
    if warm_start is not None:
        if abs(warm_start.length - length) > 1e-12:
            raise ValueError('warm_start must be a state of the same length')
        return continue_in_eta(warm_start, eta)
    return fold_from_flat(eta, length)


def maximal_height(state):
    """h_m: the maximum of y over the strip, from the table (includes the float).

    A parabola through the highest node and its neighbours refines the
    maximum between nodes.
    """
    y = state.y
    i = int(np.argmax(y))
    if 0 < i < y.size - 1:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        curvature = y0 - 2 * y1 + y2
        if curvature < 0:
            return float(y1 - 0.125 * (y2 - y0) ** 2 / curvature)
    return float(y[i])


def folded_height(eta, length=1.0):
    """h_m [m] of the folded state (8) of ``eta`` [1/m^3], measured from the table."""
    return maximal_height(solve_folded_state(eta, length))


def hm_curve(etas, length=1.0):
    """h_m for each eta (any order), by a warm-started sweep; decreasing in eta."""
    etas = np.asarray(etas, dtype=float)
    for eta in etas.ravel():
        model.validate_eta(eta)
    order = np.argsort(etas.ravel())
    heights = np.empty(etas.size)
    state = None
    for i in order:
        state = solve_folded_state(etas.ravel()[i], length, warm_start=state)
        heights[i] = maximal_height(state)
    return heights.reshape(etas.shape)


# The free fold with friction: the free-hinge lift in steps of this [fraction of l]
# and the laying-down arc in steps of this [fraction of its path parameter], each
# halved down to 1/64 before the strip snaps. A lift step moves the edge 5 mm, a
# laying step about 4 mm (the arc is ~0.8 l long), as a sample of a fold
# (simulation.FRICTION_LIFT_STEP).
FRICTION_LIFT_STEP = 0.005
FRICTION_LAY_STEP = 0.005
# eta_with_friction stops when h_m is matched to this [relative]: 0.1 % is 0.02 mm of
# Table 1's 12-25 mm (their printed precision is 1 mm) and 0.3 % of eta.
HM_TOLERANCE = 1e-3
HM_ITERATIONS = 8
# Where the secant does not converge (a jump of the height), its iterates are
# bracketed, widened by this factor in eta at most BRACKET_STEPS times (h ~ eta^(-1/3):
# 1.5 in eta is 13 % in h, more than any reading's uncertainty of 0.5 mm in 12-45 mm).
BRACKET_FACTOR = 1.5
BRACKET_STEPS = 4


def frictional_fold(eta, kappa_f, length=1.0):
    """The free fold (8) of a strip of ``eta`` [1/m^3] with friction curvature ``kappa_f``
    [1/m] (H1), as ``fold_from_flat``: lift by a free hinge to ``l / 2``, lay down
    clamped along ``laying_pose``, release. Returns ``(StripState, FrictionalStrip)``.

    Each stage is a sequence of incremental problems (H3) on the fold mesh
    (``incremental.follow``: quasi-static steps, a snap where none is near). The
    release replaces the clamp ``theta^+ = 0`` by ``k^+ = 0``: one incremental
    problem (H3) from the laid state with its slip (the rate-independent
    strip's answer to a sudden release), or where Newton finds no state near,
    the fall with friction (``incremental.relax``). At ``kappa_f`` -> 0 its h_m is
    the elastic one to the discretisation: 22.028 mm against the collocation's
    22.059 at eta = 7.7e4.
    """
    s = fold_mesh(length, eta)
    law = BendingFriction(m0=friction_moment(kappa_f, eta), eta=eta, s=s)
    rise = incremental.follow(
        incremental.flat_strip(s, length), law, s, eta, length,
        lambda h: se.position_conditions(lifting_conditions(length, h), s.size),
        lambda h: np.array([0.0, h]), model.Y_REST, 0.5 * length,
        step=FRICTION_LIFT_STEP * length, min_step=FRICTION_LIFT_STEP * length / 64.0,
        stop_on_touch=False)
    top = rise[-1].strip
    start = (top.p[0, -1], top.p[1, -1],
             positions_to_state(top.p, s, eta, length, top.tension).theta[-1])
    lay = incremental.follow(
        top, law, s, eta, length,
        lambda t: se.position_conditions(grasp_conditions(length, *laying_pose(length, start, t)),
                                         s.size),
        lambda t: np.array(laying_pose(length, start, t)[:2]), 0.0, 1.0,
        step=FRICTION_LAY_STEP, min_step=FRICTION_LAY_STEP / 64.0, stop_on_touch=False)
    laid = lay[-1].strip
    released = se.position_conditions(folded_conditions(length), s.size)
    step = incremental.incremental_step(laid, law, s, eta, released, incremental.STATIC_TAU,
                                        length)
    if step is not None:
        folded, _ = incremental.accept_step(laid, law, step[0], step[1])
    else:
        folded = incremental.relax(laid, law, s, eta, released, length, stop_on_touch=False).end
    return positions_to_state(folded.p, s, eta, length, folded.tension), folded


def frictional_folded_height(eta, kappa_f, length=1.0):
    """h_m(eta, kappa_f) [m]: the maximal height of ``frictional_fold``."""
    return maximal_height(frictional_fold(eta, kappa_f, length)[0])


def eta_with_friction(h_m, kappa_f, eta_guess, length=1.0):
    """The eta [1/m^3] whose free fold with friction ``kappa_f`` has the height ``h_m`` [m],
    and that fold's height (``invert_height`` of ``frictional_folded_height``).

    Friction holds a fold's loop open (it resists the bend while the strip is laid
    down), so h_m(eta, kappa_f) > h_m(eta, 0) and the eta of a measured h_m grows
    with the friction. The height can jump: at 53.7 per m (denim's published
    maximum) it falls 0.88 mm between eta = 3.36e4 and 3.38e4 (34.72 to 33.84 mm,
    measured), against 0.06 mm per 1e2 on either side; a reading in the gap is the
    material at the jump.
    """
    return invert_height(lambda eta: frictional_folded_height(eta, kappa_f, length), h_m, eta_guess,
                         f'eta with friction kappa_f = {kappa_f:g}')


def invert_height(height_of, h_m, eta_guess, what='eta'):
    """``(eta, h)``: the eta whose ``height_of(eta)`` is ``h_m`` to ``HM_TOLERANCE``, by a
    secant in ``(log eta, log h)`` from ``eta_guess`` (the first step with the slope
    -1/3 of ``h ~ c = eta^(-1/3)``: the fold's loop scales with the bending length),
    then, where ``HM_ITERATIONS`` steps do not get there, bisection in log eta on a
    bracket of the iterates (widened by ``BRACKET_FACTOR`` until it holds ``h_m``).

    The height falls with eta, so a reading that no eta folds to lies in a jump of
    the height: the bisection closes on the jump (to ``HM_TOLERANCE`` in log eta),
    and the answer is the jump's eta with the height on its nearer side, the only
    material a reading in the gap can be. Raises ``SolverError`` where no bracket is
    found in ``BRACKET_STEPS`` widenings.
    """
    target = math.log(h_m)
    tried = []

    def log_height(x):
        tried.append((x, math.log(height_of(math.exp(x)))))
        return tried[-1][1]

    x0 = math.log(eta_guess)
    y0 = log_height(x0)
    slope = -1.0 / 3.0
    for _ in range(HM_ITERATIONS):
        if abs(y0 - target) <= HM_TOLERANCE:
            return math.exp(x0), math.exp(y0)
        x1 = x0 + (target - y0) / slope
        y1 = log_height(x1)
        if y1 != y0:
            slope = (y1 - y0) / (x1 - x0)
        x0, y0 = x1, y1
    if abs(y0 - target) <= HM_TOLERANCE:
        return math.exp(x0), math.exp(y0)
    # below: the most pliable iterate whose fold is higher than the reading, above: the
    # stiffest one lower (the height falls with eta)
    for _ in range(BRACKET_STEPS + 1):
        below = max((point for point in tried if point[1] > target), default=None)
        above = min((point for point in tried if point[1] < target), default=None)
        if below is not None and above is not None:
            break
        log_height(min(tried)[0] - math.log(BRACKET_FACTOR) if below is None
                   else max(tried)[0] + math.log(BRACKET_FACTOR))
    else:
        raise SolverError(f'{what}: h_m = {h_m * 1e3:.2f} mm not matched in {len(tried)} free folds '
                          f'and not bracketed (last eta = {math.exp(tried[-1][0]):.4g}, '
                          f'h_m = {math.exp(tried[-1][1]) * 1e3:.2f} mm)', state='folded')
    while above[0] - below[0] > HM_TOLERANCE:
        x = 0.5 * (below[0] + above[0])
        y = log_height(x)
        if abs(y - target) <= HM_TOLERANCE:
            return math.exp(x), math.exp(y)
        if y > target:
            below = (x, y)
        else:
            above = (x, y)
    nearer = min((below, above), key=lambda point: abs(point[1] - target))
    return math.exp(0.5 * (below[0] + above[0])), math.exp(nearer[1])
