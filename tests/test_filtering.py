"""The Wk filter applied to sampled accelerations by exact discretisation (``busopt/filtering.py``).

Oracles written independently here: the ``phi`` functions by quadrature (scipy ``quad``); the
filter's response to a piecewise-cubic input by the matrix exponential of the filter augmented with
the cubic as an exosystem (scipy ``expm``, no modes), integrated on a fine grid (Simpson); a long
sine through Wk against the ISO 8041-1 weighting factor; and the batch comfort metrics, member by
member, against the in-model weighted crossing (CVODES, BDF) and the exact oracle.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson, quad
from scipy.linalg import expm

from busopt.batch import Crossing
from busopt.bus import Bus
from busopt.filtering import filter_samples, phi_functions
from busopt.models import parameter_vector
from busopt.peaks import hermite_peak
from busopt.phases import SolverOptions
from busopt.road import Hump, Route, Table
from busopt.weighting import weighting_response, weighting_state_space
from conftest import run_benchmark_quick


@pytest.mark.parametrize("x", [0.0, 1e-9, 0.3 - 0.2j, -0.99 + 0.1j, 1.2 + 0.4j, -3.0 + 2.0j, -44.4 + 44.4j, 5.0])
def test_phi_functions_match_their_integrals(x):
    """phi_j(x) = int_0^1 e^((1 - s) x) s^(j-1) / (j-1)! ds, by quad (relative 1e-12)."""
    got = phi_functions(np.array([x]), 4)[0]
    assert got[0] == pytest.approx(np.exp(x), rel=1e-14)
    for j in range(1, 5):
        f = lambda s, part: part(np.exp((1 - s) * x) * s ** (j - 1) / math.factorial(j - 1))  # noqa: E731
        want = quad(f, 0, 1, args=(np.real,), epsabs=1e-300, epsrel=1e-13)[0] + 1j * quad(
            f, 0, 1, args=(np.imag,), epsabs=1e-300, epsrel=1e-13)[0]
        assert abs(got[j] - want) <= 1e-12 * abs(want), (j, got[j], want)


def _oracle(pieces, dt: float = 1e-4):
    """Wk's a_w and its rate on a fine grid for a piecewise cubic input, filter at rest at the start: each piece
    ``(t0, t1, (c0, c1, c2, c3))`` is ``a(t) = sum c_m (t - t0)^m``; the state ``[w; a and its
    three derivatives]`` stepped by expm of ``[[A, B e1], [0, shift]]`` (exact up to rounding),
    carried across pieces."""
    A, B, C, _ = weighting_state_space("Wk")
    n = A.shape[0]
    M = np.zeros((n + 4, n + 4))
    M[:n, :n], M[:n, n] = A, B[:, 0]
    M[n, n + 1] = M[n + 1, n + 2] = M[n + 2, n + 3] = 1.0
    w, ts, aws = np.zeros(n), [], []
    for t0, t1, c in pieces:
        tt = np.linspace(t0, t1, int(round((t1 - t0) / dt)) + 1)
        step = expm(M * (tt[1] - tt[0]))
        z = np.concatenate([w, [c[0], c[1], 2 * c[2], 6 * c[3]]])
        out = np.empty((2, tt.size))
        for i in range(tt.size):
            out[:, i] = C[0] @ z[:n], C[0] @ (A @ z[:n] + B[:, 0] * z[n])  # a_w and its rate
            if i < tt.size - 1:
                z = step @ z
        w = z[:n]
        ts.append(tt)
        aws.append(out)
    return ts, aws


def _cubic(c, t):
    return sum(cm * t**m for m, cm in enumerate(c)), sum(m * cm * t ** (m - 1) for m, cm in enumerate(c) if m)


def test_a_piecewise_cubic_input_is_filtered_exactly():
    """Two phases of cubics (the input jumps between them) sampled every 37 ms and 10 ms: a_w, its
    rate (1e-10 of their largest) and the running int a_w^2, int a_w^4 (2e-6 of the total) against
    the expm oracle (Simpson on 0.1 ms)."""
    pieces = [(0.0, 0.74, (0.3, 2.0, -4.0, 3.5)), (0.74, 1.54, (-0.8, 1.0, 0.5, -1.5))]
    t = np.concatenate([np.linspace(0.0, 0.74, 21), np.linspace(0.74, 1.54, 81)])
    runs = [slice(0, 21), slice(21, 102)]
    a, da = np.empty(t.size), np.empty(t.size)
    for (t0, _, c), run in zip(pieces, runs):
        a[run], da[run] = _cubic(c, t[run] - t0)
    got = filter_samples("Wk", t[None, :], a[None, None, :], da[None, None, :], runs)
    ts, both = _oracle(pieces)
    aws = [x[0] for x in both]
    for row, name in ((0, "aw"), (1, "daw")):
        scale = max(np.max(np.abs(x[row])) for x in both)
        for run, tt, x in zip(runs, ts, both):  # the samples lie on the oracle's grid
            np.testing.assert_allclose(getattr(got, name)[0, 0, run], np.interp(t[run], tt, x[row]), rtol=0,
                                       atol=1e-10 * scale, err_msg=name)
    for power in (2, 4):
        first, second = (cumulative_simpson(x**power, x=tt, initial=0.0) for tt, x in zip(ts, aws))
        want = np.concatenate([np.interp(t[runs[0]], ts[0], first), first[-1] + np.interp(t[runs[1]], ts[1], second)])
        running = got.running_integral(got.nodes[0] ** power)[0]
        # measured 8.5e-7 of the total: all of it in the first 37 ms interval, where 8 Gauss nodes
        # cross the 2.25 ms transient of the 100 Hz Wk poles after the input's jump from rest
        np.testing.assert_allclose(running, want, rtol=0, atol=2e-6 * want[-1])


@pytest.mark.parametrize("f_hz", [0.5, 2.0, 8.0, 25.0])
def test_a_sine_is_weighted_by_the_iso_factor(f_hz):
    """a = sin(2 pi f t) sampled 80 times a period for 12 s: after the transient, max |a_w| is
    |Wk(f)| (the ISO 8041-1 formulas of busopt.weighting) within 1e-6 (the cubic input: (2 pi / 80)^4 / 384 = 1e-7)."""
    omega = 2 * np.pi * f_hz
    t = np.arange(0.0, 12.0, 1.0 / (80 * f_hz))
    a, da = np.sin(omega * t), omega * np.cos(omega * t)
    got = filter_samples("Wk", t[None, :], a[None, None, :], da[None, None, :], [slice(0, t.size)], nodes=0)
    late = t > 9.0
    peak = hermite_peak(t[late], got.aw[0, 0, late], got.daw[0, 0, late], [slice(0, int(late.sum()))])
    assert peak == pytest.approx(abs(weighting_response("Wk", f_hz)), rel=1e-6)


#: (model, bus, feature, worst relative difference measured, filtered against the in-model
#: weighted crossing, default grid, 10 speeds 2-20 m/s stacked, 3 seats: peak_weighted, mtvv, vdv)
BATCHES = {
    "halfcar": ("halfcar", Bus.city_bus_12m(), Table(0.075, 1.0, 4.0)),
    "paper": ("paper", Bus.yutong_zk6105(), Hump(0.075, 3.7)),
    "halfcar4": ("halfcar4", Bus.city_bus_12m(), Hump(0.075, 3.7)),
}


def _batch_differences(key: str) -> dict:
    model, bus, feature = BATCHES[key]
    crossing = Crossing(Route.single(feature, "f"), bus.wheelbase, 8.0, model, SolverOptions(), "f")
    vector = np.asarray(parameter_vector(bus, model), float)
    speeds = np.linspace(2.0, 20.0, 10)
    seats = tuple(bus.default_seats())
    out = {}
    for metric in ("peak_weighted", "mtvv", "vdv"):
        new = crossing.comfort(vector, speeds, seats, metric)
        old = crossing.comfort(vector, speeds, seats, metric, filtered=False)
        out[metric] = np.abs(new / old - 1)
    return out


#: The bounds of :func:`test_filtered_batches_match_the_weighted_crossing`, (at 2 m/s, from 4 m/s up),
#: about twice the worst measured: halfcar 2.2e-6 / 1.3e-7, paper 3.5e-7 / 2.7e-8, halfcar4 1.4e-3
#: / 8.9e-5 (its 9 Hz wheel hop in the body acceleration: at 2 m/s a 0.05 m sample is 25 ms, and
#: the cubic between samples is the error; on a 5 mm grid within 2.8e-6 at 1 m/s, measured).
BOUNDS = {"halfcar": (5e-6, 3e-7), "paper": (1e-6, 6e-8), "halfcar4": (3e-3, 2e-4)}


@pytest.mark.parametrize("key", sorted(BATCHES))
def test_filtered_batches_match_the_weighted_crossing(key):
    """Member by member (10 speeds 2-20 m/s, stacked; 3 seats) the filtered peak |a_w|, MTVV and
    VDV equal the in-model weighted crossing's: damped half car, undamped paper model, halfcar4."""
    slow, fast = BOUNDS[key]
    for metric, rel in _batch_differences(key).items():
        assert rel[:, 0].max() <= slow, (metric, rel[:, 0])
        assert rel[:, 1:].max() <= fast, (metric, rel[:, 1:].max(axis=0))


