"""Bending with internal friction: Grosberg's elastic-frictional law at every material point.

A fabric bends elastically and by friction between its yarns (Grosberg; Lahey &
Heppler, J. Appl. Mech. 71, 2004). Per unit width::

    M = B k + M_f,    |M_f| <= M0,    M_f = M0 sign(dk/dt) while the yarns slip     (H1)

two parallel lines of slope ``B`` a loop of height ``2 M0`` apart: the Kawabata
KES-FB2 pure-bending test reads ``B`` from the slope and ``2HB = 2 M0`` from the
width. The friction is rate-independent (Coulomb) and path-dependent: every
material point carries its own state, the curvature at which its yarns last
slipped.

Scaled as the model (moments per weight per area ``rho_A g``, DESIGN.md section 4):
``M / (rho_A g) = k / eta + m_f`` with ``|m_f| <= m0``, ``m0 = M0 / (rho_A g) [m^2]
= kappa_f / eta``, ``kappa_f = M0 / B [1/m]`` the friction curvature (the
curvature a bend keeps when its moment is released, ``2HB / (2B)`` in KES terms).
Its dimensionless form, next to ``eta l^3``, is the friction curvature in bending
lengths ``c = eta^(-1/3)``::

    mu = kappa_f c = M0 / (rho_A g c^2) = m0 eta^(2/3)                            (H2)

the frictional moment over the elastic moment at the curvature ``1 / c`` of a
fold's loop (equally, over the moment of the weight of a bending length about
its end): ``mu << 1`` is the ideal elastic strip, ``mu ~ 1`` a fold's loop held
as much by friction as by elasticity.

Discretised at the interior nodes (turning angle ``phi_i ~ k_i hbar_i``,
``strip_energy``), each node is a Jenkins element, a slider of threshold ``m0``
in series with a stick spring ``K_i = STICK_STIFFNESS / (eta hbar_i)``, in
parallel with the elastic bending; its state is the slip angle ``phi_s,i``. A
fold is a sequence of incremental problems along the path, each (with the
previous slip fixed)::

    z_(k+1) = argmin  E(z) + sum_i psi_i(phi_i(z) - phi_s,i) [+ |z - z_k|_G^2 / (2 tau)]   (H3)

    psi_i(x) = min_q [K_i (x - q)^2 / 2 + m0 |q|]
             = K_i x^2 / 2              for |x| <= x_c,i = m0 / K_i    (stick)
             = m0 |x| - m0 x_c,i / 2    beyond                         (slip)

``psi_i`` is the Moreau envelope of the dissipation potential ``m0 |dphi|`` of (H1):
as ``K -> infinity`` (H3) is the incremental energy minimisation of Grosberg's
law, ``E + sum_i m0 |phi_i - phi_i,prev|``, which has no derivative at the stick
the strip rests in; with the stick spring it is once differentiable (its
Hessian ``K_i`` sticking, 0 slipping) and Newton solves it on the banded KKT
system of the elastic energy (``strip_energy.factorize_kkt``, ``bending_extra``).
After the step the return map per node,

    phi_s,i <- phi_i - clip(phi_i - phi_s,i, -x_c,i, x_c,i)                       (H4)

moves the slip; the step dissipates ``D = m0 sum_i |d phi_s,i| >= 0`` and keeps
``S = sum_i K_i clip(.)^2 / 2`` in the stick springs, so that ``psi = S + D`` at the
step's end: with the gripper held a step lowers ``E + S`` by at least ``D``.
The clamp's half cell at a held end bends elastically only.
"""

from dataclasses import dataclass

import numpy as np

from folding_planner.strip.model import validate_in_range

# The stick spring of a node over its elastic bending stiffness, K_i eta hbar_i. A
# reversal sticks until the curvature has moved by kappa_f / STICK_STIFFNESS (Grosberg's
# law is the limit of an infinite one): d moved by 0.08 mm from 20 to 40 (Table 1's
# denim, 40 per m), by 1 mm from 10 to 20 and 3.8 mm from 5 to 10, so 20 is in the
# converged range; stiffer ones lengthen Newton's solves across the kinks of psi'.
STICK_STIFFNESS = 20.0
# The relative width of the stick range's edge that counts as slipping (``stiffness``):
# far above the round-off of the return map (1e-16), far below any step's turn.
SLIP_EDGE = 1e-9
# 1 gf [N]: KES-FB2 reports B in gf cm^2 / cm and 2HB in gf cm / cm.
# [1/m] The largest friction curvature accepted: Table 1's kinds have 18-73 per m
# (fabrics_kes.yaml); four times the stiffest is past any woven fabric, and a fold
# with it is held by friction alone.
FRICTION_MAX = 200.0


