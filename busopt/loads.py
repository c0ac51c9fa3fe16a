"""Static axle loads of a bus under longitudinal acceleration (paper §2, Eq. 1–5).

The bus is one rigid body of mass ``m`` whose centre of gravity (CG) sits at height ``h`` above the
road, a distance ``b`` behind the front axle and ``c`` ahead of the rear axle (wheelbase
``L = b + c``).  It moves in a straight line with longitudinal acceleration ``a`` (positive =
speeding up forward, negative = braking).  With D'Alembert's inertial force ``F_g = m a`` acting
backwards at the CG (Eq. 1) and gravity ``P = m g`` (Eq. 2), moments about each contact point
(Eq. 3, Eq. 4) give the ground support forces (Eq. 5)::

    F_front = m (c g - h a) / L        F_rear = m (b g + h a) / L

They are linear in ``a`` and always sum to ``m g``: acceleration only moves load from one axle to the
other.  An axle "takes off" (the paper's *critical take-off*) where its force reaches zero; beyond
that acceleration the formula returns a negative (tensile) force, which a tyre cannot carry, so the
rigid-body static model no longer applies there.  The numbers are reported as computed so that a
caller can see how far past lift-off a manoeuvre would be.

Sign convention, derived once so the tests can check it.  Axes: x forward, z up; a pitch moment is
positive nose-up.  Taking moments about the CG, the front support force (lever ``b`` ahead) gives
``+F_front b``, the rear one (lever ``c`` behind) gives ``-F_rear c``, and the ground's total
tractive/braking force ``m a`` (forward, acting ``h`` below the CG) gives ``+m a h``; gravity and
the inertial force act at the CG and give nothing.  A non-rotating body therefore needs::

    F_front b - F_rear c + m a h = 0

Everything is in SI units: kg, m, s, N.  The module constant :data:`GRAVITY` is 9.81 m/s², the value
the paper's Fig. 2 is drawn with (it never states g, and 9.81 reproduces its reading of the figure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .bus import ParameterError

__all__ = [
    "GRAVITY",
    "UnloadingAccelerations",
    "axle_load_table",
    "axle_loads",
    "equal_load_acceleration",
    "format_axle_load_rows",
    "unloading_accelerations",
]

#: Standard acceleration of gravity used throughout busopt, m/s².  9.81 (not 9.80665) because the
#: paper's numbers are computed with it; pass ``g=`` to any function here to use another value.
GRAVITY: float = 9.81


def _check(name: str, value: float, unit: str, *, lower: float, strict: bool) -> float:
    """Validate one scalar parameter and return it as a float.

    The message names the field, the value and the allowed range, as the design asks for every
    user-facing parameter. :class:`ParameterError` is a ``ValueError``.
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number in {unit}, got {value!r}") from None
    ok = number > lower if strict else number >= lower
    if not (math.isfinite(number) and ok):
        bound = f"> {lower:g}" if strict else f">= {lower:g}"
        raise ParameterError(f"{name} = {value!r} {unit} is outside the allowed range ({bound} {unit}, finite)")
    return number


def _check_geometry(
    mass: float, b: float, c: float, h: float, g: float
) -> tuple[float, float, float, float, float]:
    """Validate the bus parameters shared by every function of this module."""
    mass = _check("mass", mass, "kg", lower=0.0, strict=True)
    b = _check("cg_to_front_axle", b, "m", lower=0.0, strict=False)
    c = _check("cg_to_rear_axle", c, "m", lower=0.0, strict=False)
    h = _check("cg_height", h, "m", lower=0.0, strict=False)
    g = _check("g", g, "m/s^2", lower=0.0, strict=True)
    if b + c <= 0.0:
        # Both distances zero would mean no wheelbase: the loads are then undefined (0/0).
        raise ParameterError(
            f"wheelbase cg_to_front_axle + cg_to_rear_axle = {b + c!r} m must be > 0"
        )
    return mass, b, c, h, g


