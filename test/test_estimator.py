"""Material estimation from the free fold test and the cantilever test (issue 5)."""

import math

import pytest

from folding_common.errors import InvalidInputError
from material_estimator.cantilever_reading import estimate_from_cantilever
from folding_planner.fabric_kinds import kind_friction
from material_estimator.estimate import estimate_material, estimate_material_cantilever, with_friction

# Paper Table 1: (material, h_m [mm], eta_m [1/m^3], eta_t [1/m^3]); strips of 1 m.
TABLE_1 = [
    ('Georgette', 12, 4.7e5, 5.2e5), ('Chiffon', 14, 3.2e5, 5.2e5),
    ('Acetate lining', 16, 2.1e5, 5.2e5), ('Twill', 17, 1.7e5, 1.9e5),
    ('Wool suiting', 18, 1.6e5, 1.9e5), ('Herringbone pattern', 19, 1.3e5, 1.9e5),
    ('Coating', 20, 1.0e5, 1.9e5), ('Terry cloth', 21, 9.0e4, 1.0e5),
    ('Denim', 22, 7.7e4, 1.0e5), ('Plain weave', 22, 7.7e4, 1.0e5), ('Chanel', 25, 5.2e4, 7.2e4),
]


@pytest.mark.parametrize('name, h_mm, eta_m, eta_t', TABLE_1)
def test_table_1_fabric_is_estimated_into_its_listed_range_and_category(name, h_mm, eta_m, eta_t):
    # Table 1 lists h_m rounded to whole mm and eta_m to two significant
    # digits; the default uncertainty is 0.5 mm.
    found = estimate_material(h_mm * 1e-3, length=1.0)
    assert found.eta_t == eta_t
    assert found.eta_m_min < found.eta_m < found.eta_m_max
    if name == 'Wool suiting':
        # The model's h_m(1.6e5) is 17.46 mm: 0.54 mm below the listed 18 mm,
        # so 1.6e5 sits 0.6 % above the +-0.5 mm range. The pair is consistent
        # once eta_m's own rounding (1.55e5..1.65e5) is allowed for.
        assert found.eta_m_min <= 1.55e5 <= found.eta_m_max
        assert not found.eta_m_min <= eta_m <= found.eta_m_max
    else:
        assert found.eta_m_min <= eta_m <= found.eta_m_max, (
            f'{name}: listed eta_m {eta_m:.3g} not in '
            f'[{found.eta_m_min:.3g}, {found.eta_m_max:.3g}]')


def test_an_estimate_just_past_the_pliable_end_uses_the_category_its_range_overlaps():
    # Georgette, h_m = 12 mm: the model estimates eta slightly above 5.2e5.
    found = estimate_material(0.012)
    assert found.eta_m > 5.2e5 and found.eta_m_min < 5.2e5
    assert found.category == 'pliable'


@pytest.mark.parametrize('eta', [6e4, 1.5e5, 4e5])
def test_estimate_inverts_the_models_own_folded_height(eta):
    from folding_planner.strip.folded_state import folded_height

    # The curve is interpolated on a grid; the inversion of an exact model
    # height must return the material within 1 %.
    found = estimate_material(folded_height(eta, 1.0), length=1.0, uncertainty=0.0)
    assert found.eta_m == pytest.approx(eta, rel=0.01)


@pytest.mark.parametrize('h_m', [float('nan'), float('inf'), -0.02, 0.0])
def test_invalid_heights_are_clear_errors(h_m):
    with pytest.raises(InvalidInputError, match='h_m'):
        estimate_material(h_m)


def test_a_height_outside_the_model_range_states_the_range():
    with pytest.raises(InvalidInputError, match=r'outside the model.s range.*mm'):
        estimate_material(0.5)


def test_a_material_outside_every_category_gets_a_trajectory_of_its_own():
    # 35 mm on a 1 m strip: h_m eta^(1/3) ~ 0.95 (DESIGN.md section 4) puts it near 2e4,
    # stiffer than Table 1's stiffest category (eta > 5e4); the model covers it.
    found = estimate_material(0.035)
    assert 1e4 < found.eta_m < 5e4
    assert found.eta_m_min < found.eta_m < found.eta_m_max
    assert found.category == ''
    # Planned at the pliable end of the range, as the categories are (Sect. 4.4).
    assert found.eta_t == found.eta_m_max
    assert 'outside every category' in found.note and '(5e+04, 5.2e+05]' in found.note


