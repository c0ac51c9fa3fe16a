"""``halfcar4``: the half car on an unsprung mass and a tyre per axle, with wheel lift-off.

Side view, bus driving to the left, displacements positive up (from static equilibrium)::

                 z_A = z + b theta         z (heave of G)         z_B = z - c theta
        ===============A================G=======================B==========  rigid body m, I
                   k_f [/] ||| c_f                         k_r [/] ||| c_r      suspension
                     z_uf [#] m_uf                           z_ur [#] m_ur      unsprung masses
                  k_tf [/] ||| c_tf                       k_tr [/] ||| c_tr     tyres (push only)
        ______________(O)_____ y_A = y(x) ______________________(O)_____ y_B = y(x - L) ___

The suspension acts between the body point above an axle and its wheel, the tyre between the
wheel and the road (point contact; with ``bus.tyre_contact_length`` the engine hands the model
the road averaged over the footprint, :mod:`busopt.footprint`). The suspension force on the body
and the dynamic tyre force on the wheel are

    F_sA = -k_f (z_A - z_uf) - c_f (z_A' - z_uf'),
    F_tA = max(-F0_A, k_tf (y_A - z_uf) + c_tf (y_A' - z_uf')),
    F0_A = g (m c / L + m_uf)       (static tyre load: the sprung share of the axle and the wheel),

and the same at B. Newton-Euler:

    m z''      = F_sA + F_sB,        I theta'' = b F_sA - c F_sB,
    m_uf z_uf'' = -F_sA + F_tA,       m_ur z_ur'' = -F_sB + F_tB.

Unilateral contact: a tyre cannot pull, so the total tyre force ``F0 + F_t`` is clipped at zero
(``fmax``); while clipped the wheel is airborne and falls under gravity and its spring. Gravity
drops out elsewhere because displacements are measured from static equilibrium on the flat road.
The clip makes the right-hand side non-smooth, so the model is ``nonsmooth``: the engine bounds
every CVODES step by one output interval (see :mod:`busopt.models.common`), so that no lift-off
can fall unseen inside a long step. Measured (city bus, 0.1 m x 0.9 m bump, 5-20 m/s, reltol
1e-10): the samples agree with DOP853 switching at located events (``tests/liftoff_reference.py``)
to 1e-8..1e-7 of the peak with or without the bound, even with 40 ms steps allowed: CVODES' error
control resolves the kinks by itself; the bound is a safety net that costs 0-20 %.

Rows supplied besides the body motion (:data:`output_rows`): the wheel motion, the tyre
deflection ``y - z_u`` (dynamic, compression positive), the contact force ``F0 + F_t`` (>= 0),
the unclipped contact demand ``F0 + k_t (y - z_u) + c_t (y' - z_u')`` whose zero crossings are the
lift-off and touch-down instants, and the suspension deflection ``z_A - z_uf`` (body over wheel).

While both tyres touch the road (both contact demands positive) the clip is inactive and the model
is linear: :func:`equations_in_contact` writes it so, the tyre forces unclipped, for the stacked
engine's affine path (:mod:`busopt.stack`), which integrates it as matrix products and re-runs
through :func:`equations` only the crossings whose demand in :data:`contact_rows` does not stay
positive.
"""

from __future__ import annotations

import math

import casadi as ca

from ..loads import GRAVITY
from . import halfcar
from .common import BodyMotion, RoadInput

name = "halfcar4"
parameters = halfcar.parameters + (
    ("unsprung_mass_front", "kg"),
    ("unsprung_mass_rear", "kg"),
    ("tyre_stiffness_front", "N/m"),
    ("tyre_stiffness_rear", "N/m"),
    ("tyre_damping_front", "N s/m"),
    ("tyre_damping_rear", "N s/m"),
)
states = (
    ("heave", "m"), ("pitch", "rad"), ("wheel_front", "m"), ("wheel_rear", "m"),
    ("heave_rate", "m/s"), ("pitch_rate", "rad/s"), ("wheel_front_rate", "m/s"), ("wheel_rear_rate", "m/s"),
)
accepts_dampers = True
nonsmooth = True
#: The rows whose positivity makes :func:`equations_in_contact` exact (the contact demands) [N].
contact_rows = ("contact_demand_front", "contact_demand_rear")

