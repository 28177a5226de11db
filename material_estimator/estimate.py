"""The estimator's answer: eta_m, its range, and the trajectory to fold it with.

Every reading the model can produce gets an estimate. The category is the one
covering the material (``CategorySet.covering``), folded with the category's
trajectory. A material no category covers (stiffer or more pliable than the
categories, which are a choice of trajectories for some fabrics, not the
model's range) is folded with a trajectory of its own: ``category`` is empty,
``note`` says why, and ``eta_t`` is the pliable (large-eta) end of the
estimate's range, the rule the categories follow (a trajectory for a larger
eta than the material's gives the smaller displacement, Sect. 4.1), so the
planner plans it on demand and keeps it in its library.

With a fabric kind a free fold estimate also carries eta with the kind's published
internal friction and its range (``friction_estimate``, ``with_friction``). The
category and ``eta_t`` still follow the elastic ``eta_m``: the trajectories and
categories are designed on the elastic model, and which trajectory folds a
frictional fabric best is not measured yet (issue 23).
"""

import math
from dataclasses import asdict, dataclass, replace

from folding_common.errors import InvalidInputError
from material_estimator.cantilever_reading import (
    DEFAULT_ANGLE_UNCERTAINTY, DEFAULT_OVERHANG_UNCERTAINTY, estimate_from_cantilever)
from folding_workcell.categories import load_default_categories
from material_estimator.free_fold import DEFAULT_UNCERTAINTY, estimate_from_height
from material_estimator.friction_estimate import estimate_with_friction


@dataclass(frozen=True)
class MaterialEstimate:
    method: str
    h_m: float
    length: float
    eta_m: float
    eta_m_min: float
    eta_m_max: float
    bending_length: float
    category: str
    eta_t: float
    eta_peirce: float = math.nan
    uncertainty: float = math.nan
    angle: float = math.nan
    angle_uncertainty: float = math.nan
    overhang_uncertainty: float = math.nan
    note: str = ''
    friction_kind: str = ''
    friction_curvature: float = math.nan
    friction_curvature_min: float = math.nan
    friction_curvature_max: float = math.nan
    eta_m_friction: float = math.nan
    eta_m_friction_min: float = math.nan
    eta_m_friction_max: float = math.nan
    friction_source: str = ''

    def as_dict(self):
        return asdict(self)


def fold_target(categories, eta_m, eta_m_min, eta_m_max):
    """``(category name, eta_t, note)`` of a material estimated as ``eta_m`` in
    ``[eta_m_min, eta_m_max]`` (module docstring)."""
    category = categories.covering(eta_m, eta_m_min, eta_m_max)
    if category is not None:
        return category.name, category.eta_t, ''
    note = (f'{categories.outside_note(eta_m)}: folded with a trajectory of its own, eta_t = '
            f'{eta_m_max:.3g} 1/m^3 (the pliable end of the estimate\'s range)')
    return '', eta_m_max, note


def estimate_material(h_m, length=1.0, uncertainty=DEFAULT_UNCERTAINTY, categories=None):
    """Free fold test -> eta_m range -> trajectory at the pliable end (Sect. 4.4)."""
    categories = categories or load_default_categories()
    found = estimate_from_height(h_m, length, uncertainty)
    category, eta_t, note = fold_target(categories, found.eta_m, found.eta_m_min, found.eta_m_max)
    return MaterialEstimate(
        method='free_fold', h_m=h_m, length=length, eta_m=found.eta_m,
        eta_m_min=found.eta_m_min, eta_m_max=found.eta_m_max,
        bending_length=found.eta_m ** (-1.0 / 3.0), category=category, eta_t=eta_t,
        uncertainty=uncertainty, note=note)


def with_friction(estimate, kind, progress=None):
    """The free fold ``estimate`` with eta under the published friction of the fabric
    ``kind`` (``friction_estimate.estimate_with_friction``) in its friction fields."""
    if estimate.method != 'free_fold':
        raise InvalidInputError('eta with friction is estimated from a free fold reading (h_m), '
                                f'not from a {estimate.method} test')
    found = estimate_with_friction(estimate, kind, progress)
    return replace(estimate, friction_kind=found.kind, friction_curvature=found.kappa_f,
                   friction_curvature_min=found.kappa_f_min, friction_curvature_max=found.kappa_f_max,
                   eta_m_friction=found.eta, eta_m_friction_min=found.eta_min,
                   eta_m_friction_max=found.eta_max, friction_source=found.source)


def estimate_material_cantilever(overhang, angle, angle_uncertainty=DEFAULT_ANGLE_UNCERTAINTY,
                                 overhang_uncertainty=DEFAULT_OVERHANG_UNCERTAINTY,
                                 categories=None):
    """Cantilever test -> eta_m and its range (exact elastica) -> trajectory."""
    categories = categories or load_default_categories()
    found = estimate_from_cantilever(overhang, angle, angle_uncertainty, overhang_uncertainty)
    category, eta_t, note = fold_target(categories, found.eta_m, found.eta_m_min, found.eta_m_max)
    return MaterialEstimate(
        method='cantilever', h_m=math.nan, length=overhang, eta_m=found.eta_m,
        eta_m_min=found.eta_m_min, eta_m_max=found.eta_m_max,
        bending_length=found.eta_m ** (-1.0 / 3.0), category=category, eta_t=eta_t,
        eta_peirce=found.eta_peirce, angle=angle, angle_uncertainty=angle_uncertainty,
        overhang_uncertainty=overhang_uncertainty, note=note)
