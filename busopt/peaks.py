"""Continuous peaks of sampled signals whose time derivative is known at the samples.

Between samples busopt maximises the cubic Hermite interpolant built from each quantity and its
exact time derivative (jerk for acceleration), so a peak converges as O(dt^4) instead of the
O(dt^2) of the sampled maximum. Used by one crossing (:mod:`busopt.simulate`), the comfort metrics,
the speed limits and the optimiser alike.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hermite_peak"]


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
    for run in runs:
        tt, ff, dd = t[..., run], f[..., run], df[..., run]
        best = np.maximum(best, np.max(np.abs(ff), axis=-1))
        if tt.shape[-1] < 2:
            continue
        h = np.diff(tt, axis=-1)
        f0, f1, m0, m1 = ff[..., :-1], ff[..., 1:], dd[..., :-1] * h, dd[..., 1:] * h
        a = 2 * (f0 - f1) + m0 + m1
        b = 3 * (f1 - f0) - 2 * m0 - m1
        c = m0
        # Stationary points of a s^3 + b s^2 + c s + f0 on (0, 1): 3a s^2 + 2b s + c = 0.
        root = np.sqrt(np.maximum(b * b - 3 * a * c, 0.0))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            quad = np.abs(a) > 1e-14 * (np.abs(b) + np.abs(c) + 1e-300)
            for s in ((-b + root) / (3 * a), (-b - root) / (3 * a)):
                s = np.where(quad, s, -c / (2 * b))
                ok = np.isfinite(s) & (s > 0) & (s < 1)
                if ok.any():
                    val = np.where(ok, ((a * s + b) * s + c) * s + f0, 0.0)
                    best = np.maximum(best, np.max(np.abs(val), axis=-1))
    return float(best) if best.ndim == 0 else best
