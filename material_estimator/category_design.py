"""Category design: the fewest trajectories that fold every material of a range
within a displacement bound (generalising paper Sect. 4.4).

Sect. 4.1 finds that a trajectory planned for eta_t folds materials with
eta_m < eta_t (stiffer ones) with a displacement that grows as eta_m moves away
from eta_t, while materials with eta_m > eta_t fare worse. So every category is
folded by the trajectory at its pliable end, and the categories are laid
greedily from the pliable end of the range ``[eta_min, eta_max]`` down:

1. ``eta_t = eta_max``; plan its trajectory (``method``, the ``bvp`` one with a
   stability margin by default).
2. An estimate may be off toward pliable: the materials up to
   ``pliable_error`` eta_t (Table 1's estimates are 10 % apart) must fold within
   the bound too, or no category can start here (a clear error).
3. Walk the materials of a log-spaced grid (``per_decade`` per decade) from
   eta_t towards stiffer ones, simulating each fold (eq. 9), until
   ``|d| > max_displacement``; the last material that passed, ``g``, closes the
   category ``(g, eta_t]``.
4. ``eta_t = g`` starts the next category; stop once a category reaches
   ``eta_min``.

Greedy covering from one end is optimal for intervals anchored at their
pliable end: no choice of eta_t can reach further than the one at the end of
the uncovered range. Every material the result claims is checked on the grid,
and each simulation's snaps are kept (``CheckedMaterial.snaps``): a category's
snap-free range is reported next to its displacement.
"""

import math
from dataclasses import dataclass

import numpy as np

from folding_common.errors import InvalidInputError
from folding_planner.simulation import simulate_fold
from folding_planner.strip import model
from folding_planner.trajectories import plan_trajectory
from folding_workcell.categories import Category, CategorySet


@dataclass(frozen=True)
class CheckedMaterial:
    eta_m: float
    eta_t: float
    displacement: float
    accepted: bool
    snaps: int = 0


def snap_free_range(checked, eta_t):
    """``(low, high)``: the contiguous run of checked materials through ``eta_t``'s own
    (nearest) that fold ``eta_t``'s trajectory without a snap, or None if that one snaps."""
    mine = sorted((c for c in checked if c.eta_t == eta_t), key=lambda c: c.eta_m)
    if not mine:
        return None
    j = min(range(len(mine)), key=lambda i: abs(math.log(mine[i].eta_m / eta_t)))
    if mine[j].snaps:
        return None
    low, high = j, j
    while low > 0 and not mine[low - 1].snaps:
        low -= 1
    while high < len(mine) - 1 and not mine[high + 1].snaps:
        high += 1
    return mine[low].eta_m, mine[high].eta_m


def material_grid(eta_min, eta_max, per_decade):
    """Log-spaced materials from eta_max down to eta_min (both included)."""
    count = max(2, int(math.ceil(math.log10(eta_max / eta_min) * per_decade)) + 1)
    grid = np.logspace(math.log10(eta_max), math.log10(eta_min), count)
    # The range's own ends exactly, not their round trip through log10.
    grid[0], grid[-1] = eta_max, eta_min
    return grid


# The largest estimate error toward pliable a category must fold within its bound.
PLIABLE_ERROR = 1.1