def test_a_material_more_pliable_than_every_category_gets_a_trajectory_of_its_own():
    from folding_planner.strip.folded_state import folded_height

    # eta = 8e5: beyond the pliable category's end 5.2e5, inside the model's range.
    found = estimate_material(folded_height(8e5, 1.0))
    assert found.category == '' and found.eta_t == found.eta_m_max
    assert found.eta_m_min <= 8e5 <= found.eta_m_max <= 1e6


def test_a_category_has_no_note():
    assert estimate_material(0.022).note == ''


def heavy_cantilever_chord_angle(eta_l3):
    """Chord angle [rad] of Peirce's heavy cantilever, solved independently of the
    strip model: the classical heavy elastica in the arc length sigma = s / L from
    the clamp, theta the angle below the horizontal,
    theta'' = -eta L^3 (1 - sigma) cos(theta), theta(0) = 0, theta'(1) = 0 (no
    moment at the tip), by scipy's solve_bvp with continuation in eta L^3."""
    import numpy as np
    from scipy.integrate import solve_bvp

    sigma = np.linspace(0.0, 1.0, 101)
    y = np.zeros((4, sigma.size))
    y[2] = sigma
    for q in np.geomspace(0.1, eta_l3, 12):
        def rhs(s, y, q=q):
            return np.vstack([y[1], -q * (1 - s) * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])])

        solution = solve_bvp(rhs, lambda a, b: np.array([a[0], b[1], a[2], a[3]]), sigma, y,
                             tol=1e-8)
        assert solution.success, solution.message
        sigma, y = solution.x, solution.y
    return math.atan2(y[3, -1], y[2, -1])


def test_the_independent_elastica_gives_astm_d1388s_angle():
    # ASTM D1388: 41.5 deg at eta L^3 = 8 (DESIGN.md section 4).
    assert math.degrees(heavy_cantilever_chord_angle(8.0)) == pytest.approx(41.5, abs=0.05)


@pytest.mark.parametrize('eta_l3', [16.0, 4.0])
def test_cantilever_outside_the_categories_is_estimated_with_a_range_holding_the_truth(eta_l3):
    # Overhang 0.1 m: eta = 1.6e4 and 4e3, stiffer than every Table 1 category,
    # inside the model's range. The reading is the independent elastica's angle.
    overhang = 0.1
    eta = eta_l3 / overhang ** 3
    found = estimate_material_cantilever(overhang, heavy_cantilever_chord_angle(eta_l3))
    assert found.eta_m == pytest.approx(eta, rel=0.01)
    assert found.eta_m_min < eta < found.eta_m_max
    assert found.category == '' and found.eta_t == found.eta_m_max
    assert found.angle_uncertainty == pytest.approx(math.radians(0.5))
    assert found.overhang_uncertainty == 1e-3


def test_cantilever_range_spans_every_reading_of_the_box():
    # eta grows with the angle and falls with the overhang, so the readings
    # within the uncertainties (a 3 x 3 grid over the box, each estimated as an
    # exact reading) all lie in the range, and two corners are its ends.
    overhang, angle = 0.1, math.radians(50.0)
    du_angle, du_overhang = math.radians(0.5), 2e-3
    found = estimate_from_cantilever(overhang, angle, du_angle, du_overhang)
    grid = {(i, j): estimate_from_cantilever(overhang + j * du_overhang, angle + i * du_angle,
                                             0.0, 0.0).eta_m
            for i in (-1, 0, 1) for j in (-1, 0, 1)}
    assert all(found.eta_m_min <= eta <= found.eta_m_max for eta in grid.values())
    assert grid[-1, 1] == pytest.approx(found.eta_m_min, rel=1e-6)
    assert grid[1, -1] == pytest.approx(found.eta_m_max, rel=1e-6)
    assert found.eta_m_min < found.eta_m < found.eta_m_max


def test_cantilever_range_is_clipped_to_the_models_range():
    from folding_planner.strip import model

    # A nearly flat reading at a short overhang whose angle uncertainty reaches 0 deg.
    found = estimate_from_cantilever(0.01, math.radians(0.3), math.radians(0.5), 1e-3)
    assert found.eta_m_min == model.ETA_MIN
    assert model.ETA_MIN < found.eta_m < found.eta_m_max <= model.ETA_MAX


