"""Bending with internal friction (strip.hysteresis, strip.incremental): the law's loop,
the dissipation, the elastic limit and a cantilever's hysteresis band."""

import math

import numpy as np
import pytest

from folding_planner import simulation
from folding_planner.simulation import simulate_fold
from folding_planner.strip import incremental, model
from folding_common.errors import InvalidInputError, SolverError
from folding_planner.strip.folded_state import (HM_TOLERANCE, eta_with_friction, folded_height,
                                                frictional_folded_height, invert_height)
from folding_planner.strip import strip_energy as se
from folding_planner.strip.hysteresis import FRICTION_MAX, BendingFriction, friction_curvature, kes_eta
from folding_planner.strip.state_solver import at_start, uniform_mesh
from folding_planner.trajectories import DEFAULT_SAMPLES, TOUCH_TOLERANCE, plan_trajectory, stable_bvp_trajectory

# Kumari & Khurana 2016, Table 5, denim sample A (fabrics_kes.yaml): B 0.172 gf cm^2/cm,
# 2HB 0.139 gf cm/cm, W 24.6 mg/cm^2.
DENIM_B, DENIM_2HB, DENIM_W = 0.172, 0.139, 24.6


def test_kes_units():
    # 2HB / (2B) = 0.139 / 0.344 per cm = 40.4 per m; eta = W g / B (NOTES.md section 2:
    # B x 9.80665e-5 N m, W x 1e-2 kg/m^2) = 0.246 * 9.80665 / 1.6867e-5 = 1.43e5 per m^3
    assert friction_curvature(DENIM_B, DENIM_2HB) == pytest.approx(40.41, rel=1e-3)
    assert kes_eta(DENIM_B, DENIM_W) == pytest.approx(1.430e5, rel=1e-3)


def test_kes_pure_bending_cycle_has_slope_B_and_width_2HB():
    """KES-FB2 bends the specimen uniformly between -2.5 and +2.5 per cm and back (Kawabata):
    every material point alike, so one node's law (H1) through its return map (H4) is
    the test. Loop slope 1/eta (B / (rho_A g)), width 2 m0 (2HB / (rho_A g))."""
    eta = kes_eta(DENIM_B, DENIM_W)
    kappa_f = friction_curvature(DENIM_B, DENIM_2HB)
    s = np.linspace(0.0, 0.2, 201)
    law = BendingFriction(m0=kappa_f / eta, eta=eta, s=s)
    hbar = law.hbar
    k_max = 250.0   # 2.5 per cm
    path = np.concatenate([np.linspace(0, k_max, 200), np.linspace(k_max, -k_max, 400),
                           np.linspace(-k_max, k_max, 400)])
    slip = np.zeros(s.size - 2)
    moments, dissipated = [], []
    for k in path:
        phi = np.full(s.size - 2, k) * hbar
        moments.append(k / eta + law.moment(phi, slip)[100])
        slip, spent = law.return_map(phi, slip)
        dissipated.append(spent)
    moments = np.array(moments)
    down, up = slice(300, 500), slice(700, 900)   # k from 1.25 to -1.25 per cm, and back
    k_down, k_up = path[down], path[up]
    slope_down = np.polyfit(k_down, moments[down], 1)[0]
    slope_up = np.polyfit(k_up, moments[up], 1)[0]
    assert slope_down == pytest.approx(1.0 / eta, rel=1e-9)
    assert slope_up == pytest.approx(1.0 / eta, rel=1e-9)
    width = np.interp(0.0, k_up, moments[up]) - np.interp(0.0, k_down[::-1], moments[down][::-1])
    assert width == pytest.approx(2.0 * kappa_f / eta, rel=1e-9)
    # in gf cm/cm: width times rho_A g; 2HB back
    rho_g = DENIM_W * 1e-2 * 9.80665
    assert width * rho_g / 9.80665e-3 == pytest.approx(DENIM_2HB, rel=1e-3)
    assert min(dissipated) >= 0.0


def _cantilever(length=0.2, nodes=81, height=0.5):
    """A short strip clamped at s = 0 in the air, tip free (Peirce's cantilever)."""
    s = np.linspace(0.0, length, nodes)
    strip = incremental.FrictionalStrip(np.array([s, np.full(nodes, height)]),
                                        np.zeros(nodes - 1), np.zeros(nodes - 2))
    return s, strip


def _clamp(angle, height=0.5):
    return [at_start(model.THETA, angle), at_start(model.X, 0.0), at_start(model.Y, height)]


