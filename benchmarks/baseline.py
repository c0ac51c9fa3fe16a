"""What the benchmarks share: timing, and the scipy side's own peak refinement.

The baseline's peak refinement is written here, not taken from busopt, so that the scipy route
shares no code with what it is compared against.
"""

from __future__ import annotations

import gc
import time

import numpy as np


def time_calls(fn, n: int | None, seconds: float = 0.0) -> list[float]:
    """Wall times of ``n`` calls, or (``n`` None) of calls until ``seconds`` have passed (at least one)."""
    times = []
    start = time.perf_counter()
    while (len(times) < n) if n is not None else (not times or time.perf_counter() - start < seconds):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def time_interleaved(calls: dict, repeats: int | None, budget: float, blocks: int) -> dict:
    """Wall times of each of ``calls`` (name -> function), timed in ``blocks`` interleaved rounds.

    Interleaved, so that a slow spell of the (shared) machine hits every call alike: ``repeats``
    calls of each in all (split over the blocks), or (``repeats`` None) about ``budget`` seconds of
    each, a share per block. The garbage collector is off while timing.
    """
    times = {name: [] for name in calls}
    gc.collect()
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for k in range(blocks):
            for name, fn in calls.items():
                n = None if repeats is None else repeats * (k + 1) // blocks - repeats * k // blocks
                if n != 0:
                    times[name] += time_calls(fn, n, budget / blocks)
    finally:
        if gc_was_enabled:
            gc.enable()
    return times


def hermite_peak(t: np.ndarray, f: np.ndarray, df: np.ndarray) -> float:
    """Max |f| of the cubic Hermite interpolant of (f, f') on one smooth phase."""
    best = float(np.max(np.abs(f)))
    h = np.diff(t)
    f0, f1, m0, m1 = f[:-1], f[1:], df[:-1] * h, df[1:] * h
    a = 2 * (f0 - f1) + m0 + m1
    b = 3 * (f1 - f0) - 2 * m0 - m1
    c = m0
    # stationary points of a s^3 + b s^2 + c s + f0 on (0, 1)
    root = np.sqrt(np.maximum(b * b - 3 * a * c, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        quad = np.abs(a) > 1e-14 * (np.abs(b) + np.abs(c) + 1e-300)
        for s in (np.where(quad, (-b + root) / (3 * a), -c / (2 * b)),
                  np.where(quad, (-b - root) / (3 * a), -c / (2 * b))):
            ok = np.isfinite(s) & (s > 0) & (s < 1)
            if ok.any():
                ss = s[ok]
                best = max(best, float(np.max(np.abs(((a[ok] * ss + b[ok]) * ss + c[ok]) * ss + f0[ok]))))
    return best
