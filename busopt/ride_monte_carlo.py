"""Monte Carlo ride in the time domain: realisations of an ISO 8608 road crossed by the engine.

Each realisation is the road with another ``seed`` (:class:`busopt.roughness.Iso8608Road`),
crossed at constant speed by :func:`busopt.simulate.simulate` with the ISO weightings integrated
in CVODES. Its metrics are taken over the window ``II`` (both wheels on the random road, from
``x = L`` to ``x = length``; the bus met the road at rest, so the window begins about ``L / v``
into the start-up transient), per seat: a_w, VDV, MTVV and the peak |a| (ISO 2631-1, as
:func:`busopt.comfort.comfort_metrics`), and whether a wheel leaves the road anywhere in the
crossing (``halfcar4``: a tyre's contact force reaches zero; the models without tyres: an axle
point accelerating at ``|a| >= g``, busopt's ``axle-lift-off`` warning).

The spread of a_w over the realisations is the sampling error of a finite record. With the
standard's deterministic amplitudes (random phases only) a linear response's mean square over a
whole period of the profile does not depend on the phases at all, so the spread comes from the
window (shorter than the period by the wheelbase) and the transient, and is far below the
``1/(2 sqrt(B T))`` of a record of a Gaussian process; VDV, MTVV and the peak do vary.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .bus import Bus, ParameterError
from .comfort import comfort_label, comfort_metrics
from .loads import GRAVITY
from .phases import SolverOptions
from .road import Route
from .roughness import Iso8608Road
from .simulate import seat_name, simulate
from .spectral import DEFAULT_FREQUENCIES
from .tyres import tyre_metrics
from .validation import check_keys, whole

__all__ = ["MONTE_CARLO_METRICS", "WINDOW", "RideSettings", "monte_carlo"]

#: The per-seat metrics of a realisation (keys of :func:`busopt.comfort.comfort_metrics`).
MONTE_CARLO_METRICS = ("weighted_rms", "rms_acceleration", "vdv", "msdv", "mtvv", "peak_acceleration")
#: The window of every realisation: both wheels on the random road.
WINDOW = "II"


@dataclasses.dataclass(frozen=True)
class RideSettings:
    """The ``[ride]`` section of ``busopt ride``.

    Parameters
    ----------
    frequencies : int
        Points of the spectral quadrature (odd, 3 to 200 001; default 601, :data:`busopt.spectral.DEFAULT_FREQUENCIES`).
    realisations : int
        Time-domain Monte Carlo realisations per speed (seeds ``road.seed``, ``road.seed + 1``,
        ...); 0 (default) for none, else at least 2.
    """

    frequencies: int = DEFAULT_FREQUENCIES
    realisations: int = 0

    def __post_init__(self):
        whole("ride", "frequencies", self.frequencies, 3)
        if self.frequencies % 2 == 0 or self.frequencies > 200_001:
            raise ParameterError(f"ride.frequencies = {self.frequencies!r} must be odd and at most 200001")
        whole("ride", "realisations", self.realisations, 0)
        if self.realisations == 1:
            raise ParameterError("ride.realisations = 1 must be 0 (none) or >= 2 (a spread needs two)")

    @classmethod
    def from_table(cls, table: dict | None) -> "RideSettings":
        """The settings of a ``[ride]`` TOML table (None: the defaults); unknown keys are errors."""
        table = dict(table or {})
        check_keys("ride", table, {f.name for f in dataclasses.fields(cls)})
        return cls(**table)


def _lift_off(result) -> bool:
    """Whether a wheel leaves the road anywhere in the crossing (module docstring)."""
    if result.tyres:
        runs = result.window_runs("all")
        return any(tyre_metrics(result.t, tyre, runs)["airborne"] for tyre in result.tyres.values())
    return any(np.max(np.abs(result.points[p].acceleration)) >= GRAVITY for p in ("front_axle", "rear_axle"))


def _statistics(values: np.ndarray) -> dict:
    return {"mean": float(np.mean(values)), "std": float(np.std(values, ddof=1)) if values.size > 1 else None,
            "p05": float(np.percentile(values, 5)), "p95": float(np.percentile(values, 95)),
            "values": values.tolist()}


def monte_carlo(bus: Bus, road: Iso8608Road, speed: float, seats, seeds, *, model: str = "halfcar",
                options: SolverOptions = SolverOptions(), name: str = "iso8608", progress=None) -> list[dict]:
    """Time-domain realisations of ``road`` (one per seed) at ``speed``: flat records per seat.

    Parameters
    ----------
    bus : Bus
    road : Iso8608Road
        The road; each realisation replaces its ``seed``.
    speed : float
        [m/s]
    seats : sequence of float
        [m behind the front axle]
    seeds : sequence of int
        One realisation each (at least 2).
    model : str
    options : SolverOptions
    name : str
        The road's name in the records.
    progress : callable(str), optional
        A line per realisation.

    Returns
    -------
    list of dict
        Per seat: ``road``, ``class``, ``speed``, ``point``, ``method`` = ``"monte_carlo"``,
        ``realisations``, ``window``, ``duration`` [s], the mean over the realisations of every
        metric of :data:`MONTE_CARLO_METRICS` (SI units), ``comfort_label`` of the mean a_w,
        ``mean``, ``std``, ``p05``, ``p95`` of a_w, ``lift_off_probability`` (the fraction of
        realisations in which a wheel left the road) and ``distribution``: per metric ``mean``,
        ``std``, ``p05``, ``p95`` and the ``values``.
    """
    seeds = list(seeds)
    if len(seeds) < 2:
        raise ParameterError(f"ride.realisations = {len(seeds)} must be >= 2 (a spread needs two)")
    progress = progress or (lambda message: None)
    values = {m: np.empty((len(seeds), len(seats))) for m in MONTE_CARLO_METRICS}
    lifted, duration = 0, None
    for k, seed in enumerate(seeds):
        result = simulate(bus, Route.single(road.with_seed(seed)), speed, seats=tuple(seats),
                          model=model, tail=0.0, options=options, comfort=True)
        for j, seat in enumerate(seats):
            m = comfort_metrics(result, seat_name(seat), WINDOW)
            for key in MONTE_CARLO_METRICS:
                values[key][k, j] = (m[key] if key != "peak_acceleration"
                                     else result.peak(seat_name(seat), "acceleration", WINDOW))
        duration = float(np.ptp(result.t[result.phase == WINDOW]))
        lifted += _lift_off(result)
        progress(f"ride monte carlo {speed:g} m/s: realisation {k + 1}/{len(seeds)} (seed {seed})")
    return [_record(road, name, speed, seat, {key: _statistics(values[key][:, j]) for key in MONTE_CARLO_METRICS},
                    len(seeds), duration, lifted / len(seeds)) for j, seat in enumerate(seats)]


def _record(road, name: str, speed: float, seat: float, stats: dict, count: int, duration, lift_off: float) -> dict:
    """One seat's flat Monte Carlo record (see :func:`monte_carlo`)."""
    aw = stats["weighted_rms"]
    return {"road": name, "class": road.label, "gd": road.roughness, "speed": float(speed), "point": seat_name(seat),
            "x_seat": float(seat), "method": "monte_carlo", "realisations": count, "window": WINDOW,
            "duration": duration, **{key: stats[key]["mean"] for key in MONTE_CARLO_METRICS},
            "comfort_label": comfort_label(aw["mean"]), "mean": aw["mean"], "std": aw["std"], "p05": aw["p05"],
            "p95": aw["p95"], "lift_off_probability": lift_off, "distribution": stats}
