"""busopt.peaks.hermite_peak against scipy's cubic Hermite spline (its maximum found through the
roots of its derivative): runs consecutive or with gaps, one grid or one per series, every shape."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from busopt.peaks import hermite_peak


def _scipy_peak(t, f, df, runs) -> float:
    """Max |p| over the runs of one series, p the C^1 cubic Hermite spline of each run."""
    best = 0.0
    for run in runs:
        tt, ff, dd = t[run], f[run], df[run]
        best = max(best, float(np.max(np.abs(ff))))
        if tt.size >= 2:
            spline = CubicHermiteSpline(tt, ff, dd)
            stationary = spline.derivative().roots(extrapolate=False)
            if stationary.size:
                best = max(best, float(np.max(np.abs(spline(stationary)))))
    return best


def _case(rng, shape, gaps: bool):
    n = shape[-1]
    cuts = np.sort(rng.choice(np.arange(2, n - 1), size=3, replace=False))
    edges = [0, *cuts.tolist(), n]
    runs = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]
    runs = runs[::2] if gaps else runs
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    # Smooth series with peaks between samples: a few sines, their exact derivatives.
    w = rng.uniform(2.0, 9.0, shape[:-1] + (1,))
    phase = rng.uniform(0, 2 * np.pi, shape[:-1] + (1,))
    f = np.sin(w * t + phase) + 0.3 * np.cos(2.3 * w * t)
    df = w * np.cos(w * t + phase) - 0.69 * w * np.sin(2.3 * w * t)
    return t, f, df, runs


@pytest.mark.parametrize("gaps", [False, True], ids=["consecutive", "gaps"])
@pytest.mark.parametrize("shape", [(40,), (5, 40), (2, 3, 40)])
def test_the_refined_peak_is_the_splines_maximum(shape, gaps):
    rng = np.random.default_rng(7)
    for _ in range(5):
        t, f, df, runs = _case(rng, shape, gaps)
        got = np.atleast_1d(hermite_peak(t, f, df, runs)).ravel()
        want = [_scipy_peak(t, fi, di, runs) for fi, di in zip(f.reshape(-1, shape[-1]), df.reshape(-1, shape[-1]))]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
        # The refinement matters: the sampled maximum (over the runs) is below it somewhere.
        sampled = np.max([np.max(np.abs(f[..., run]), axis=-1) for run in runs], axis=0).ravel()
        assert np.any(np.asarray(want) > sampled * (1 + 1e-6))


def test_one_grid_per_series_and_a_scalar_series():
    rng = np.random.default_rng(3)
    t, f, df, runs = _case(rng, (4, 30), False)
    grids = np.stack([t * (1 + 0.1 * k) for k in range(4)])  # each series on its own grid
    got = hermite_peak(grids, f, df * (1 / (1 + 0.1 * np.arange(4)))[:, None], runs)
    want = [_scipy_peak(g, fi, di / (1 + 0.1 * k), runs) for k, (g, fi, di) in enumerate(zip(grids, f, df))]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    scalar = hermite_peak(t, f[0], df[0], runs)
    assert isinstance(scalar, float) and scalar == pytest.approx(_scipy_peak(t, f[0], df[0], runs), rel=1e-12)


def test_the_interval_between_two_runs_is_not_interpolated():
    # Two runs meeting at a jump of the slope: across it the interpolant would overshoot to ~3.
    t = np.array([0.0, 1.0, 2.0, 3.0])
    f = np.array([0.0, 1.0, 1.0, 0.0])
    df = np.array([1.0, 20.0, -20.0, -1.0])
    assert hermite_peak(t, f, df, [slice(0, 2), slice(2, 4)]) == pytest.approx(
        max(_scipy_peak(t, f, df, [slice(0, 2)]), _scipy_peak(t, f, df, [slice(2, 4)])), rel=1e-12)
    assert hermite_peak(t, f, df, [slice(0, 4)]) > 3.0
