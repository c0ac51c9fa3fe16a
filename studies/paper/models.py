"""Peaks per road condition from every model the study compares, in the paper's units.

The study sets four evaluations of the same bus and road side by side:

``closed_form``
    The paper's printed Eqs. 16, 21, 26 evaluated as printed (:mod:`busopt_studies.paper.closed_form`).
``paper``
    busopt's CVODES solution of the paper's ODE (Eq. 11, with Eq. 13 for the rear), with continuity
    of the state across the road conditions.
``paper_consistent``
    The same ODE with the forcing the paper's own Eqs. 8–10 and 13 give (:mod:`.consistent`).
``halfcar``
    Heave and pitch with the preset's pitch inertia, no dampers.
``halfcar_damped``
    The same with a damper per axle (``dampers = (c_front, c_rear)``; the study sizes them with
    :func:`damped` for a damping ratio at the preset's springs and keeps them when springs change).

Every peak is the continuous maximum of ``|.|`` over one road condition's closed interval (busopt's
refined ``SimulationResult.peak``; the closed forms are sampled densely by ``paper_peak_table``).
Quantities, with the paper's units:

``net_front_cm``, ``net_rear_cm``
    The paper's "net displacement" δ = u − y (spring deflection, Eq. 6) above the front and rear
    axle [cm].
``netacc_front``, ``netacc_rear``
    d²δ/dt² [m/s²]: the second derivative of the net displacement.
``absacc_front``, ``absacc_rear``
    d²u/dt² [m/s²]: the absolute vertical acceleration of the body above the axle.

Which of the two accelerations the paper's tables print is decided by the fit (see ``fit.py``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from busopt.bus import Bus
from . import consistent
from .closed_form import paper_peak_table
from busopt.road import CosineSection, Route
from busopt.simulate import PointSeries, SimulationResult, SolverOptions, simulate

__all__ = [
    "CONDITIONS",
    "MODEL_LABELS",
    "PEAK_QUANTITIES",
    "RoadParameters",
    "closed_form_peaks",
    "damped",
    "net_acceleration_series",
    "model_peaks",
    "simulate_model",
    "simulated_peaks",
]

CONDITIONS = ("I", "II", "III")
PEAK_QUANTITIES = ("net_front_cm", "net_rear_cm", "netacc_front", "netacc_rear", "absacc_front", "absacc_rear")
MODEL_LABELS = {
    "closed_form": "printed closed forms (Eqs. 16, 21, 26)",
    "paper": "paper ODE (printed Eq. 11) by CVODES",
    "paper_consistent": "Eq. 11 with the forcing of the paper's Eqs. 8-10, 13, by CVODES",
    "halfcar": "halfcar, undamped",
    "halfcar_damped": "halfcar, damped",
}


@dataclass(frozen=True)
class RoadParameters:
    """The paper's road and spring: ``y = h cos(2 pi x/s)`` on ``P`` full waves, one ``k`` per axle.

    Attributes
    ----------
    h : float
        Amplitude [m].
    s : float
        Wavelength [m].
    k : float
        Spring stiffness per axle [N/m] (front = rear).
    periods : int
        Number of full waves P (the paper's 2n); the section is ``P s`` long.
    """

    h: float
    s: float
    k: float
    periods: int

    @property
    def section_length(self) -> float:
        """The paper's 2ns = P s [m]."""
        return self.periods * self.s

    def route(self) -> Route:
        return Route.single(CosineSection(self.h, self.s, self.periods))

    def to_dict(self) -> dict:
        return {"h": self.h, "s": self.s, "k": self.k, "periods": self.periods, "section_length": self.section_length}


def damped(bus: Bus, zeta: float) -> Bus:
    """``bus`` with a damper per axle of damping ratio ``zeta`` on the static axle mass.

    ``c_axle = 2 zeta sqrt(k_axle m_axle)`` [N s/m], ``m_axle`` the sprung mass the axle carries at rest.
    """
    m_front, m_rear = bus.static_axle_masses()
    return bus.replace(
        c_front=2.0 * zeta * math.sqrt(bus.k_front * m_front),
        c_rear=2.0 * zeta * math.sqrt(bus.k_rear * m_rear),
    )


def closed_form_peaks(bus: Bus, road: RoadParameters, v: float, clock: str = "absolute") -> dict:
    """Peaks of the printed closed forms per condition: ``{condition: {quantity: value}}``."""
    table = paper_peak_table(
        h=road.h, s=road.s, k=road.k, mass=bus.mass, b=bus.cg_to_front_axle, c=bus.cg_to_rear_axle, v=v,
        section_length=road.section_length, condition_iii_clock=clock,
    )
    out = {}
    for cond in CONDITIONS:
        row = table[cond]
        out[cond] = {
            "net_front_cm": 100.0 * row.max_net_front,
            "net_rear_cm": 100.0 * row.max_net_rear,
            "netacc_front": row.max_net_acc_front,
            "netacc_rear": row.max_net_acc_rear,
            "absacc_front": row.max_acc_front,
            "absacc_rear": row.max_acc_rear,
        }
    return out


def net_acceleration_series(result: SimulationResult, road: RoadParameters, point: str) -> PointSeries:
    """d²δ/dt² and its rate at an axle point, as a :class:`PointSeries` (acceleration and jerk slots).

    The road's second and third time derivatives on the cosine section are exact:
    ``y = h (cos(kappa xi) - 1)``, ``y'' = -h (kappa v)^2 cos(kappa xi)``,
    ``y''' = h (kappa v)^3 sin(kappa xi)``, ``xi`` the wheel's distance into the section; zero on the
    flat road. A wheel is on the section in the phases where the planner says so (front: I, II;
    rear: II, III), which also settles the boundary samples (each belongs to its phase).
    """
    series = result.points[point]
    kap, v = 2.0 * math.pi / road.s, result.speed
    if point == "front_axle":
        xi, on = result.x, np.isin(result.phase, ("I", "II"))
    else:
        xi, on = result.x - result.wheelbase, np.isin(result.phase, ("II", "III"))
    ddy = np.where(on, -road.h * (kap * v) ** 2 * np.cos(kap * xi), 0.0)
    dddy = np.where(on, road.h * (kap * v) ** 3 * np.sin(kap * xi), 0.0)
    return PointSeries(
        x_seat=series.x_seat,
        displacement=series.deflection,
        velocity=series.deflection_rate,
        acceleration=series.acceleration - ddy,
        jerk=series.jerk - dddy,
    )


def simulated_peaks(
    result: SimulationResult, road: RoadParameters, windows=CONDITIONS
) -> dict:
    """Peaks of a simulated crossing per window: ``{window: {quantity: value}}``."""
    net = {
        "net_front": net_acceleration_series(result, road, "front_axle"),
        "net_rear": net_acceleration_series(result, road, "rear_axle"),
    }
    extended = dataclasses.replace(result, points={**result.points, **net})
    out = {}
    for w in windows:
        out[w] = {
            "net_front_cm": 100.0 * extended.peak("front_axle", "deflection", w),
            "net_rear_cm": 100.0 * extended.peak("rear_axle", "deflection", w),
            "netacc_front": extended.peak("net_front", "acceleration", w),
            "netacc_rear": extended.peak("net_rear", "acceleration", w),
            "absacc_front": extended.peak("front_axle", "acceleration", w),
            "absacc_rear": extended.peak("rear_axle", "acceleration", w),
        }
    return out


def simulate_model(
    model: str, bus: Bus, road: RoadParameters, v: float, *, dampers: tuple = (0.0, 0.0), tail: float = 0.0,
    seats=(), options: SolverOptions = SolverOptions(),
) -> SimulationResult:
    """One crossing with a study model name (``paper``, ``paper_consistent``, ``halfcar``, ``halfcar_damped``)."""
    if model == "halfcar_damped":
        return simulate(bus.replace(c_front=dampers[0], c_rear=dampers[1]), road.route(), v, seats=seats, model="halfcar",
                        tail=tail, options=options)
    if model in ("paper", "halfcar"):
        return simulate(bus.replace(c_front=0.0, c_rear=0.0), road.route(), v, seats=seats, model=model,
                        tail=tail, options=options)
    if model == consistent.NAME:
        with consistent.registered():
            return simulate(bus.replace(c_front=0.0, c_rear=0.0), road.route(), v, seats=seats, model=model,
                            tail=tail, options=options)
    raise ValueError(f"unknown study model {model!r}; allowed values are paper, {consistent.NAME}, halfcar, "
                     "halfcar_damped")


def model_peaks(model: str, bus: Bus, road: RoadParameters, v: float, *, dampers: tuple = (0.0, 0.0),
                clock: str = "absolute") -> dict:
    """Peaks per condition I, II, III of any study model, ``{condition: {quantity: value}}``.

    ``bus`` carries the stiffness (``k_front``, ``k_rear``); ``road.k`` is used only by the closed
    forms, which have a single spring constant (they need ``k_front == k_rear``).
    """
    if model == "closed_form":
        if bus.k_front != bus.k_rear:
            raise ValueError("the printed closed forms have one spring constant: k_front must equal k_rear")
        return closed_form_peaks(bus, dataclasses.replace(road, k=bus.k_front), v, clock)
    return simulated_peaks(simulate_model(model, bus, road, v, dampers=dampers), road)
