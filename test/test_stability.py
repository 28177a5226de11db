"""Stability of strip states (second variation of the energy) and the strip's fall."""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq
from scipy.special import jv

from folding_planner.strip import model, stability
from folding_planner.strip import strip_energy as se
from folding_planner.strip.folded_state import grasp_conditions, lifting_conditions
from folding_planner.strip.state_solver import at_end, at_start, flat_state, solve_state
from folding_planner.strip.continuation import follow

# A column this high above the table feels no contact force (1e-6 / y^2 of its weight).
BASE = 1.0


def standing_column(eta, nodes=101, length=1.0, tip_load=0.0):
    """A straight column clamped upright at its foot, free (or under a dead ``tip_load``,
    per weight per length, downward) at the top: the collocation state and its conditions."""
    s = np.linspace(0.0, length, nodes)
    Y_ = np.zeros((6, nodes))
    Y_[model.Y] = BASE + s
    Y_[model.THETA] = 0.5 * math.pi
    Y_[model.HY] = -(length - s) - tip_load
    conditions = [at_start(model.X, 0.0), at_start(model.Y, BASE),
                  at_start(model.THETA, 0.5 * math.pi), at_end(model.K, 0.0),
                  at_end(model.HX, 0.0), at_end(model.HY, -tip_load)]
    state = solve_state(s, Y_, eta, conditions, length=length)
    return state, conditions


def buckling_eta(nodes, tip_load=0.0):
    """eta (l = 1 m) where the standing column's margin crosses zero."""
    return brentq(lambda eta: stability.stability(*standing_column(eta, nodes, tip_load=tip_load)).margin,
                  0.2, 20.0, xtol=1e-10)


def test_heavy_column_buckles_under_its_own_weight_where_greenhill_puts_it():
    # Greenhill (1881); Timoshenko & Gere, Theory of Elastic Stability, sect. 2.13: a
    # heavy column clamped upright buckles at q l^3 / EI = (9/4) j^2, j the first zero
    # of the Bessel function J_(-1/3) (7.837); here q / EI is eta.
    j = brentq(lambda x: jv(-1.0 / 3.0, x), 1.0, 3.0)
    greenhill = 2.25 * j ** 2
    assert buckling_eta(101) == pytest.approx(greenhill, rel=2e-4)
    # the discretisation converges at second order: halving h quarters the error
    coarse, fine = buckling_eta(51) - greenhill, buckling_eta(101) - greenhill
    assert abs(fine) < 0.35 * abs(coarse)


def test_column_under_a_tip_load_buckles_at_euler_s_load():
    # Euler's clamped-free column: P = pi^2 EI / (4 l^2); its weight lowers that by about
    # 0.3 q l (Timoshenko & Gere, sect. 2.13), 1e-4 of it at eta l^3 = 0.012. In units of
    # the weight per length, P = pi^2 / (4 eta l^2) - 0.3 l.
    eta = 0.012
    load = brentq(lambda P: stability.stability(*standing_column(eta, tip_load=P)).margin,
                  150.0, 250.0, xtol=1e-8)
    assert load == pytest.approx(math.pi ** 2 / (4.0 * eta) - 0.3, rel=1e-3)


def lifted_state(eta=1e3, height=0.2, nodes=101):
    """The free-hinge lift of the flat strip to ``height`` (a smooth, cheap state)."""
    steps = follow(lambda h: lifting_conditions(1.0, h), flat_state(1.0, eta, np.linspace(0, 1, nodes)),
                   model.Y_REST, height, eta, name='lift', step=0.02)
    return steps[-1].state


def test_banded_pencil_gives_the_null_space_reduced_hessian_s_smallest_eigenvalue():
    state = lifted_state()
    conditions = stability.clamp_conditions(state)
    K, B = stability.kkt_pencil(state, conditions)
    n2 = 2 * state.nodes
    H, C = K[:n2, :n2].toarray(), K[n2:, :n2].toarray()
    Z = scipy.linalg.null_space(C)
    G = np.diag(B.diagonal()[:n2])
    dense = scipy.linalg.eigh(Z.T @ H @ Z, Z.T @ G @ Z, eigvals_only=True)[0]
    p, tension = se.positions(state), se.segment_tensions(state)
    banded = stability.margin(p, tension, state.s, state.eta,
                              se.position_conditions(conditions, state.nodes))
    assert banded.margin == pytest.approx(dense, rel=1e-6)


