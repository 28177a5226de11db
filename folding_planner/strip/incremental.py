"""A strip with internal friction along a path: the sequence of incremental problems (H3).

With the bending law (H1) of ``hysteresis`` a state depends on the way it was
reached: every material point carries its slip. A fold is therefore followed
as a sequence of incremental problems in the discrete energy (``strip_energy``),
each from the last state and its slip, at the next point of the path
(the gripper's pose, a height), then the return map (H4) per node:

* **a quasi-static step** (``incremental_step``) solves (H3) by Newton on its
  banded KKT system, with a proximal term ``G / STATIC_TAU`` that only keeps the
  step regular (as ``stability.TWIN_TAU``); predicted by the secant of the last
  step;
* **the path** (``follow``) takes such steps, at most ``max_step`` of the path
  parameter, halved where Newton does not converge or the step would carry a
  node further than the gripper's move allows (``_reachable``): a quasi-static
  step moves the strip by about what the gripper moved;
* **a snap**: where even ``min_step`` finds no state near, the strip has lost its
  equilibrium (a limit point of (H3), the frictional strip's snap) and falls,
  gripper held, by the gradient flow of ``E + psi`` with the friction acting
  along the way (``relax``: implicit steps (H3) with a growing ``tau``, each
  followed by its return map); the flow ends at rest or in the touch of the
  upper layer;
* **the touch** of the upper layer (``fronts.touch_point``), the fold's end, is
  bisected between the last step without it and the first with it.

The flow lowers the free energy ``F = E + S`` by at least the dissipation of each
step (``hysteresis``), tested; ``D >= 0`` for every step.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import LinAlgError

from folding_common.errors import SolverError
from folding_planner.strip import model
from folding_planner.strip import strip_energy as se
from folding_planner.strip.fall import positions_to_state
from folding_planner.strip.fronts import touch_point

# The proximal step of a quasi-static step [m]: 1e-6 of the foundation's stiffness,
# it only keeps the KKT matrix regular (stability.TWIN_TAU).
STATIC_TAU = 1e3
# Newton iterations of one quasi-static step: a contact front moves about a node per
# iteration and a step of one sample moves it by a few nodes (README "Numerics"),
# and where the nodes that stick change Newton takes an iteration or two more.
STATIC_ITERATIONS = 20
# From this iteration on, a correction that grows fourfold ends the step (Newton
# diverges: the step is halved).
DIVERGENCE_CHECK = 6
# From this iteration on the step length is backtracked on the KKT residual, at most
# BACKTRACKS halvings (``_backtrack``).
CYCLE_CHECK = 2
BACKTRACKS = 5
# Of one step of the flow, and the step's growth (fall.STEP_ITERATIONS, TAU_GROWTH).
FLOW_ITERATIONS = 8
FAST_ITERATIONS = 3
TAU_START = 1e-3
TAU_GROWTH = 2.0
TAU_MAX = 1e4
TAU_MIN = 1e-9
REST_TAU = 1.0
# At rest: a step at tau >= REST_TAU moves no node more than this [fraction of l].
REST_MOVE = 1e-7
MAX_FLOW_STEPS = 400
# The first implicit step of a fall, which puts the start onto the moved gripper's
# constraints [m], then smaller ones (fall.TAU_PROJECT). It is backtracked as a
# quasi-static step: the gripper's move changes which nodes stick, and without it
# Newton cycled across psi's kinks at every tau (the snap before the touch of
# denim at kappa_f = 0.5-2.5 per m on the 1e5 trajectory).
TAU_PROJECT = (1e-2, 1e-3, 1e-4)
# Largest move of a node in one step of the flow [fraction of l] (fall.MAX_MOVE).
MAX_MOVE = 0.01
# A touching step of the flow that moved a node further than this [fraction of l] is
# retried smaller (fall.TOUCH_RESOLUTION).
TOUCH_RESOLUTION = 5e-5
# Newton's tolerance on a step's largest correction [fraction of l].
STEP_TOL = 1e-10
# A Newton correction may shrink a node's height by at most this factor (eq. 7 is
# singular at the table).
MAX_HEIGHT_SHRINK = 0.3
# A quasi-static step may carry a node this much further than the gripper moved
# [fraction of l]: a strip that follows its gripper moves by about the gripper's
# move (a hanging strand turning about its lift-off point, its contact front
# sliding); more is the Newton iterate of another equilibrium across a snap.
REACH = 0.01
# Energies equal to this relative round-off count as not increasing.
ENERGY_ROUNDOFF = 1e-12
# Bisections of the path parameter where the upper layer touches (simulation.BISECTIONS).
TOUCH_BISECTIONS = 6
# A fall that moves no node further than this [fraction of l] is a relaxation, not a
# snap (simulation.SNAP_TRAVEL).
SNAP_TRAVEL = 0.01


@dataclass
class FrictionalStrip:
    """A state of the strip with friction: node positions ``p`` (2, n), segment tensions
    (the multipliers of inextensibility) and the slip angle per interior node."""
    p: np.ndarray = field(repr=False)
    tension: np.ndarray = field(repr=False)
    slip: np.ndarray = field(repr=False)

    @property
    def z(self):
        return self.p.T.ravel()


@dataclass
class Relaxation:
    """One flow (a snap's fall): its states, the free energy ``F = E + S`` of each, the
    dissipation of each step, and whether it ended in the touch."""
    path: list = field(repr=False)
    free_energy: list = field(repr=False)
    dissipation: list = field(repr=False)
    touched: bool = False

    @property
    def end(self):
        return self.path[-1]

    @property
    def energy_released(self):
        """``F(start) - F(end)`` per weight per length [m^2]."""
        return float(self.free_energy[0] - self.free_energy[-1])

    @property
    def max_travel(self):
        return float(np.max(np.hypot(*(self.end.p - self.path[0].p))))


@dataclass
class PathPoint:
    """A state reached along a path: its path parameter, the strip, and the snap that led
    to it (a ``Relaxation``, None for a quasi-static step)."""
    t: float
    strip: FrictionalStrip
    fall: Relaxation = None


def flat_strip(s, length):
    """The flat strip at rest (``x = l - s``, ``y = Y_REST``), no tension, no slip."""
    flat = np.array([length - s, np.full(s.size, model.Y_REST)])
    return FrictionalStrip(flat, np.zeros(s.size - 1), np.zeros(s.size - 2))


def _safe_fraction(y, dy):
    falling = dy < 0
    if not np.any(falling):
        return 1.0
    return min(1.0, float(np.min((1.0 - MAX_HEIGHT_SHRINK) * y[falling] / -dy[falling])))


def incremental_potential(p, s, eta, conditions, law, slip, tension):
    """``E(p) + sum psi(phi - slip)`` (H3) at the constraints' point nearest ``p`` (to first
    order, ``+ T . g(p)``, as ``fall``)."""
    return (se.energy(p, s, eta, conditions) + law.potential(se.turning_angles(p), slip)
            + float(tension @ se.inextensibility(p, s)))


def incremental_step(strip, law, s, eta, conditions, tau, length, guess=None,
                     max_iterations=STATIC_ITERATIONS, backtrack=True):
    """(H3) from ``strip`` (its slip fixed) under ``conditions`` by Newton on the KKT
    system, from ``guess`` (positions, node-major; default the strip's); returns
    ``(v, tension, iterations)`` or None where Newton does not converge.

    Newton solves ``(H_L + psi'' g g^T + psi' D + G / tau) dv + C^T lambda = -grad``,
    ``C dv = -c`` (``fall.implicit_step`` with the frictional moment ``psi'`` and its
    stiffness ``psi''``, ``K`` sticking and 0 slipping: piecewise constant, so once
    the nodes that stick stay the same Newton converges as on the elastic energy).
    With ``backtrack`` (a quasi-static step) the step length is backtracked on the
    KKT residual from the second iteration on (``_backtrack``); the flow's steps
    are kept short by their ``tau`` instead (a failed one is retried shorter).
    """
    G = se.metric(s)
    n2 = G.size
    z = strip.z
    v = (z if guess is None else guess).copy()
    T = strip.tension.copy()
    multipliers = None
    residual = None
    kkt = _KKTResidual(strip, law, s, eta, conditions, tau, z, G) if backtrack else None
    previous = math.inf
    for iteration in range(1, max_iterations + 1):
        p = v.reshape(-1, 2).T
        phi = se.turning_angles(p)
        moment = law.moment(phi, strip.slip)
        gradient = (se.energy_gradient(p, s, eta, conditions)
                    + se.turning_angle_gradient(p, moment) + G * (v - z) / tau)
        try:
            step = se.factorize_kkt(p, s, eta, T, conditions, G / tau,
                                    bending_extra=(moment, law.stiffness(phi, strip.slip))
                                    ).solve(-np.concatenate([gradient, se.inextensibility(p, s),
                                                             conditions.A @ v - conditions.b]))
        except LinAlgError:
            return None
        if not np.all(np.isfinite(step)):
            return None
        dz = step[:n2]
        size = float(np.max(np.abs(dz))) / length
        alpha = _safe_fraction(v[1::2], dz[1::2])
        if backtrack and multipliers is not None and iteration >= CYCLE_CHECK:
            alpha, residual = _backtrack(v, multipliers, dz, step[n2:], alpha, residual, kkt)
        else:
            residual = None
        multipliers = (step[n2:] if multipliers is None or alpha == 1.0
                       else multipliers + alpha * (step[n2:] - multipliers))
        v = v + alpha * dz
        T = multipliers[:s.size - 1]
        if alpha == 1.0 and (size < STEP_TOL or (size < previous
                                                  and size ** 3 < STEP_TOL * previous ** 2)):
            if np.max(np.abs(se.inextensibility(v.reshape(-1, 2).T, s))) < STEP_TOL * length:
                return v, T, iteration
        if iteration >= DIVERGENCE_CHECK and size > 4.0 * previous:
            return None
        previous = size if alpha == 1.0 else math.inf
    return None


class _KKTResidual:
    """The norm of the KKT residual of (H3) from ``strip`` (its slip fixed) at positions
    ``v`` and multipliers (segments, then point constraints): ``grad + C^T lambda`` and
    the constraints (``C^T`` of the segments as ``se.inextensibility_forces``, of the
    point constraints transposed once per step)."""

    def __init__(self, strip, law, s, eta, conditions, tau, z, G):
        self.strip, self.law, self.s, self.eta, self.conditions = strip, law, s, eta, conditions
        self.tau, self.z, self.G = tau, z, G
        self.AT = conditions.A.T.tocsr()

    def __call__(self, v, multipliers):
        p = v.reshape(-1, 2).T
        m = self.s.size - 1
        conditions = self.conditions
        gradient = (se.energy_gradient(p, self.s, self.eta, conditions) + self.G * (v - self.z) / self.tau
                    + se.turning_angle_gradient(p, self.law.moment(se.turning_angles(p), self.strip.slip))
                    + se.inextensibility_forces(p, multipliers[:m])
                    + self.AT @ multipliers[m:])
        return math.sqrt(float(gradient @ gradient) + float(np.sum(se.inextensibility(p, self.s) ** 2))
                         + float(np.sum((conditions.A @ v - conditions.b) ** 2)))


def _backtrack(v, multipliers, dz, target, alpha, now, kkt):
    """``(alpha, residual)``: the step length along a Newton correction from ``(v,
    multipliers)`` to ``(v + dz, target)``, ``alpha`` (the height-safe fraction) halved
    until the ``kkt`` residual falls below ``now`` (None: evaluated here) at most
    ``BACKTRACKS`` times; ``residual`` is the residual at the point the step reaches,
    None when no trial passed (the next step's ``now``, reached by the same arithmetic).

    ``psi'`` has a kink where a node starts to slip or to stick; Newton with the
    derivative of either side can step to and fro across it for ever (a
    two-cycle of the same correction, seen lifting the flat strip at kappa_f =
    10 per m). A residual that must fall breaks it; in Newton's quadratic regime
    the full step always passes.
    """
    now = kkt(v, multipliers) if now is None else now
    for _ in range(BACKTRACKS):
        trial = kkt(v + alpha * dz, target if alpha == 1.0 else multipliers + alpha * (target - multipliers))
        if trial <= (1.0 - 1e-4 * alpha) * now:
            return alpha, trial
        alpha *= 0.5
    return alpha, None


def accept_step(strip, law, v, tension):
    """The state at positions ``v`` after its step: the slip return-mapped (H4); returns
    ``(state, dissipation)``."""
    p = v.reshape(-1, 2).T
    slip, dissipation = law.return_map(se.turning_angles(p), strip.slip)
    return FrictionalStrip(p, tension, slip), dissipation


def touches(p, s, eta, length, tension):
    """Whether the upper layer touches the table (``fronts.touch_point``), and where."""
    return touch_point(positions_to_state(p, s, eta, length, tension))


def relax(strip, law, s, eta, conditions, length, stop_on_touch=True, tau_start=TAU_START):
    """The gradient flow of ``E + psi`` with friction from ``strip`` under ``conditions``
    (the gripper held) until at rest or until the upper layer touches: implicit
    steps (H3) of a growing ``tau``, each accepted when it lowers the step's
    potential and moves no node by more than ``MAX_MOVE``, then return-mapped.
    Returns a ``Relaxation``; raises ``SolverError`` if the flow does not rest."""
    projected = None
    for tau in TAU_PROJECT:
        projected = incremental_step(strip, law, s, eta, conditions, tau, length)
        if projected is not None:
            break
    if projected is None:
        raise SolverError(f'frictional fall at eta = {eta:g}: the start cannot be put on its '
                          f'constraints', state='fall')
    start, spent = accept_step(strip, law, projected[0], projected[1])
    path, dissipation = [start], [spent]
    free = [se.energy(start.p, s, eta, conditions) + law.stored(se.turning_angles(start.p), start.slip)]
    tau, touched = tau_start, False
    for _ in range(MAX_FLOW_STEPS):
        z = path[-1]
        result = incremental_step(z, law, s, eta, conditions, tau, length,
                                  max_iterations=FLOW_ITERATIONS, backtrack=False)
        if result is not None:
            v, T, iterations = result
            p = v.reshape(-1, 2).T
            before = incremental_potential(z.p, s, eta, conditions, law, z.slip, z.tension)
            after = incremental_potential(p, s, eta, conditions, law, z.slip, T)
            move = float(np.max(np.hypot(*(p - z.p))))
            if after <= before + ENERGY_ROUNDOFF * max(1.0, abs(before)) and move <= MAX_MOVE * length:
                hit = stop_on_touch and touches(p, s, eta, length, T) is not None
                if not hit or move <= TOUCH_RESOLUTION * length or tau <= TAU_MIN:
                    new, spent = accept_step(z, law, v, T)
                    path.append(new)
                    dissipation.append(spent)
                    free.append(se.energy(p, s, eta, conditions)
                                + law.stored(se.turning_angles(p), new.slip))
                    touched = hit
                    if touched or (tau >= REST_TAU and move < REST_MOVE * length):
                        return Relaxation(path, free, dissipation, touched)
                    if iterations <= FAST_ITERATIONS:
                        tau = min(TAU_GROWTH * tau, TAU_MAX)
                    continue
        tau *= 0.25
        if tau < TAU_MIN:
            raise SolverError(f'frictional fall at eta = {eta:g}: the implicit step does not '
                              f'converge even at tau = {tau:.1e}', state='fall')
    raise SolverError(f'frictional fall at eta = {eta:g}: not at rest after {MAX_FLOW_STEPS} '
                      f'steps', state='fall')


def _reachable(previous, p, gripper_move, length):
    """Whether a quasi-static step from ``previous`` to ``p`` moved no node further than
    the gripper's move plus ``REACH``."""
    return float(np.max(np.hypot(*(p - previous.p)))) <= gripper_move + REACH * length


def follow(strip, law, s, eta, length, conditions_of, gripper_of, t0, t1, step, min_step,
           max_step=None, stop_on_touch=True):
    """The strip with friction from ``strip`` (at ``t0``) along the path ``conditions_of(t)``
    (``PositionConditions``) to ``t1``, or to the first touch of its upper layer.

    ``gripper_of(t)`` is the held end's position (2,) at ``t``, which bounds a
    quasi-static step's move (``_reachable``). Steps of ``step`` double (up to
    ``max_step``) while Newton converges in at most ``FAST_ITERATIONS`` and halve
    where it fails; below ``min_step`` the strip snaps (``relax`` at the next
    point). Returns the ``PathPoint`` list (the start first); the last touches
    when the path was left for the touch.
    """
    max_step = step if max_step is None else max_step
    points = [PathPoint(t0, strip)]
    dt, secant = step, None
    while points[-1].t < t1 - 1e-12:
        last = points[-1]
        t = min(last.t + dt, t1)
        conditions = conditions_of(t)
        guess = None
        if secant is not None:
            guess = last.strip.z + (t - last.t) / secant[0] * secant[1]
            if np.any(guess[1::2] <= MAX_HEIGHT_SHRINK * last.strip.z[1::2]):
                guess = None
        move = float(np.hypot(*(gripper_of(t) - gripper_of(last.t))))
        result = incremental_step(last.strip, law, s, eta, conditions, STATIC_TAU, length, guess)
        if result is not None and _reachable(last.strip, result[0].reshape(-1, 2).T, move, length):
            new, _ = accept_step(last.strip, law, result[0], result[1])
            if stop_on_touch and touches(new.p, s, eta, length, new.tension) is not None:
                points.append(_bisect_touch(last, PathPoint(t, new), law, s, eta, length,
                                            conditions_of))
                return points
            secant = (t - last.t, new.z - last.strip.z)
            points.append(PathPoint(t, new))
            if result[2] <= FAST_ITERATIONS:
                dt = min(2.0 * dt, max_step)
            continue
        if dt > min_step:
            dt = max(0.5 * dt, min_step)
            secant = None
            continue
        fallen = relax(last.strip, law, s, eta, conditions, length, stop_on_touch)
        points.append(PathPoint(t, fallen.end, fallen))
        if fallen.touched:
            return points
        dt, secant = step, None
    return points


def _bisect_touch(before, after, law, s, eta, length, conditions_of):
    """The first state along the path whose upper layer touches, between ``before`` (no
    touch) and ``after`` (touch), each a step from ``before``'s state and slip."""
    for _ in range(TOUCH_BISECTIONS):
        tm = 0.5 * (before.t + after.t)
        result = incremental_step(before.strip, law, s, eta, conditions_of(tm), STATIC_TAU,
                                  length, 0.5 * (before.strip.z + after.strip.z))
        if result is None:
            break
        middle, _ = accept_step(before.strip, law, result[0], result[1])
        if touches(middle.p, s, eta, length, middle.tension) is None:
            before = PathPoint(tm, middle)
        else:
            after = PathPoint(tm, middle)
    return after
