"""Stability of a strip state: the second variation of the energy under its constraints.

A state is stable when the second variation of ``E`` (``strip_energy``) is
positive for every perturbation its constraints allow (DESIGN.md section 5;
Petrik, Smutny, Kyrki 2020 for strip folding). Discretised: the Hessian of the
Lagrangian ``L = E - sum mu_i g_i`` (multipliers ``mu_i = -T_i``, the state's
tensions) reduced to the null space of the constraint Jacobian ``C`` is
positive definite. Its smallest eigenvalue in the position metric ``G``
(``sum_i w_i |dp_i|^2``),

    margin = min over C v = 0 of (v^T H_L v) / (v^T G v)        [1/m]

is the state's stability margin: the stiffness of its softest admissible
motion per weight per length, the same for every mesh. It is the smallest
finite eigenvalue of the pencil

    [ H_L  C^T ] [v]       [ G  0 ] [v]
    [ C    0   ] [l] = mu  [ 0  0 ] [l]

whose other eigenvalues are infinite. That pencil is banded (a node couples to
two neighbours each side), so its eigenvalues nearest a shift ``sigma`` come
from a sparse LU of ``K - sigma B`` and Lanczos iteration in the ``B`` inner
product (``scipy.sparse.linalg.eigsh`` in shift-invert mode, which takes a
semi-definite ``B``), milliseconds for a state of 1000 nodes.

Along a continuation a limit point of the statics is where the margin crosses
zero (the collocation Jacobian is singular there too): past it the state is a
saddle of the energy and the strip leaves it by itself (``fall``).
"""

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError, eigh

from folding_common.errors import SolverError
from folding_planner.strip import fall, model
from folding_planner.strip import strip_energy as se
from folding_planner.strip.fronts import blend
from folding_planner.strip.state_solver import at_end, at_start

# The shift of the first shift-invert solve [1/m]: below the softest motion of a
# stable fold state (a lifted strip swinging about the table, ~0.1-1 per m) and
# far above the stiffest (bending at the mesh size, ~1e5 per m and more), so the
# eigenvalues nearest it are the smallest.
SHIFT = -1.0
# Motions iterated together: the softest and three more, so that a close pair
# separates (the rate is |mu_1 - sigma| / |mu_5 - sigma|).
BLOCK = 4
# Relative change of the smallest Ritz value between two steps that ends the search.
EIGEN_TOL = 1e-7
MAX_ITERATIONS = 40
# Where a branch's states lose stability is bisected down to this [samples].
LIMIT_POINT_RESOLUTION = 0.01
# The multipliers' regularisation where the constraints are dependent (the flat strip
# with both ends held: the segments' lengths fix the distance of the ends): far
# below the matrix's entries (1 and more), far above round-off of a pivot.
DEPENDENT_CONSTRAINTS = 1e-10
# Motions of a block whose Gram eigenvalue is below this fraction of its largest are
# dependent on the others (``_ritz_pairs``): far above round-off, far below any two
# distinct motions of the strip.
RANK_TOLERANCE = 1e-12
# A state is stable when its margin is above this [1/m].
MARGIN_FLOOR = 0.0
# Newton on a collocation state's discrete twin: one implicit step this long [m]
# (the proximal term G / tau, 1e-6 of the foundation's stiffness, only keeps the
# step regular). The twin lies within a contact length ``(2000 eta)^(-1/4)`` of
# the state (``twin_distance``): the two discretisations put a contact front up to
# a node apart, which moves the strip near it by up to 6 mm (eta = 3.7e3, the upper
# layer about to touch).
TWIN_TAU = 1e3
# ... else the flow from it, starting at this step [m].
TWIN_FLOW_TAU = 0.1


@dataclass
class Stability:
    """Stability of one state: the smallest eigenvalue of the reduced Hessian, its mode;
    for a collocation state, the discrete twin it was computed at (``discrete_twin``;
    ``held`` False where there is none: the strip is not held there)."""
    margin: float
    mode: np.ndarray = field(repr=False)
    held: bool = True
    positions: np.ndarray = field(default=None, repr=False)
    tensions: np.ndarray = field(default=None, repr=False)

    @property
    def stable(self):
        return self.held and self.margin > MARGIN_FLOOR


