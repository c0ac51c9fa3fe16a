"""``paper``: the seed paper's one-degree-of-freedom model (its Eqs. 11 and 13), k_f != k_r allowed.

The paper replaces the pitch equation by a *static* moment balance about the centre of gravity,

    k_f delta_A b = k_r delta_B c           (paper Eq. 10; delta = u - y, the "net displacement"),

so the rear deflection follows the front one, ``delta_B = rho delta_A`` with ``rho = k_f b/(k_r c)``,
and only the body point above the front axle, ``u_A``, has dynamics. With the rigid-body relation
``u_G = (c u_A + b u_B)/L`` (Eq. 8) and vertical Newton ``k_f delta_A + k_r delta_B = -m u_G''``
(Eq. 9), and neglecting the road's acceleration in ``u_G''`` exactly as the paper does,

    M u_A'' + K (u_A - y_A) = 0,      M = m (c + b rho)/L,   K = k_f L / c,      (Eq. 11)
    u_B = rho (u_A - y_A) + y_B.                                                  (Eq. 13)

For k_f = k_r = k this is the paper's Eq. 11, with natural frequency
``omega = L / sqrt(b^2 + c^2) sqrt(k/m)``. No damping and no pitch inertia: the model accepts only
undamped buses and ignores ``pitch_inertia``.
"""

from __future__ import annotations

import math

import casadi as ca

from .common import BodyMotion, RoadInput
from .halfcar import static_sags  # noqa: F401  (the same springs carry the same weight)

name = "paper"
parameters = (
    ("mass", "kg"),
    ("cg_to_front_axle", "m"),
    ("cg_to_rear_axle", "m"),
    ("k_front", "N/m"),
    ("k_rear", "N/m"),
)
states = (("u_front", "m"), ("u_front_rate", "m/s"))
accepts_dampers = False


def mass_and_stiffness(p) -> tuple:
    """``(rho, M, K)`` of Eq. 11: the rear/front deflection ratio, modal mass and stiffness."""
    b, c = p.cg_to_front_axle, p.cg_to_rear_axle
    L = b + c
    rho = p.k_front * b / (p.k_rear * c)
    return rho, p.mass * (c + b * rho) / L, p.k_front * L / c


def equations(X, road: RoadInput, p) -> tuple:
    """Time derivative of ``[u_A, u_A']`` and the motion of both axle points (Eqs. 11, 13)."""
    u, du = X[0], X[1]
    rho, M, K = mass_and_stiffness(p)

    ddu = -K / M * (u - road.y_front)

    motion = BodyMotion(
        z_front=u,
        z_rear=rho * (u - road.y_front) + road.y_rear,
        dz_front=du,
        dz_rear=rho * (du - road.dy_front) + road.dy_rear,
        ddz_front=ddu,
        ddz_rear=rho * (ddu - road.ddy_front) + road.ddy_rear,
    )
    return ca.vertcat(du, ddu), motion


def natural_frequencies(p) -> list:
    """The single mode ``omega^2 = K/M`` of Eq. 11 [Hz], given twice (lower = upper)."""
    _, M, K = mass_and_stiffness(p)
    omega2 = K / M
    f = (ca.sqrt(omega2) if isinstance(omega2, (ca.MX, ca.SX)) else math.sqrt(omega2)) / (2 * math.pi)
    return [f, f]