def axle_loads(
    mass: float,
    cg_to_front_axle: float,
    cg_to_rear_axle: float,
    cg_height: float,
    acceleration: ArrayLike,
    g: float = GRAVITY,
) -> tuple[np.ndarray, np.ndarray]:
    """Ground support force on the front and rear axle (paper Eq. 5).

    Parameters
    ----------
    mass : float
        Total mass of the bus ``m``, kg (> 0).
    cg_to_front_axle : float
        Horizontal distance ``b`` from the CG to the front axle, m (>= 0).
    cg_to_rear_axle : float
        Horizontal distance ``c`` from the CG to the rear axle, m (>= 0); ``b + c > 0``.
    cg_height : float
        Height ``h`` of the CG above the road, m (>= 0).
    acceleration : array_like
        Longitudinal acceleration ``a``, m/s²; positive = accelerating forward, negative = braking.
        Any shape; the result broadcasts over it.
    g : float, optional
        Acceleration of gravity, m/s² (default :data:`GRAVITY` = 9.81).

    Returns
    -------
    F_front, F_rear : numpy.ndarray
        Support forces, N, with the shape of ``acceleration``:
        ``F_front = m (c g - h a)/L`` and ``F_rear = m (b g + h a)/L`` with ``L = b + c``.
        A negative value means the axle would have lifted off (see the module docstring).

    Examples
    --------
    The paper's bus at constant speed carries 2/3 of its weight on the rear axle:

    >>> f, r = axle_loads(12000.0, 6.0, 3.0, 1.5, 0.0)
    >>> round(float(f)), round(float(r))
    (39240, 78480)
    """
    mass, b, c, h, g = _check_geometry(mass, cg_to_front_axle, cg_to_rear_axle, cg_height, g)
    a = np.asarray(acceleration, dtype=float)
    wheelbase = b + c
    # Eq. (5): moments about the rear contact point give F_front, about the front one F_rear.
    front = mass * (c * g - h * a) / wheelbase
    rear = mass * (b * g + h * a) / wheelbase
    return front, rear


@dataclass(frozen=True)
class UnloadingAccelerations:
    """Longitudinal accelerations at which an axle's static support force reaches zero.

    Attributes
    ----------
    front : float
        Acceleration at which the front axle unloads, m/s²: ``a = c g / h`` (> 0, when speeding up
        hard the load moves to the rear).  ``+inf`` when ``h = 0`` (no load transfer).
    rear : float
        Acceleration at which the rear axle unloads, m/s²: ``a = -b g / h`` (< 0, under hard
        braking).  ``-inf`` when ``h = 0``.
    """

    front: float = field(metadata={"unit": "m/s^2"})
    rear: float = field(metadata={"unit": "m/s^2"})

    def to_dict(self) -> dict[str, float]:
        """Return ``{"front": ..., "rear": ...}`` in m/s² (JSON-ready floats)."""
        return {"front": float(self.front), "rear": float(self.rear)}


def unloading_accelerations(
    mass: float,
    cg_to_front_axle: float,
    cg_to_rear_axle: float,
    cg_height: float,
    g: float = GRAVITY,
) -> UnloadingAccelerations:
    """Accelerations at which the front and rear axle loads of Eq. 5 reach zero ("take-off").

    Parameters
    ----------
    mass : float
        Total mass ``m``, kg (> 0).  It cancels out of the result; it is taken (and validated) so
        that the signature matches :func:`axle_loads`.
    cg_to_front_axle : float
        ``b``, CG to front axle, m (>= 0).
    cg_to_rear_axle : float
        ``c``, CG to rear axle, m (>= 0).
    cg_height : float
        ``h``, CG height above the road, m (>= 0).
    g : float, optional
        Acceleration of gravity, m/s² (default :data:`GRAVITY`).

    Returns
    -------
    UnloadingAccelerations
        ``front = c g / h`` (m/s², reached while accelerating) and ``rear = -b g / h`` (m/s²,
        reached while braking); infinite when ``h = 0``.

    Examples
    --------
    The paper's bus would need 19.62 m/s² to lift its front axle and -39.24 m/s² to lift its rear
    one, both far outside Fig. 2's range [-10, 8] m/s²:

    >>> u = unloading_accelerations(12000.0, 6.0, 3.0, 1.5)
    >>> round(u.front, 2), round(u.rear, 2)
    (19.62, -39.24)
    """
    _, b, c, h, g = _check_geometry(mass, cg_to_front_axle, cg_to_rear_axle, cg_height, g)
    if h == 0.0:
        # A CG on the ground transfers no load: neither axle ever unloads.
        return UnloadingAccelerations(front=math.inf, rear=-math.inf)
    # Set F_front = 0 and F_rear = 0 in Eq. (5) and solve for a.
    return UnloadingAccelerations(front=c * g / h, rear=-b * g / h)


