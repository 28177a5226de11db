"""Free fold test with internal friction: h_m and a fabric kind's published friction -> eta.

With friction in the bending law (H1, ``folding_planner.strip.hysteresis``) the free
fold (8) depends on two numbers of the material, ``h_m = h(eta, kappa_f)``
(``folded_state.frictional_fold``, the fold followed as incremental problems).
Friction holds the fold's loop open while the strip is laid down, so at a given
eta the height grows with ``kappa_f``; at a given ``kappa_f`` it falls with eta, as
the elastic one does (``h ~ eta^(-1/3)``). One reading is one equation in two
unknowns:

* it tells eta once ``kappa_f`` is known (``folded_state.eta_with_friction``), and
  for every ``kappa_f`` the eta that folds to it: a curve of pairs;
* it cannot tell ``kappa_f``. Every friction fits the reading with an eta of its
  own, and the more friction the more pliable that eta (Table 1's kinds: 3-47 %
  above the elastic estimate, planner README); the elastic estimate
  (``kappa_f = 0``) is the stiffest material the reading allows.

So ``kappa_f`` comes from outside the reading: the fabric kind's published KES
value (``folding_planner.fabric_kinds``, ``2HB / (2 B)``), its range the band of
the kind's published samples. With eta falling in h and rising in ``kappa_f``, the
box of readings ``[h_m - u, h_m + u]`` times the band ``[kappa_lo, kappa_hi]`` has
its extremes at two corners:

    eta_min = eta(h_m + u, kappa_lo),    eta_max = eta(h_m - u, kappa_hi).

The central inversion starts from the elastic estimate; each corner's from the
central eta moved as the elastic estimate moves between the two heights, the
elastic curve standing in for the frictional one's slope (the secant's first
guess; Table 1's denim, 22 mm: 10 free folds for the three, 21 s on an idle core). A second
reading that would tell ``kappa_f`` apart, the cantilever pushed out and drawn
back (its two angles differ by the hysteresis band, ``test_hysteresis``), is not
built (README).
"""

from dataclasses import dataclass

from folding_planner.fabric_kinds import kind_friction
from folding_planner.strip.folded_state import eta_with_friction


@dataclass(frozen=True)
class FrictionEstimate:
    """eta [1/m^3] with the friction ``kappa_f`` [1/m] of a fabric ``kind``, and the
    range over the reading's uncertainty and the kind's published band."""
    kind: str
    kappa_f: float
    kappa_f_min: float
    kappa_f_max: float
    eta: float
    eta_min: float
    eta_max: float
    source: str


def estimate_with_friction(found, kind, progress=None):
    """``FrictionEstimate`` of an elastic free fold estimate ``found`` (its ``h_m``,
    ``uncertainty``, ``length`` and ``eta_m`` range: ``free_fold.FreeFoldEstimate``
    or ``estimate.MaterialEstimate``) with the published friction of ``kind``
    (module docstring). ``progress(done, total)`` after each inversion. Raises
    ``InvalidInputError`` for a kind without values, ``SolverError`` where an
    inversion does not converge."""
    friction = kind_friction(kind)
    kappa_f = friction['kappa_f']
    low, high = friction['band'] or (kappa_f, kappa_f)
    corners = ((found.h_m, kappa_f, found.eta_m),
               (found.h_m + found.uncertainty, low, found.eta_m_min),
               (found.h_m - found.uncertainty, high, found.eta_m_max))
    etas, solved = [], {}
    for done, (h_m, kappa, elastic) in enumerate(corners, start=1):
        # without an uncertainty or a band, corners coincide
        if (h_m, kappa) not in solved:
            guess = elastic if not etas else etas[0] * elastic / found.eta_m
            solved[h_m, kappa] = eta_with_friction(h_m, kappa, guess, found.length)[0]
        etas.append(solved[h_m, kappa])
        if progress is not None:
            progress(done, len(corners))
    return FrictionEstimate(kind=kind, kappa_f=kappa_f, kappa_f_min=low, kappa_f_max=high,
                            eta=etas[0], eta_min=etas[1], eta_max=etas[2],
                            source=f'{friction["source"]} ({friction["kind_evidence"]})')