def test_every_step_of_a_fall_dissipates_and_lowers_the_free_energy_by_it():
    """Released straight and horizontal, the cantilever (eta l^3 = 8: Peirce's 41.5 deg)
    falls under its weight with friction: each implicit step (H3) dissipates D >= 0 and
    lowers F = E + S by at least D (hysteresis module docstring)."""
    s, strip = _cantilever()
    eta = 8.0 / 0.2 ** 3
    # the weight's moment at the root, l^2 / 2 = 0.02 m^2 per weight per length, is four
    # times m0 = kappa_f / eta = 0.005 m^2: the root slips, the tip sticks
    law = BendingFriction(m0=5.0 / eta, eta=eta, s=s)
    conditions = se.position_conditions(_clamp(0.0), s.size)
    fall = incremental.relax(strip, law, s, eta, conditions, 0.2, stop_on_touch=False)
    assert len(fall.path) > 5
    assert min(fall.dissipation) >= 0.0
    assert sum(fall.dissipation) > 0.0
    drops = -np.diff(fall.free_energy)
    assert np.all(drops >= np.array(fall.dissipation[1:]) - 1e-12)


def _tip_drop_cycle(kappa_f, angles):
    """The tip's height below the clamp along a sweep of the clamp's angle, from the
    strip standing straight up (eta l^3 = 5, below Greenhill's 7.84: it stands)."""
    s, strip = _cantilever()
    strip = incremental.FrictionalStrip(np.array([np.zeros(s.size), 0.5 + s]), strip.tension,
                                        strip.slip)
    eta = 5.0 / 0.2 ** 3
    law = BendingFriction(m0=kappa_f / eta, eta=eta, s=s)
    drops = []
    for a, b in zip(angles[:-1], angles[1:]):
        points = incremental.follow(strip, law, s, eta, 0.2,
                                    lambda t: se.position_conditions(_clamp(a + t * (b - a)), s.size),
                                    lambda t: np.zeros(2), 0.0, 1.0, step=1.0, min_step=1.0 / 64.0,
                                    stop_on_touch=False)
        strip = points[-1].strip
        drops.append(0.5 - strip.p[1, -1])
    return np.array(drops)


def test_loading_and_unloading_a_cantilever_give_a_band_the_elastic_curve_lies_in():
    """The clamp turned from straight up (no bending) down to horizontal and back. (H1):
    loading, k = (M - M0) / B (friction resists the bend: the tip hangs less than the
    elastic one's k = M / B); unloading from the bend at horizontal, the strip sticks
    until the moment has fallen by 2 M0, then k = (M + M0) / B (friction holds the
    bend: it hangs more). The elastic curve lies between the two branches."""
    down = np.radians(np.linspace(90.0, 0.0, 19))
    angles = np.concatenate([down, down[::-1][1:]])
    # kappa_f = 1 per m: m0 = 1.6e-3 m^2, 8 % of the weight's moment at the root held
    # horizontal (l^2 / 2 = 0.02 m^2 per weight per length)
    frictional = _tip_drop_cycle(1.0, angles)
    elastic = _tip_drop_cycle(1e-9, angles)
    # entry i is the state at angles[i + 1] = 85 - 5 i deg on the way down (i < 17), and
    # on the way back entry 34 - i is at the same angle
    loading, unloading = frictional[:17], frictional[34:17:-1]
    elastic_down, elastic_up = elastic[:17], elastic[34:17:-1]
    assert np.allclose(elastic_down, elastic_up, atol=1e-6)
    # loading: from 80 deg on the root's moment (cos 80 deg of 0.02 m^2) exceeds m0
    assert np.all(loading[1:] < elastic_down[1:])
    # unloading: the root re-slips once its moment has fallen by 2 m0 (16 %, from 35 deg
    # up); the tip's height integrates the whole strip, whose outer part carries less
    # moment and re-slips later: above the elastic one from 65 deg up (measured)
    assert np.all(unloading[:5] > elastic_down[:5])
    assert np.all(unloading >= loading - 1e-9)


@pytest.fixture(scope='module')
def paper_trajectory():
    # Table 1: denim and plain weave, eta_t = 1e5 (the paper's trajectory)
    return plan_trajectory(1e5, 1.0, 'bvp-paper', stability=False)


def test_zero_friction_is_the_elastic_simulation(paper_trajectory):
    a = simulate_fold(paper_trajectory, 7.7e4)
    b = simulate_fold(paper_trajectory, 7.7e4, friction=0.0)
    assert a.displacement == b.displacement
    assert [snap.sample for snap in a.snaps] == [snap.sample for snap in b.snaps]