def clamp_conditions(state):
    """The constraints a real strip at this state feels when the gripper holds its pose:
    eq. (9) with the state's own end pose, ``theta^- = pi, x^- = l`` at the resting edge
    (its moment-free end, ``k^- = 0``, is natural)."""
    length = state.length
    return [at_start(model.THETA, math.pi), at_start(model.K, 0.0), at_start(model.X, length),
            at_end(model.X, state.x[-1]), at_end(model.Y, state.y[-1]),
            at_end(model.THETA, state.theta[-1])]


def kkt_pencil(state, conditions):
    """``(K, B)`` of the pencil (module docstring) as sparse matrices (to check the banded
    solve against; the margin itself comes from ``stability``)."""
    p, tension = se.positions(state), se.segment_tensions(state)
    position_conditions = se.position_conditions(conditions, state.nodes)
    G = se.metric(state.s)
    H = se.lagrangian_hessian(p, state.s, state.eta, tension, position_conditions.clamps)
    C = sp.vstack([se.inextensibility_jacobian(p), position_conditions.A])
    K = sp.bmat([[H, C.T], [C, None]], format='csc')
    B = sp.diags(np.concatenate([G, np.zeros(C.shape[0])]), format='csc')
    return K, B


def _nearest_eigenpairs(s, eta, parts, sigma, start):
    """The eigenpairs of the pencil nearest ``sigma`` by subspace iteration on
    ``S = (K - sigma B)^-1 B`` with Rayleigh-Ritz, ``start`` (2 n x b) the first block.

    ``S`` is self-adjoint in the metric ``G`` on the admissible motions (``C v = 0``,
    which every ``Y = S X`` satisfies), its eigenvalues ``1 / (mu - sigma)``: the
    eigenvalues ``mu`` nearest the shift converge first, at the rate ``|mu_1 -
    sigma| / |mu_(b+1) - sigma|`` per step. From ``(K - sigma B) Y = B X`` and ``C Y =
    0``, ``Y^T H Y = Y^T G X + sigma Y^T G Y``: the projected pencil needs no product
    with ``H``. The Ritz values are upper bounds of the smallest eigenvalues
    (Courant-Fischer), so an unfinished search never reports a state less stable
    than it is, and where the smallest eigenvalues cluster (a strip resting on the
    table, all its motions on the foundation, ~2000 per m) it stops on a value
    within the cluster. Returns ``(values, modes)``, ascending.
    """
    p, tension, constraints, G = parts
    try:
        lu = se.factorize_kkt(p, s, eta, tension, constraints, -sigma * G)
    except LinAlgError:
        lu = se.factorize_kkt(p, s, eta, tension, constraints, -sigma * G,
                              regularization=DEPENDENT_CONSTRAINTS)
    n2 = G.size
    X = start
    rhs = np.zeros((lu.layout.size, X.shape[1]))
    previous = math.inf
    for _ in range(MAX_ITERATIONS):
        if rhs.shape[1] != X.shape[1]:
            rhs = np.zeros((lu.layout.size, X.shape[1]))  # the block lost a motion (_ritz_pairs)
        rhs[:n2] = G[:, None] * X
        Y = lu.solve(rhs)[:n2]
        GY = G[:, None] * Y
        A = Y.T @ (G[:, None] * X) + sigma * (Y.T @ GY)
        values, vectors = _ritz_pairs(0.5 * (A + A.T), Y.T @ GY)
        X = Y @ vectors
        if abs(values[0] - previous) <= EIGEN_TOL * max(1.0, abs(values[0])):
            break
        previous = values[0]
    return values, X


