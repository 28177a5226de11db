"""The strip's discrete energy in node positions, its constraints, and their derivatives.

The same equilibria as the BVP of ``model`` are the stationary points of the
energy per weight per length (DESIGN.md section 4)::

    E = integral of [ k^2 / (2 eta) + y + 1e-6 / y ] ds

(bending, weight, the contact potential whose force is eq. 7) over the
inextensible strip under its point conditions. Discretised on the mesh
``s_0 < ... < s_{n-1}`` in the node positions ``p_i = (x_i, y_i)``:

    E(p) = sum_{i=1}^{n-2} phi_i^2 / (2 eta hbar_i) + sum_i w_i (y_i + 1e-6 / y_i)

with ``phi_i`` the turning angle between the segments ``d_{i-1} = p_i - p_{i-1}``
and ``d_i = p_{i+1} - p_i`` (so ``k ~ phi_i / hbar_i``), ``hbar_i = (h_{i-1} +
h_i) / 2`` and ``w_i`` the trapezoidal weights; every segment keeps its length,
``g_i = |d_i| - h_i = 0``. In this form the Hessian and the constraint Jacobian
are banded (a node couples to its two neighbours on each side), and the
position metric of the overdamped motion, ``sum_i w_i |dp_i|^2``, is diagonal.

The point conditions of a state (``state_solver.PointCondition``) become:

* ``x`` or ``y`` of a node held: a linear constraint;
* an end's angle held (a clamp): the turning angle from the clamp's direction
  to the end segment bends the half cell at the end, ``phi^2 / (eta h)``. Holding
  the end segment's direction instead would clamp the strip half a segment in
  and move Greenhill's load (``stability``) at first order in ``h``;
* a zero moment (``k = 0``) or a zero force (``Hx, Hy = 0``) at an end: the
  energy's natural boundary conditions, nothing to add; a given force at an
  end is a dead load, the linear potential ``-f . p``.

Only the inextensibility constraints are nonlinear: their multipliers are the
tensions ``T_i = H . t_i`` (eq. 6) that a collocation state carries.

Unknowns are node-major, ``z[2 i] = x_i, z[2 i + 1] = y_i``.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError
from scipy.linalg.lapack import dgbtrf, dgbtrs

from folding_planner.strip import model


@dataclass(frozen=True)
class PositionConditions:
    """A state's point conditions in positions (module docstring): linear constraints
    ``A z = b``, dead loads ``load`` (2 n), and clamps, ``(end, angle)`` with ``end`` 0
    (``s = 0``) or -1 (``s = l``)."""
    A: sp.csr_matrix
    b: np.ndarray
    load: np.ndarray
    clamps: tuple

    @property
    def rows(self):
        """The unknowns each linear constraint touches (its sparsity, a hashable key)."""
        A = self.A
        return tuple(tuple(int(c) for c in A.indices[A.indptr[r]:A.indptr[r + 1]])
                     for r in range(A.shape[0]))


def position_conditions(conditions, n):
    """The point conditions of a state as ``PositionConditions`` (module docstring).

    Raises ``ValueError`` for a condition the energy cannot take: a moment
    (``k``) other than zero, an angle or a force at an interior node.
    """
    cols, b, clamps = [], [], []
    load = np.zeros(2 * n)
    for condition in conditions:
        j = condition.node % n
        c, v = condition.component, condition.value
        end = j in (0, n - 1)
        if c in (model.X, model.Y):
            cols.append(2 * j + c)
            b.append(v)
        elif c == model.THETA and end:
            clamps.append((0 if j == 0 else -1, float(v)))
        elif c == model.K and end and v == 0.0:
            continue
        elif c in (model.HX, model.HY) and end:
            # H is the force on [0, s] from beyond s: at s = l the load on the strip is
            # +H, at s = 0 it is -H.
            load[2 * j + c - model.HX] += v if j == n - 1 else -v
        else:
            raise ValueError(f'point condition {model.STATE_NAMES[c]} = {v:g} at node {j} has '
                             f'no place in the energy (a moment, or an interior angle or force)')
    # one unknown per constraint: its row of A in CSR form directly
    A = sp.csr_matrix((np.ones(len(b)), np.array(cols, dtype=np.int32),
                       np.arange(len(b) + 1, dtype=np.int32)), shape=(len(b), 2 * n))
    return PositionConditions(A, np.array(b, dtype=float), load, tuple(clamps))


def positions(state):
    """Node positions of a collocation state, shape (2, n)."""
    return np.array([state.x, state.y])


def trapezoidal_weights(s):
    """``w_i``: the arc length each node carries (``h_0 / 2, (h_0 + h_1) / 2, ..., h_{n-2} / 2``)."""
    h = np.diff(s)
    w = np.zeros(s.size)
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


def metric(s):
    """The position metric ``G = diag(w_0, w_0, w_1, w_1, ...)`` of ``sum_i w_i |dp_i|^2``."""
    return np.repeat(trapezoidal_weights(s), 2)


def _segments(p):
    d = np.diff(p, axis=1)
    return d, np.hypot(d[0], d[1])


def _angle_between(a, b):
    """Signed angle from the vectors ``a`` to ``b`` (columns)."""
    return np.arctan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])


def _angle_gradient(d, r):
    """``d theta / d(d)`` of a segment's angle ``atan2(d_y, d_x)``: ``(-d_y, d_x) / r^2``."""
    return np.array([-d[1], d[0]]) / r ** 2


