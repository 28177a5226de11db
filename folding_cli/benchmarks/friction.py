"""Benchmarks of the bending law with friction (issue 23): one fold with friction, the
free fold with friction (one h_m(eta, kappa_f)), a ``bvp`` trajectory designed with
friction and its stability, an estimate with a fabric kind's friction, and Table 1 with
friction.

Baselines in the same run: the same fold of the ideal elastic strip, the elastic
folded state from the flat strip, the elastic ``bvp`` trajectory with its stability,
the elastic estimate, and Table 1 elastic (``table1 --elastic``).
"""

from folding_cli.bench import BenchCase

ETA_T = 1e5
# Table 1: denim on the paper's 1e5 trajectory; Kumari & Khurana 2016, Table 5, A:
# kappa_f = 2HB / (2B) = 40.4 per m.
ETA_M, KAPPA_F = 7.7e4, 40.4
# Denim's eta with that friction: the eta whose frictional free fold has h_m 22 mm
# (planner README, "Eta with friction"), what a trajectory with friction is planned for.
ETA_F = 1.076e5


def _trajectory(cache):
    from folding_planner.trajectories import plan_trajectory

    if 'trajectory' not in cache:
        cache['trajectory'] = plan_trajectory(ETA_T, 1.0, 'bvp-paper', stability=False)


def _fold(cache, friction):
    from folding_planner.simulation import simulate_fold

    result = simulate_fold(cache['trajectory'], ETA_M, friction=friction)
    return {'d_mm': result.displacement * 1e3, 'snaps': len(result.snaps)}


def _free_fold():
    from folding_planner.strip.folded_state import frictional_folded_height

    return {'h_m_mm': frictional_folded_height(ETA_M, KAPPA_F) * 1e3}


def _elastic_fold():
    from folding_planner.strip.folded_state import folded_height

    return {'h_m_mm': folded_height(ETA_M) * 1e3}


def _frictional_trajectory(friction):
    from folding_planner.trajectories import plan_trajectory

    trajectory = plan_trajectory(ETA_F, 1.0, 'bvp', friction=friction)
    return {'snaps': len(trajectory.snaps), 'unstable_samples': trajectory.stable.count(False)}


def _estimate(kind):
    from material_estimator.estimate import estimate_material, with_friction

    # Table 1's denim reading, h_m = 22 mm (its kind's band: three inversions)
    found = estimate_material(0.022)
    if kind is None:
        return {'eta_m': found.eta_m}
    found = with_friction(found, kind)
    return {'eta_m_friction': found.eta_m_friction, 'range': [found.eta_m_friction_min,
                                                              found.eta_m_friction_max]}


def _table_1(friction):
    from folding_planner.displacement_map import table_1_side_by_side, table_1_with_friction

    rows = table_1_side_by_side()
    if not friction:
        return {'fabrics': len(rows)}
    rows, fit = table_1_with_friction(rows)
    within = sum(abs(r['d_hysteresis_mm'] - r['d_measured_mm']) <= 3.0 for r in rows)
    return {'within_3_mm': int(within), 'fit_kappa_f_per_m': fit['kappa_f_per_m']}


def cases():
    cache = {}
    return [
        BenchCase(name=f'fold with friction eta_m={ETA_M:g} kappa_f={KAPPA_F:g}',
                  setup=lambda: _trajectory(cache), run=lambda: _fold(cache, KAPPA_F),
                  baseline=lambda: _fold(cache, 0.0), repeats=3, target_s=2.0),
        BenchCase(name=f'free fold with friction eta={ETA_M:g} kappa_f={KAPPA_F:g}',
                  run=_free_fold, baseline=_elastic_fold, repeats=3),
        BenchCase(name=f'trajectory bvp eta_t={ETA_F:g} with friction kappa_f={KAPPA_F:g} and its stability',
                  run=lambda: _frictional_trajectory(KAPPA_F), baseline=lambda: _frictional_trajectory(0.0),
                  repeats=3, target_s=3.0),
        BenchCase(name='estimate with friction h_m=22mm denim', run=lambda: _estimate('denim'),
                  baseline=lambda: _estimate(None), repeats=3),
        BenchCase(name='table1 with friction', run=lambda: _table_1(True),
                  baseline=lambda: _table_1(False), repeats=1, target_s=60.0),
    ]