def test_vanishing_friction_reaches_the_elastic_d(paper_trajectory):
    """The incremental problems with a friction far below any fabric's (1e-3 per m, mu ~
    2e-5) follow the elastic strip: the same touchdown snap, d within 0.5 mm (the
    discrete energy and the collocation differ by up to a node at a front)."""
    elastic = simulate_fold(paper_trajectory, 7.7e4)
    frictional = simulate_fold(paper_trajectory, 7.7e4, friction=1e-3)
    assert frictional.displacement == pytest.approx(elastic.displacement, abs=5e-4)
    assert len(frictional.snaps) == len(elastic.snaps) == 1
    assert frictional.snaps[0].sample == pytest.approx(elastic.snaps[0].sample, abs=0.5)


def test_denim_with_its_published_friction_folds_without_the_skip(paper_trajectory):
    """Sect. 4.3, Fig. 10: the elastic strip skips in one step before the touch, the real
    one does not. Denim's friction (Kumari & Khurana 2016, Table 5, A: 40.4 per m, mu =
    0.95) folds it quasi-statically to the touch, short of the fixed edge as measured
    (Table 1: -4 mm)."""
    result = simulate_fold(paper_trajectory, 7.7e4, friction=friction_curvature(DENIM_B, DENIM_2HB))
    assert result.touched
    assert result.snaps == []
    assert -7e-3 < result.displacement < -1e-3
    assert math.isnan(result.stability_margin[0])


@pytest.mark.parametrize('friction', [math.nan, -1.0, 2.0 * FRICTION_MAX])
def test_a_friction_outside_its_range_is_refused_naming_the_range(paper_trajectory, friction):
    with pytest.raises(InvalidInputError, match=rf'\[0, {FRICTION_MAX:g}\] 1/m'):
        simulate_fold(paper_trajectory, 7.7e4, friction=friction)
    with pytest.raises(InvalidInputError, match=rf'\[0, {FRICTION_MAX:g}\] 1/m'):
        plan_trajectory(1e5, 1.0, 'bvp', friction=friction)


def test_friction_shapes_the_bvp_design_alone():
    # bvp-paper is eta_t's own equilibria, linear and circular no material's
    for method in ('bvp-paper', 'linear', 'circular'):
        with pytest.raises(InvalidInputError, match='bvp design only'):
            plan_trajectory(1e5, 1.0, method, friction=10.0)


def test_a_bvp_trajectory_designed_with_friction_lands_its_fabric_on_the_fixed_edge():
    """Issue 23, item 6: the bvp design's touch shot folds eta_t's strip with its
    friction. Denim with its published friction (Kumari & Khurana 2016) and the eta
    its h_m gives with it (1.08e5, planner README "Eta with friction"): friction holds
    the loop open, and the elastic design's poses do not bring it within the
    shooting's tolerance; the design with its friction does."""
    eta, kappa_f = 1.076e5, friction_curvature(DENIM_B, DENIM_2HB)
    designed, fold = stable_bvp_trajectory(eta, 1.0, DEFAULT_SAMPLES, friction=kappa_f)
    assert designed.friction == kappa_f
    assert abs(fold.displacement) <= TOUCH_TOLERANCE * designed.length
    elastic = plan_trajectory(eta, 1.0, 'bvp', stability=False)
    assert elastic.friction == 0.0
    assert abs(simulate_fold(elastic, eta, kappa_f).displacement) > TOUCH_TOLERANCE * elastic.length


def _lift_off(state):
    """Where the strip leaves the table (the lower layer's end, the loop's foot) [m]."""
    return float(state.s[np.nonzero(state.y > 2e-3)[0][0]])


def test_a_small_friction_snaps_as_the_elastic_strip_does_and_falls_onto_the_touch(paper_trajectory):
    """0.5 per m (mu = 0.01) cannot hold what the elastic strip leaves: the loop rolls
    as the elastic one's, the strip snaps within a sample of the elastic snap and its
    fall, with friction, ends in the touch (measured: 238.25 against 237.71, d -0.6
    mm against +0.3)."""
    elastic = simulate_fold(paper_trajectory, 7.7e4)
    frictional = simulate_fold(paper_trajectory, 7.7e4, friction=0.5)
    assert len(frictional.snaps) == 1 and frictional.snaps[0].landed == 'touch'
    assert frictional.snaps[0].sample == pytest.approx(elastic.snaps[0].sample, abs=1.0)
    assert frictional.displacement == pytest.approx(elastic.displacement, abs=1.5e-3)