def _angle_hessian(d, r):
    """Second derivatives of ``atan2(d_y, d_x)``, shape (2, 2, m)."""
    a, b = d
    return np.array([[2 * a * b, b * b - a * a], [b * b - a * a, -2 * a * b]]) / r ** 4


def _clamp_terms(p, s, clamps):
    """Per clamp: ``(segment, phi, sign, hbar)``, ``phi = sign (theta(d) - angle)`` the
    turning angle at the clamped end, ``hbar`` the half cell it bends."""
    terms = []
    for end, angle in clamps:
        segment = 0 if end == 0 else p.shape[1] - 2
        d = (float(p[0, segment + 1] - p[0, segment]), float(p[1, segment + 1] - p[1, segment]))
        sign = 1.0 if end == 0 else -1.0
        phi = sign * float(_angle_between((math.cos(angle), math.sin(angle)), d))
        terms.append((segment, phi, sign, 0.5 * float(s[segment + 1] - s[segment])))
    return terms


def turning_angles(p):
    """``phi_i`` at the interior nodes, the signed angle from ``d_{i-1}`` to ``d_i``."""
    d, _ = _segments(p)
    return _angle_between(d[:, :-1], d[:, 1:])


def energy(p, s, eta, conditions):
    """``E(p)`` (module docstring) under ``PositionConditions``, per weight per length [m^2]."""
    h = np.diff(s)
    hbar = 0.5 * (h[:-1] + h[1:])
    y = p[1]
    bending = np.sum(turning_angles(p) ** 2 / (2.0 * eta * hbar))
    bending += sum(phi ** 2 / (2.0 * eta * hb) for _, phi, _, hb in _clamp_terms(p, s, conditions.clamps))
    return float(bending + np.sum(trapezoidal_weights(s) * (y + model.CONTACT_COEFFICIENT / y))
                 - conditions.load @ p.T.ravel())


def energy_gradient(p, s, eta, conditions):
    """``dE/dz``, node-major, shape (2 n,)."""
    n = s.size
    h = np.diff(s)
    hbar = 0.5 * (h[:-1] + h[1:])
    d, r = _segments(p)
    ga, gb = _angle_gradient(d[:, :-1], r[:-1]), _angle_gradient(d[:, 1:], r[1:])
    c = turning_angles(p) / (eta * hbar)
    grad = np.zeros((2, n))
    # phi_i = theta(d_i) - theta(d_{i-1}); d_{i-1} = p_i - p_{i-1}, d_i = p_{i+1} - p_i
    grad[:, :-2] += c * ga
    grad[:, 1:-1] -= c * (ga + gb)
    grad[:, 2:] += c * gb
    for segment, phi, sign, hb in _clamp_terms(p, s, conditions.clamps):
        g = sign * _angle_gradient(d[:, segment], r[segment]) * phi / (eta * hb)
        grad[:, segment] -= g
        grad[:, segment + 1] += g
    grad[1] += trapezoidal_weights(s) * (1.0 - model.CONTACT_COEFFICIENT / p[1] ** 2)
    return grad.T.ravel() - conditions.load


