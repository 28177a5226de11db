"""The estimator node over real DDS: answers, refuses bad input, keeps serving."""

import math

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from folding_cell.client import call, serve

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def estimator():
    from folding_interfaces.srv import EstimateMaterial

    yield from serve('material_estimator', EstimateMaterial, '/material_estimator/estimate', 'estimator_probe')


def test_denim_is_estimated_into_its_table_1_category(estimator):
    from folding_interfaces.srv import EstimateMaterial

    node, client = estimator
    # Paper Table 1: denim, h_m = 22 mm -> eta_m 7.7e4, folded with eta_t = 1.0e5.
    response = call(node, client, EstimateMaterial.Request(h_m=0.022))
    assert response.success, response.message
    estimate = response.estimate
    assert estimate.eta_m_min <= 7.7e4 <= estimate.eta_m_max
    assert estimate.eta_t == 1.0e5
    assert estimate.length == 1.0 and estimate.method == 'free_fold'


def test_cantilever_over_the_service(estimator):
    from folding_interfaces.srv import EstimateMaterial

    node, client = estimator
    # ASTM D1388: 41.5 deg at eta L^3 = 8 -> eta = 8 / 0.04^3 = 1.25e5.
    response = call(node, client, EstimateMaterial.Request(
        method='cantilever', overhang=0.04, angle=math.radians(41.5)))
    assert response.success, response.message
    assert response.estimate.eta_m == pytest.approx(1.25e5, rel=0.01)


def test_a_material_outside_every_category_is_answered_with_its_own_trajectory(estimator):
    from folding_interfaces.srv import EstimateMaterial

    node, client = estimator
    # 35 mm on a 1 m strip: eta ~ 2e4 (h_m eta^(1/3) ~ 0.95, DESIGN.md section 4),
    # stiffer than every Table 1 category.
    response = call(node, client, EstimateMaterial.Request(h_m=0.035))
    assert response.success, response.message
    estimate = response.estimate
    assert estimate.category == '' and estimate.eta_t == estimate.eta_m_max
    assert estimate.eta_m_min < estimate.eta_m < estimate.eta_m_max < 5e4
    assert 'outside every category' in estimate.note and estimate.note in response.message
    assert estimate.uncertainty == 0.0005 and math.isnan(estimate.angle)


def test_cantilever_range_over_the_service_follows_the_uncertainties(estimator):
    from folding_interfaces.srv import EstimateMaterial

    node, client = estimator
    # The reading: eta L^3 = 16 at a 0.1 m overhang hangs at 57.386 deg.
    reading = dict(method='cantilever', overhang=0.1, angle=math.radians(57.386))
    default = call(node, client, EstimateMaterial.Request(**reading))
    wider = call(node, client, EstimateMaterial.Request(
        **reading, angle_uncertainty=math.radians(2.0), overhang_uncertainty=0.005))
    assert default.success and wider.success, (default.message, wider.message)
    # Defaults 0.5 deg and 1 mm; a wider box of readings gives a wider range.
    assert default.estimate.angle_uncertainty == pytest.approx(math.radians(0.5))
    assert default.estimate.overhang_uncertainty == 0.001
    assert default.estimate.eta_m_min < 1.6e4 < default.estimate.eta_m_max
    assert wider.estimate.eta_m_min < default.estimate.eta_m_min
    assert wider.estimate.eta_m_max > default.estimate.eta_m_max
    assert default.estimate.category == '' and default.estimate.note


def test_cantilever_beyond_the_models_range_is_refused_naming_it(estimator):
    from folding_interfaces.srv import EstimateMaterial

    node, client = estimator
    response = call(node, client, EstimateMaterial.Request(
        method='cantilever', overhang=0.1, angle=math.radians(89.0)))
    assert not response.success and 'eta in [1e+03, 1e+06]' in response.message


numbers = st.one_of(st.just(float('nan')), st.just(float('inf')), st.just(-float('inf')),
                    st.floats(-1e9, 0.0), st.floats(1.0, 1e12), st.just(0.0))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(h_m=numbers, uncertainty=st.one_of(numbers, st.just(0.0005)),
       length=st.one_of(numbers, st.just(1.0)),
       method=st.sampled_from(['', 'free_fold', 'cantilever', 'magic', ' ', 'FREE_FOLD']))
def test_bad_requests_get_success_false_with_a_reason(estimator, h_m, uncertainty, length, method):
    from folding_interfaces.srv import EstimateMaterial

    node, client = estimator
    response = call(node, client, EstimateMaterial.Request(
        method=method, h_m=h_m, uncertainty=uncertainty, length=length,
        overhang=h_m, angle=h_m, angle_uncertainty=uncertainty, overhang_uncertainty=uncertainty))
    # None of these is a measurement a strip can give (h_m out of the model's range,
    # non-finite or non-positive values, unknown methods).
    assert response.success is False
    assert response.message


def test_a_free_fold_with_a_fabric_kind_carries_eta_with_its_friction_at_the_end(estimator):
    from folding_interfaces.srv import EstimateMaterial

    from folding_planner.fabric_kinds import kind_friction

    node, client = estimator
    # A stiff strip (35 mm on 1 m, eta ~ 2e4: a coarse fold mesh, the cheapest inversion) of
    # wool suiting, one published sample (Matsudaira et al. 2015, Table 1, B): no band.
    response = call(node, client, EstimateMaterial.Request(h_m=0.035, fabric_kind='wool_suiting'))
    assert response.success, response.message
    estimate = response.estimate
    published = kind_friction('wool_suiting')
    assert estimate.friction_kind == 'wool_suiting' and estimate.friction_curvature == published['kappa_f']
    assert estimate.friction_curvature_min == estimate.friction_curvature_max == published['kappa_f']
    # friction holds the fold open: the reading is a more pliable strip (friction_estimate)
    assert estimate.eta_m < estimate.eta_m_friction
    assert estimate.eta_m_friction_min < estimate.eta_m_friction < estimate.eta_m_friction_max
    assert 'Matsudaira' in estimate.friction_source and "wool_suiting's friction" in response.message
    unknown = call(node, client, EstimateMaterial.Request(h_m=0.035, fabric_kind='silk'))
    assert not unknown.success and 'kinds: denim' in unknown.message
    cantilever = call(node, client, EstimateMaterial.Request(
        method='cantilever', overhang=0.04, angle=math.radians(41.5), fabric_kind='denim'))
    assert not cantilever.success and 'free fold reading' in cantilever.message
    elastic = call(node, client, EstimateMaterial.Request(h_m=0.035))
    assert elastic.estimate.friction_kind == '' and math.isnan(elastic.estimate.eta_m_friction)


def test_still_serving_after_bad_input(estimator):
    from folding_interfaces.srv import EstimateMaterial

    node, client = estimator
    response = call(node, client, EstimateMaterial.Request(h_m=0.02))
    assert response.success, response.message
