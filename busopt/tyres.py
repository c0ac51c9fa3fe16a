"""Tyre forces of one crossing: the series at an axle and their road-holding metrics.

For a model with tyres (``halfcar4``) every axle has a tyre deflection, a contact force that
cannot go negative, and the *contact demand* (the force the tyre would carry if it could pull),
each with its exact time derivative from the model. Lift-off and touch-down are the zero
crossings of the demand; between samples they are located on the cubic Hermite interpolant of
the demand and its rate (as the peaks are, :mod:`busopt.peaks`). The demand is twice
continuously differentiable at a lift-off without tyre damping (its third derivative jumps), so
the located instants converge as O(dt^3); with the default 0.05 m grid they are within a few
microseconds, with 0.01 m within ~0.1 microsecond (``tests/test_halfcar4.py`` against DOP853 with
events).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .peaks import hermite_peak

__all__ = ["TyreSeries", "TYRE_METRIC_KEYS", "airborne_intervals", "tyre_metrics", "hermite_minimum",
           "TYRE_UNITS", "tyre_summary", "tyres_from_rows", "wheels_from_rows", "contact_switches", "kinked_peak"]

_SIDES = (("front", 0), ("rear", 1))

#: Keys :func:`tyre_metrics` adds to an axle's window in ``summary.json`` (units in the README).
TYRE_METRIC_KEYS = ("peak_tyre_deflection", "peak_dynamic_tyre_load", "min_tyre_load",
                    "dynamic_load_coefficient", "airborne")


#: Their units, for the ``units`` of ``summary.json``.
TYRE_UNITS = {"peak_tyre_deflection": "m", "peak_dynamic_tyre_load": "N", "min_tyre_load": "N",
              "dynamic_load_coefficient": "1 (r.m.s. dynamic / static tyre load)",
              "airborne": "list of [start, duration] in s (time since the front wheel met the road)"}


@dataclass(frozen=True)
class TyreSeries:
    """The tyres of one axle over a crossing (numpy arrays over the samples).

    Attributes
    ----------
    static_load : float
        Static tyre load F0 of the axle [N].
    deflection, deflection_rate : ndarray
        Dynamic tyre deflection ``y - z_u`` [m] (compression positive) and its rate [m/s].
    force, force_rate : ndarray
        Contact force ``max(0, demand)`` [N] and its rate [N/s].
    demand, demand_rate : ndarray
        Contact demand ``F0 + k_t (y - z_u) + c_t (y' - z_u')`` [N] and its rate [N/s]; negative
        while the wheel is airborne.
    """

    static_load: float
    deflection: np.ndarray
    deflection_rate: np.ndarray
    force: np.ndarray
    force_rate: np.ndarray
    demand: np.ndarray
    demand_rate: np.ndarray


def _hermite_root(t0, t1, f0, f1, d0, d1) -> float:
    """The zero of the cubic Hermite interpolant on ``[t0, t1]`` whose end values change sign
    (bisection to machine precision: the cubic is monotone enough near a simple root)."""
    h = t1 - t0
    m0, m1 = d0 * h, d1 * h
    a, b, c = 2 * (f0 - f1) + m0 + m1, 3 * (f1 - f0) - 2 * m0 - m1, m0
    lo, hi, sign_lo = 0.0, 1.0, np.sign(f0)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.sign(((a * mid + b) * mid + c) * mid + f0) == sign_lo:
            lo = mid
        else:
            hi = mid
    return t0 + 0.5 * (lo + hi) * h


def airborne_intervals(t: np.ndarray, demand: np.ndarray, demand_rate: np.ndarray, runs: list[slice]) -> list:
    """Airborne intervals ``[start, duration]`` [s] where the contact demand is negative.

    Parameters
    ----------
    t : ndarray
        Sample times [s].
    demand, demand_rate : ndarray
        Contact demand [N] and its time derivative [N/s] at the samples.
    runs : list of slice
        Consecutive runs of samples, one per integration phase, in time order (a window).

    Returns
    -------
    list of [float, float]
        Each interval's start and duration [s]; an interval open at the window's end lasts until
        it, one open at its start begins there.
    """
    out, start = [], None
    for run in runs:
        tt, ff, dd = t[run], demand[run], demand_rate[run]
        if start is None and ff[0] < 0:
            start = float(tt[0])
        for i in range(len(tt) - 1):
            if (ff[i] < 0) == (ff[i + 1] < 0):
                continue
            root = _hermite_root(tt[i], tt[i + 1], ff[i], ff[i + 1], dd[i], dd[i + 1])
            if ff[i + 1] < 0:
                start = root
            elif start is not None:
                out.append([start, root - start])
                start = None
    if start is not None:
        end = float(t[runs[-1]][-1])
        out.append([start, end - start])
    return out


def contact_switches(t: np.ndarray, tyre: TyreSeries) -> np.ndarray:
    """Every lift-off and touch-down instant [s] of an axle over the whole crossing."""
    runs = [slice(0, t.size)]
    return np.array([instant for start, duration in airborne_intervals(t, tyre.demand, tyre.demand_rate, runs)
                     for instant in (start, start + duration)])


def _cubic(t, f, df, j):
    """Coefficients ``(a, b, c, d)`` of the Hermite cubic of interval ``j`` in ``s = (t - t_j)/h``, and h."""
    h = t[j + 1] - t[j]
    m0, m1 = df[j] * h, df[j + 1] * h
    return (2 * (f[j] - f[j + 1]) + m0 + m1, 3 * (f[j + 1] - f[j]) - 2 * m0 - m1, m0, f[j]), h


def _cubic_max(coef, s_lo: float, s_hi: float) -> float:
    """Max |a s^3 + b s^2 + c s + d| over ``[s_lo, s_hi]``."""
    a, b, c, d = coef
    candidates = [s_lo, s_hi]
    if abs(a) + abs(b) > 0:
        roots = np.roots([3 * a, 2 * b, c])
        candidates += [r.real for r in roots if abs(r.imag) < 1e-12 and s_lo < r.real < s_hi]
    return max(abs(((a * s + b) * s + c) * s + d) for s in candidates)


def kinked_peak(t: np.ndarray, f: np.ndarray, df: np.ndarray, runs: list[slice], kinks: np.ndarray) -> float:
    """Continuous max |f| of a quantity whose slope jumps at known instants (lift-off, touch-down).

    Away from the kinks, :func:`~busopt.peaks.hermite_peak`. On a sample interval that holds a
    kink the two sides are different smooth functions, and the cubic through the end values and
    slopes of the whole interval overshoots a corner by O(h |jump in f'|). There each side is the
    Hermite cubic of its smooth neighbouring interval, extrapolated up to the kink (error
    O(h^4 |f^(4)| / 6)); a side without a smooth neighbour in its phase keeps its sampled end.

    Parameters
    ----------
    t, f, df : ndarray
        Sample times [s], values and time derivatives.
    runs : list of slice
        The window's runs (one per integration phase).
    kinks : ndarray
        The instants [s] where the slope of ``f`` jumps (:func:`contact_switches`).
    """
    best, smooth = 0.0, []
    for run in runs:
        lo, hi = run.start, run.stop
        cut = lo
        for tk in kinks:
            j = int(np.searchsorted(t[lo:hi], tk)) + lo - 1  # interval [t_j, t_j+1] holds the kink
            if not lo <= j < hi - 1 or t[j] == tk:
                continue
            smooth.append(slice(cut, j + 1))
            cut = j + 1
            best = max(best, abs(f[j]), abs(f[j + 1]))
            if j - 1 >= lo:
                coef, h = _cubic(t, f, df, j - 1)
                best = max(best, _cubic_max(coef, 1.0, 1.0 + (tk - t[j]) / h))
            if j + 2 < hi:
                coef, h = _cubic(t, f, df, j + 1)
                best = max(best, _cubic_max(coef, (tk - t[j + 1]) / h, 0.0))
        smooth.append(slice(cut, hi))
    smooth = [run for run in smooth if run.stop > run.start]
    return max(best, hermite_peak(t, f, df, smooth) if smooth else 0.0)


def hermite_minimum(t: np.ndarray, f: np.ndarray, df: np.ndarray, runs: list[slice]) -> float:
    """Continuous minimum of ``f`` (refined between samples like :func:`~busopt.peaks.hermite_peak`).

    ``max |f - C|`` with ``C`` above every value is ``C - min f``.
    """
    ceiling = 2.0 * float(np.max(np.abs(np.concatenate([f[run] for run in runs])))) + 1.0
    return ceiling - hermite_peak(t, f - ceiling, df, runs)


def _mean_square(t: np.ndarray, g: np.ndarray, dg: np.ndarray, runs: list[slice]) -> float:
    """Time average of ``g`` over the runs: trapezoids with the end correction
    ``-h^2/12 (g'(b) - g'(a))`` per run (O(h^4) on the uniform grid of a phase)."""
    total, duration = 0.0, 0.0
    for run in runs:
        tt, gg, dd = t[run], g[run], dg[run]
        if len(tt) < 2:
            continue
        h = (tt[-1] - tt[0]) / (len(tt) - 1)
        total += float(np.trapezoid(gg, tt)) - h * h / 12 * float(dd[-1] - dd[0])
        duration += float(tt[-1] - tt[0])
    return total / duration if duration > 0 else 0.0


def tyre_metrics(t: np.ndarray, tyre: TyreSeries, runs: list[slice]) -> dict:
    """Road-holding metrics of one axle over a window (the keys :data:`TYRE_METRIC_KEYS`).

    Returns
    -------
    dict
        ``peak_tyre_deflection`` [m] (max ``|y - z_u|``), ``peak_dynamic_tyre_load`` [N] (max
        ``|F - F0|``), ``min_tyre_load`` [N] (0 when the wheel leaves the road),
        ``dynamic_load_coefficient`` (r.m.s. of ``F - F0`` over ``F0``) and ``airborne`` (list of
        ``[start, duration]`` in s).
    """
    dynamic = tyre.force - tyre.static_load
    mean_square = _mean_square(t, dynamic**2, 2 * dynamic * tyre.force_rate, runs)
    return {
        "peak_tyre_deflection": hermite_peak(t, tyre.deflection, tyre.deflection_rate, runs),
        "peak_dynamic_tyre_load": kinked_peak(t, dynamic, tyre.force_rate, runs, contact_switches(t, tyre)),
        "min_tyre_load": max(0.0, hermite_minimum(t, tyre.force, tyre.force_rate, runs)),
        "dynamic_load_coefficient": float(np.sqrt(max(mean_square, 0.0))) / tyre.static_load,
        "airborne": airborne_intervals(t, tyre.demand, tyre.demand_rate, runs),
    }


def tyre_summary(result) -> dict:
    """``{axle: tyre_metrics}`` over the whole crossing of a result with tyres (empty without)."""
    runs = result.window_runs("all") if result.tyres else []
    return {axle: tyre_metrics(result.t, tyre, runs) for axle, tyre in result.tyres.items()}


def tyres_from_rows(Y: np.ndarray, rows: dict) -> dict:
    """The :class:`TyreSeries` of each axle (``front_axle``, ``rear_axle``) from a crossing's
    matrix ``Y`` and the model's rows (:func:`busopt.crossing.model_output_row`); empty without tyres."""
    tyres = {}
    for side, _ in _SIDES:
        if f"tyre_force_{side}" not in rows:
            continue
        get = lambda name: Y[rows[name]]  # noqa: E731
        tyres[f"{side}_axle"] = TyreSeries(
            static_load=float(get(f"static_tyre_load_{side}")[0]),
            deflection=get(f"tyre_deflection_{side}"),
            deflection_rate=get(f"tyre_deflection_{side}_rate"),
            force=get(f"tyre_force_{side}"),
            force_rate=get(f"tyre_force_{side}_rate"),
            demand=get(f"contact_demand_{side}"),
            demand_rate=get(f"contact_demand_{side}_rate"),
        )
    return tyres


def wheels_from_rows(Y: np.ndarray, rows: dict, wheelbase: float) -> dict:
    """The motion of the unsprung masses, ``front_wheel`` and ``rear_wheel``, as the keyword
    arguments of a :class:`busopt.simulate.PointSeries` (``x_seat`` 0 and L [m]; displacement,
    velocity, acceleration, jerk [m, m/s, m/s^2, m/s^3]); empty for a model without wheels."""
    points = {}
    for side, at in _SIDES:
        if f"wheel_z_{side}" not in rows:
            continue
        get = lambda name: Y[rows[name]]  # noqa: E731
        points[f"{side}_wheel"] = {
            "x_seat": at * wheelbase,
            "displacement": get(f"wheel_z_{side}"),
            "velocity": get(f"wheel_dz_{side}"),
            "acceleration": get(f"wheel_ddz_{side}"),
            "jerk": get(f"wheel_ddz_{side}_rate"),
        }
    return points