def test_a_mixed_batch_meets_the_bound_member_by_member():
    """2 and 20 m/s, soft and stiff springs in one stacked batch: each member's filtered MTVV equals
    its own crossing's evaluated alone, filtered (1e-9) and in-model (1e-5)."""
    bus = Bus.city_bus_12m()
    crossing = Crossing(Route.single(Hump(0.075, 3.7), "h"), bus.wheelbase, 8.0, "halfcar", SolverOptions(), "h")
    columns, speeds = [], []
    for scale in (0.5, 2.0):
        sprung = dataclasses.replace(bus, k_front=scale * bus.k_front, k_rear=scale * bus.k_rear)
        for v in (2.0, 20.0, 2.0, 20.0):
            columns.append(parameter_vector(sprung, "halfcar"))
            speeds.append(v)
    B = np.array(columns).T
    seats = (-2.0, 9.0)
    batch = crossing.comfort(B, speeds, seats, "mtvv")
    for k, v in enumerate(speeds):
        alone = crossing.comfort(B[:, k], [v], seats, "mtvv")[:, 0]
        model = crossing.comfort(B[:, k], [v], seats, "mtvv", filtered=False)[:, 0]
        np.testing.assert_allclose(batch[:, k], alone, rtol=1e-9)  # measured 2.7e-10
        np.testing.assert_allclose(batch[:, k], model, rtol=1e-5)  # measured 4.0e-6 (stiff, 2 m/s)


