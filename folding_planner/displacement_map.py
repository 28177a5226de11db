"""The displacement map of Fig. 8 and Table 1 side by side (paper Sect. 4.1, 4.4), with
friction (the bending law (H1), ``strip.hysteresis``) from published KES data
(``fabrics_kes.yaml``) and as a single value fitted to the table, each fabric's eta
identified from its h_m with its friction (``folded_state.eta_with_friction``).

Each trajectory (linear, circular and a material-aware one, ``bvp`` or
``bvp-paper``, for eta_t log-spaced over [1e3, 1e6]) folds each material eta_m
(log-spaced over the same range) by eq. (9); ``d`` per pair, and the number of
times the strip snapped on the way (``simulation.Snap``). A pair whose
simulation fails is NaN and its reason is kept.
"""

import csv
import math
import multiprocessing
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from folding_common.errors import FoldingCellError
from folding_planner.fabric_kinds import fabric_friction
from folding_planner.simulation import simulate_fold
from folding_planner.strip.folded_state import eta_with_friction, folded_height
from folding_planner.strip.hysteresis import dimensionless_friction
from folding_planner.trajectories import DEFAULT_SAMPLES, plan_trajectory, stable_bvp_trajectory

# Paper, Table 1: material, h_m [mm], eta_m, eta_t [1/m^3], measured d [mm]; l = 1 m.
TABLE_1 = [('Georgette', 12, 4.7e5, 5.2e5, -5), ('Chiffon', 14, 3.2e5, 5.2e5, -9),
           ('Acetate lining', 16, 2.1e5, 5.2e5, -10), ('Twill', 17, 1.7e5, 1.9e5, -8),
           ('Wool suiting', 18, 1.6e5, 1.9e5, -6), ('Herringbone pattern', 19, 1.3e5, 1.9e5, -7),
           ('Coating', 20, 1.0e5, 1.9e5, -9), ('Terry cloth', 21, 9.0e4, 1.0e5, -7),
           ('Denim', 22, 7.7e4, 1.0e5, -4), ('Plain weave', 22, 7.7e4, 1.0e5, -6),
           ('Chanel', 25, 5.2e4, 7.2e4, -3)]


@dataclass
class DisplacementMap:
    """d[i, j] [m] for trajectory i (``labels[i]``) folding material ``eta_m[j]``, and
    ``snaps[i, j]``, how often the strip snapped on the way (-1 where the pair failed)."""
    labels: list
    eta_t: list
    eta_m: np.ndarray
    d: np.ndarray
    snaps: np.ndarray = None
    failures: dict = field(default_factory=dict)
    method: str = 'bvp'

    def snap_free_range(self, i):
        """``(low, high)``: the materials around row ``i``'s eta_t (the nearest of the
        grid) that fold without a snap, the contiguous run of the grid through it; None
        when that material snaps too (or the row is a baseline without an eta_t of its own)."""
        if self.snaps is None:
            return None
        return self._run_through_eta_t(i, self.snaps[i] == 0)

    def range_within(self, i, bound):
        """Like ``snap_free_range``, the run of materials folded with ``|d| <= bound`` [m]."""
        return self._run_through_eta_t(i, np.abs(self.d[i]) <= bound)

    def _run_through_eta_t(self, i, free):
        if self.labels[i] in ('linear', 'circular'):
            return None
        j = int(np.argmin(np.abs(np.log(self.eta_m / self.eta_t[i]))))
        if not free[j]:
            return None
        low, high = j, j
        while low > 0 and free[low - 1]:
            low -= 1
        while high < free.size - 1 and free[high + 1]:
            high += 1
        return float(self.eta_m[low]), float(self.eta_m[high])


def map_trajectories(n_eta_t=22, method='bvp'):
    """(label, method, eta_t) of the map's rows: linear, circular, then ``method`` by eta_t."""
    rows = [('linear', 'linear', 1e5), ('circular', 'circular', 1e5)]
    rows += [(f'{eta:.3g}', method, float(eta)) for eta in np.geomspace(1e3, 1e6, n_eta_t)]
    return rows