def validate_friction(kappa_f, name='friction'):
    """``kappa_f`` [1/m] as float, or ``InvalidInputError`` naming ``[0, FRICTION_MAX]``."""
    return validate_in_range(kappa_f, name, 0.0, FRICTION_MAX, '1/m')


GRAM_FORCE = 9.80665e-3
STANDARD_GRAVITY = 9.80665


@dataclass(frozen=True)
class BendingFriction:
    """The frictional part of the bending law (H1) of a strip of ``eta`` [1/m^3] on
    mesh ``s``: ``m0`` [m^2] (``M0 / (rho_A g)``) and the stick spring per interior node."""
    m0: float
    eta: float
    s: np.ndarray

    @property
    def hbar(self):
        h = np.diff(self.s)
        return 0.5 * (h[:-1] + h[1:])

    @property
    def stick(self):
        """``K_i`` per interior node [m^2 per rad^2]."""
        return STICK_STIFFNESS / (self.eta * self.hbar)

    @property
    def stick_range(self):
        """``x_c,i = m0 / K_i``: the turning angle a node takes before its yarns slip."""
        return self.m0 / self.stick

    def moment(self, phi, slip):
        """``m_f = psi'(phi - phi_s)`` per interior node [m^2]: the frictional moment."""
        return self.stick * np.clip(phi - slip, -self.stick_range, self.stick_range)

    def stiffness(self, phi, slip):
        """``psi''(phi - phi_s)``: ``K_i`` where the node sticks, 0 where it slips.

        A node that slipped in the last step sits at ``|phi - phi_s| = x_c`` after its
        return map (H4), to round-off: it counts as slipping (``SLIP_EDGE``), the
        tangent of a bend that goes on in the same direction. Counted as sticking
        (``K``), each Newton step of a fall underestimated the slipping nodes' turn
        by the stick spring's factor and the flow crept by ~1 um per step without
        reaching rest (the snap of denim at kappa_f = 0.25-3.5 per m on the 1e5
        trajectory); a node that unloads is inside the range after one iteration.
        """
        return np.where(np.abs(phi - slip) < (1.0 - SLIP_EDGE) * self.stick_range,
                        self.stick, 0.0)

    def potential(self, phi, slip):
        """``sum_i psi_i(phi_i - phi_s,i)`` [m^2] (H3)."""
        x = np.abs(phi - slip)
        xc = self.stick_range
        return float(np.sum(np.where(x <= xc, 0.5 * self.stick * x ** 2,
                                     self.m0 * x - 0.5 * self.m0 * xc)))

    def stored(self, phi, slip):
        """``S``: the energy in the stick springs at ``phi`` with the slip ``slip`` [m^2]."""
        x = np.clip(phi - slip, -self.stick_range, self.stick_range)
        return float(np.sum(0.5 * self.stick * x ** 2))

    def return_map(self, phi, slip):
        """(H4): the slip after a step that ended at turning angles ``phi``, and the
        step's dissipation ``m0 sum |d phi_s|`` [m^2]."""
        new = phi - np.clip(phi - slip, -self.stick_range, self.stick_range)
        return new, float(self.m0 * np.sum(np.abs(new - slip)))


def friction_curvature(B, two_HB):
    """``kappa_f = M0 / B`` [1/m] from KES-FB2's ``B`` [gf cm^2 / cm] and ``2HB``
    [gf cm / cm]: ``M0 = 2HB / 2`` (H1), the ratio in 1/cm times 100."""
    return 100.0 * 0.5 * two_HB / B


def kes_eta(B, weight):
    """``eta = rho_A g / B`` [1/m^3] from KES's ``B`` [gf cm^2 / cm] and the weight per
    area ``weight`` [mg / cm^2] (``B`` times 9.80665e-5 is N m, ``W`` times 1e-2 kg/m^2)."""
    return weight * 1e-2 * STANDARD_GRAVITY / (B * GRAM_FORCE * 1e-2)


def dimensionless_friction(kappa_f, eta):
    """``mu = kappa_f eta^(-1/3)`` (H2)."""
    return kappa_f * eta ** (-1.0 / 3.0)


def friction_moment(kappa_f, eta):
    """``m0 = kappa_f / eta`` [m^2]: the frictional moment per weight per area."""
    return kappa_f / eta
