"""Which trajectory folds Table 1's fabrics best, their friction included (issue 23, item 6).

Each fabric of Table 1 is the pair ``(eta_f, kappa_f)`` that Table 1 with friction
folds (``displacement_map.table_1_with_friction``): ``kappa_f`` its kind's published
KES value (``fabric_kinds``), ``eta_f`` the eta whose free fold with that friction
has the h_m of Table 1's eta (``folded_state.eta_with_friction``). It is folded by
eq. (9) with friction (``simulation.simulate_fold(..., friction)``) along each of
``TRAJECTORIES``, the trajectory a cell could run for it:

* ``bvp-paper`` and ``bvp`` for Table 1's eta_t (the category the paper put it in:
  what its robot ran, and the product's trajectory for the same category);
* ``linear`` and ``circular`` (the material-independent baselines);
* ``bvp`` for the fabric's elastic estimate ``eta_m`` (what h_m alone gives the
  product: its own trajectory);
* ``bvp`` designed with friction for ``(eta_f, kappa_f)`` (what h_m and the fabric
  kind give: ``trajectories.stable_bvp_trajectory(..., friction=)``, its touch shot
  folding that pair onto the fixed edge).

Beside each frictional fold, the ideal elastic strip of ``eta_m`` along the same
trajectory, with both folds' snaps: a state friction holds where the elastic
strip fell shows as fewer snaps.
"""

import math
import multiprocessing

from tqdm import tqdm

from folding_common.errors import FoldingCellError
from folding_planner.displacement_map import TABLE_1
from folding_planner.fabric_kinds import fabric_friction
from folding_planner.simulation import simulate_fold
from folding_planner.strip.folded_state import eta_with_friction, folded_height
from folding_planner.trajectories import plan_trajectory

# (label, method, which eta the trajectory is planned for, designed with the friction)
TRAJECTORIES = (('bvp-paper eta_t', 'bvp-paper', 'eta_t', False),
                ('bvp eta_t', 'bvp', 'eta_t', False),
                ('linear', 'linear', 'eta_t', False),
                ('circular', 'circular', 'eta_t', False),
                ('bvp eta_m', 'bvp', 'eta_m', False),
                ('bvp eta_f with friction', 'bvp', 'eta_f', True))


def _fabric(entry):
    """A worker's job: ``(name, eta_m, eta_t, measured d [mm], kappa_f, eta_f)``, eta_f
    NaN where the inversion fails."""
    name, _, eta_m, eta_t, measured = entry
    kappa_f = fabric_friction(name)['kappa_f']
    try:
        eta_f, _ = eta_with_friction(folded_height(eta_m, 1.0), kappa_f, eta_m)
    except FoldingCellError:
        eta_f = math.nan
    return name, eta_m, eta_t, measured, kappa_f, eta_f


def _plan(task):
    """A worker's job: the trajectory of ``(method, eta, friction)``, or the reason it failed."""
    method, eta, friction = task
    try:
        return plan_trajectory(eta, 1.0, method, stability=False, friction=friction), None
    except FoldingCellError as exc:
        return None, str(exc)


def _fold(task):
    """A worker's job: ``(d [mm], snaps)`` of one fold, NaN and the reason on failure."""
    trajectory, eta, friction = task
    if trajectory is None or not math.isfinite(eta):
        return math.nan, None, 'no trajectory or no eta'
    try:
        result = simulate_fold(trajectory, eta, friction)
        return result.displacement * 1e3, len(result.snaps), None
    except FoldingCellError as exc:
        return math.nan, None, str(exc)


def plan_for(fabric, how):
    """``(method, eta, friction)`` of trajectory ``how`` (a ``TRAJECTORIES`` entry) for
    ``fabric`` (``_fabric``'s tuple); the baselines' eta is only recorded."""
    _, eta_m, eta_t, _, kappa_f, eta_f = fabric
    _, method, which, with_friction = how
    eta = {'eta_t': eta_t, 'eta_m': eta_m, 'eta_f': eta_f}[which]
    return method, eta, kappa_f if with_friction else 0.0


def compare_trajectories(processes=2, progress=True):
    """Per Table 1 fabric (l = 1 m), per trajectory of ``TRAJECTORIES``: d [mm] and snaps
    of the fabric ``(eta_f, kappa_f)`` and of the elastic strip ``eta_m``, with the
    measured d; a tqdm bar per stage unless ``progress`` is False (minutes)."""
    with multiprocessing.get_context('fork').Pool(processes) as pool:
        fabrics = list(tqdm(pool.imap(_fabric, TABLE_1), total=len(TABLE_1), desc='eta with friction',
                            unit='fabric', disable=not progress))
        plans = sorted({plan_for(fabric, how) for fabric in fabrics for how in TRAJECTORIES
                        if math.isfinite(plan_for(fabric, how)[1])})
        planned = dict(zip(plans, tqdm(pool.imap(_plan, plans), total=len(plans), desc='trajectories',
                                       unit='trajectory', disable=not progress)))
        folds = []
        for fabric in fabrics:
            _, eta_m, _, _, kappa_f, eta_f = fabric
            for how in TRAJECTORIES:
                trajectory = planned.get(plan_for(fabric, how), (None, 'no eta with friction'))[0]
                folds += [(trajectory, eta_f, kappa_f), (trajectory, eta_m, 0.0)]
        folded = list(tqdm(pool.imap(_fold, folds), total=len(folds), desc='folds', unit='fold',
                           disable=not progress))
    rows, k = [], 0
    for fabric in fabrics:
        name, eta_m, eta_t, measured, kappa_f, eta_f = fabric
        row = {'material': name, 'eta_m': eta_m, 'eta_t': eta_t, 'd_measured_mm': measured,
               'kappa_f_per_m': kappa_f, 'eta_friction': eta_f, 'trajectories': {}}
        for how in TRAJECTORIES:
            (d, snaps, error), (d_elastic, snaps_elastic, error_elastic) = folded[k:k + 2]
            k += 2
            plan_error = planned.get(plan_for(fabric, how), (None, None))[1]
            row['trajectories'][how[0]] = {
                'eta_planned': plan_for(fabric, how)[1], 'd_mm': d, 'snaps': snaps,
                'd_elastic_mm': d_elastic, 'snaps_elastic': snaps_elastic,
                'error': plan_error or error or error_elastic}
        rows.append(row)
    return rows


def summary(rows, bound=3.0):
    """Per trajectory: how many fabrics land within ``bound`` mm of the fixed edge, the
    rms and worst |d| [mm], and the snaps of the fabrics and of the elastic strips."""
    out = {}
    for label, *_ in TRAJECTORIES:
        values = [row['trajectories'][label] for row in rows]
        d = [v['d_mm'] for v in values if math.isfinite(v['d_mm'])]
        out[label] = {
            'within_bound': sum(1 for x in d if abs(x) <= bound), 'folded': len(d),
            'rms_mm': math.sqrt(sum(x * x for x in d) / len(d)) if d else math.nan,
            'worst_mm': max((abs(x) for x in d), default=math.nan),
            'snaps': sum(v['snaps'] or 0 for v in values),
            'snaps_elastic': sum(v['snaps_elastic'] or 0 for v in values)}
    return out