def test_a_repeated_batch_is_remembered_and_handed_out_as_a_copy():
    """A hump table scans the same speeds once per criterion: the second identical evaluate is the
    first's numbers (a copy: writing into it changes nothing), another speed is computed afresh."""
    bus = Bus.city_bus_12m()
    crossing = Crossing(Route.single(Hump(0.05, 3.7), "h"), bus.wheelbase, 2.0, "halfcar", SolverOptions(), "h")
    vector = np.asarray(parameter_vector(bus, "halfcar"), float)
    first = crossing.evaluate(vector, [3.0, 4.0], ("ddz_front", "jerk_front"))
    first[:] = 0.0
    again = crossing.evaluate(vector, [3.0, 4.0], ("ddz_front", "jerk_front"))
    fresh = crossing.evaluate(vector, [3.0, 4.0], ("ddz_front", "jerk_front"), stacked=False)  # the same path
    np.testing.assert_array_equal(again, fresh)
    other = crossing.evaluate(vector, [3.0, 4.5], ("ddz_front", "jerk_front"))
    row = crossing.rows["ddz_front"]
    assert np.all(other[row, 0] == again[row, 0]) and not np.allclose(other[row, 1], again[row, 1])


def test_bench_filtered_work_precision_quick_mode():
    """``benchmarks/bench_filtered_work_precision.py --quick``: both methods at both tolerances,
    finite times, and the stack at least as accurate as one crossing at a time (it runs 100x
    tighter); the 0.05 m grid's own floor against the 5 mm grid is the same for both."""
    result = run_benchmark_quick("bench_filtered_work_precision.py")
    points = result["points"]
    assert [p["reltol"] for p in points["stacked"]] == [p["reltol"] for p in points["one at a time"]] == [1e-6, 1e-9]
    for stacked, single in zip(points["stacked"], points["one at a time"]):
        assert math.isfinite(stacked["ms_per_crossing"]) and math.isfinite(single["ms_per_crossing"])
        assert stacked["worst_rel_peak_error"] <= max(single["worst_rel_peak_error"], 1e-9)
        assert stacked["fine_error"] <= 2 * result["floor_grid_vs_fine"] + 1e-6
    assert points["stacked"][-1]["worst_rel_peak_error"] < 1e-8  # measured 1.3e-10 at reltol 1e-9
    assert all(math.isfinite(r["single_over_stacked"]) for r in result["at_equal_error"])
