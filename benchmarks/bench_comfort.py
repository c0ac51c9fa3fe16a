#!/usr/bin/env python
"""Time the weighted (comfort) crossing against the plain one and against post-hoc digital filtering.

Scenario: the paper's cosine section (h = 0.03 m, s = 10.6 m, 2 periods), flat tail 20 m,
``halfcar``, two buses (city-bus-12m, damped; yutong-zk6105, undamped) at 4 and 8 m/s. Points:
front axle, rear axle and the rear end of the body.

Methods (one process, ``time.perf_counter``, median of warm runs in interleaved blocks):

``plain``
    ``simulate(..., comfort=False)``: the bus ODE only, CVODES Adams (the default), 1e-10/1e-12.
``plain-bdf``
    The same with ``SolverOptions(method="bdf")``: the integrator the weighted crossing uses, so
    the ratio to it is the cost of the 32 filter states and 14 integrals alone.
``weighted``
    ``simulate(..., comfort=True)``: bus + Wk and Wf at both axle points + the running integrals,
    CVODES BDF, same tolerances.
``weighted+metrics``
    ``weighted`` plus :func:`busopt.comfort.comfort_metrics` of the three points (whole crossing).
``digital``
    Post-hoc: ``plain``, then the acceleration samples resampled (cubic Hermite with the exact jerk)
    on a uniform grid at the mean sample spacing, filtered by the bilinear transform of Wk
    (``scipy.signal``, second-order sections), integrals by the trapezoid rule, MTVV from a running
    trapezoid sum: what one does with measured or simulated samples.
``digital-fine``
    The same on a grid 16x finer than the samples.

Accuracy: against the exact solution, the augmented LTI system (bus + road exosystem of
``tests/exact.py`` + the Wk state space of :mod:`busopt.weighting` at both axles), propagated
by the matrix exponential per phase, with the integrals by Simpson's rule on 40001 points per
phase (``--quick``: 10001) and MTVV from the running integral on that grid. Reported: the
largest error of a_w at the samples (relative to the peak |a_w|) and the worst relative error of
a_w (r.m.s.), VDV and MTVV over the three points.

Goal (issue 3): the weighted crossing costs at most 2x the unweighted one.

Usage::

    python benchmarks/bench_comfort.py            # ~1.5 s per method and case, ~50 s in all
    python benchmarks/bench_comfort.py --quick --json   # v = 8 m/s only, for the tests
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402
from scipy.integrate import cumulative_simpson, simpson  # noqa: E402

from busopt.bus import Bus  # noqa: E402
from busopt.comfort import comfort_metrics  # noqa: E402
from busopt.peaks import hermite_interpolate  # noqa: E402
from busopt.road import CosineSection, Route  # noqa: E402
from busopt.simulate import SolverOptions, simulate  # noqa: E402
from busopt.weighting import weighting_state_space, weighting_transfer_function  # noqa: E402
from baseline import time_calls  # noqa: E402
from exact import exact_halfcar, propagate  # noqa: E402

H, S, PERIODS, TAIL = 0.03, 10.6, 2, 20.0
SPEEDS = (4.0, 8.0)
GOAL_RATIO = 2.0
GOAL = "weighted crossing at most 2x the unweighted one"
METHODS = ("plain", "plain-bdf", "weighted", "weighted+metrics", "digital", "digital-fine")
CASES = (("city-bus-12m", Bus.city_bus_12m), ("yutong-zk6105", Bus.yutong_zk6105))
METRICS = ("weighted_rms", "vdv", "mtvv")


# -- the exact solution ------------------------------------------------------------------------------


def exact_weighted(bus: Bus, v: float, grid_taus: list, n_fine: int) -> dict:
    """a_w of both axles at busopt's samples, and the integrals on a fine grid, from expm."""
    args = dict(m=bus.mass, I=bus.pitch_inertia, b=bus.cg_to_front_axle, c=bus.cg_to_rear_axle,
                k_f=bus.k_front, k_r=bus.k_rear, c_f=bus.c_front, c_r=bus.c_rear,
                h=H, s=S, section_length=PERIODS * S, v=v, tail=TAIL)
    base = exact_halfcar(**args, n_per_phase=3)
    Aw, Bw, Cw, _ = weighting_state_space("Wk")
    w_prev = np.zeros(16)
    at_samples = {"front": [], "rear": []}
    fine = {"t": [], "front": [], "rear": []}
    for seg, taus in zip(base["_segments"], grid_taus):
        A, X0, rows = seg["A"], seg["X0"], seg["rows"]
        n = A.shape[0]
        Az = np.zeros((n + 16, n + 16))
        Az[:n, :n] = A
        for k, name in enumerate(("front_axle_acceleration", "rear_axle_acceleration")):
            sl = slice(n + 8 * k, n + 8 * k + 8)
            Az[sl, sl] = Aw
            Az[sl, :n] = Bw @ rows[name][None, :]
        Z0 = np.concatenate([X0, w_prev])
        Zs = propagate(Az, Z0, np.asarray(taus))
        Zf = propagate(Az, Z0, np.linspace(0.0, seg["t1"] - seg["t0"], n_fine))
        for k, side in enumerate(("front", "rear")):
            sl = slice(n + 8 * k, n + 8 * k + 8)
            at_samples[side].append(Zs[:, sl] @ Cw[0])
            fine[side].append(Zf[:, sl] @ Cw[0])
        fine["t"].append(seg["t0"] + np.linspace(0.0, seg["t1"] - seg["t0"], n_fine))
        w_prev = Zf[-1, n:]
    return {"samples": {k: np.concatenate(v) for k, v in at_samples.items()}, "fine": fine,
            "duration": base["_segments"][-1]["t1"], "exposure": (PERIODS * S + bus.wheelbase) / v}