def turning_angle_gradient(p, c):
    """``sum_i c_i dphi_i/dz`` (node-major, shape (2 n,)) for coefficients ``c_i`` per interior
    node: the gradient of any function of the turning angles whose derivative in
    ``phi_i`` is ``c_i`` (a moment, as the bending's ``phi_i / (eta hbar_i)``)."""
    d, r = _segments(p)
    ga, gb = _angle_gradient(d[:, :-1], r[:-1]), _angle_gradient(d[:, 1:], r[1:])
    grad = np.zeros((2, p.shape[1]))
    grad[:, :-2] += c * ga
    grad[:, 1:-1] -= c * (ga + gb)
    grad[:, 2:] += c * gb
    return grad.T.ravel()


def _pair_blocks(A):
    """``[[A, -A], [-A, A]]`` for each ``A[..., m]`` (2, 2, m): a term in one segment's
    vector ``d = p_{i+1} - p_i`` over its two nodes, shape (4, 4, m)."""
    out = np.empty((4, 4) + A.shape[2:])
    out[:2, :2] = out[2:, 2:] = A
    out[:2, 2:] = out[2:, :2] = -A
    return out


def _per_segment(blocks):
    """Blocks stored entry-major (k, k, m) as the pattern's entries, segment-major."""
    return blocks.transpose(2, 0, 1).ravel()


def lagrangian_hessian_entries(p, s, eta, tension, clamps, bending_extra=None):
    """Entries of the Hessian of ``E - sum_i mu_i g_i`` with ``mu_i = -T_i``, in the
    order of ``_hessian_pattern``.

    Bending at node i, ``phi_i^2 / (2 eta hbar_i)`` with ``phi_i = theta(d_i) -
    theta(d_{i-1})`` over ``(p_{i-1}, p_i, p_{i+1})``: ``(g g^T + phi_i D) / (eta
    hbar_i)``, ``g`` the gradient of ``phi_i`` and ``D`` its Hessian, the second
    derivatives ``P`` of ``theta(d_{i-1})`` and ``Q`` of ``theta(d_i)`` placed as

        D = [[-P, P, 0], [P, Q - P, -Q], [0, -Q, Q]].

    ``tension`` per segment: the multiplier of ``|d_i| = h_i``; ``T_i (I - t_i t_i^T) /
    |d_i|`` on ``(p_i, p_{i+1})`` stiffens a stretched segment against turning
    and softens a compressed one (Euler buckling lives in this term). The blocks
    are built entry-major (each entry one array along the strip), which numpy
    fills fastest.

    ``bending_extra``, ``(m, c)`` per interior node, adds a further term ``f_i(phi_i)``
    of the turning angles with ``f_i' = m_i`` and ``f_i'' = c_i`` (the frictional
    moment of ``hysteresis``): ``c g g^T + m D`` on the same blocks.
    """
    h = np.diff(s)
    hbar = 0.5 * (h[:-1] + h[1:])
    d, r = _segments(p)
    grad = _angle_gradient(d, r)
    hess = _angle_hessian(d, r)
    g = np.concatenate([grad[:, :-1], -(grad[:, :-1] + grad[:, 1:]), grad[:, 1:]])
    bend = g[:, None, :] * g[None, :, :]
    phi = _angle_between(d[:, :-1], d[:, 1:])
    P = phi * hess[:, :, :-1]
    Q = phi * hess[:, :, 1:]
    bend[0:2, 0:2] -= P
    bend[0:2, 2:4] += P
    bend[2:4, 0:2] += P
    bend[2:4, 2:4] += Q - P
    bend[2:4, 4:6] -= Q
    bend[4:6, 2:4] -= Q
    bend[4:6, 4:6] += Q
    bend *= 1.0 / (eta * hbar)
    if bending_extra is not None:
        moment, stiffness = bending_extra
        extra = stiffness * (g[:, None, :] * g[None, :, :])
        P, Q = moment * hess[:, :, :-1], moment * hess[:, :, 1:]
        extra[0:2, 0:2] -= P
        extra[0:2, 2:4] += P
        extra[2:4, 0:2] += P
        extra[2:4, 2:4] += Q - P
        extra[2:4, 4:6] -= Q
        extra[4:6, 2:4] -= Q
        extra[4:6, 4:6] += Q
        bend += extra
    t = d / r
    A = (np.eye(2)[:, :, None] - t[:, None, :] * t[None, :, :]) * (tension / r)
    blocks = [_per_segment(bend), _per_segment(_pair_blocks(A))]
    for segment, phi_c, sign, hb in _clamp_terms(p, s, clamps):
        gc = sign * grad[:, segment]
        gg = np.concatenate([-gc, gc])
        blocks.append(((np.outer(gg, gg) + phi_c * sign * _pair_blocks(hess[:, :, segment]))
                       / (eta * hb)).ravel())
    blocks.append(2.0 * model.CONTACT_COEFFICIENT * trapezoidal_weights(s) / p[1] ** 3)
    return np.concatenate(blocks)