def test_energy_gradient_and_hessian_are_its_derivatives():
    n = 31
    s = np.linspace(0.0, 1.0, n)
    rng = np.random.default_rng(1)
    p = np.array([1.0 - s + 0.01 * rng.standard_normal(n),
                  0.002 + 0.3 * np.sin(np.pi * s) ** 2 + 1e-3 * rng.standard_normal(n)])
    conditions = se.position_conditions(grasp_conditions(1.0, 0.05, 0.3, 2.0), n)
    z, eta, eps = p.T.ravel(), 1e3, 1e-7
    energy = lambda v: se.energy(v.reshape(-1, 2).T, s, eta, conditions)
    gradient = lambda v: se.energy_gradient(v.reshape(-1, 2).T, s, eta, conditions)
    unit = np.eye(z.size)
    numeric = np.array([(energy(z + eps * e) - energy(z - eps * e)) / (2 * eps) for e in unit])
    np.testing.assert_allclose(gradient(z), numeric, atol=1e-6 * np.abs(numeric).max())
    tension = rng.standard_normal(n - 1)
    lagrangian = lambda v: gradient(v) + se.inextensibility_jacobian(v.reshape(-1, 2).T).T @ tension
    numeric = np.array([(lagrangian(z + eps * e) - lagrangian(z - eps * e)) / (2 * eps) for e in unit])
    hessian = se.lagrangian_hessian(p, s, eta, tension, conditions.clamps).toarray()
    np.testing.assert_allclose(hessian, numeric, atol=1e-6 * np.abs(numeric).max())
    # the tensions' forces without the sparse Jacobian (the frictional fold's KKT residual):
    # the same product to round-off
    np.testing.assert_allclose(se.inextensibility_forces(p, tension),
                               se.inextensibility_jacobian(p).T @ tension, rtol=0, atol=1e-14)


def test_collocation_tensions_are_the_discrete_energy_s_multipliers():
    # grad E = -J^T T at an equilibrium: the collocation's H . t balances the discrete
    # energy's forces up to the two discretisations' difference, second order in h
    # (the end nodes carry the reactions of the held pose, not compared)
    def imbalance(nodes):
        state = lifted_state(nodes=nodes)
        p = se.positions(state)
        conditions = se.position_conditions(stability.clamp_conditions(state), state.nodes)
        residual = (se.energy_gradient(p, state.s, state.eta, conditions)
                    + se.inextensibility_jacobian(p).T @ se.segment_tensions(state)).reshape(-1, 2)
        in_air = state.y > 0.01
        in_air[[0, 1, -2, -1]] = False
        return np.max(np.abs(residual[in_air] / se.trapezoidal_weights(state.s)[in_air, None]))

    coarse, fine = imbalance(101), imbalance(201)
    assert fine < 0.01
    assert fine < 0.35 * coarse


def test_a_search_whose_block_lost_a_motion_finds_the_same_margin():
    # A held strip (the firm category's bvp fold of a 3e5 strip, 40 samples in) and the
    # first block of its search with one motion twice: its Gram matrix is singular, which
    # stopped a twin's fold with "the leading minor ... is not positive definite".
    from folding_planner.clamped_strip import ClampedStrip
    from folding_planner.trajectories import plan_trajectory

    trajectory = plan_trajectory(1.0e5, 1.0, 'bvp')
    strip = ClampedStrip(3.0e5, 1.0)
    for k in range(41):
        state = strip.step_to((trajectory.x[k], trajectory.y[k], trajectory.theta[k]))
    conditions = se.position_conditions(stability.clamp_conditions(state), state.nodes)
    p, tension = stability.discrete_twin(state, conditions)
    parts = (p, tension, conditions, se.metric(state.s))
    block = stability._start_block(state.s.size, None)
    doubled = block.copy()
    doubled[:, 1] = doubled[:, 0]
    with pytest.raises(np.linalg.LinAlgError):
        scipy.linalg.eigh(np.eye(2), doubled[:, :2].T @ (parts[3][:, None] * doubled[:, :2]))
    values, _ = stability._nearest_eigenpairs(state.s, state.eta, parts, stability.SHIFT, block)
    found, _ = stability._nearest_eigenpairs(state.s, state.eta, parts, stability.SHIFT, doubled)
    assert found[0] == pytest.approx(values[0], rel=1e-6)
