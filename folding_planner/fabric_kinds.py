"""Published KES-FB2 bending data of Table 1's fabric kinds (``fabrics_kes.yaml``): each
kind's friction curvature ``kappa_f = 2HB / (2B)`` (law H1, ``strip.hysteresis``), the
band of its published samples, and the kind that stands in for each Table 1 fabric."""

from functools import lru_cache
from pathlib import Path

import yaml

from folding_common.errors import InvalidInputError
from folding_planner.strip.hysteresis import friction_curvature, kes_eta

# Table 1's fabric kinds in KES-FB2 terms, each value with its source.
FABRICS_FILE = Path(__file__).with_name('fabrics_kes.yaml')


@lru_cache(maxsize=1)
def fabrics_data():
    """``fabrics_kes.yaml`` as read."""
    return yaml.safe_load(FABRICS_FILE.read_text())


def kind_names(fabrics=None):
    """The fabric kinds with published values."""
    return tuple((fabrics_data() if fabrics is None else fabrics)['kinds'])


def kind_friction(kind_name, fabrics=None):
    """A kind's friction: ``kappa_f`` [1/m] of its main source, the band of its samples
    (None where it has one sample), eta from KES (``W g / B``), evidence and source.
    Raises ``InvalidInputError`` naming the kinds for one that has no values."""
    data = fabrics_data() if fabrics is None else fabrics
    if kind_name not in data['kinds']:
        raise InvalidInputError(f'no published KES values for the fabric kind "{kind_name}" '
                                f'(kinds: {", ".join(kind_names(data))})')
    kind = data['kinds'][kind_name]
    curvatures = [friction_curvature(B, two_HB) for B, two_HB in kind['samples']]
    return {'kind': kind_name, 'kind_evidence': kind['evidence'], 'source': kind['source'],
            'kappa_f': friction_curvature(kind['B'], kind['two_HB']),
            'band': (min(curvatures), max(curvatures)) if len(curvatures) > 1 else None,
            'eta_kes': kes_eta(kind['B'], kind['W'])}


def fabric_friction(name, fabrics=None):
    """A Table 1 fabric's friction: that of the kind whose values are used
    (``kind_friction``), with the fabric's own evidence and note."""
    data = fabrics_data() if fabrics is None else fabrics
    entry = data['fabrics'][name]
    return {**kind_friction(entry['kind'], data), 'evidence': entry['evidence'],
            'note': entry.get('note')}