def equal_load_acceleration(
    cg_to_front_axle: float,
    cg_to_rear_axle: float,
    cg_height: float,
    g: float = GRAVITY,
) -> float:
    """Acceleration at which both axles carry the same load, m/s².

    From Eq. 5, ``F_front = F_rear`` at ``a = (c - b) g / (2 h)``.  For the paper's bus this is
    -9.81 m/s², which is what lies behind its remark that the rear axle carries more "when
    a > -10 m/s²".

    Parameters
    ----------
    cg_to_front_axle, cg_to_rear_axle : float
        ``b`` and ``c``, m.
    cg_height : float
        ``h``, m (> 0 for a finite answer; ``nan`` is returned for ``h = 0`` with ``b = c`` and
        ``±inf`` for ``h = 0`` otherwise).
    g : float, optional
        Acceleration of gravity, m/s².

    Returns
    -------
    float
        The equal-load acceleration, m/s².
    """
    _, b, c, h, g = _check_geometry(1.0, cg_to_front_axle, cg_to_rear_axle, cg_height, g)
    if h == 0.0:
        return math.nan if b == c else math.copysign(math.inf, c - b)
    return (c - b) * g / (2.0 * h)


def format_axle_load_rows(rows: list[dict[str, float]]) -> str:
    """Fixed-width text of :func:`axle_load_table` rows (forces in kN, shares in %)."""
    lines = [
        f"{'a [m/s^2]':>10} {'F_front [kN]':>13} {'F_rear [kN]':>12} "
        f"{'front [%]':>10} {'rear [%]':>9}"
    ]
    for row in rows:
        lines.append(
            f"{row['acceleration']:10.3f} {row['F_front'] / 1e3:13.3f} "
            f"{row['F_rear'] / 1e3:12.3f} {100 * row['front_share']:10.2f} "
            f"{100 * row['rear_share']:9.2f}"
        )
    return "\n".join(lines)


def axle_load_table(
    mass: float,
    b: float,
    c: float,
    h: float,
    accelerations: ArrayLike,
    g: float = GRAVITY,
) -> list[dict[str, float]]:
    """Tabulate Eq. 5 over a list of accelerations, one JSON-ready dict per row.

    Parameters
    ----------
    mass : float
        Bus mass ``m``, kg.
    b : float
        CG to front axle, m.
    c : float
        CG to rear axle, m.
    h : float
        CG height, m.
    accelerations : array_like
        Longitudinal accelerations, m/s² (flattened to 1-D).
    g : float, optional
        Acceleration of gravity, m/s² (default :data:`GRAVITY`).

    Returns
    -------
    list of dict
        One dict per acceleration with plain-float values: ``acceleration`` (m/s²), ``F_front``
        and ``F_rear`` (N), ``front_share`` and ``rear_share`` (share of the weight ``m g``, 1).
        ``json.dumps`` takes it as is; :func:`format_axle_load_rows` prints it.

    Examples
    --------
    >>> rows = axle_load_table(12000.0, 6.0, 3.0, 1.5, [0.0])
    >>> rows[0]["F_rear"], round(rows[0]["rear_share"], 4)
    (78480.0, 0.6667)
    """
    a = np.asarray(accelerations, dtype=float).ravel()
    front, rear = axle_loads(mass, b, c, h, a, g=g)
    weight = float(mass) * float(g)
    return [
        {"acceleration": float(ai), "F_front": float(f), "F_rear": float(r),
         "front_share": float(f / weight), "rear_share": float(r / weight)}
        for ai, f, r in zip(a, front, rear)
    ]