@lru_cache(maxsize=32)
def _hessian_pattern(n, clamp_segments):
    """Rows and columns of the Hessian's entries: 6 x 6 blocks over three nodes (bending),
    4 x 4 over two (the segments' tension, then each clamped end segment), the
    heights' diagonal (contact)."""
    rows, cols = [], []

    def blocks(first_nodes, width):
        index = 2 * np.asarray(first_nodes)[:, None] + np.arange(2 * width)[None, :]
        rows.append(np.repeat(index[:, :, None], 2 * width, axis=2).ravel())
        cols.append(np.repeat(index[:, None, :], 2 * width, axis=1).ravel())

    blocks(np.arange(n - 2), 3)
    blocks(np.arange(n - 1), 2)
    for segment in clamp_segments:
        blocks([segment], 2)
    rows.append(2 * np.arange(n) + 1)
    cols.append(2 * np.arange(n) + 1)
    return np.concatenate(rows), np.concatenate(cols)


def _clamp_segments(n, clamps):
    return tuple(0 if end == 0 else n - 2 for end, _ in clamps)


def lagrangian_hessian(p, s, eta, tension, clamps=()):
    """The Hessian of ``lagrangian_hessian_entries`` as a sparse matrix (2 n x 2 n)."""
    n = s.size
    rows, cols = _hessian_pattern(n, _clamp_segments(n, clamps))
    return sp.csc_matrix((lagrangian_hessian_entries(p, s, eta, tension, clamps), (rows, cols)),
                         shape=(2 * n, 2 * n))


def inextensibility(p, s):
    """``g_i = |d_i| - h_i`` per segment."""
    return _segments(p)[1] - np.diff(s)


def _inextensibility_entries(p):
    """``dg_i/dz``: ``-t_i`` at ``p_i``, ``+t_i`` at ``p_{i+1}``, four entries per segment."""
    d, r = _segments(p)
    t = d / r
    return np.stack([-t[0], -t[1], t[0], t[1]], axis=1).ravel()


def inextensibility_forces(p, tension):
    """``(dg/dz)^T T`` (node-major, shape (2 n,)): each segment's tension as the forces
    ``-T_i t_i`` at ``p_i`` and ``+T_i t_i`` at ``p_{i+1}``, without building
    ``inextensibility_jacobian`` (a sparse matrix costs more than the product: a
    KKT residual in a frictional fold's backtracking, ``incremental._stationarity``)."""
    d, r = _segments(p)
    f = d / r * tension
    out = np.zeros_like(p)
    out[:, :-1] -= f
    out[:, 1:] += f
    return out.T.ravel()


def inextensibility_jacobian(p):
    """``dg/dz`` (sparse, (n - 1) x 2 n)."""
    m = p.shape[1] - 1
    rows = np.repeat(np.arange(m), 4)
    cols = (2 * np.arange(m)[:, None] + np.arange(4)[None, :]).ravel()
    return sp.csr_matrix((_inextensibility_entries(p), (rows, cols)), shape=(m, 2 * (m + 1)))


def segment_tensions(state):
    """``T = H . t`` (eq. 6) at each segment's midpoint, ``t`` its direction: the
    multipliers of inextensibility that the collocation state carries."""
    d, r = _segments(positions(state))
    H = 0.5 * (state.Y[[model.HX, model.HY], 1:] + state.Y[[model.HX, model.HY], :-1])
    return (H[0] * d[0] + H[1] * d[1]) / r


@dataclass(frozen=True)
class _KKTLayout:
    """Where the entries of a KKT matrix go in LAPACK's band storage (as ``state_solver``)."""
    position: np.ndarray
    lower: int
    upper: int
    flat: np.ndarray
    size: int
    width: int