@pytest.mark.parametrize('angle_deg', [88.0, 3.0])
def test_cantilever_reading_of_a_material_outside_the_model_names_the_valid_angles(angle_deg):
    # At a 0.1 m overhang eta in [1e3, 1e6] hangs between about 7.1 and 87.3 deg.
    with pytest.raises(InvalidInputError, match=r'outside the model.s range.*\[7\.\d\d, 87\.\d\d\] deg'):
        estimate_from_cantilever(0.1, math.radians(angle_deg))


@pytest.mark.parametrize('overhang, angle, du_angle, du_overhang, message', [
    (0.1, math.radians(95.0), 0.0, 0.0, 'between 0 and 90 deg'),
    (0.1, 0.0, 0.0, 0.0, 'between 0 and 90 deg'),
    (0.1, math.nan, 0.0, 0.0, 'between 0 and 90 deg'),
    (-0.1, 0.5, 0.0, 0.0, 'overhang'),
    (0.1, 0.5, -0.01, 0.0, 'angle uncertainty'),
    (0.1, 0.5, 0.0, math.inf, 'overhang uncertainty'),
])
def test_impossible_cantilever_readings_are_clear_errors(overhang, angle, du_angle, du_overhang,
                                                         message):
    with pytest.raises(InvalidInputError, match=message):
        estimate_from_cantilever(overhang, angle, du_angle, du_overhang)


@pytest.mark.parametrize('eta_l3', [3.0, 8.0, 20.0, 60.0])
def test_cantilever_estimate_is_exact_to_one_percent_against_the_elastica(eta_l3):
    from folding_planner.strip.cantilever import chord_angle

    overhang = 0.1
    eta = eta_l3 / overhang ** 3
    found = estimate_from_cantilever(overhang, chord_angle(eta, overhang))
    assert found.eta_m == pytest.approx(eta, rel=0.01)


def test_cantilever_at_astm_angle_gives_eta_l3_of_eight():
    # ASTM D1388: at a chord angle of 41.5 deg the bending length is half the
    # overhang, i.e. eta L^3 = 8 (DESIGN.md section 4).
    overhang = 0.04
    found = estimate_material_cantilever(overhang, math.radians(41.5))
    assert found.category == 'medium'  # eta = 8 / 0.04^3 = 1.25e5 lies in Table 1's (1e5, 1.9e5]
    assert found.eta_m * overhang ** 3 == pytest.approx(8.0, rel=0.01)


def test_peirce_approximation_is_labelled_and_off_at_large_angles():
    from folding_planner.strip.cantilever import chord_angle

    overhang = 0.1
    eta = 60.0 / overhang ** 3
    found = estimate_from_cantilever(overhang, chord_angle(eta, overhang))
    # Issue 5: Peirce's closed form is off by over 10 % in eta at large angles.
    assert abs(found.eta_peirce / found.eta_m - 1.0) > 0.10


def test_with_its_kinds_published_friction_a_reading_is_a_more_pliable_strip_in_a_range_of_the_band():
    """One h_m and the fabric kind's friction (friction_estimate docstring): friction holds
    the fold open, so the height is a more pliable strip's than the elastic estimate's; the
    range's ends are the reading's corners with the band's ends, which bracket the kind's
    own value. A stiff denim strip, h_m = 30 mm (a coarser fold mesh than Table 1's 22 mm:
    half the time); Kumari & Khurana 2016, Table 5 (its six samples' 2HB / (2B) from 23
    to 54 per m, sample A 40.4)."""
    elastic = estimate_material(0.030)
    found = with_friction(elastic, 'denim')
    published = kind_friction('denim')
    assert (found.friction_kind, found.friction_curvature) == ('denim', published['kappa_f'])
    assert (found.friction_curvature_min, found.friction_curvature_max) == published['band']
    assert found.friction_curvature_min < found.friction_curvature < found.friction_curvature_max
    assert found.eta_m_friction > elastic.eta_m
    assert found.eta_m_friction_min < found.eta_m_friction < found.eta_m_friction_max
    assert 'Kumari' in found.friction_source and 'primary' in found.friction_source
    # the elastic answer is kept: the category follows it
    assert (found.eta_m, found.category, found.eta_t) == (elastic.eta_m, elastic.category, elastic.eta_t)


def test_friction_for_an_unknown_kind_or_a_cantilever_reading_is_a_clear_error():
    with pytest.raises(InvalidInputError, match='kinds: denim'):
        with_friction(estimate_material(0.022), 'silk')
    with pytest.raises(InvalidInputError, match='free fold reading'):
        with_friction(estimate_material_cantilever(0.04, math.radians(41.5)), 'denim')
