"""Ride comfort: ISO 2631-1 metrics at any body point and along the body.

Seat rows, the seat report and the ranking are in :mod:`busopt.seats`; the criterion (metric, limit) in
:mod:`busopt.criteria`.

Where the numbers come from
---------------------------
``simulate(..., comfort=True)`` integrates the ISO 2631-1 weightings inside the model
(:mod:`busopt.simulate`, :mod:`busopt.weighting`): the Wk- and Wf-weighted accelerations of both
axle points are ODE states of the same CVODES phases as the bus, and the running integrals
``int a^2``, ``int a_w^2``, ``int a_w^4``, ``int a_wf^2`` of every body point follow exactly from 14
axle integrals integrated with them. So every metric below is computed from exact quantities,
not from a digital filter of samples, and is differentiable through the integrator
(:func:`crossing_comfort_function`). Over a window (the whole crossing, or the samples of one
road condition); the r.m.s. values average over its duration T, which for the whole crossing is
the *exposure*: from the start of the road until the rear wheel leaves its last feature,
``T = (road length + L) / v``, the flat ``tail`` left out, so that they do not depend on how long
a tail the run adds (a whole-run average would be diluted by it: over one hump, tails of 1 / 5 /
20 / 100 m gave a_w speed limits of 11.8 / 12.2 / 17.0 / 28.6 km/h). The maxima (peak, MTVV) and
the doses (VDV, MSDV) count the whole window, the decay on the tail included:

==================  ===========================================  =====================================
key                 definition                                   source
==================  ===========================================  =====================================
peak_acceleration   max |a| (the paper's measure), refined       exact samples + cubic Hermite with
                    between samples                              the exact jerk
rms_acceleration    sqrt(int a^2 dt / T)                         CVODES integral
weighted_rms        a_w = sqrt(int a_w^2 dt / T), Wk             ISO 2631-1 6.1 eq. (1)
vdv                 (int a_w^4 dt)^(1/4) [m/s^1.75], Wk          ISO 2631-1 6.3.2 eq. (4)
mtvv                max over t0 in the window of the 1 s         ISO 2631-1 6.3.1 eqs. (2)-(3),
                    running r.m.s. sqrt((1/tau) int_{t0-tau}^t0  linear integration, tau = 1 s
                    a_w^2 dt)
crest_factor        max |a_w| / a_w                              ISO 2631-1 6.2.1
msdv                sqrt(int a_wf^2 dt) [m/s^1.5], Wf            ISO 2631-1 clause 9
comfort_label       band of a_w, see :func:`comfort_label`       ISO 2631-1 Annex C.2.3
meets_limit         criterion metric <= limit                    :class:`ComfortCriterion`
==================  ===========================================  =====================================

MTVV: the running integral ``I(t) = int_0^t a_w^2`` is known exactly at the samples, and so is its
slope ``a_w^2``; ``I(t0 - 1 s)`` between samples is its cubic Hermite interpolant (error
``h^4/384 max|d^3(a_w^2)/dt^3|``, below 1e-6 of the value on the default grid, checked in the
tests against a signal with a 1 s burst), and the maximum over ``t0`` is refined between samples
the same way as the peaks. Before the crossing the bus is at rest (``a_w = 0``), so a window that
starts less than 1 s into the crossing looks back onto rest; a phase window's MTVV looks back into
the phases before it, as the running r.m.s. of a measurement would.

ISO 2631-1 notes: a crest factor above 9 means the basic r.m.s. method may underestimate the
effect of the shocks (6.2.1); MTVV/a_w > 1.5 or VDV/(a_w T^(1/4)) > 1.75 call for the additional
methods (6.3.3). Each window lists the ones that apply in ``iso_notes``. (Clause numbers are those
of ISO 2631-1:1997 as we know them; the formulas are the standard's.)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .crossing import crossing_comfort_function  # noqa: F401  (the engine's, importable from here as before)
from .models.common import seat_mix
from .crossing import seat_integrals
from .peaks import hermite_interpolate, hermite_peak
from .criteria import COMFORT_BANDS, METRIC_FIELD, G, ComfortCriterion
from .weighting import weighting_response

__all__ = [
    "COMFORT_BANDS",
    "LABEL_RULE",
    "METRIC_KEYS",
    "REAR_SEAT_CLAIM",
    "ComfortCriterion",
    "G",
    "comfort_label",
    "comfort_metrics",
    "comfort_metrics_by_window",
    "crossing_comfort_function",
    "metrics_along_body",
    "rear_seat_groups",
    "running_rms",
    "seat_verdict",
    "weighting_response",
]


#: How a value in an overlap is labelled.
LABEL_RULE = (
    "ISO 2631-1:1997 Annex C.2.3 bands overlap (0.315-0.63, 0.5-1, 0.8-1.6, 1.25-2.5, >2 m/s^2); "
    "busopt applies the more uncomfortable band as soon as its lower limit is reached (lower limits "
    "inclusive), so the label changes at 0.315, 0.5, 0.8, 1.25 and 2 m/s^2: the conservative reading "
    "for a passenger-comfort limit"
)

#: The comfort keys :func:`comfort_metrics` adds to every point and window of ``summary.json``.
METRIC_KEYS = (
    "rms_acceleration",
    "weighted_rms",
    "peak_weighted_acceleration",
    "vdv",
    "mtvv",
    "crest_factor",
    "msdv",
    "comfort_label",
    "meets_limit",
    "iso_notes",
)

#: Units of every metric, as written in the reports.
UNITS = {
    "speed": "m/s",
    "x_seat": "m behind the front axle",
    "peak_acceleration": "m/s^2",
    "rms_acceleration": "m/s^2",
    "weighted_rms": "m/s^2 (Wk)",
    "peak_weighted_acceleration": "m/s^2 (Wk)",
    "vdv": "m/s^1.75 (Wk)",
    "mtvv": "m/s^2 (Wk, 1 s running r.m.s.)",
    "crest_factor": "1",
    "msdv": "m/s^1.5 (Wf)",
    "duration": "s",
}

_TAU = 1.0  # ISO 2631-1 6.3.1: integration time of the running r.m.s. for MTVV [s]


def comfort_label(weighted_rms: float) -> str:
    """ISO 2631-1 Annex C.2.3 comfort reaction for an overall weighted r.m.s. a_w [m/s^2].

    The bands overlap; :data:`LABEL_RULE` says how an overlap is resolved (the more uncomfortable
    band from its lower limit on).
    """
    if not (isinstance(weighted_rms, (int, float)) and math.isfinite(weighted_rms) and weighted_rms >= 0):
        raise ValueError(f"weighted r.m.s. {weighted_rms!r} m/s^2 must be a finite number >= 0")
    label = COMFORT_BANDS[0][2]
    for lower, _, name in COMFORT_BANDS:
        if weighted_rms >= lower:
            label = name
    return label


# -- the criterion ---------------------------------------------------------------------------------


# -- metrics ---------------------------------------------------------------------------------------


def running_rms(t, aw, daw, integral, tau: float = _TAU):
    """Mean square of the ``tau`` running r.m.s. at every sample, and its time derivative.

    Parameters
    ----------
    t : ndarray (N,) or (..., N)
        Sample times [s], non-decreasing (phase boundaries repeated); or one grid per row (a
        batch of crossings at different speeds), broadcast against ``aw``.
    aw, daw : ndarray (..., N)
        Weighted acceleration [m/s^2] and its rate [m/s^3] at the samples.
    integral : ndarray (..., N)
        Running ``int_0^t a_w^2 dt`` [m^2/s^3] at the samples.
    tau : float
        Integration time [s] (ISO 2631-1: 1 s).

    Returns
    -------
    g, dg : ndarray (..., N)
        ``g(t0) = (I(t0) - I(t0 - tau)) / tau`` [m^2/s^4] (its square root is the running r.m.s.
        of ISO 2631-1 eq. (2) with linear integration) and ``dg/dt0``.
    """
    s = t - tau
    aw2 = aw * aw
    I_back = hermite_interpolate(t, integral, aw2, s)
    aw_back = hermite_interpolate(t, aw, daw, s)
    return (integral - I_back) / tau, (aw2 - aw_back * aw_back) / tau


def _window_total(series: np.ndarray, runs: list[slice]) -> np.ndarray:
    """Increase of a running integral over the runs of a window."""
    return sum(series[..., r.stop - 1] - series[..., r.start] for r in runs)


def _exposure(t, runs) -> float:
    """Duration [s] of the runs."""
    return sum(float(t[r.stop - 1] - t[r.start]) for r in runs)


def _metric_arrays(t, runs, exposure, acc, jerk, aw, daw, i_a2, i_aw2, i_aw4, i_awf2, running=None) -> dict:
    """Every metric of the window ``runs`` for series with leading axes (vectorised over points).

    ``exposure``: the runs the r.m.s. values average over (``SimulationResult.exposure_runs``);
    ``running``: the (g, dg) of :func:`running_rms` if already computed (it does not depend on
    the window).
    """
    duration = _exposure(t, exposure)
    rms = np.sqrt(np.maximum(_window_total(i_a2, exposure), 0.0) / duration)
    aw_rms = np.sqrt(np.maximum(_window_total(i_aw2, exposure), 0.0) / duration)
    vdv = np.maximum(_window_total(i_aw4, runs), 0.0) ** 0.25
    msdv = np.sqrt(np.maximum(_window_total(i_awf2, runs), 0.0))
    peak = hermite_peak(t, acc, jerk, runs)
    peak_w = hermite_peak(t, aw, daw, runs)
    g, dg = running if running is not None else running_rms(t, aw, daw, i_aw2)
    mtvv = np.sqrt(hermite_peak(t, g, dg, runs))
    with np.errstate(divide="ignore", invalid="ignore"):
        crest = np.where(aw_rms > 0, peak_w / aw_rms, np.nan)
    return {
        "duration": duration,
        "peak_acceleration": peak,
        "rms_acceleration": rms,
        "weighted_rms": aw_rms,
        "peak_weighted_acceleration": peak_w,
        "vdv": vdv,
        "mtvv": mtvv,
        "crest_factor": crest,
        "msdv": msdv,
    }


def _iso_notes(m: dict) -> list[str]:
    notes = []
    cf, aw, duration = m["crest_factor"], m["weighted_rms"], m["duration"]
    if cf is not None and cf > 9:
        notes.append(f"crest factor {cf:.3g} > 9: the basic r.m.s. method may underestimate the shocks "
                     "(ISO 2631-1 6.2.1); judge by VDV or MTVV")
    if aw and m["mtvv"] / aw > 1.5:
        notes.append(f"MTVV/a_w = {m['mtvv'] / aw:.3g} > 1.5: ISO 2631-1 6.3.3 asks for the running r.m.s. method")
    if aw and m["vdv"] / (aw * duration**0.25) > 1.75:
        notes.append(f"VDV/(a_w T^1/4) = {m['vdv'] / (aw * duration ** 0.25):.3g} > 1.75: ISO 2631-1 6.3.3 "
                     "asks for the fourth-power vibration dose method")
    return notes


def _finite(value):
    value = float(value)
    return value if math.isfinite(value) else None


def comfort_metrics(result, point, window: str = "all", criterion: ComfortCriterion | None = None,
                    *, peak_acceleration: float | None = None) -> dict:
    """The comfort metrics of one body point over one window of a crossing.

    Parameters
    ----------
    result : SimulationResult
        From ``simulate(..., comfort=True)``; with ``comfort=False`` the metrics that need the
        weighted crossing are None.
    point : str or float
        A name in ``result.points`` (``front_axle``, ``rear_axle``, ``seat@X``) or any body
        position [m behind the front axle] (:meth:`SimulationResult.point_at`).
    window : str
        ``all`` or a phase label.
    criterion : ComfortCriterion, optional
        What ``meets_limit`` tests (default: peak |a| <= 0.5 m/s^2).
    peak_acceleration : float, optional
        The point's peak |a| over the window if already known (saves recomputing it).

    Returns
    -------
    dict
        The keys of :data:`METRIC_KEYS` (see the module docstring): floats in SI units, the ISO
        label (str), ``meets_limit`` (bool), ``iso_notes`` (list of str).
    """
    out = comfort_metrics_by_window(result, point, [window], criterion, peak_acceleration=peak_acceleration)[window]
    return {k: out[k] for k in METRIC_KEYS}


def comfort_metrics_by_window(result, point, windows=None, criterion: ComfortCriterion | None = None,
                              *, peak_acceleration: float | None = None) -> dict:
    """:func:`comfort_metrics` for several windows at once (the running r.m.s. is computed once).

    Returns ``{window: metrics}``; each metrics dict also has ``peak_acceleration`` and
    ``duration`` [s]. ``windows`` defaults to ``result.windows``; ``peak_acceleration`` may only
    be given with a single window.
    """
    criterion = criterion or ComfortCriterion()
    windows = list(result.windows if windows is None else windows)
    series = result.points[point] if isinstance(point, str) else result.point_at(point)
    running = None
    if series.aw2_integral is not None:
        running = running_rms(result.t, series.weighted_acceleration, series.weighted_jerk, series.aw2_integral)
    out = {}
    for window in windows:
        runs, exposure = result.window_runs(window), result.exposure_runs(window)
        peak = peak_acceleration
        if peak is None:
            peak = hermite_peak(result.t, series.acceleration, series.jerk, runs)
        entry = dict.fromkeys(METRIC_KEYS)
        entry["iso_notes"] = []
        entry["peak_acceleration"] = float(peak)
        entry["duration"] = _exposure(result.t, exposure)
        if running is None:
            if criterion.metric == "peak":
                entry["meets_limit"] = criterion.meets(peak)
            out[window] = entry
            continue
        m = _metric_arrays(
            result.t, runs, exposure, series.acceleration, series.jerk, series.weighted_acceleration, series.weighted_jerk,
            series.a2_integral, series.aw2_integral, series.aw4_integral, series.awf2_integral, running,
        )
        m = {k: (v if k == "duration" else _finite(v)) for k, v in m.items()}
        m["peak_acceleration"] = float(peak)
        entry.update({k: m[k] for k in m})
        entry["comfort_label"] = comfort_label(m["weighted_rms"])
        entry["meets_limit"] = criterion.meets(m[criterion.field])
        entry["iso_notes"] = _iso_notes(m)
        out[window] = entry
    return out


# -- metrics along the body ------------------------------------------------------------------------------------


def metrics_along_body(result, xs, window: str = "all") -> dict:
    """Every metric of :func:`comfort_metrics` that is a number, at many body positions at once.

    Parameters
    ----------
    result : SimulationResult
        From ``simulate(..., comfort=True)``.
    xs : array_like (n,)
        Body positions [m behind the front axle].
    window : str
        ``all`` or a phase label.

    Returns
    -------
    dict
        Per metric key (``peak_acceleration``, ``weighted_rms``, ``vdv``, ...; SI units, see
        :data:`UNITS`) an array over ``xs``; ``duration`` [s] of the window.
    """
    front, rear = result.points["front_axle"], result.points["rear_axle"]
    w = (np.asarray(xs, dtype=float) / result.wheelbase)[:, None]
    mix = lambda a, b: seat_mix(a, b, w)  # noqa: E731
    g = seat_integrals(result.integrals, w)
    m = _metric_arrays(
        result.t, result.window_runs(window), result.exposure_runs(window),
        mix(front.acceleration, rear.acceleration), mix(front.jerk, rear.jerk),
        mix(front.weighted_acceleration, rear.weighted_acceleration),
        mix(front.weighted_jerk, rear.weighted_jerk),
        g["a2"], g["aw2"], g["aw4"], g["awf2"],
    )
    return m


#: How ``rear_seats.statement`` names the advice it tests, unless told (:func:`busopt.seats.comfort_report`).
REAR_SEAT_CLAIM = "the advice 'avoid the rear seats'"


def rear_seat_groups(rows: list[dict], first: float, last: float) -> dict:
    """Compare the rear third of the rows with the front third, for each speed and metric."""
    third = (last - first) / 3
    xs = np.array([r["x_seat"] for r in rows])
    front = xs <= first + third + 1e-9
    rear = xs >= last - third - 1e-9
    if not front.any() or not rear.any() or (front == rear).all():
        front, rear = xs == xs.min(), xs == xs.max()
    return {"front": [r["seat"] for r, f in zip(rows, front) if f], "rear": [r["seat"] for r, q in zip(rows, rear) if q]}


#: Rear/front ratio within which the two ends are called "no clear difference".
VERDICT_MARGIN = 0.05


def seat_verdict(runs: list[dict], groups: dict, criterion: ComfortCriterion, subject: str, claim: str) -> dict:
    """Whether the rear rows are worse than the front rows, per speed and metric and in one
    sentence, "SUBJECT: CLAIM holds at ...": a general seat comparison (rear third against front
    third of the body); ``claim`` names the advice it tests."""
    rule = (
        "'avoid the rear seats' holds at a speed when the rows in the rear third of the body are, on average, "
        f"worse than the rows in the front third by more than {VERDICT_MARGIN:.0%} in the criterion's metric "
        f"(whole crossing); it does not hold when they are better by more than {VERDICT_MARGIN:.0%}; in between "
        "there is no clear difference. With too few rows the rear-most row is compared with the front-most"
    )
    per_speed = []
    for run in runs:
        entry = {"speed": run["speed"]}
        for metric, key in METRIC_FIELD.items():
            front = float(np.mean([run["seats"][n]["all"][key] for n in groups["front"]]))
            rear = float(np.mean([run["seats"][n]["all"][key] for n in groups["rear"]]))
            ratio = rear / front if front > 0 else math.inf
            verdict = ("holds" if ratio >= 1 + VERDICT_MARGIN else
                       "does not hold" if ratio <= 1 / (1 + VERDICT_MARGIN) else "no clear difference")
            entry[metric] = {"front": front, "rear": rear, "ratio": _finite(ratio), "verdict": verdict,
                             "holds": verdict == "holds"}
        vals = {n: s["all"][criterion.field] for n, s in run["seats"].items()}
        entry["worst_seat"] = max(vals, key=vals.get)
        entry["best_seat"] = min(vals, key=vals.get)
        entry["verdict"] = entry[criterion.metric]["verdict"]
        entry["holds"] = entry[criterion.metric]["holds"]
        per_speed.append(entry)
    by = {v: [e["speed"] for e in per_speed if e["verdict"] == v] for v in ("holds", "does not hold",
                                                                           "no clear difference")}
    fmt = lambda vs: ", ".join(f"{v:g}" for v in vs) + " m/s"  # noqa: E731
    what = f"by {criterion.describe().split(' <=')[0]}"
    if len(by["holds"]) == len(per_speed):
        tail = f"holds at every speed tried ({fmt(by['holds'])}): the rear rows are worse than the front rows {what}"
    elif not by["holds"] and not by["no clear difference"]:
        tail = f"does not hold at any speed tried ({fmt(by['does not hold'])}): the front rows are worse {what}"
    else:
        parts = []
        if by["holds"]:
            parts.append(f"holds at {fmt(by['holds'])}")
        if by["does not hold"]:
            parts.append(f"does not hold at {fmt(by['does not hold'])} (the front rows are worse there)")
        if by["no clear difference"]:
            parts.append(f"shows no clear difference (within {VERDICT_MARGIN:.0%}) at {fmt(by['no clear difference'])}")
        tail = "; ".join(parts) + f", {what}"
    statement = f"{subject}: {claim} {tail}."
    return {"rule": rule, "metric": criterion.metric, "front_rows": groups["front"], "rear_rows": groups["rear"],
            "per_speed": per_speed, "holds_at": by["holds"], "fails_at": by["does not hold"],
            "unclear_at": by["no clear difference"], "statement": statement}


