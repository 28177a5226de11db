"""Benchmarks of issue 4: one trajectory, one simulation, the displacement map.

No baseline: the paper gives none for these; the targets are absolute.
"""

from folding_cli.bench import BenchCase

ETA_T = 1e5
ETA_M = 7.7e4  # Table 1: denim, folded with the 1.0e5 trajectory


def _map_small():
    from folding_planner.displacement_map import compute_map

    return compute_map(n_eta_t=4, n_eta_m=4, processes=2, progress=False)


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
        BenchCase(name='displacement map 6 x 4 (2 processes)', run=_map_small, repeats=1),
    ]
