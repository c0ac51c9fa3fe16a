"""``paper_consistent``: the paper's Eq. 11 with the forcing its own Eqs. 8–10 and 13 give.

busopt's ``paper`` model solves the *printed* Eq. 11, ``M δ̈_A + K δ_A = −M ÿ_A`` (in the net
displacement δ = u − y; ``M = m (c + bρ)/L``, ``K = k_f L/c``, ``ρ = k_f b/(k_r c)``). Deriving it
from the paper's Eqs. 8–10 and 13 instead (``δ_B = ρ δ_A``, ``u_B = δ_B + y_B``,
``u_G = (c u_A + b u_B)/L``, ``k_f δ_A + k_r δ_B = −m ü_G``) gives the same ``M`` and ``K`` (so the
same ω and resonance speeds) but the forcing ``−m (c ÿ_A + b ÿ_B)/L``: the printed one keeps the
whole of ``ÿ_A`` and drops the road's share of ``ü_G``.

This module is that variant *of* ``busopt.models.paper``: it calls the printed model's equations
and adds the forcing difference ``ÿ_A − m (c ÿ_A + b ÿ_B)/(L M)`` to ``ü_A`` (Eq. 13 for the rear is
unchanged), so there is one copy of the physics. It is registered with busopt's model registry only
while a study crossing runs (:func:`registered`), so that busopt's own model list (the CLI's
"allowed values") never shows it.
"""

from __future__ import annotations

import contextlib
import dataclasses

import casadi as ca

from busopt.models import MODELS, paper, register

__all__ = ["NAME", "registered"]

NAME = "paper_consistent"

name = NAME
parameters = paper.parameters
states = paper.states
accepts_dampers = False
natural_frequencies = paper.natural_frequencies
static_sags = paper.static_sags


def forcing_difference(road, p):
    """Consistent minus printed forcing of Eq. 11 per unit modal mass [m/s²]:
    ``ÿ_A − m (c ÿ_A + b ÿ_B)/(L M)`` (zero only if the road had no acceleration)."""
    b, c = p.cg_to_front_axle, p.cg_to_rear_axle
    _, M, _ = paper.mass_and_stiffness(p)  # the printed model's own modal mass (one copy of it)
    return road.ddy_front - p.mass * (c * road.ddy_front + b * road.ddy_rear) / ((b + c) * M)


def equations(X, road, p) -> tuple:
    """``busopt.models.paper.equations`` with the consistent forcing (Eq. 13 for the rear as printed)."""
    dX, motion = paper.equations(X, road, p)
    rho, _, _ = paper.mass_and_stiffness(p)
    ddu = dX[1] + forcing_difference(road, p)
    motion = dataclasses.replace(motion, ddz_front=ddu, ddz_rear=rho * (ddu - road.ddy_front) + road.ddy_rear)
    return ca.vertcat(dX[0], ddu), motion


@contextlib.contextmanager
def registered():
    """Make ``paper_consistent`` a busopt model name for the duration of a ``with`` block."""
    import sys

    was = MODELS.get(NAME)
    register(sys.modules[__name__])
    try:
        yield NAME
    finally:
        if was is None:
            MODELS.pop(NAME, None)
        else:
            MODELS[NAME] = was
