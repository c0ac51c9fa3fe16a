"""Ride on ISO 8608 random roads: exact ensemble comfort per seat, per speed and per road class.

For the linear models the stationary response to a random road is exact in the frequency domain
(:mod:`busopt.spectral`): at every seat, speed and class

* ``weighted_rms`` a_w = sqrt(int |Wk H|^2 Gd dn) [m/s^2] (ISO 2631-1 6.1, the ensemble value),
* ``rms_acceleration`` the same unweighted [m/s^2],
* ``msdv`` = a_wf sqrt(T) [m/s^1.5] with the Wf-weighted r.m.s. a_wf (ISO 2631-1 clause 9),
* ``vdv`` the *estimated* VDV of ISO 2631-1 6.3.2, eVDV = 1.4 a_w T^(1/4) [m/s^1.75], an
  estimate for a stationary Gaussian signal (crest factor ~3), not an ensemble mean,

with ``T = length / speed`` [s] the time to cross the road of the config (every record says it).
At the axle points also the r.m.s. suspension deflection [m] and, for ``halfcar4``, the r.m.s.
dynamic tyre load [N]. Every mean square is proportional to Gd(n0): a class changes a_w by
``sqrt(Gd_class / Gd)`` exactly, so one evaluation serves all classes A..H.

The speed limit of a class is where the criterion (the largest a_w, or eVDV, over the criterion's
seats) first reaches the limit, located by Brent's method on the exact spectral criterion (a
smooth function of the speed) after a scan of ``scan_step``; like :mod:`busopt.speed_limit` the
recommended limit is the top of the comfortable band that starts at ``v_min``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .bus import Bus, ParameterError
from .comfort import COMFORT_BANDS, ComfortCriterion, comfort_label
from .phases import SolverOptions
from .ride_monte_carlo import monte_carlo
from .roughness import CLASSES, Iso8608Road, iso8608_features
from .models import get_model
from .models.common import pack, unpack
from .simulate import seat_name
from .spectral import DEFAULT_FREQUENCIES, GRID_KNEE, FrequencyGrid, linear_model, mean_squares, road_response, sweep
from .validation import check_on_body
from .weighting import weighting_response

__all__ = ["VDV_FACTOR", "RIDE_LIMIT", "RIDE_UNITS", "ride_road", "ensemble_records", "criterion_curve",
           "class_speed_limits", "spectra", "seat_map", "ride", "spectral_road_limit"]

#: ISO 2631-1 6.3.2: estimated VDV = 1.4 a_w T^(1/4) for a stationary signal of duration T.
VDV_FACTOR = 1.4
#: The a_w limit [m/s^2] when the run's criterion is the peak (undefined on a random road): the
#: top of ISO 2631-1 Annex C's "not uncomfortable".
RIDE_LIMIT = 0.315
RIDE_UNITS = {"speed": "m/s", "weighted_rms": "m/s^2 (Wk)", "rms_acceleration": "m/s^2",
              "vdv": "m/s^1.75 (spectral: eVDV = 1.4 a_w T^1/4; monte_carlo: VDV over the window)",
              "msdv": "m/s^1.5 (Wf)", "deflection_rms": "m", "tyre_load_rms": "N", "duration": "s",
              "tyre_unloaded_fraction": "1 (Gaussian estimate)",
              "gd": "m^3 at n0 = 0.1 cycles/m", "x_seat": "m behind the front axle",
              "mtvv": "m/s^2 (Wk, 1 s running r.m.s.; monte_carlo)", "peak_acceleration": "m/s^2 (monte_carlo)",
              "lift_off_probability": "1 (monte_carlo)", "mean": "m/s^2 (a_w)", "std": "m/s^2 (a_w)",
              "p05": "m/s^2 (a_w)", "p95": "m/s^2 (a_w)"}


def ride_road(route, what: str = "busopt ride") -> Iso8608Road:
    """The one ISO 8608 feature a ride runs on (a route of exactly one such feature); ``what``
    names the command or objective in the message."""
    found = iso8608_features(route)
    if len(found) != 1 or len(route.features) != 1:
        kinds = ", ".join(type(f).__name__ for _, f in route.features)
        raise ParameterError(f"{what} needs a road of one feature of type 'iso8608' ([road] type = \"iso8608\"), "
                             f"got {kinds}")
    return found[0]


def _unloaded(static: float, sigma: float) -> float:
    """``P(F_dyn < -F0) = Phi(-F0 / sigma) = erfc(F0 / (sigma sqrt 2)) / 2`` for a Gaussian dynamic load."""
    return 0.5 * math.erfc(static / (sigma * math.sqrt(2.0))) if sigma > 0 else 0.0


def _metrics(ms: dict, speed: float, length: float, scale: float) -> dict:
    """Per-seat metrics from :func:`busopt.spectral.mean_squares` (``scale`` = Gd_class / Gd)."""
    duration = length / speed
    aw = np.sqrt(ms["aw2"] * scale)
    return {"weighted_rms": aw, "rms_acceleration": np.sqrt(ms["a2"] * scale),
            "vdv": VDV_FACTOR * aw * duration**0.25, "msdv": np.sqrt(ms["awf2"] * scale * duration),
            "duration": duration}


def ensemble_records(bus: Bus, road: Iso8608Road, speeds, seats, *, model: str = "halfcar", name: str = "iso8608",
                     frequencies: int = DEFAULT_FREQUENCIES) -> list[dict]:
    """Flat spectral records: one per speed and point (each seat, then both axle points).

    Parameters
    ----------
    bus : Bus
    road : Iso8608Road
    speeds : sequence of float
        [m/s]
    seats : sequence of float
        [m behind the front axle]
    model : {"halfcar", "halfcar4"}
    name : str
        The road's name in the records.
    frequencies : int
        Points of the quadrature grid (odd).

    Returns
    -------
    list of dict
        ``road``, ``class``, ``gd`` [m^3], ``speed``, ``point``, ``x_seat``, ``method`` =
        ``"spectral"``, ``weighted_rms``, ``rms_acceleration``, ``vdv`` (eVDV), ``msdv``,
        ``comfort_label``, ``duration`` [s]; axle points also ``deflection_rms`` [m] and
        ``tyre_load_rms`` [N] and ``tyre_unloaded_fraction`` (None without tyres): the fraction
        of the time the linear tyre force demand is below zero, ``Phi(-F0 / sigma)`` for a Gaussian
        road (static load ``F0``, r.m.s. dynamic load ``sigma``): where it is not small the tyres
        lift off and the linear (always in contact) spectral values no longer hold.
    """
    lin = linear_model(bus, model)
    grid = FrequencyGrid.over(road.band, frequencies)
    psd = road.psd(grid.n)
    points = [(seat_name(s), float(s)) for s in seats] + [("front_axle", 0.0), ("rear_axle", lin.wheelbase)]
    module = get_model(model)
    static = module.static_tyre_loads(unpack(module, pack(module, bus))) if lin.has_tyres else None
    records = []
    for v in speeds:
        ms = mean_squares(lin, grid, psd, float(v), [x / lin.wheelbase for _, x in points])
        m = _metrics(ms, float(v), road.length, 1.0)
        for i, (point, x) in enumerate(points):
            rec = {"road": name, "class": road.label, "gd": road.roughness, "speed": float(v), "point": point,
                   "x_seat": x, "method": "spectral", "weighted_rms": float(m["weighted_rms"][i]),
                   "rms_acceleration": float(m["rms_acceleration"][i]), "vdv": float(m["vdv"][i]),
                   "msdv": float(m["msdv"][i]), "comfort_label": comfort_label(float(m["weighted_rms"][i])),
                   "duration": m["duration"]}
            if point.endswith("_axle"):
                side = 0 if point == "front_axle" else 1
                rec["deflection_rms"] = float(math.sqrt(ms["deflection2"][side]))
                rec["tyre_load_rms"] = float(math.sqrt(ms["tyre_load2"][side])) if lin.has_tyres else None
                rec["tyre_unloaded_fraction"] = (_unloaded(static[side], rec["tyre_load_rms"]) if lin.has_tyres
                                                 else None)
            records.append(rec)
    return records


def criterion_curve(bus: Bus, road: Iso8608Road, seats, metric: str = "weighted_rms", *, model: str = "halfcar",
                    frequencies: int = DEFAULT_FREQUENCIES):
    """``C(v)``: the largest a_w [m/s^2] (or eVDV [m/s^1.75]) over ``seats`` at speed ``v`` on ``road``.

    Returns a function of the speed [m/s]: a float for a float (~1 ms), an array for an array
    of speeds (:func:`busopt.spectral.sweep`).
    """
    if metric not in ("weighted_rms", "vdv"):
        raise ParameterError(f"speed_limit.metric = {metric!r} has no ensemble value on an ISO 8608 road; "
                             "use weighted_rms or vdv")
    lin = linear_model(bus, model)
    grid = FrequencyGrid.over(road.band, frequencies)
    psd = road.psd(grid.n)
    fractions = [s / lin.wheelbase for s in seats]

    def value(speed):
        if np.ndim(speed):
            v = np.asarray(speed, dtype=float)
            m = _metrics(sweep(lin, grid, psd, v, fractions), v[:, None], road.length, 1.0)
            return np.max(m[metric], axis=1)
        m = _metrics(mean_squares(lin, grid, psd, float(speed), fractions, axles=False), float(speed), road.length, 1.0)
        return float(np.max(m[metric]))

    return value


def _bands(curve, speeds: np.ndarray, values: np.ndarray, limit: float, tolerance: float) -> list:
    """Comfortable bands ``[lo, hi]`` [m/s] of ``curve <= limit``, edges by Brent to ``tolerance``
    or 1e-9 m/s, whichever is finer (an evaluation costs ~1 ms: the edge is as exact as the curve)."""
    from scipy.optimize import brentq  # here: scipy.optimize costs ~1 s to import, every command paid it

    ok = values <= limit
    edges = [brentq(lambda v: curve(v) - limit, speeds[i], speeds[i + 1], xtol=min(tolerance, 1e-9))
             for i in np.flatnonzero(ok[:-1] != ok[1:])]
    bounds = ([speeds[0]] if ok[0] else []) + edges + ([speeds[-1]] if ok[-1] else [])
    return [[float(bounds[i]), float(bounds[i + 1])] for i in range(0, len(bounds) - 1, 2)]


def class_speed_limits(curve, settings, limit: float, gd: float) -> dict:
    """The recommended speed limit of every ISO 8608 class, by class name.

    Parameters
    ----------
    curve : callable
        :func:`criterion_curve` of the road at its own roughness ``gd``.
    settings : SpeedLimitSettings
        ``v_min``, ``v_max``, ``scan_step``, ``tolerance``.
    limit : float
        Threshold on the criterion (its unit).
    gd : float
        Gd(n0) [m^3] of the road ``curve`` was built for (each class scales it by sqrt(Gd_k / gd)).

    Returns
    -------
    dict
        Per class: ``gd``, ``recommended_limit`` [m/s] or None, ``bands``, ``limited_by``
        (``comfort``, ``v_max``, ``v_min``), ``criterion_at_v_min``.
    """
    speeds = settings.scan_speeds
    base = curve(speeds)
    out = {}
    for name, gd_k in CLASSES.items():
        scale = math.sqrt(gd_k / gd)
        out[name] = {"gd": gd_k, **_limit_entry(lambda v, s=scale: s * curve(v), speeds, scale * base, limit,
                                                settings.tolerance)}
    return out


def _limit_entry(curve, speeds: np.ndarray, values: np.ndarray, limit: float, tolerance: float) -> dict:
    """``recommended_limit`` (top of the band from ``v_min``, or None), ``bands``, ``limited_by``,
    ``criterion_at_v_min`` of a criterion ``curve`` scanned as ``values`` on ``speeds``."""
    bands = _bands(curve, speeds, values, limit, tolerance)
    first = bands[0] if bands and bands[0][0] == speeds[0] else None
    recommended = None if first is None else first[1]
    limited = "v_min" if first is None else ("v_max" if recommended == speeds[-1] else "comfort")
    return {"recommended_limit": recommended, "bands": bands, "limited_by": limited,
            "criterion_at_v_min": float(values[0])}


def spectra(bus: Bus, road: Iso8608Road, speeds, seats, *, model: str = "halfcar", points: int = 1001) -> dict:
    """The road PSD and each seat's acceleration PSD (weighted and not), for the figures.

    Returns ``n`` [cycles/m], ``road_psd`` Gd(n) [m^3], and per speed ``f = n v`` [Hz] with per seat
    ``psd`` and ``weighted_psd`` [(m/s^2)^2/Hz] (``S(f) = |H|^2 Gd(n) / v``).
    """
    lin = linear_model(bus, model)
    n = FrequencyGrid.over(road.band, points).n
    gd = road.psd(n)
    out = {"n": n.tolist(), "road_psd": gd.tolist(), "speeds": []}
    for v in speeds:
        H = road_response(lin, n, float(v))
        wk2 = np.abs(weighting_response("Wk", n * v)) ** 2
        entry = {"speed": float(v), "f": (n * v).tolist(), "seats": {}}
        for s in seats:
            w = s / lin.wheelbase
            psd = np.abs((1 - w) * H[0] + w * H[1]) ** 2 * gd / v
            entry["seats"][seat_name(s)] = {"psd": psd.tolist(), "weighted_psd": (psd * wk2).tolist()}
        out["speeds"].append(entry)
    return out


def seat_map(bus: Bus, road: Iso8608Road, speeds, *, model: str = "halfcar", positions: int = 41,
             frequencies: int = DEFAULT_FREQUENCIES) -> dict:
    """a_w [m/s^2] along the whole body (``positions`` points) at each speed: ``x``, ``speed``, ``weighted_rms``."""
    lin = linear_model(bus, model)
    grid = FrequencyGrid.over(road.band, frequencies)
    psd = road.psd(grid.n)
    x = np.linspace(*bus.body_range, positions)
    aw = [np.sqrt(mean_squares(lin, grid, psd, float(v), x / lin.wheelbase, axles=False)["aw2"]).tolist()
          for v in speeds]
    return {"x": x.tolist(), "speed": [float(v) for v in speeds], "weighted_rms": aw}


def _criterion(criterion: ComfortCriterion, settings) -> tuple[str, float, str]:
    """(metric, limit, text) of the ride's speed limits: the run's criterion when it is a_w or VDV."""
    chosen = settings.criterion(criterion)
    if chosen.metric not in ("weighted_rms", "vdv"):
        return ("weighted_rms", RIDE_LIMIT, f"ISO 2631-1 a_w <= {RIDE_LIMIT:g} m/s^2 ('not uncomfortable'; the run's "
                f"criterion, {chosen.describe()}, has no ensemble value on a random road)")
    text = chosen.describe() + (" (eVDV = 1.4 a_w T^1/4)" if chosen.metric == "vdv" else "")
    return chosen.metric, chosen.limit / chosen.dose_factor, text  # one pass's share of a daily VDV dose


def ride(bus: Bus, route, speeds, seats, settings, *, criterion: ComfortCriterion = ComfortCriterion(),
         model: str = "halfcar", name: str | None = None, frequencies: int = DEFAULT_FREQUENCIES, curve_speeds: int = 40,
         realisations: int = 0, options: SolverOptions = SolverOptions(), progress=None) -> dict:
    """Everything ``busopt ride`` reports, JSON-ready (``ride.json``).

    Parameters
    ----------
    bus : Bus
    route : Route
        One ISO 8608 feature (:func:`ride_road`).
    speeds : sequence of float
        Speeds of the records [m/s].
    seats : sequence of float
        Seats [m behind the front axle].
    settings : SpeedLimitSettings
        Range and tolerance of the speed limits; its ``seats``, metric and limit where given.
    criterion : ComfortCriterion
        The run's ``[comfort]`` (see :func:`_criterion` for the peak).
    model : {"halfcar", "halfcar4"}
    name : str, optional
        The road's name.
    frequencies : int
        Quadrature points (odd).
    curve_speeds : int
        Speeds of the a_w-against-speed curves, ``v_min`` to ``v_max``.
    realisations : int
        Time-domain Monte Carlo realisations per speed (0: none;
        :func:`busopt.ride_monte_carlo.monte_carlo`), their records after the spectral ones.
    options : SolverOptions
        Accuracy of the Monte Carlo crossings.
    progress : callable(str), optional
        A line per Monte Carlo realisation.

    Long because it assembles the report's sections (records, curves, limits, spectra, map) in
    one pass that reads top to bottom.
    """
    road = ride_road(route)
    check_on_body(seats, bus.body_range, "seats.positions")
    name = name or route.names[0]
    metric, limit, text = _criterion(criterion, settings)
    limit_seats = tuple(settings.seats) if settings.seats is not None else tuple(seats)
    check_on_body(limit_seats, bus.body_range, "speed_limit.seats")
    curve = criterion_curve(bus, road, limit_seats, metric, model=model, frequencies=frequencies)
    grid = np.linspace(settings.v_min, settings.v_max, curve_speeds)
    base = curve(grid).tolist()
    curves = {k: [math.sqrt(g / road.roughness) * c for c in base] for k, g in CLASSES.items()}
    return {
        "road": name, "class": road.label, "gd": road.roughness, "waviness": road.waviness, "length": road.length,
        "seed": road.seed, "band": list(road.band), "model": model, "bus": dataclasses.asdict(bus),
        "seats": [seat_name(s) for s in seats], "frequencies": frequencies, "units": RIDE_UNITS,
        "method": ("spectral: a_w^2 = int |Wk(n v) (H_A(n v) + H_B(n v) exp(-i 2 pi n L))|^2 Gd(n) dn, Simpson in ln n + n / "
                   f"{GRID_KNEE:g} on {frequencies} points over the band; eVDV = 1.4 a_w T^(1/4), T = length / speed"
                   + (f"; tyre footprint l = {bus.tyre_contact_length:g} m: Gd(n) sinc(n l)^2" if bus.tyre_contact_length
                      else "")),
        "records": ensemble_records(bus, road, speeds, seats, model=model, name=name, frequencies=frequencies)
        + [rec for v in (speeds if realisations else ()) for rec in monte_carlo(
            bus, road, v, seats, range(road.seed, road.seed + realisations), model=model, options=options, name=name,
            progress=progress)],
        "criterion": {"metric": metric, "limit": limit, "text": text, "seats": [seat_name(s) for s in limit_seats]},
        "curves": {"speed": grid.tolist(), "classes": curves},
        "speed_limits": class_speed_limits(curve, settings, limit, road.roughness),
        "comfort_bands": [[lo, None if math.isinf(hi) else hi, label] for lo, hi, label in COMFORT_BANDS],
        "spectra": spectra(bus, road, speeds, seats, model=model),
        "seat_map": seat_map(bus, road, grid[:: max(1, curve_speeds // 20)], model=model, frequencies=frequencies),
    }


def spectral_road_limit(bus: Bus, route, name: str, settings, criterion: ComfortCriterion, seats, *,
                        model: str = "halfcar", frequencies: int = DEFAULT_FREQUENCIES) -> dict:
    """One ``speed_limits.json`` road entry for an ISO 8608 road, from the spectral criterion.

    The keys of :meth:`busopt.speed_limit.RoadLimit.to_dict` (the scan, bands, limit of the
    road's own roughness; ``evaluations`` counts spectral evaluations), plus ``method`` =
    ``"spectral"``, ``class`` and ``by_class`` (the recommended limit [m/s] of every class).

    Raises
    ------
    ParameterError
        A peak criterion (no ensemble value), an undamped model, seats off the body.
    """
    road = ride_road(route)
    chosen = settings.criterion(criterion)
    limit_seats = tuple(settings.seats) if settings.seats is not None else tuple(seats)
    check_on_body(limit_seats, bus.body_range, "speed_limit.seats")
    one_pass = criterion_curve(bus, road, limit_seats, chosen.metric, model=model, frequencies=frequencies)
    curve = lambda v: one_pass(v) * chosen.dose_factor  # noqa: E731  (the daily VDV of `passes` crossings)
    classes = class_speed_limits(curve, settings, chosen.limit, road.roughness)
    speeds = settings.scan_speeds
    values = curve(speeds)
    mine = _limit_entry(curve, speeds, values, chosen.limit, settings.tolerance)
    limit = mine["recommended_limit"]
    return {
        "name": name, "method": "spectral", "class": road.label, "recommended_limit": limit,
        "recommended_limit_kmh": None if limit is None else limit * 3.6, "bands": mine["bands"],
        "bands_kmh": [[lo * 3.6, hi * 3.6] for lo, hi in mine["bands"]], "tolerance": min(settings.tolerance, 1e-9),
        "limit": chosen.limit, "metric": chosen.metric, "limited_by": mine["limited_by"],
        "criterion_at_v_min": mine["criterion_at_v_min"], "evaluations": int(speeds.size),
        "scan": {"speed": speeds.tolist(), "criterion": values.tolist()}, "warnings": [],
        "by_class": {k: v["recommended_limit"] for k, v in classes.items()},
    }