def _ritz_pairs(A, M):
    """The eigenpairs of the projected pencil ``(A, M)``, ``M = Y^T G Y`` the block's Gram
    matrix. A block whose motions became dependent (two of them converged onto one,
    or a previous mode in the span of the sines) has a singular ``M``, and the
    generalised ``eigh`` fails (measured once, a twin's fold under CI-style load:
    "the leading minor of order 3 of B is not positive definite"). Rayleigh-Ritz then
    runs on the motions the block still spans, ``Z = Y T`` with ``T^T M T = I``: the
    values stay upper bounds of the smallest eigenvalues, the block one motion fewer."""
    try:
        return eigh(A, M)
    except LinAlgError:
        w, V = np.linalg.eigh(0.5 * (M + M.T))
        keep = w > RANK_TOLERANCE * max(w.max(), 0.0)
        if not np.any(keep):
            raise SolverError('stability: the subspace iteration lost every motion',
                              state='stability') from None
        T = V[:, keep] / np.sqrt(w[keep])
        values, vectors = eigh(T.T @ A @ T)
        return values, T @ vectors


def _start_block(nodes, previous):
    """The first block of the subspace iteration: the previous state's mode (when on the
    same mesh) and smooth motions of the whole strip (sines in x and y)."""
    s = np.linspace(0.0, 1.0, nodes)
    columns = [np.stack([np.sin((j + 1) * np.pi * s), np.cos((j + 1) * np.pi * s)]).T.ravel()
               for j in range(BLOCK)]
    if previous is not None and previous.mode.shape == (2, nodes):
        columns[0] = previous.mode.T.ravel()
    return np.array(columns).T


def stability(state, conditions=None, previous=None, previous_state=None):
    """``Stability`` of the collocation ``state`` under ``conditions`` (default:
    ``clamp_conditions``): the margin of its discrete twin (``discrete_twin``).

    ``previous``, the ``Stability`` of the state before it on its branch,
    ``previous_state``, starts the twin's Newton at the previous twin moved by
    the collocation states' increment (so the twin follows its own branch) and the
    eigenvalue search at its mode (``margin``).
    """
    conditions = clamp_conditions(state) if conditions is None else conditions
    position_conditions = se.position_conditions(conditions, state.nodes)
    guess = None
    if (previous is not None and previous.positions is not None and previous_state is not None
            and previous_state.nodes == state.nodes):
        guess = previous.positions + se.positions(state) - se.positions(previous_state)
    twin = discrete_twin(state, position_conditions, guess)
    if twin is None:
        result = margin(se.positions(state), se.segment_tensions(state), state.s, state.eta,
                        position_conditions, previous)
        result.held = False
        return result
    p, tension = twin
    result = margin(p, tension, state.s, state.eta, position_conditions, previous)
    result.positions, result.tensions = p, tension
    return result


def discrete_twin(state, conditions, guess=None):
    """The equilibrium of the discrete energy next to a collocation ``state``, ``(p, T)``
    under ``PositionConditions``, or None when there is none within ``twin_distance``.

    The two discretisations put a state's limit point at different places: the
    energy's Hessian evaluated at the collocation state itself turned negative 6
    samples before either branch folded (eta = 1e6, the own material following its
    trajectory), its twin's margin where both do. So the margin is the twin's: the
    energy in which the strip falls (``fall``) loses stability where its margin
    says, and where the collocation branch goes on past the energy's fold there is
    no twin, the strip is not held. Newton on the twin's equilibrium equations is
    one implicit step (``fall.implicit_step``) with a long ``TWIN_TAU`` from
    ``guess`` (positions, the previous twin moved on) or else from the state, and
    where that fails the flow from there; a flow that carries the strip further than
    ``twin_distance`` finds no twin.
    Near a fold of the energy a stable and an unstable twin are close: started
    from the collocation state Newton finds either, so a branch's twins are
    followed from the one before (``stability``).
    """
    z = se.positions(state).T.ravel()
    start = None if guess is None else guess.T.ravel()
    result = fall.implicit_step(start if start is not None else z, se.segment_tensions(state),
                                state.s, state.eta, conditions, TWIN_TAU, state.length)
    if result is not None:
        v, tension, _ = result
        p = v.reshape(-1, 2).T
    else:
        # Newton's basin shrinks near the energy's fold: the flow from the same start
        # finds the twin if it is there
        start_state = state if guess is None else fall.positions_to_state(
            guess, state.s, state.eta, state.length, se.segment_tensions(state))
        try:
            relaxed = fall.flow(start_state, conditions, stop_on_touch=False,
                                tau_start=TWIN_FLOW_TAU, travel_limit=twin_distance(state.eta))
        except SolverError:
            return None
        if relaxed.left:
            return None
        p, tension = relaxed.end, relaxed.tensions
    if np.max(np.hypot(*(p - se.positions(state)))) > twin_distance(state.eta):
        return None
    return p, tension