def _row(task):
    """One trajectory against all materials (a worker's job): d and snaps per material.

    A ``bvp`` trajectory is shot on its own material's simulation
    (``trajectories.stable_bvp_trajectory``): that simulation is the row's pair
    ``eta_m = eta_t``, not run again."""
    method, eta_t, etas_m, length = task
    d, snaps, errors = [], [], {}
    try:
        if method == 'bvp':
            trajectory, own = stable_bvp_trajectory(eta_t, length, DEFAULT_SAMPLES)
        else:
            trajectory, own = plan_trajectory(eta_t, length, method, stability=False), None
    except FoldingCellError as exc:
        return [math.nan] * len(etas_m), [-1] * len(etas_m), {'trajectory': str(exc)}
    for eta_m in etas_m:
        try:
            result = own if own is not None and own.eta_m == eta_m else simulate_fold(trajectory, eta_m)
            d.append(result.displacement)
            snaps.append(len(result.snaps))
        except FoldingCellError as exc:
            d.append(math.nan)
            snaps.append(-1)
            errors[f'{eta_m:.3g}'] = str(exc)
    return d, snaps, errors


def compute_map(n_eta_t=22, n_eta_m=22, length=1.0, processes=2, progress=True, method='bvp'):
    """The map with ``processes`` worker processes and a tqdm progress bar (one tick per row)."""
    rows = map_trajectories(n_eta_t, method)
    etas_m = np.geomspace(1e3, 1e6, n_eta_m)
    tasks = [(row_method, eta_t, list(etas_m), length) for _, row_method, eta_t in rows]
    results = [None] * len(tasks)
    with multiprocessing.get_context('fork').Pool(processes) as pool:
        iterator = pool.imap(_row, tasks)
        for i, result in enumerate(tqdm(iterator, total=len(tasks), desc='displacement map',
                                        unit='trajectory', disable=not progress)):
            results[i] = result
    failures = {label: errors for (label, _, _), (_, _, errors) in zip(rows, results) if errors}
    return DisplacementMap(labels=[r[0] for r in rows], eta_t=[r[2] for r in rows], eta_m=etas_m,
                           d=np.array([r[0] for r in results]),
                           snaps=np.array([r[1] for r in results], dtype=int), failures=failures,
                           method=method)


def write_csv(result, path, snaps_path=None):
    """Rows: trajectory label, method's eta_t, then d [m] per eta_m (header); the snaps per
    pair in the same layout to ``snaps_path`` when given."""
    tables = [(path, result.d, '{:.6g}')]
    if snaps_path is not None and result.snaps is not None:
        tables.append((snaps_path, result.snaps, '{:d}'))
    for table_path, values, form in tables:
        with open(table_path, 'w', newline='') as handle:
            writer = csv.writer(handle)
            writer.writerow(['trajectory', 'eta_t'] + [f'{eta:.6g}' for eta in result.eta_m])
            for label, eta_t, row in zip(result.labels, result.eta_t, values):
                writer.writerow([label, f'{eta_t:.6g}'] + [form.format(v) for v in row])
    return str(path)


def read_csv(path, snaps_path=None):
    """A map written by ``write_csv`` (with its snaps when ``snaps_path`` exists)."""
    import os

    def table(table_path, kind):
        with open(table_path, newline='') as handle:
            rows = list(csv.reader(handle))
        return rows, np.array([[kind(v) for v in r[2:]] for r in rows[1:]])

    rows, d = table(path, float)
    snaps = None
    if snaps_path is not None and os.path.exists(snaps_path):
        snaps = table(snaps_path, int)[1]
    return DisplacementMap(labels=[r[0] for r in rows[1:]], eta_t=[float(r[1]) for r in rows[1:]],
                           eta_m=np.array([float(v) for v in rows[0][2:]]), d=d, snaps=snaps)