def exact_metrics(fine: dict, exposure: float, w: float) -> dict:
    """a_w (over the exposure [s], until the rear wheel leaves the section: the phases before the
    tail), VDV, MTVV of the point (1 - w) front + w rear from the fine exact grid."""
    i2 = i4 = 0.0
    ts, cums = [], []
    offset = 0.0
    for t, f, r in zip(fine["t"], fine["front"], fine["rear"]):
        aw = (1 - w) * f + w * r
        if t[-1] <= exposure + 1e-12:
            i2 += simpson(aw**2, x=t)
        i4 += simpson(aw**4, x=t)
        cum = offset + cumulative_simpson(aw**2, x=t, initial=0.0)
        offset = cum[-1]
        ts.append(t)
        cums.append(cum)
    t, cum = np.concatenate(ts), np.concatenate(cums)
    back = np.interp(t - 1.0, t, cum, left=0.0)
    return {"weighted_rms": math.sqrt(i2 / exposure), "vdv": i4**0.25, "mtvv": math.sqrt(np.max(cum - back))}


# -- post-hoc digital filtering -----------------------------------------------------------------------


def _wk_sos(fs: float):
    num, den = weighting_transfer_function("Wk")
    z, p, k = signal.tf2zpk(num, den)
    return signal.zpk2sos(*signal.bilinear_zpk(z, p, k, fs))


def digital_metrics(res, points: dict, refine: int) -> dict:
    """a_w at the samples and the metrics of each point by digital filtering of the samples."""
    dt = (res.t[-1] - res.t[0]) / (res.t.size - 1) / refine
    tu = np.arange(0.0, res.t[-1] + 0.5 * dt, dt)
    sos = _wk_sos(1.0 / dt)
    out = {}
    for name, w in points.items():
        front, rear = res.points["front_axle"], res.points["rear_axle"]
        a = (1 - w) * front.acceleration + w * rear.acceleration
        j = (1 - w) * front.jerk + w * rear.jerk
        aw = signal.sosfilt(sos, hermite_interpolate(res.t, a, j, tu))
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (aw[1:] ** 2 + aw[:-1] ** 2) * dt)])
        running = cum - np.interp(tu - 1.0, tu, cum, left=0.0)  # exactly 1 s back, linear between samples
        exposure = (PERIODS * S + res.wheelbase) / (res.x[-1] - res.x[0]) * res.t[-1]  # until the rear wheel is off
        out[name] = {
            "aw_at_samples": np.interp(res.t, tu, aw),
            "weighted_rms": math.sqrt(np.interp(exposure, tu, cum) / exposure),
            "vdv": np.trapezoid(aw**4, dx=dt) ** 0.25,
            "mtvv": math.sqrt(float(np.max(running))),
        }
    return out


# -- timing ------------------------------------------------------------------------------------------


