"""A strip held at a moving gripper pose (folding_planner.clamped_strip): eq. (9)
followed pose by pose, as the fake hardware's twin and the in-fold table do."""

import math

import numpy as np
import pytest

from folding_planner.strip import model
from folding_planner.clamped_strip import START_LIFT, ClampedStrip
from folding_planner.strip.state_solver import NEWTON_TOL, collocation_residual
from folding_planner.trajectories import plan_trajectory


@pytest.fixture(scope='module')
def firm():
    """The paper's trajectory of Table 1's firm category (eta_t = 1e5, l = 1 m), with its
    states: equilibria of eta_t itself (the bvp method's are of a more pliable material)."""
    return plan_trajectory(1.0e5, 1.0, 'bvp-paper', stability=False)


def test_below_the_start_lift_the_strip_hangs_on_a_free_hinge():
    strip = ClampedStrip(1e5, 1.0)
    height = model.Y_REST + 0.5 * START_LIFT
    state = strip.step_to((0.0, height, math.pi))
    assert not strip.clamped
    # The free hinge of the forward phase: k(l) = 0, Hx = 0 at the gripper's height.
    assert abs(state.k[-1]) < 1e-9 and abs(state.Hx[-1]) < 1e-9
    assert state.y[-1] == pytest.approx(height, abs=1e-12)


def test_clamped_states_are_equilibria_of_eq9_at_the_gripper_pose(firm):
    strip = ClampedStrip(3e5, 1.0)
    for i in range(0, 120, 3):
        state = strip.step_to((firm.x[i], firm.y[i], firm.theta[i]))
    assert strip.clamped
    np.testing.assert_allclose([state.x[-1], state.y[-1], state.theta[-1]],
                               [firm.x[117], firm.y[117], firm.theta[117]], atol=1e-9)
    # Eq. (9)'s other three conditions, and the collocation equations solved
    # to Newton's tolerance on the step.
    np.testing.assert_allclose([state.theta[0], state.k[0], state.x[0]], [math.pi, 0.0, 1.0], atol=1e-9)
    assert state.residual < NEWTON_TOL


def test_the_state_at_a_pose_does_not_depend_on_the_steps_taken(firm):
    # One branch of equilibria: the state at a pose is the same whether the
    # gripper got there in steps of one sample or of a quarter.
    coarse, fine = ClampedStrip(2e5, 1.0), ClampedStrip(2e5, 1.0)
    poses = np.column_stack((firm.x, firm.y, firm.theta))
    for t in np.arange(0.0, 150.25, 0.25):
        i = int(t)
        pose = poses[i] if t == i else poses[i] + (t - i) * (poses[i + 1] - poses[i])
        fine.step_to(pose)
        if t == i:
            coarse.step_to(pose)
    np.testing.assert_allclose(coarse.state.Y[:3], fine.state.Y[:3], atol=1e-7)


def test_its_own_material_retraces_the_forward_phase_of_its_trajectory(firm):
    # Every forward-phase state of a bvp trajectory is an equilibrium of its
    # material with the gripper a free hinge; clamped at that state's own pose
    # eq. (9) has the same state (DESIGN.md section 5).
    strip = ClampedStrip(1.0e5, 1.0, mesh=firm.states[0].s)
    forward = [st for st, label in zip(firm.states, firm.state_phases) if label == 'forward']
    compared = 0
    for state in forward:
        mine = strip.step_to((state.x[-1], state.y[-1], state.theta[-1]))
        if strip.clamped:
            np.testing.assert_allclose(mine.Y[:3], state.Y[:3], atol=1e-6)
            compared += 1
    assert compared > len(forward) // 2


def test_the_strip_is_reset_flat_and_unheld():
    strip = ClampedStrip(1e5, 1.0)
    strip.step_to((0.05, 0.2, 1.6))
    strip.reset()
    assert not strip.clamped and not strip.snapping
    np.testing.assert_allclose(strip.state.y, model.Y_REST)
    R = collocation_residual(strip.state.Y, np.diff(strip.state.s), 1e5, [])
    assert np.max(np.abs(R)) < 1e-12


def test_checked_where_its_margin_can_be_small_it_snaps_where_a_check_of_every_step_does(monkeypatch):
    # The firm category's bvp fold with the stiffest material of the in-fold grid (1e6):
    # two snaps (measured with a check at every step, before the checks were skipped).
    import folding_planner.clamped_strip as clamped_strip

    trajectory = plan_trajectory(1.0e5, 1.0, 'bvp')
    poses = np.column_stack((trajectory.x, trajectory.y, trajectory.theta))
    checks = []

    def counted(*args, **kwargs):
        checks.append(1)
        return stability(*args, **kwargs)

    stability = clamped_strip.stability
    monkeypatch.setattr(clamped_strip, 'stability', counted)

    def fold(max_unchecked):
        monkeypatch.setattr(clamped_strip, 'MAX_UNCHECKED', max_unchecked)
        checks.clear()
        strip = ClampedStrip(1.0e6, 1.0)
        states = []
        for pose in poses:
            state = strip.step_to(pose)
            states.append(None if strip.snapping else state.Y.copy())
        return strip.snaps, states, len(checks)

    skipping = clamped_strip.MAX_UNCHECKED
    every_snaps, every_states, every_checks = fold(0)
    snaps, states, count = fold(skipping)
    assert snaps == every_snaps == 2
    assert all((a is None) == (b is None) and (a is None or np.array_equal(a, b))
               for a, b in zip(states, every_states))
    assert count < 0.8 * every_checks