def table_1_side_by_side(length=1.0, method='bvp-paper'):
    """Table 1's fabrics: simulated d with the table's eta_t (``method``'s trajectory, the
    paper's by default, as the table's) next to the measured d."""
    trajectories = {}
    rows = []
    for name, h_m, eta_m, eta_t, d_measured in TABLE_1:
        if eta_t not in trajectories:
            trajectories[eta_t] = plan_trajectory(eta_t, length, method, stability=False)
        try:
            result = simulate_fold(trajectories[eta_t], eta_m)
            d_sim, snaps, error = result.displacement, len(result.snaps), None
        except FoldingCellError as exc:
            d_sim, snaps, error = math.nan, None, str(exc)
        rows.append({'material': name, 'h_m_mm': h_m, 'eta_m': eta_m, 'eta_t': eta_t,
                     'd_measured_mm': d_measured, 'd_simulated_mm': d_sim * 1e3,
                     'overestimate_mm': d_sim * 1e3 - d_measured, 'snaps': snaps,
                     'error': error})
    return rows


# The friction curvatures [1/m] at which every fabric is folded for the single-value
# fit, with 0 (the elastic d): they span the published kinds' 18-73 per m (and the
# low-friction regime where the loop rolls, README). Each has its own eta per fabric
# (``eta_with_friction``), so each costs a free-fold inversion per fabric; the fit
# chooses among them: d is not interpolated between them (README: d(kappa_f)).
FIT_GRID = (10.0, 25.0, 50.0)
_TRAJECTORIES = {}


def _identified_eta(task):
    """(eta, h_m) with friction (a worker's job): ``eta_with_friction`` from Table 1's eta,
    or (NaN, reason) on failure."""
    h_m, kappa_f, eta_guess = task
    try:
        return eta_with_friction(h_m, kappa_f, eta_guess), None
    except FoldingCellError as exc:
        return (math.nan, math.nan), str(exc)


def _frictional_d(task):
    """d [mm] of one frictional simulation (a worker's job), NaN and the reason on failure."""
    eta_t, eta_m, kappa_f = task
    if not math.isfinite(eta_m):
        return math.nan, 'no eta with friction'
    try:
        return simulate_fold(_TRAJECTORIES[eta_t], eta_m, friction=kappa_f).displacement * 1e3, None
    except FoldingCellError as exc:
        return math.nan, str(exc)


def fit_friction(d_of, measured, search):
    """The single ``kappa_f`` of ``search`` that fits the table best (least squares) and the
    leave-one-out errors: per fabric its d at the value fitted to the others minus its
    measured d. ``d_of`` is (fabrics, search) of d [mm], ``measured`` [mm]."""
    residual = d_of - np.asarray(measured, dtype=float)[:, None]

    def best(rows):
        cost = np.nansum(residual[rows] ** 2, axis=0)
        return int(np.argmin(cost))

    everyone = best(np.arange(len(measured)))
    loo = []
    for i in range(len(measured)):
        k = best(np.array([j for j in range(len(measured)) if j != i]))
        loo.append((float(search[k]), float(residual[i, k])))
    return float(search[everyone]), residual[:, everyone], loo