def run_case(name: str, bus: Bus, v: float, repeats, budget: float, blocks: int, n_fine: int) -> dict:
    route = Route.single(CosineSection(H, S, PERIODS))
    rear_end = bus.body_range[1]
    points = {"front_axle": 0.0, "rear_axle": 1.0, f"seat@{rear_end:g}": rear_end / bus.wheelbase}
    bdf = SolverOptions(method="bdf")

    def plain():
        return simulate(bus, route, v, tail=TAIL)

    def weighted():
        return simulate(bus, route, v, tail=TAIL, comfort=True)

    def weighted_metrics():
        res = weighted()
        return res, {n: comfort_metrics(res, w * bus.wheelbase) for n, w in points.items()}

    builds = {}
    for label, fn in (("plain", plain), ("weighted", weighted)):
        t0 = time.perf_counter()
        fn()
        builds[label] = (time.perf_counter() - t0) * 1e3
    methods = {
        "plain": plain,
        "plain-bdf": lambda: simulate(bus, route, v, tail=TAIL, options=bdf),
        "weighted": weighted,
        "weighted+metrics": weighted_metrics,
        "digital": lambda: digital_metrics(plain(), points, 1),
        "digital-fine": lambda: digital_metrics(plain(), points, 16),
    }

    # accuracy (untimed runs)
    res = weighted()
    taus = [res.t[res.phase_index == k] - res.t[res.phase_index == k][0] for k in range(res.phase_index.max() + 1)]
    exact = exact_weighted(bus, v, taus, n_fine)
    ref = {n: exact_metrics(exact["fine"], exact["exposure"], w) for n, w in points.items()}
    ex_aw = {n: (1 - w) * exact["samples"]["front"] + w * exact["samples"]["rear"] for n, w in points.items()}
    errors = {}
    model = weighted_metrics()[1]
    model_aw = {n: res.point_at(w * bus.wheelbase).weighted_acceleration for n, w in points.items()}
    for method, got, aw in (
        ("weighted", model, model_aw),
        ("digital", (d := digital_metrics(plain(), points, 1)), {n: d[n]["aw_at_samples"] for n in points}),
        ("digital-fine", (d := digital_metrics(plain(), points, 16)), {n: d[n]["aw_at_samples"] for n in points}),
    ):
        errors[method] = {
            "aw_samples": max(float(np.max(np.abs(aw[n] - ex_aw[n])) / np.max(np.abs(ex_aw[n]))) for n in points),
            **{m: max(abs(got[n][m] / ref[n][m] - 1) for n in points) for m in METRICS},
        }
    errors["weighted+metrics"] = errors["weighted"]

    times = {m: [] for m in methods}
    gc.collect()
    was = gc.isenabled()
    gc.disable()
    try:
        for k in range(blocks):
            for m, fn in methods.items():
                n = None if repeats is None else repeats * (k + 1) // blocks - repeats * k // blocks
                if n != 0:
                    times[m] += time_calls(fn, n, budget / blocks)
    finally:
        if was:
            gc.enable()
    med = {m: float(np.median(t)) for m, t in times.items()}
    out = {
        m: {"repeats": len(times[m]), "median_ms": med[m] * 1e3, "min_ms": float(np.min(times[m])) * 1e3,
            "ratio_to_plain": med[m] / med["plain"], "errors": errors.get(m)}
        for m in methods
    }
    ratio = med["weighted"] / med["plain"]
    return {
        "case": f"{name} v={v:g}",
        "samples": int(res.x.size),
        "build_ms": builds,
        "methods": out,
        "weighted_over_plain": ratio,
        "weighted_over_plain_bdf": med["weighted"] / med["plain-bdf"],
        "reference": {n: ref[n] for n in points},
        "pass": bool(ratio <= GOAL_RATIO),
    }


def report(results: dict) -> str:
    lines = [
        "busopt comfort benchmark: halfcar, cosine section h = 0.03 m, s = 10.6 m, 2 periods, tail 20 m",
        "errors against the exact expm solution: a_w at the samples (/ peak |a_w|), relative a_w, VDV, MTVV; "
        "worst of front axle, rear axle, rear end",
        "",
    ]
    for case in results["cases"]:
        lines.append(f"== {case['case']}: {case['samples']} samples; first calls (build + run) "
                     f"plain {case['build_ms']['plain']:.0f} ms, weighted {case['build_ms']['weighted']:.0f} ms")
        lines.append(f"{'method':<17} {'N':>5} {'median ms':>10} {'min ms':>8} {'x plain':>8} "
                     f"{'a_w(t) err':>11} {'a_w err':>9} {'VDV err':>9} {'MTVV err':>9}")
        for m, r in case["methods"].items():
            e = r["errors"]
            errs = (f"{e['aw_samples']:>11.1e} {e['weighted_rms']:>9.1e} {e['vdv']:>9.1e} {e['mtvv']:>9.1e}"
                    if e else "")
            lines.append(f"{m:<17} {r['repeats']:>5} {r['median_ms']:>10.2f} {r['min_ms']:>8.2f} "
                         f"{r['ratio_to_plain']:>8.2f} {errs}")
        lines.append(f"   weighted / plain = {case['weighted_over_plain']:.2f}x (goal <= {GOAL_RATIO:g}x: "
                     f"{'PASS' if case['pass'] else 'MISS'}); weighted / plain-bdf = "
                     f"{case['weighted_over_plain_bdf']:.2f}x")
        lines.append("")
    lines.append(f"GOAL {GOAL}: {'PASS' if results['pass'] else 'MISS'} (all cases)")
    return "\n".join(lines)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per method (default: --budget)")
    parser.add_argument("--budget", type=float, default=1.5, help="seconds per method and case")
    parser.add_argument("--quick", action="store_true", help="v = 8 m/s only, 2 repeats, coarser reference (tests)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    args = parser.parse_args(argv)
    if args.repeats is not None and args.repeats < 1:
        parser.error("--repeats must be >= 1")
    repeats = 2 if args.quick and args.repeats is None else args.repeats
    blocks = 5 if repeats is None else min(5, repeats)
    n_fine = 10001 if args.quick else 40001
    speeds = SPEEDS[-1:] if args.quick else SPEEDS
    cases = [run_case(name, make(), v, repeats, args.budget, blocks, n_fine) for name, make in CASES for v in speeds]
    results = {
        "scenario": {"model": "halfcar", "h": H, "s": S, "periods": PERIODS, "tail": TAIL, "speeds": list(speeds),
                     "reference_points_per_phase": n_fine},
        "goal": GOAL,
        "cases": cases,
        "pass": all(c["pass"] for c in cases),
    }
    print(json.dumps(results, indent=1) if args.json else report(results))
    return results


if __name__ == "__main__":
    main()