_AXLE_ROWS = (
    ("wheel_z", "m"), ("wheel_dz", "m/s"), ("wheel_ddz", "m/s^2"),
    ("tyre_deflection", "m"), ("tyre_force", "N"), ("contact_demand", "N"), ("static_tyre_load", "N"),
    ("deflection", "m"),
)
output_rows = tuple((f"{row}_{side}", unit) for side in ("front", "rear") for row, unit in _AXLE_ROWS)


def static_tyre_loads(p) -> list:
    """Static load of the front and the rear tyres [N]: ``g (sprung share + unsprung mass)``."""
    m, b, c = p.mass, p.cg_to_front_axle, p.cg_to_rear_axle
    L = b + c
    return [GRAVITY * (m * c / L + p.unsprung_mass_front), GRAVITY * (m * b / L + p.unsprung_mass_rear)]


def _axle(side: str, z_body, dz_body, z_wheel, dz_wheel, y, dy, k, c, k_t, c_t, static, clip: bool) -> tuple:
    """Suspension force on the body, dynamic tyre force on the wheel and the tyre rows of one axle
    (forces in N); ``clip`` False: the tyre in contact whatever its demand (linear)."""
    force_susp = -k * (z_body - z_wheel) - c * (dz_body - dz_wheel)
    dynamic = k_t * (y - z_wheel) + c_t * (dy - dz_wheel)
    demand = static + dynamic
    if not clip:  # written without "+ static - static", so that the force is linear as it stands
        return force_susp, dynamic, _tyre_rows(side, z_body, z_wheel, y, demand, demand, static)
    contact = ca.fmax(demand, 0)
    return force_susp, contact - static, _tyre_rows(side, z_body, z_wheel, y, contact, demand, static)


def _tyre_rows(side: str, z_body, z_wheel, y, contact, demand, static) -> dict:
    """The tyre rows of one axle (:data:`output_rows`; forces in N)."""
    return {
        f"tyre_deflection_{side}": y - z_wheel,
        f"tyre_force_{side}": contact,
        f"contact_demand_{side}": demand,
        f"static_tyre_load_{side}": static + 0 * z_wheel,
        f"deflection_{side}": z_body - z_wheel,
    }


def equations_in_contact(X, road: RoadInput, p) -> tuple:
    """:func:`equations` with both tyres held on the road (no clip): exact while both contact
    demands stay positive, and affine in the state and the road there."""
    return equations(X, road, p, clip=False)


def equations(X, road: RoadInput, p, clip: bool = True) -> tuple:
    """Time derivative of the state, the motion of the two axle points, and the model's rows.

    Parameters
    ----------
    X : casadi.SX
        State ``[z, theta, z_uf, z_ur, z', theta', z_uf', z_ur']`` [m, rad, m, m, m/s, rad/s, m/s, m/s].
    road : RoadInput
        Road height and its time derivatives under each wheel [m, m/s, m/s^2].
    p : namespace
        Symbolic bus parameters by field name (SI units, :data:`parameters`).
    clip : bool
        False: the tyres cannot leave the road (:func:`equations_in_contact`).

    Returns
    -------
    (dX/dt, BodyMotion, dict of :data:`output_rows` expressions)
    """
    b, c = p.cg_to_front_axle, p.cg_to_rear_axle
    z, theta, zuf, zur, dz, dtheta, dzuf, dzur = (X[i] for i in range(8))
    z_front, z_rear = z + b * theta, z - c * theta
    dz_front, dz_rear = dz + b * dtheta, dz - c * dtheta
    static_front, static_rear = static_tyre_loads(p)

    susp_f, tyre_f, rows = _axle("front", z_front, dz_front, zuf, dzuf, road.y_front, road.dy_front, p.k_front,
                                 p.c_front, p.tyre_stiffness_front, p.tyre_damping_front, static_front, clip)
    susp_r, tyre_r, rows_r = _axle("rear", z_rear, dz_rear, zur, dzur, road.y_rear, road.dy_rear, p.k_rear,
                                   p.c_rear, p.tyre_stiffness_rear, p.tyre_damping_rear, static_rear, clip)
    rows.update(rows_r)

    ddz = (susp_f + susp_r) / p.mass
    ddtheta = (b * susp_f - c * susp_r) / p.pitch_inertia
    ddzuf = (tyre_f - susp_f) / p.unsprung_mass_front
    ddzur = (tyre_r - susp_r) / p.unsprung_mass_rear
    for side, zw, dzw, ddzw in (("front", zuf, dzuf, ddzuf), ("rear", zur, dzur, ddzur)):
        rows.update({f"wheel_z_{side}": zw, f"wheel_dz_{side}": dzw, f"wheel_ddz_{side}": ddzw})

    motion = BodyMotion(
        z_front=z_front,
        z_rear=z_rear,
        dz_front=dz_front,
        dz_rear=dz_rear,
        ddz_front=ddz + b * ddtheta,
        ddz_rear=ddz - c * ddtheta,
    )
    return ca.vertcat(dz, dtheta, dzuf, dzur, ddz, ddtheta, ddzuf, ddzur), motion, rows