def table_1_with_friction(rows, length=1.0, method='bvp-paper', processes=2, progress=True):
    """Table 1 (``table_1_side_by_side``'s ``rows``) with friction: per fabric its eta
    identified with its friction and d folded with that pair, the band of its kind's
    samples, d at Table 1's eta with the same friction (the identification's share),
    and the single friction value fitted to the table with its leave-one-out errors.

    With friction a fabric's eta comes from its measured h_m and its friction together:
    the eta whose free fold (8) folded with friction ``kappa_f`` has the h_m the elastic
    free fold of Table 1's eta has (``eta_with_friction``; Table 1's eta is the paper's
    reading of the measured h_m, which is printed to 1 mm, and this model's elastic
    h_m of it is within 0.5 mm of the print). Every ``kappa_f`` (published, band, fit)
    has its own eta so. A tqdm progress bar per stage (the inversions, the folds)
    unless ``progress`` is False: the whole takes minutes.
    """
    for eta_t in {row['eta_t'] for row in rows}:
        if eta_t not in _TRAJECTORIES:
            _TRAJECTORIES[eta_t] = plan_trajectory(eta_t, length, method, stability=False)
    frictions = [fabric_friction(row['material']) for row in rows]
    heights = [folded_height(row['eta_m'], length) for row in rows]
    curvatures = []
    for friction in frictions:
        curvatures.append([friction['kappa_f']] + list(friction['band'] or ()) + list(FIT_GRID))
    inversions = sorted({(h, k, row['eta_m']) for h, row, ks in zip(heights, rows, curvatures)
                         for k in ks})
    with multiprocessing.get_context('fork').Pool(processes) as pool:
        identified = dict(zip(inversions, tqdm(pool.imap(_identified_eta, inversions), total=len(inversions),
                                               desc='eta with friction', unit='free fold',
                                               disable=not progress)))
        simulations = []
        for h, row, ks in zip(heights, rows, curvatures):
            simulations += [(row['eta_t'], identified[(h, k, row['eta_m'])][0][0], k) for k in ks]
            simulations.append((row['eta_t'], row['eta_m'], ks[0]))
        results = dict(zip(simulations, tqdm(pool.imap(_frictional_d, simulations), total=len(simulations),
                                             desc='folds with friction', unit='fold', disable=not progress)))
    out, d_grid = [], []
    for row, friction, h, ks in zip(rows, frictions, heights, curvatures):
        (eta_f, h_f), eta_error = identified[(h, ks[0], row['eta_m'])]

        def d_at(kappa_f):
            return results[(row['eta_t'], identified[(h, kappa_f, row['eta_m'])][0][0], kappa_f)]

        d, error = d_at(ks[0])
        band = None
        if friction['band'] is not None:
            ends = [d_at(value)[0] for value in friction['band']]
            band = [float(np.nanmin(ends)), float(np.nanmax(ends))]
        grid = [row['d_simulated_mm']] + [d_at(value)[0] for value in FIT_GRID]
        d_grid.append(grid)
        out.append(dict(row, d_elastic_mm=row['d_simulated_mm'], d_hysteresis_mm=d,
                        d_hysteresis_band_mm=band, hysteresis_minus_measured_mm=d - row['d_measured_mm'],
                        eta_friction=eta_f, h_m_model_mm=h * 1e3, h_m_friction_mm=h_f * 1e3,
                        d_hysteresis_table_eta_mm=results[(row['eta_t'], row['eta_m'], ks[0])][0],
                        kappa_f_per_m=friction['kappa_f'], kappa_f_band_per_m=friction['band'],
                        mu=dimensionless_friction(friction['kappa_f'], eta_f),
                        eta_kes=friction['eta_kes'], friction_kind=friction['kind'],
                        friction_evidence=friction['evidence'], friction_source=friction['source'],
                        friction_note=friction['note'], hysteresis_error=error or eta_error,
                        eta_friction_grid={value: identified[(h, value, row['eta_m'])][0][0]
                                           for value in FIT_GRID},
                        d_fit_grid_mm=dict(zip((0.0,) + FIT_GRID, grid))))
    kappa, residual, loo = fit_friction(np.array(d_grid), [row['d_measured_mm'] for row in rows],
                                        np.array((0.0,) + FIT_GRID))
    for row, r, (k_loo, e_loo) in zip(out, residual, loo):
        row['fit_minus_measured_mm'] = float(r)
        row['loo_kappa_f_per_m'] = k_loo
        row['loo_error_mm'] = e_loo
    fit = {'kappa_f_per_m': kappa, 'rms_mm': float(np.sqrt(np.nanmean(residual ** 2))),
           'loo_rms_mm': float(np.sqrt(np.nanmean(np.array([e for _, e in loo]) ** 2))),
           'grid_per_m': list(FIT_GRID), 'note': 'a fit to Table 1 itself, not a prediction',
           'eta': 'each kappa_f with its own eta per fabric (eta_with_friction)'}
    return out, fit
