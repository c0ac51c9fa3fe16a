"""Continuous peaks of sampled signals whose time derivative is known at the samples.

Between samples busopt maximises the cubic Hermite interpolant built from each quantity and its
exact time derivative (jerk for acceleration), so a peak converges as O(dt^4) instead of the
O(dt^2) of the sampled maximum. Used by one crossing (:mod:`busopt.simulate`), the comfort metrics,
the speed limits and the optimiser alike.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hermite_coefficients", "hermite_cubic", "stationary_points", "hermite_basis", "hermite_interpolate",
           "hermite_peak", "hermite_max"]


def hermite_coefficients(f0, f1, m0, m1):
    """The cubic ``p(s) = ((a s + b) s + c) s + f0`` on ``s`` in [0, 1] with ``p(0) = f0``,
    ``p(1) = f1``, ``p'(0) = m0``, ``p'(1) = m1``: the one place the Hermite cubic is written.

    The slopes are per unit ``s``: a time derivative times the interval's length ``h`` [s].
    Works on floats, numpy arrays and CasADi expressions alike.

    Returns
    -------
    a, b, c
        The coefficients of ``s^3``, ``s^2`` and ``s`` (the constant is ``f0``).
    """
    return 2 * (f0 - f1) + m0 + m1, 3 * (f1 - f0) - 2 * m0 - m1, m0


def hermite_cubic(a, b, c, f0, s):
    """``((a s + b) s + c) s + f0``: the cubic of :func:`hermite_coefficients` at ``s``."""
    return ((a * s + b) * s + c) * s + f0


def stationary_points(a, b, c) -> list:
    """``[(s, inside), (s, inside)]``: the two stationary points of the cubic of
    :func:`hermite_coefficients` (roots of ``3 a s^2 + 2 b s + c``; the linear root where ``a``
    vanishes), elementwise, and where each lies in (0, 1) (``s`` is 0 where it does not)."""
    root = np.sqrt(np.maximum(b * b - 3 * a * c, 0.0))
    out = []
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        quad = np.abs(a) > 1e-14 * (np.abs(b) + np.abs(c) + 1e-300)
        for s in ((-b + root) / (3 * a), (-b - root) / (3 * a)):
            s = np.where(quad, s, -c / (2 * b))
            inside = np.isfinite(s) & (s > 0) & (s < 1)
            out.append((np.where(inside, s, 0.0), inside))
    return out


def hermite_basis(u):
    """The four cubic Hermite basis functions ``h00, h10, h01, h11`` at ``u`` in [0, 1] (float or
    ndarray): the interpolant is ``h00 f0 + h10 m0 + h01 f1 + h11 m1`` (slopes per unit ``u``).

    Each is the cubic of :func:`hermite_coefficients` for one unit datum, so the basis and the
    power form of :func:`hermite_peak` cannot disagree.
    """
    return tuple(hermite_cubic(*hermite_coefficients(f0, f1, m0, m1), f0, u)
                 for f0, f1, m0, m1 in ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0),
                                        (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))


def hermite_interpolate(t: np.ndarray, f: np.ndarray, df: np.ndarray, s):
    """Cubic Hermite interpolant of (f, f') at times ``s`` (any shape), per interval of ``t``.

    ``t`` [s] may repeat a value (phase boundaries): the interval taken is always one of positive
    length. Before ``t[0]`` the value is 0 (the bus at rest before the crossing). ``t`` may also
    hold one grid per row, ``(..., N)`` broadcast against ``f``, with ``s`` of ``t``'s shape (each
    row's times looked up on its own grid).
    """
    t = np.asarray(t)
    n = t.shape[-1]
    if t.ndim == 1:
        k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, n - 2)
        h = t[k + 1] - t[k]
        h00, h10, h01, h11 = hermite_basis((s - t[k]) / h)
        value = h00 * f[..., k] + h10 * h * df[..., k] + h01 * f[..., k + 1] + h11 * h * df[..., k + 1]
        return np.where(s <= t[0], 0.0, value)
    rows, times = t.reshape(-1, n), np.reshape(s, (-1, n))
    k = np.stack([np.searchsorted(row, at, side="right") for row, at in zip(rows, times)]).reshape(t.shape)
    k = np.clip(k - 1, 0, n - 2)

    def at(g, i):
        return np.take_along_axis(g, np.broadcast_to(i, np.broadcast_shapes(g.shape, i.shape)), axis=-1)

    t0, h = at(t, k), at(t, k + 1) - at(t, k)
    h00, h10, h01, h11 = hermite_basis((s - t0) / h)
    value = h00 * at(f, k) + h10 * h * at(df, k) + h01 * at(f, k + 1) + h11 * h * at(df, k + 1)
    return np.where(s <= t[..., :1], 0.0, value)


def hermite_peak(t: np.ndarray, f: np.ndarray, df: np.ndarray, runs: list[slice]):
    """Max |f| of the cubic Hermite interpolant of (f, f') between samples, phase by phase.

    The cubic through the values and slopes at both ends of each interval has an interpolation
    error of O(dt^4 f''''/384), so its maximum approaches the continuous peak far faster than
    the sampled maximum does (which converges only as O(dt^2)).

    Parameters
    ----------
    t : ndarray, (..., N)
        Sample times [s], broadcast against ``f`` (one grid, or one per row).
    f, df : ndarray, (..., N)
        Values and their time derivatives; leading axes are independent series.
    runs : list of slice
        The samples to consider, as runs that each lie inside one integration phase.

    Returns
    -------
    float, or ndarray of shape ``f.shape[:-1]``
    """
    f, df = np.asarray(f, dtype=float), np.asarray(df, dtype=float)
    t = np.broadcast_to(np.asarray(t, dtype=float), f.shape)
    best = np.zeros(f.shape[:-1])
    for first, last, joins in _spans(runs, f.shape[-1]):
        tt, ff, dd = t[..., first:last], f[..., first:last], df[..., first:last]
        best = np.maximum(best, np.max(np.abs(ff), axis=-1))
        if tt.shape[-1] >= 2:
            best = np.maximum(best, _between_samples(tt, ff, dd, joins, best))
    return float(best) if best.ndim == 0 else best


def _spans(runs: list[slice], n: int) -> list:
    """``(first, last, joins)`` per stretch of consecutive ``runs`` (each run starting where the
    previous one stopped): one numpy pass per stretch, not per run (a crossing's phases are
    consecutive); ``joins`` the intervals of the stretch between two runs (no interpolant there)."""
    spans = []
    for run in runs:
        first, last, _ = run.indices(n)
        if spans and spans[-1][1] == first and last > first:
            spans[-1][1] = last
            spans[-1][2].append(first - spans[-1][0] - 1)
        elif last > first:
            spans.append([first, last, []])
    return spans


def _between_samples(tt: np.ndarray, ff: np.ndarray, dd: np.ndarray, joins: list, sampled: np.ndarray) -> np.ndarray:
    """Max |f| of the interpolant at its stationary points inside the intervals of one stretch of
    samples that can beat ``sampled`` (per series), ignoring the intervals ``joins`` (0 where none
    does).

    On ``s`` in [0, 1] the interpolant is ``h00 f0 + h01 f1 + h10 m0 + h11 m1`` with ``h00, h01``
    in [0, 1] summing to 1 and ``|h10|, |h11| <= 4/27``: ``|p| <= max(|f0|, |f1|) + 4/27 (|m0| +
    |m1|)``. Only the intervals whose bound exceeds ``sampled`` are solved (a few near each peak).
    """
    h = np.diff(tt, axis=-1)
    m0, m1 = dd[..., :-1] * h, dd[..., 1:] * h
    absf = np.abs(ff)
    bound = np.maximum(absf[..., :-1], absf[..., 1:]) + (4.0 / 27.0) * (np.abs(m0) + np.abs(m1))
    candidate = bound > np.asarray(sampled)[..., None]
    candidate[..., joins] = False
    where = np.nonzero(candidate)
    if not where[0].size:
        return np.zeros(ff.shape[:-1])
    f0, f1 = ff[..., :-1][where], ff[..., 1:][where]
    a, b, c = hermite_coefficients(f0, f1, m0[where], m1[where])
    peak = np.zeros(f0.shape)
    for s, inside in stationary_points(a, b, c):
        peak = np.maximum(peak, np.abs(np.where(inside, hermite_cubic(a, b, c, f0, s), 0.0)))
    full = np.zeros(candidate.shape)  # back in place: one max per series (no unbuffered ufunc.at)
    full[where] = peak
    return np.max(full, axis=-1)


def hermite_max(t: np.ndarray, f: np.ndarray, df: np.ndarray, runs: list[slice]):
    """Max of ``f`` (signed, not ``|f|``) of the cubic Hermite interpolant, as :func:`hermite_peak`.

    ``max f = max |f + C| - C`` with ``C = 2 max |f| + 1`` per series: the interpolant of ``f + C``
    stays positive (it overshoots the samples by far less than ``max |f| + 1``).
    """
    f = np.asarray(f, dtype=float)
    lift = 2.0 * np.max(np.abs(f), axis=-1, keepdims=True) + 1.0
    return hermite_peak(t, f + lift, df, runs) - lift[..., 0]