def twin_distance(eta):
    """How far a collocation state's discrete twin may lie [m] (``TWIN_TAU``)."""
    return model.contact_length_scale(eta)


def margin(p, tension, s, eta, conditions, previous=None):
    """``Stability`` at node positions ``p`` with segment ``tension`` under
    ``PositionConditions`` (a collocation state's, or a fall's end).

    ``previous``, the ``Stability`` of a neighbouring state on the same mesh (the
    last step of a continuation), starts the search at its mode with the shift
    at half its margin: the eigenvalues nearest that shift are the smallest
    unless the margin more than halved. When the smallest found lies below the
    shift there may be more further down, and the shift moves below it until
    none is left below.
    """
    parts = (p, tension, conditions, se.metric(s))
    nodes = s.size
    sigma = SHIFT
    if previous is not None and previous.margin > 2.0 * abs(SHIFT):
        sigma = 0.5 * previous.margin
    X = _start_block(nodes, previous)
    for _ in range(8):
        values, X = _nearest_eigenpairs(s, eta, parts, sigma, X)
        if values[0] >= sigma:
            break
        sigma = values[0] - max(1.0, abs(values[0]))
    mode = X[:, 0].reshape(-1, 2).T
    return Stability(margin=float(values[0]),
                     mode=mode / math.sqrt(float(np.sum(parts[3] * X[:, 0] ** 2))))



def of_fall(fallen, conditions, previous=None):
    """``Stability`` of a fall's end (``fall.Fall``) under its ``PositionConditions``."""
    return margin(fallen.end, fallen.tensions, fallen.s, fallen.eta, conditions, previous)

def along(states, conditions_of=clamp_conditions):
    """``Stability`` of each state of a branch, in order, each search started from the last."""
    result, previous, before = [], None, None
    for state in states:
        previous = stability(state, conditions_of(state), previous, before)
        result.append(previous)
        before = state
    return result


@dataclass
class BranchPoint:
    """A point of a branch at path parameter ``t``: its state (None past a fold, where
    there is none) and its ``Stability``."""
    t: float
    state: object
    stability: object = None

    @property
    def stable(self):
        return self.state is not None and self.stability.stable


def locate_loss_of_stability(solve, stable, unstable, resolution=None,
                             conditions_of=clamp_conditions):
    """Bisect the path parameter between a ``stable`` and an ``unstable`` ``BranchPoint``
    down to ``resolution`` (default ``LIMIT_POINT_RESOLUTION``).

    ``solve(t, guess) -> state`` solves the branch at ``t`` from ``guess`` (shape
    (6, n)) or raises ``SolverError``: a state that cannot be found is past the
    fold of the branch (a saddle-node, where the margin goes to zero as the
    square root of the distance), one found unstable is past the loss of
    stability (the margin crosses zero linearly). The guess is the stable
    end's state blended towards the unstable end's, or the stable end's state
    where the other has none. Returns the bracketing ``(stable, unstable)``.
    """
    resolution = LIMIT_POINT_RESOLUTION if resolution is None else resolution
    while abs(unstable.t - stable.t) > resolution:
        t = 0.5 * (stable.t + unstable.t)
        a = stable.state
        guess = a.Y if unstable.state is None else blend(a.s, a.Y, unstable.state.Y, 0.5)
        try:
            state = solve(t, guess)
        except SolverError:
            unstable = BranchPoint(t, None)
            continue
        point = BranchPoint(t, state, stability(state, conditions_of(state), stable.stability,
                                                stable.state))
        if point.stable:
            stable = point
        else:
            unstable = point
    return stable, unstable
