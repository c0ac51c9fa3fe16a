"""Bus parameters: one frozen dataclass, SI units, validated on construction.

Geometry (side view, bus driving to the left)::

      front overhang     b             c        rear overhang
    |<------------>|<---------->|<--------->|<------------>|
    ================A===========G===========B===============   sprung body
                    |           ^ CG        |
                   k_f, c_f   (h_cg above   k_r, c_r
                    |          the road)    |
                   (O)  front axle         (O)  rear axle

``b`` is the distance from the centre of gravity G forward to the front axle A, ``c`` from G
back to the rear axle B; the wheelbase is ``L = b + c``. Seats are named by their distance
``x_seat`` behind the front axle (negative in the front overhang, above ``L`` in the rear one).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

__all__ = ["Bus", "PRESETS", "ParameterError", "SEAT_END_INSET", "TYRE_FIELDS"]

#: Distance [m] from each end of the body to the centre of its end seat row, for the default seats
#: (:meth:`Bus.default_seats`): half a seat pitch of 0.8 m (the row pitch of
#: :func:`busopt.seats.default_seat_rows`) plus about 0.1 m of end wall. A reasoned figure, not
#: a standard; it puts the paper's Yutong (0.5 m overhangs) seats over its axles, as the paper has.
SEAT_END_INSET = 0.5


class ParameterError(ValueError):
    """A parameter value a user supplied is not allowed (the message names it)."""


def _param(unit: str, doc: str, low: float, high: float, *, low_open: bool = False, **default):
    """A dataclass field carrying its SI unit, description and allowed range (``default=`` optional)."""
    return field(metadata={"unit": unit, "doc": doc, "low": low, "high": high, "low_open": low_open}, **default)


#: The fields only a model with unsprung masses and tyres reads (``halfcar4``); a config that sets
#: one for another model is refused (:func:`busopt.models.check_tyre_fields`).
TYRE_FIELDS = (
    "unsprung_mass_front", "unsprung_mass_rear",
    "tyre_stiffness_front", "tyre_stiffness_rear",
    "tyre_damping_front", "tyre_damping_rear",
    "tyre_contact_length",
)


@dataclass(frozen=True)
class Bus:
    """Rigid sprung body of a bus in the pitch plane, on one linear spring and damper per axle.

    Parameters
    ----------
    mass : float
        Sprung mass m [kg].
    pitch_inertia : float
        Pitch moment of inertia about the centre of gravity I_y [kg m^2].
    cg_to_front_axle : float
        Horizontal distance b from the centre of gravity forward to the front axle [m].
    cg_to_rear_axle : float
        Horizontal distance c from the centre of gravity back to the rear axle [m].
    cg_height : float
        Height of the centre of gravity above the road [m] (static axle loads only).
    front_overhang, rear_overhang : float
        Body length ahead of the front axle and behind the rear axle [m]; seats must lie on the body.
    k_front, k_rear : float
        Suspension stiffness per axle (both wheels together) [N/m].
    c_front, c_rear : float
        Suspension viscous damping per axle [N s/m].
    unsprung_mass_front, unsprung_mass_rear : float
        Unsprung mass per axle (axle, wheels, tyres, brakes, half the springs and dampers) [kg],
        > 0; read by ``halfcar4`` only. Default 700 and 1100 kg (the presets say why).
    tyre_stiffness_front, tyre_stiffness_rear : float
        Vertical stiffness of all the tyres of an axle together [N/m], > 0; ``halfcar4`` only.
        Default 1.8e6 (two single tyres) and 3.6e6 N/m (two pairs of twin tyres).
    tyre_damping_front, tyre_damping_rear : float
        Vertical viscous damping of the tyres of an axle [N s/m], default 0; ``halfcar4`` only.
    tyre_contact_length : float
        Length of the tyres' contact patch along the road [m], in [0, 1], default 0 (point
        contact); ``halfcar4`` only. The tyres see the road averaged over the patch
        (:mod:`busopt.footprint`); a bus tyre's footprint is ~0.2-0.3 m long (Wong, *Theory of
        Ground Vehicles*; ~0.26 m for a 295/80R22.5 at its rated load). It matters for features
        shorter than ~1 m (a pothole, a kerb-like ramp): the presets keep 0.
    """

    mass: float = _param("kg", "sprung mass", 0.0, 1e6, low_open=True)
    pitch_inertia: float = _param("kg m^2", "pitch inertia about the CG", 0.0, 1e8, low_open=True)
    cg_to_front_axle: float = _param("m", "CG to front axle (b)", 0.0, 30.0, low_open=True)
    cg_to_rear_axle: float = _param("m", "CG to rear axle (c)", 0.0, 30.0, low_open=True)
    cg_height: float = _param("m", "CG height above the road", 0.0, 10.0, low_open=True)
    front_overhang: float = _param("m", "body length ahead of the front axle", 0.0, 10.0)
    rear_overhang: float = _param("m", "body length behind the rear axle", 0.0, 10.0)
    k_front: float = _param("N/m", "front suspension stiffness", 0.0, 1e9, low_open=True)
    k_rear: float = _param("N/m", "rear suspension stiffness", 0.0, 1e9, low_open=True)
    c_front: float = _param("N s/m", "front suspension damping", 0.0, 1e8)
    c_rear: float = _param("N s/m", "rear suspension damping", 0.0, 1e8)
    unsprung_mass_front: float = _param("kg", "front unsprung mass", 0.0, 1e5, low_open=True, default=700.0)
    unsprung_mass_rear: float = _param("kg", "rear unsprung mass", 0.0, 1e5, low_open=True, default=1100.0)
    tyre_stiffness_front: float = _param("N/m", "front tyre stiffness (axle)", 0.0, 1e11, low_open=True,
                                         default=1.8e6)
    tyre_stiffness_rear: float = _param("N/m", "rear tyre stiffness (axle)", 0.0, 1e11, low_open=True,
                                        default=3.6e6)
    tyre_damping_front: float = _param("N s/m", "front tyre damping (axle)", 0.0, 1e8, default=0.0)
    tyre_damping_rear: float = _param("N s/m", "rear tyre damping (axle)", 0.0, 1e8, default=0.0)
    tyre_contact_length: float = _param("m", "tyre contact (footprint) length", 0.0, 1.0, default=0.0)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, self.check_field(f.name, getattr(self, f.name)))

    @classmethod
    def check_field(cls, name: str, value, where: str = "bus") -> float:
        """``value`` of the field ``name`` as a float, or :class:`ParameterError` naming ``where.name``.

        Parameters
        ----------
        name : str
            A field of :class:`Bus` (``mass``, ``k_front``, ...).
        value
            The value to check, in the field's SI unit.
        where : str
            The section the value came from, for the message (``bus``, ``optimize.load_cases[2]``).
        """
        meta = _FIELDS[name].metadata
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{where}.{name} must be a number in {meta['unit']}, got {value!r}")
        low_ok = value > meta["low"] if meta["low_open"] else value >= meta["low"]
        if not (math.isfinite(value) and low_ok and value <= meta["high"]):
            bracket = "(" if meta["low_open"] else "["
            raise ParameterError(
                f"{where}.{name} = {value!r} {meta['unit']} is outside the allowed range "
                f"{bracket}{meta['low']:g}, {meta['high']:g}] ({meta['doc']})"
            )
        return float(value)

    # -- derived quantities -------------------------------------------------------------------
    @property
    def wheelbase(self) -> float:
        """Wheelbase L = b + c [m]."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def body_range(self) -> tuple[float, float]:
        """Allowed seat positions, as distance behind the front axle [m]: (first, last)."""
        return (-self.front_overhang, self.wheelbase + self.rear_overhang)

    def default_seats(self) -> tuple[float, float, float]:
        """Seats of a run whose config lists none: front-most row, mid-wheelbase, rear-most row [m].

        The end rows sit :data:`SEAT_END_INSET` inside the ends of the body (``body_range``), the
        middle seat at ``L / 2``: they follow the bus, so every preset and every edited geometry has
        its default seats on the body. A rigid body's acceleration is linear in the seat position,
        so the end rows bound every seat between them. On a body shorter than 4 insets the end rows
        move in by a quarter of its length instead. Rounded to the millimetre (names ``seat@X``).

        Returns
        -------
        tuple of float
            ``(front row, L / 2, rear row)`` in m behind the front axle: 0, 4.5, 9 on the paper's
            Yutong (its axles, the seats the paper discusses); -2.2, 2.95, 8.8 on ``city-bus-12m``.
        """
        first, last = self.body_range
        inset = min(SEAT_END_INSET, (last - first) / 4)
        return tuple(round(x, 3) + 0.0 for x in (first + inset, self.wheelbase / 2, last - inset))

    def static_axle_masses(self) -> tuple[float, float]:
        """Sprung mass carried by the front and the rear axle at rest [kg]."""
        L = self.wheelbase
        return (self.mass * self.cg_to_rear_axle / L, self.mass * self.cg_to_front_axle / L)

    def replace(self, **changes) -> "Bus":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # -- presets ------------------------------------------------------------------------------
    @classmethod
    def preset(cls, name: str) -> "Bus":
        """The named preset; see :data:`PRESETS` for the names."""
        try:
            return PRESETS[name]()
        except KeyError:
            raise ParameterError(
                f"unknown bus preset {name!r}; allowed values are {', '.join(sorted(PRESETS))}"
            ) from None

    @classmethod
    def yutong_zk6105(cls) -> "Bus":
        """The seed paper's Yutong ZK6105HNGS1 as the paper describes it.

        Given by the paper: m = 12 000 kg, wheelbase 9 m with the rear axle carrying 2/3 of the
        weight (b = 6 m, c = 3 m), CG height 1.5 m, body length 10 m, springs of 150 000 N/m per
        axle (Table 6, "medium" group), no dampers.

        Assumed here (the paper does not give them):

        - overhangs: the 1 m of body beyond the 9 m wheelbase is split evenly, 0.5 m each end;
        - pitch inertia: the body as a uniform beam of 10 m over that length, about the CG:
          I = m (l^2/12 + d^2), with d = 1.5 m from the beam centre (5 m from the front end) to the
          CG (6.5 m from the front end): I = 12 000 (100/12 + 2.25) = 127 000 kg m^2. The paper's own
          model has no pitch inertia (its moment balance is static), so this only matters for
          ``halfcar``;
        - unsprung masses and tyres (``halfcar4`` only; the paper has none): a beam steer axle with
          two single tyres, 700 kg, and a drive axle with twin tyres, 1100 kg, within the 640-1100 kg
          per axle that bus models in the literature use (no measured bus value was found). Tyre
          stiffness from TMeasy's rule (as in Chrono::Vehicle), k ~ F_load / (0.16 x section height):
          a 295/80R22.5 (section height 0.236 m) at its load index 152 (3550 kg) gives ~0.92 MN/m per
          tyre, so 1.8e6 N/m for the front axle (2 tyres) and 3.6e6 N/m for the rear (4 tyres); radial
          tyre stiffness moves ~10-20 % with temperature and wear. No tyre damping (a rolling radial
          tyre damps little; the default keeps the model conservative for tyre loads).
        """
        return cls(
            mass=12_000.0,
            pitch_inertia=127_000.0,
            cg_to_front_axle=6.0,
            cg_to_rear_axle=3.0,
            cg_height=1.5,
            front_overhang=0.5,
            rear_overhang=0.5,
            k_front=150_000.0,
            k_rear=150_000.0,
            c_front=0.0,
            c_rear=0.0,
            unsprung_mass_front=700.0,
            unsprung_mass_rear=1100.0,
            tyre_stiffness_front=1.8e6,
            tyre_stiffness_rear=3.6e6,
        )

    @classmethod
    def city_bus_12m(cls) -> "Bus":
        """A generic 12 m low-floor city bus on air suspension, half laden.

        Reasoned values (typical of the class: Mercedes-Benz Citaro, MAN Lion's City, Solaris
        Urbino 12; manufacturers publish wheelbase, overhangs and axle ratings, not spring rates):

        - geometry: wheelbase 5.9 m, front overhang 2.7 m, rear overhang 3.4 m (length 12.0 m);
        - sprung mass 14 000 kg, "half laden": about 12.7 t kerb weight less the 1.74 t unsprung
          (axles, wheels: 640 + 1100 kg below), i.e. 11 t sprung when empty, plus ~44 passengers
          of 68 kg (3 t);
        - 38 % of it on the front axle (front axle rated ~7.1 t, rear ~11.5 t):
          b = 0.62 L = 3.66 m, c = 2.24 m; CG height 1.1 m (low floor, roof-mounted equipment);
        - stiffness from the body bounce frequencies air-suspended buses are tuned to,
          ~1.1 Hz front and ~1.2 Hz rear: k = m_axle (2 pi f)^2 -> 254 000 and 493 000 N/m;
        - damping ratio ~0.25 per axle, c = 2 zeta sqrt(k m_axle) -> 18 400 and 32 700 N s/m;
        - pitch inertia: uniform 12 m beam about the CG, I = m (l^2/12 + d^2), d = 0.46 m ->
          171 000 kg m^2 (a rear engine raises this; the figure is a lower estimate);
        - unsprung masses (``halfcar4`` only): 640 kg for an independent low-floor front suspension
          (lighter than a beam axle) and 1100 kg for the portal drive axle with twin tyres, the two
          ends of the 640-1100 kg per axle of bus models in the literature (no measured value found);
        - tyres (``halfcar4`` only): 275/70R22.5 city tyres at ~0.9 MN/m each (TMeasy's rule,
          k ~ F_load / (0.16 x section height)), 1.8e6 N/m for the single-tyre front axle and
          3.6e6 N/m for the twin-tyre rear axle; no tyre damping.
        """
        return cls(
            mass=14_000.0,
            pitch_inertia=171_000.0,
            cg_to_front_axle=3.66,
            cg_to_rear_axle=2.24,
            cg_height=1.1,
            front_overhang=2.7,
            rear_overhang=3.4,
            k_front=254_000.0,
            k_rear=493_000.0,
            c_front=18_400.0,
            c_rear=32_700.0,
            unsprung_mass_front=640.0,
            unsprung_mass_rear=1100.0,
            tyre_stiffness_front=1.8e6,
            tyre_stiffness_rear=3.6e6,
        )


_FIELDS = {f.name: f for f in dataclasses.fields(Bus)}

PRESETS = {
    "yutong-zk6105": Bus.yutong_zk6105,
    "city-bus-12m": Bus.city_bus_12m,
}
