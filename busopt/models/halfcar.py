"""``halfcar``: heave and pitch of the sprung body on a spring and a damper per axle.

Side view, bus driving to the left, displacements positive up, pitch positive nose-up::

                 z_A = z + b theta         z (heave of G)         z_B = z - c theta
                        |                        |                        |
        ===============A================G=======================B==========  rigid body,
                       |<------ b ------>|<--------- c ---------->|           mass m, inertia I
                   k_f [/] ||| c_f                         k_r [/] ||| c_r
                       |                                          |
        ______________(O)_____ y_A = y(x) ______________________(O)_____ y_B = y(x - L) ___
                       x (front wheel travel)                     x - L

Suspension deflections (the paper's "net displacement") are ``delta_A = z_A - y_A`` and
``delta_B = z_B - y_B``. The forces of the suspension on the body are

    F_A = -k_f delta_A - c_f d(delta_A)/dt,      F_B = -k_r delta_B - c_r d(delta_B)/dt,

and Newton-Euler for the body, about its centre of gravity, gives

    m z''     = F_A + F_B,
    I theta'' = b F_A - c F_B.

Gravity is balanced by the static spring forces and drops out (displacements are measured from
static equilibrium on the flat road). Small pitch angles.
"""

from __future__ import annotations

import math

import casadi as ca

from ..loads import GRAVITY
from .common import BodyMotion, RoadInput

name = "halfcar"
parameters = (
    ("mass", "kg"),
    ("pitch_inertia", "kg m^2"),
    ("cg_to_front_axle", "m"),
    ("cg_to_rear_axle", "m"),
    ("k_front", "N/m"),
    ("k_rear", "N/m"),
    ("c_front", "N s/m"),
    ("c_rear", "N s/m"),
)
states = (("heave", "m"), ("pitch", "rad"), ("heave_rate", "m/s"), ("pitch_rate", "rad/s"))
accepts_dampers = True


def equations(X, road: RoadInput, p) -> tuple:
    """Time derivative of the state and the motion of the two axle points.

    Parameters
    ----------
    X : casadi.SX
        State ``[z, theta, z', theta']`` [m, rad, m/s, rad/s].
    road : RoadInput
        Road height and its time derivatives under each wheel [m, m/s, m/s^2].
    p : namespace
        Symbolic bus parameters by field name (SI units, :data:`parameters`).

    Returns
    -------
    (dX/dt, BodyMotion)
    """
    b, c = p.cg_to_front_axle, p.cg_to_rear_axle
    z, theta, dz, dtheta = X[0], X[1], X[2], X[3]

    z_front, z_rear = z + b * theta, z - c * theta
    dz_front, dz_rear = dz + b * dtheta, dz - c * dtheta

    force_front = -p.k_front * (z_front - road.y_front) - p.c_front * (dz_front - road.dy_front)
    force_rear = -p.k_rear * (z_rear - road.y_rear) - p.c_rear * (dz_rear - road.dy_rear)

    ddz = (force_front + force_rear) / p.mass
    ddtheta = (b * force_front - c * force_rear) / p.pitch_inertia

    motion = BodyMotion(
        z_front=z_front,
        z_rear=z_rear,
        dz_front=dz_front,
        dz_rear=dz_rear,
        ddz_front=ddz + b * ddtheta,
        ddz_rear=ddz - c * ddtheta,
    )
    return ca.vertcat(dz, dtheta, ddz, ddtheta), motion


def _sqrt(value):
    return ca.sqrt(value) if isinstance(value, (ca.MX, ca.SX)) else math.sqrt(value)


def natural_frequencies(p) -> list:
    """Undamped natural frequencies [Hz] of heave and pitch, lower then upper (floats or symbols).

    Eigenvalues of ``M^-1 K``, ``K = [[kf + kr, kf b - kr c], [kf b - kr c, kf b^2 + kr c^2]]``,
    ``M = diag(m, I)``. Numbers go through :func:`_eigenvalues`, which holds for any positive
    finite parameters (a sweep may ask for a 1e-300 kg mass); symbols keep the textbook roots.
    """
    m, inertia, b, c = p.mass, p.pitch_inertia, p.cg_to_front_axle, p.cg_to_rear_axle
    kf, kr = p.k_front, p.k_rear
    if not isinstance(m, (ca.MX, ca.SX)):
        return [math.sqrt(lam) / (2 * math.pi) for lam in _eigenvalues(*map(float, (m, inertia, b, c, kf, kr)))]
    a11 = (kf + kr) / m
    a22 = (kf * b**2 + kr * c**2) / inertia
    off = (kf * b - kr * c) ** 2 / (m * inertia)
    disc = _sqrt((a11 - a22) ** 2 + 4 * off)
    return [_sqrt(0.5 * (a11 + a22 - disc)) / (2 * math.pi), _sqrt(0.5 * (a11 + a22 + disc)) / (2 * math.pi)]


def _eigenvalues(m: float, inertia: float, b: float, c: float, kf: float, kr: float) -> tuple:
    """The eigenvalues ``(lower, upper)`` of ``M^-1 K`` [1/s^2], without overflow or cancellation.

    The textbook roots square ``a11 - a22`` (which overflowed at m = 1e-300 kg, ~3e305 squared)
    and subtract two nearly equal numbers for the lower root. Here the discriminant is a
    ``hypot`` of the symmetric form's entries, and the lower root is the product of the roots,
    ``det(M^-1 K) = kf kr L^2 / (m I)``, over the upper one, each factor formed so that no
    intermediate exceeds the result (``kf/m <= upper``). When the upper root itself exceeds the
    float range (m ~ 1e-305 kg), the springs are scaled by ``2^-600`` (exact) and the roots back:
    the upper one is then ``inf``, the lower one still its value.
    """
    for scale in (1.0, _SPRING_SCALE):
        kfs, krs = kf * scale, kr * scale
        a11, a22 = (kfs + krs) / m, (kfs * b * b + krs * c * c) / inertia
        s12 = (kfs * b - krs * c) / math.sqrt(m) / math.sqrt(inertia)  # off-diagonal of M^-1/2 K M^-1/2
        upper = 0.5 * (a11 + a22 + math.hypot(a11 - a22, 2 * s12))
        if math.isfinite(upper):
            length = b + c
            lower = (kfs / m) / upper * (krs / inertia * length) * length if upper > 0 else 0.0
            return min(lower, upper) / scale, upper / scale
    return math.inf, math.inf


#: Exact (a power of two) scale of the springs when the eigenvalues overflow.
_SPRING_SCALE = 2.0**-600


def ride_rates(p) -> list:
    """The spring [N/m] and damper [N s/m] between the road and the body at the front and the rear
    axle, ``[(K_front, C_front), (K_rear, C_rear)]`` (floats or symbols): the suspension itself
    (the tyres are rigid here)."""
    return [(p.k_front, p.c_front), (p.k_rear, p.c_rear)]


def static_sags(p) -> list:
    """Static deflection ``m_axle g / k`` [m] of the front and the rear axle (floats or symbols)."""
    m, b, c = p.mass, p.cg_to_front_axle, p.cg_to_rear_axle
    L = b + c
    return [m * c / L * GRAVITY / p.k_front, m * b / L * GRAVITY / p.k_rear]
