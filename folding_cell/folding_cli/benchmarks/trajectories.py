"""Benchmarks of issue 4: one trajectory, one simulation, the displacement map.

No baseline: the paper gives none for these; the targets are absolute.
"""

from folding_cli.bench import BenchCase

ETA_T = 1e5
ETA_M = 7.7e4  # Table 1: denim, folded with the 1.0e5 trajectory


def _full_map():
    """Fig. 8's map, 24 trajectories x 22 materials on both cores; the pairs without a d."""
    import numpy as np

    from folding_planner.displacement_map import compute_map

    result = compute_map(n_eta_t=22, n_eta_m=22, processes=2, progress=False)
    return {'pairs': int(result.d.size), 'pairs_without_d': int(np.isnan(result.d).sum())}


def cases():
    from folding_planner.simulation import simulate_fold
    from folding_planner.trajectories import plan_trajectory

    cache = {}

    def setup():
        if 'trajectory' not in cache:
            cache['trajectory'] = plan_trajectory(ETA_T)

    return [
        BenchCase(name=f'trajectory bvp eta_t={ETA_T:g} (400 samples)',
                  run=lambda: plan_trajectory(ETA_T), repeats=3, target_s=1.0),
        BenchCase(name='trajectory circular', run=lambda: plan_trajectory(ETA_T, method='circular'),
                  target_s=1.0),
        BenchCase(name=f'simulation eta_t={ETA_T:g} eta_m={ETA_M:g}',
                  run=lambda: simulate_fold(cache['trajectory'], ETA_M), setup=setup, repeats=3,
                  target_s=1.0),
        BenchCase(name='displacement map 24 x 22 (2 processes)', run=_full_map, repeats=1,
                  target_s=600.0),
    ]