@lru_cache(maxsize=32)
def _kkt_layout(n, point_rows, clamp_segments):
    """Band layout of ``[[H + D, C^T], [C, -eps I]]`` for ``n`` nodes, linear point
    constraints touching the unknowns ``point_rows`` (``PositionConditions.rows``)
    and clamped end segments.

    Ordered along the strip (node ``i``'s positions, then the multiplier of
    segment ``i``, a point constraint next to the node it holds), every row
    touches unknowns at most two nodes away: the matrix is banded (bandwidth
    ~ 8) and LAPACK's banded LU factorises it in O(n).
    """
    m, q = n - 1, len(point_rows)
    keys = np.concatenate([np.repeat(np.arange(n, dtype=float), 2), np.arange(m) + 0.5,
                           [c[0] // 2 + 0.25 for c in point_rows]])
    order = np.argsort(keys, kind='stable')
    position = np.empty_like(order)
    position[order] = np.arange(order.size)
    h_rows, h_cols = _hessian_pattern(n, clamp_segments)
    diag = np.arange(2 * n)
    j_rows = 2 * n + np.repeat(np.arange(m), 4)
    j_cols = (2 * np.arange(m)[:, None] + np.arange(4)[None, :]).ravel()
    p_rows = 2 * n + m + np.array([r for r, c in enumerate(point_rows) for _ in c], dtype=int)
    p_cols = np.array([i for c in point_rows for i in c], dtype=int)
    multipliers = np.arange(2 * n, 2 * n + m + q)
    rows = np.concatenate([h_rows, diag, j_rows, j_cols, p_rows, p_cols, multipliers])
    cols = np.concatenate([h_cols, diag, j_cols, j_rows, p_cols, p_rows, multipliers])
    rows, cols = position[rows], position[cols]
    lower, upper = int(np.max(rows - cols)), int(np.max(cols - rows))
    width = 2 * lower + upper + 1
    return _KKTLayout(position, lower, upper, cols * width + lower + upper + rows - cols,
                      2 * n + m + q, width)


@dataclass(frozen=True)
class KKTFactorization:
    """LAPACK's banded LU of ``[[H + diag(D), C^T], [C, -eps I]]``; ``solve`` takes and
    returns vectors in the order (positions, segment multipliers, point multipliers)."""
    layout: _KKTLayout
    lu: np.ndarray
    pivots: np.ndarray

    def solve(self, rhs):
        """``x`` with ``M x = rhs``; ``rhs`` of shape (size,) or (size, columns)."""
        permuted = np.empty(np.shape(rhs))
        permuted[self.layout.position] = rhs
        x, _ = dgbtrs(self.lu, self.layout.lower, self.layout.upper, permuted, self.pivots,
                      overwrite_b=True)
        return x[self.layout.position]


def factorize_kkt(p, s, eta, tension, conditions, diagonal, regularization=0.0,
                  bending_extra=None):
    """``KKTFactorization`` at positions ``p`` with segment ``tension`` (the Lagrangian's
    multipliers), ``PositionConditions`` and ``diagonal`` (2 n) added to the Hessian.

    ``regularization`` on the multipliers' diagonal (``-eps I``) makes a matrix
    whose constraints are dependent (a straight strip between two held ends)
    regular; for right-hand sides the constraints can meet, the positions'
    answer does not change with it. ``bending_extra``: a further term of the turning
    angles (``lagrangian_hessian_entries``). Raises ``LinAlgError`` for a singular matrix.
    """
    n = s.size
    clamp_segments = _clamp_segments(n, conditions.clamps)
    layout = _kkt_layout(n, conditions.rows, clamp_segments)
    j_vals = _inextensibility_entries(p)
    a_vals = conditions.A.data
    vals = np.concatenate([lagrangian_hessian_entries(p, s, eta, tension, conditions.clamps,
                                                      bending_extra),
                           diagonal, j_vals, j_vals, a_vals, a_vals,
                           np.full(layout.size - 2 * n, -regularization)])
    band = np.bincount(layout.flat, weights=vals, minlength=layout.size * layout.width)
    lu, pivots, info = dgbtrf(band.reshape(layout.size, layout.width).T, layout.lower,
                              layout.upper, overwrite_ab=True)
    if info > 0:
        raise LinAlgError(f'zero pivot in column {info} of the KKT matrix')
    return KKTFactorization(layout, lu, pivots)