def design_categories(eta_min, eta_max, max_displacement, length=1.0, method='bvp',
                      per_decade=20, progress=None, pliable_error=PLIABLE_ERROR):
    """Categories covering ``[eta_min, eta_max]`` with ``|d| <= max_displacement``, each
    also for materials up to ``pliable_error`` times its eta_t (module docstring).

    Returns the :class:`CategorySet` and every simulated :class:`CheckedMaterial`
    (eta_t's own material and the pliable ones included). ``progress(done, total)``
    is called after each simulation.
    """
    eta_min = model.validate_eta(eta_min, 'eta_min')
    eta_max = model.validate_eta(eta_max, 'eta_max')
    if not eta_min < eta_max:
        raise InvalidInputError('eta_min must be below eta_max')
    if not math.isfinite(max_displacement) or max_displacement <= 0:
        raise InvalidInputError(f'max displacement must be positive [m] (got {max_displacement})')
    if not math.isfinite(pliable_error) or pliable_error < 1.0:
        raise InvalidInputError(f'pliable error must be a factor >= 1 (got {pliable_error})')
    grid = material_grid(eta_min, eta_max, per_decade)
    checked, categories = [], []
    start = 0

    def check(trajectory, eta_t, eta_m):
        result = simulate_fold(trajectory, eta_m)
        d = float(result.displacement)
        checked.append(CheckedMaterial(eta_m, eta_t, d, abs(d) <= max_displacement,
                                       len(result.snaps)))
        if progress is not None:
            progress(len(checked), len(grid))
        return checked[-1]

    while True:
        eta_t = float(grid[start])
        trajectory = plan_trajectory(eta_t, length, method, stability=False)
        pliable = [eta for eta in material_grid(eta_t, min(pliable_error * eta_t, model.ETA_MAX),
                                                per_decade)[:-1] if eta > eta_t]
        for eta_m in [eta_t] + pliable:
            if not check(trajectory, eta_t, float(eta_m)).accepted:
                raise InvalidInputError(
                    f'the trajectory for eta_t = {eta_t:.3g} misses {max_displacement * 1e3:g} mm '
                    f'for eta_m = {eta_m:.3g} (an estimate {eta_m / eta_t - 1:.0%} toward '
                    f'pliable: d = {checked[-1].displacement * 1e3:+.1f} mm); allow a larger '
                    f'displacement or a smaller pliable error')
        last_good = start
        for index in range(start + 1, len(grid)):
            if not check(trajectory, eta_t, float(grid[index])).accepted:
                break
            last_good = index
        if last_good == start and start + 1 < len(grid):
            raise InvalidInputError(
                f'the trajectory for eta_t = {eta_t:.3g} misses {max_displacement * 1e3:g} mm already '
                f'for its neighbour eta_m = {grid[start + 1]:.3g}; refine the grid (per_decade) '
                f'or allow a larger displacement')
        reached_end = last_good == len(grid) - 1
        low = eta_min if reached_end else float(grid[last_good])
        categories.append(Category(name=f'c{len(categories) + 1}', eta_t=eta_t,
                                   eta_min=low, eta_max=eta_t))
        if reached_end:
            break
        start = last_good
    design = CategorySet(tuple(categories), float(length),
                         source=f'designed: |d| <= {max_displacement * 1e3:g} mm over '
                                f'[{eta_min:.3g}, {eta_max:.3g}] and up to {pliable_error:g} '
                                f'eta_t, {method}, {per_decade}/decade')
    return design, checked


def check_categories(design, method='bvp', per_decade=20, pliable_error=PLIABLE_ERROR,
                     progress=None, friction=0.0, design_friction=0.0):
    """Every category of a :class:`CategorySet` folded as designed: its trajectory (for its
    eta_t, ``method``) simulated for the materials of its range on the grid and up to
    ``pliable_error`` times its eta_t. Returns the :class:`CheckedMaterial` list
    (``accepted`` True: no bound is asked of a check).

    ``friction`` (kappa_f [1/m], ``folding_planner.strip.hysteresis``): the materials are
    fabrics with that internal friction, each eta their own (the eta a fold needs, not an
    elastic reading of h_m); ``design_friction``: the categories' ``bvp`` trajectories
    designed for eta_t with that friction (``plan_trajectory(..., friction=)``)."""
    checked = []
    for category in design.categories:
        trajectory = plan_trajectory(category.eta_t, design.length, method, stability=False,
                                     friction=design_friction)
        materials = list(material_grid(category.eta_t,
                                       min(pliable_error * category.eta_t, model.ETA_MAX),
                                       per_decade)[:-1])
        materials += list(material_grid(category.eta_min, category.eta_max, per_decade))
        for eta_m in materials:
            result = simulate_fold(trajectory, float(eta_m), friction)
            checked.append(CheckedMaterial(float(eta_m), category.eta_t,
                                           float(result.displacement), True, len(result.snaps)))
            if progress is not None:
                progress(len(checked), len(materials) * len(design.categories))
    return checked