def _series(k, k_t):
    """A suspension spring in series with its tyre [N/m] (the axle's ride rate)."""
    return k * k_t / (k + k_t)


def ride_rates(p) -> list:
    """The equivalent spring [N/m] and damper [N s/m] between the road and the body at the front
    and the rear axle, ``[(K_front, C_front), (K_rear, C_rear)]`` (floats or symbols).

    ``K = k k_t / (k + k_t)``, the suspension in series with its tyres, and ``C = c r^2`` with
    ``r = k_t / (k + k_t)``: at body frequencies the wheel's motion is the fraction ``1 - r`` of
    the body's, so the damper strokes ``r`` times the body's motion and dissipates as ``c r^2``
    would at the body (tyre damping left out). Measured against the body mode of the undamped
    and damped quarter car (axle share of the sprung mass, unsprung mass, k, c, k_t; numpy
    eigenvalues): for both presets at their damping, the one-degree-of-freedom frequency
    ``sqrt(K/M - C^2/(4 M^2))`` within 1.2 % (city bus) and 2.1 % (Yutong at c = 2e4/4e4 N s/m)
    and the damping ratio ``C / (2 sqrt(K M))`` within 0.5 % / 1.8 %; taking ``C = c`` instead
    overestimated the city bus's damping ratio by 30 % (0.267 against 0.206).
    """
    return [(_series(p.k_front, p.tyre_stiffness_front), p.c_front * _share(p.k_front, p.tyre_stiffness_front) ** 2),
            (_series(p.k_rear, p.tyre_stiffness_rear), p.c_rear * _share(p.k_rear, p.tyre_stiffness_rear) ** 2)]


def _share(k, k_t):
    """The fraction ``k_t / (k + k_t)`` of a body displacement that the suspension takes (massless wheel)."""
    return k_t / (k + k_t)


def natural_frequencies(p) -> list:
    """Body (sprung-mass) natural frequencies [Hz], lower then upper, on floats or CasADi symbols.

    The half car's heave/pitch frequencies (:func:`busopt.models.halfcar.natural_frequencies`)
    on each axle's ride rate ``k k_t / (k + k_t)``, the suspension in series with its tyre: the
    body modes with the unsprung masses neglected (exact as ``m_u -> 0``; for both presets within
    0.1 % of the two lowest modes of the undamped 4-DOF eigenproblem, measured; the wheel-hop
    modes lie at 8.4-9.7 Hz).
    """
    rides = dict(vars(p))
    (rides["k_front"], _), (rides["k_rear"], _) = ride_rates(p)
    return halfcar.natural_frequencies(type(p)(**rides))


def static_sags(p) -> list:
    """Static suspension deflection [m] of the front and the rear axle under the body's weight.

    The springs carry the sprung mass only (the wheels rest on the tyres): ``m_axle g / k``, as for
    ``halfcar``; the tyres' own static deflection is not suspension travel.
    """
    return halfcar.static_sags(p)


def wheel_hop_frequencies(p) -> list:
    """Uncoupled wheel-hop frequencies [Hz] of the front and the rear axle (body held fixed):
    ``sqrt((k + k_t) / m_u) / 2 pi`` (floats only)."""
    return [math.sqrt((p.k_front + p.tyre_stiffness_front) / p.unsprung_mass_front) / (2 * math.pi),
            math.sqrt((p.k_rear + p.tyre_stiffness_rear) / p.unsprung_mass_rear) / (2 * math.pi)]