def test_where_friction_stops_the_loop_rolling_d_is_short_by_twice_the_roll(paper_trajectory):
    """In backward phase (a) the fold's loop on the table can roll (the paper's own
    trajectory is unstable there, README); friction resists it. Rolled by delta, the
    loop's material moves by delta along the strip and its place by -delta along the
    table, so the upper layer lands 2 delta shorter: d = d_0 - 2 delta. At 5 per m
    (mu = 0.12) the loop rolls 3 nodes before the touch, at 12.5 (0.30) not at all
    (measured: d -11.0 against +1.5 mm). The lift-off is read to a node (2.2 mm)."""
    rolled = simulate_fold(paper_trajectory, 7.7e4, friction=5.0)
    held = simulate_fold(paper_trajectory, 7.7e4, friction=12.5)
    assert rolled.snaps == [] and held.snaps == []
    roll = _lift_off(rolled.states[-1]) - _lift_off(held.states[-1])
    node = paper_trajectory.length / (rolled.states[-1].s.size - 1)
    assert roll >= 2.0 * node
    assert rolled.displacement - held.displacement == pytest.approx(-2.0 * roll, abs=2.0 * node)


def test_the_free_fold_with_vanishing_friction_has_the_elastic_height():
    """The free fold (8) followed as incremental problems (lift to l/2, lay down, release)
    with a friction far below any fabric's reaches the elastic folded state: h_m
    within 0.3 % of the collocation's (Table 1's denim, eta = 7.7e4: 22.03 against
    22.06 mm; the discrete energy on the fold mesh against the BVP on its finer mesh)."""
    assert frictional_folded_height(7.7e4, 1e-3) == pytest.approx(folded_height(7.7e4), rel=3e-3)


def test_friction_holds_the_fold_open_and_the_eta_of_a_height_grows_with_it():
    """Laid down with friction the loop keeps more of its bend (the yarns resist the
    unbending as the edge comes down): denim's 40.4 per m raises h_m at its Table 1
    eta (24.3 against 22.0 mm), so the eta whose frictional fold has the elastic
    fold's h_m is larger; the inversion meets the height to its tolerance."""
    eta, kappa_f = 7.7e4, friction_curvature(DENIM_B, DENIM_2HB)
    elastic = folded_height(eta)
    assert frictional_folded_height(eta, kappa_f) > 1.05 * elastic
    eta_f, h = eta_with_friction(elastic, kappa_f, eta)
    assert h == pytest.approx(elastic, rel=HM_TOLERANCE)
    assert eta_f > 1.2 * eta


def test_a_reading_in_a_jump_of_the_height_is_the_material_at_the_jump():
    """The frictional free fold's height jumps: at 53.7 per m it falls 0.88 mm between
    eta = 3.36e4 and 3.38e4 (34.72 to 33.84 mm, measured; eta_with_friction), so no
    eta folds to 34.5 mm and the secant alone gave up after 8 folds. Here the same jump
    on h ~ eta^(-1/3): a reading in the gap is the jump's eta with the height on its
    nearer side, one beside it the secant's, and a height no eta reaches an error."""
    jump, step = 3.37e4, 0.88e-3

    def height(eta):
        return 0.0347 * (eta / jump) ** (-1.0 / 3.0) - (step if eta > jump else 0.0)

    eta, h = invert_height(height, 0.0345, 2.4e4)
    assert eta == pytest.approx(jump, rel=2 * HM_TOLERANCE)
    assert h == pytest.approx(height(jump), rel=2 * HM_TOLERANCE)
    eta, h = invert_height(height, 0.0300, 2.4e4)
    assert h == pytest.approx(height(eta), rel=1e-12) and h == pytest.approx(0.0300, rel=HM_TOLERANCE)
    with pytest.raises(SolverError, match='not bracketed'):
        invert_height(lambda eta: 0.02, 0.03, 2.4e4)


def test_d_with_friction_converges_with_the_mesh(paper_trajectory, monkeypatch):
    """Denim with its friction on the fold mesh (4 nodes per contact length, 447 nodes)
    and on meshes two and three times finer: d -3.87, -4.21, -4.42 mm (measured; from
    the second on about first order, 0.6 mm per mm of node spacing). The fold mesh's d
    lies within 1 mm of the finest, a third of the 3-mm agreement asked of Table 1,
    and each refinement moves it by less than 0.5 mm, towards the same side."""
    d = []
    for nodes_per_contact_length in (4.0, 8.0, 12.0):
        monkeypatch.setattr(simulation, 'fold_mesh',
                            lambda length, eta, n=nodes_per_contact_length:
                            uniform_mesh(length, eta, nodes_per_contact_length=n))
        d.append(simulate_fold(paper_trajectory, 7.7e4,
                               friction=friction_curvature(DENIM_B, DENIM_2HB)).displacement)
    assert abs(d[1] - d[0]) < 5e-4 and abs(d[2] - d[1]) < 5e-4
    assert (d[1] - d[0]) * (d[2] - d[1]) > 0.0
    assert abs(d[2] - d[0]) < 1e-3
