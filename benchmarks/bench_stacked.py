#!/usr/bin/env python
"""Stacked crossings (``busopt/stack.py``) against one crossing per CVODES call and scipy LSODA.

Scenario (the paper's section): cosine section h = 0.03 m, s = 10.6 m, 2 periods, flat tail 20 m,
the Yutong ZK6105 (undamped ``halfcar``), default 0.05 m output grid. A batch of ``N`` crossings
(1000; ``--quick`` 100) at speeds evenly spread over 2-20 m/s; the output rows a speed scan reads
(axle accelerations and jerks).

Cases, every one timed in this one process (median of interleaved repeats, ``baseline.py``):

``batch``
    Per-crossing time of ``Crossing.evaluate`` on the whole batch, stacked (the default) and one
    crossing per CVODES call (``stacked=False``, thread-mapped), at reltol 1e-6, 1e-8, 1e-10
    (abstol reltol / 100; a stack runs at :data:`busopt.stack.STACK_TIGHTENING` times tighter),
    and ``solve_ivp`` LSODA (numpy right-hand side, phase by phase, ``t_eval`` on busopt's grid,
    Hermite-refined peaks, on a subset of the speeds) at rtol 1e-6, 1e-8, 1e-10. Peak error: the
    worst relative error of the refined front and rear axle |acceleration| peaks over the batch
    (LSODA: its subset) against one-at-a-time busopt at reltol 1e-13 on the same grid. The
    stacked time at LSODA's error is interpolated log-log between the stacked points (the ratio
    at equal peak error). Goal: >= 30x LSODA per crossing at equal peak error (aim 100x).
``speed_limit``
    ``speed_limits()`` on the paper's case (peak |a| <= 0.5 m/s^2, 1-20 m/s) through CVODES
    (``speed_limit.EXACT`` off: by default this case takes the exact discretisation, timed by
    ``benchmarks/bench_speed_limit.py``), warm, stacked and not (``Crossing.evaluate`` patched to
    ``stacked=False``).
``design_scan``
    The optimiser's design scan (``Run.scan``: 13 x 13 designs, 4 scenarios each, reltol 1e-6),
    warm, stacked and not.
``sensitivities``
    The forward derivative of a 50-crossing stack's outputs with respect to all 50 speeds (one
    direction: the members are independent) and to one bus parameter, against the plain stack.

Usage::

    python benchmarks/bench_stacked.py              # a few minutes
    python benchmarks/bench_stacked.py --quick --json
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from baseline import hermite_peak as baseline_peak, time_interleaved  # noqa: E402
from busopt import batch, speed_limit  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.crossing import OUTPUT_ROW  # noqa: E402
from busopt.models import get_model  # noqa: E402
from busopt.models.common import pack  # noqa: E402
from busopt.optimize.design import OptimizeInputs  # noqa: E402
from busopt.optimize.run import Run  # noqa: E402
from busopt.optimize.settings import OptimizeSettings  # noqa: E402
from busopt.peaks import hermite_peak  # noqa: E402
from busopt.phases import SolverOptions  # noqa: E402
from busopt.road import CosineSection, Route  # noqa: E402
from busopt.speed_limit import speed_limits  # noqa: E402
from busopt.speed_limit_settings import SpeedLimitSettings  # noqa: E402
from busopt.stack import STACK_SIZE, STACK_TIGHTENING, stack_key, stacked_crossing_function  # noqa: E402

H, S, PERIODS, TAIL = 0.03, 10.6, 2, 20.0
BUS = Bus.yutong_zk6105()
ROUTE = Route.single(CosineSection(H, S, PERIODS), "paper section")
ROWS = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear")
TOLERANCES = (1e-6, 1e-8, 1e-10)
GOAL = "stacked >= 30x LSODA per crossing at equal peak error (aim 100x); the speed limit: bench_speed_limit.py"


def _crossing(reltol: float) -> batch.Crossing:
    return batch.Crossing(ROUTE, BUS.wheelbase, TAIL, "halfcar", SolverOptions(reltol=reltol, abstol=reltol * 1e-2))


def _peaks(crossing, Y, speeds) -> np.ndarray:
    """Refined |acceleration| peaks (axle, crossing)."""
    t = crossing.times(speeds)
    return np.array([hermite_peak(t, Y[OUTPUT_ROW[f"ddz_{a}"]], Y[OUTPUT_ROW[f"jerk_{a}"]], crossing.runs)
                     for a in ("front", "rear")])


def _lsoda(speeds, grid, rtol: float) -> np.ndarray:
    """The same crossings with solve_ivp LSODA, the half car in numpy: peaks (axle, crossing)."""
    b, c, m, inertia = BUS.cg_to_front_axle, BUS.cg_to_rear_axle, BUS.mass, BUS.pitch_inertia
    kf, kr, L, ell = BUS.k_front, BUS.k_rear, BUS.wheelbase, PERIODS * S
    edges = [0.0, L, ell, ell + L, ell + L + TAIL]  # the section is longer than the wheelbase
    out = np.empty((2, len(speeds)))
    for j, v in enumerate(speeds):
        w = 2 * math.pi * v / S

        def road(t, entry, on):
            phi = w * (t - entry / v)
            return (H * (np.cos(phi) - 1), -H * w * np.sin(phi)) if on else (0 * t, 0 * t)

        X0, best = np.zeros(4), [0.0, 0.0]
        for k, n in enumerate(grid):
            front_on, rear_on = k < 2, 1 <= k < 3

            def f(t, X):
                yA, dyA = road(t, 0.0, front_on)
                yB, dyB = road(t, L, rear_on)
                FA, FB = -kf * (X[0] + b * X[1] - yA), -kr * (X[0] - c * X[1] - yB)
                return np.array([X[2], X[3], (FA + FB) / m, (b * FA - c * FB) / inertia])

            t_eval = np.linspace(edges[k] / v, edges[k + 1] / v, n)
            sol = solve_ivp(f, (t_eval[0], t_eval[-1]), X0, method="LSODA", t_eval=t_eval, rtol=rtol, atol=rtol * 1e-2)
            X0 = sol.y[:, -1]
            z, th, dz, dth = sol.y
            (yA, dyA), (yB, dyB) = road(t_eval, 0.0, front_on), road(t_eval, L, rear_on)
            FA, FB = -kf * (z + b * th - yA), -kr * (z - c * th - yB)
            dFA, dFB = -kf * (dz + b * dth - dyA), -kr * (dz - c * dth - dyB)
            acc = ((FA + FB) / m + b * (b * FA - c * FB) / inertia, (FA + FB) / m - c * (b * FA - c * FB) / inertia)
            jerk = ((dFA + dFB) / m + b * (b * dFA - c * dFB) / inertia, (dFA + dFB) / m - c * (b * dFA - c * dFB) / inertia)
            best = [max(best[i], baseline_peak(t_eval, acc[i], jerk[i])) for i in range(2)]
        out[:, j] = best
    return out


def _median_ms(times) -> float:
    return 1e3 * float(np.median(times))


def _at_error(points: list, error: float) -> float:
    """Time [ms] of a method at ``error``, log-log between its points (loosest first); the end
    points' times beyond them."""
    errs = np.log([p["worst_rel_peak_error"] for p in points])
    ms = np.log([p["ms_per_crossing"] for p in points])
    order = np.argsort(errs)
    return float(np.exp(np.interp(math.log(error), errs[order], ms[order])))


def batch_case(n: int, n_lsoda: int, repeats: int) -> dict:
    """Per-crossing times and worst peak errors of the three methods at each tolerance."""
    bus = np.array(pack(get_model("halfcar"), BUS))
    speeds = np.linspace(2.0, 20.0, n)
    reference = _crossing(1e-13)
    ref = _peaks(reference, reference.evaluate(bus, speeds, ROWS, stacked=False), speeds)
    subset = np.linspace(0, n - 1, n_lsoda).round().astype(int)
    grid = [p.n_samples for p in reference.phases]
    points = {"stacked": [], "one at a time": [], "LSODA": []}
    for reltol in TOLERANCES:
        crossing = _crossing(reltol)
        runs = {"stacked": lambda: crossing.evaluate(bus, speeds, ROWS),
                "one at a time": lambda: crossing.evaluate(bus, speeds, ROWS, stacked=False)}
        values = {name: _peaks(crossing, run(), speeds) for name, run in runs.items()}  # builds
        values["LSODA"] = _lsoda(speeds[subset], grid, reltol)
        runs["LSODA"] = lambda: _lsoda(speeds[subset], grid, reltol)
        times = time_interleaved(runs, repeats, 0.0, min(repeats, 3))  # a slow spell hits all three
        for name, peaks in values.items():
            want = ref[:, subset] if name == "LSODA" else ref
            count = len(subset) if name == "LSODA" else n
            points[name].append({"reltol": reltol, "ms_per_crossing": _median_ms(times[name]) / count,
                                 "worst_rel_peak_error": float(np.max(np.abs(peaks - want) / want)),
                                 "repeats": len(times[name])})
    ratios = [{"lsoda_reltol": p["reltol"], "error": p["worst_rel_peak_error"],
               "lsoda_over_stacked": p["ms_per_crossing"] / _at_error(points["stacked"], p["worst_rel_peak_error"]),
               "lsoda_over_one_at_a_time": p["ms_per_crossing"] / _at_error(points["one at a time"], p["worst_rel_peak_error"])}
              for p in points["LSODA"]]
    return {"crossings": n, "lsoda_crossings": len(subset), "points": points, "at_equal_error": ratios}


def _time_both(call, repeats: int) -> dict:
    """Warm median [ms] of ``call()`` stacked and with ``Crossing.evaluate(..., stacked=False)``."""
    stacked = batch.Crossing.evaluate
    single = functools.partialmethod(stacked, stacked=False)

    def with_single():
        batch.Crossing.evaluate = single
        try:
            return call()
        finally:
            batch.Crossing.evaluate = stacked

    call(), with_single()  # builds
    times = time_interleaved({"stacked": call, "one at a time": with_single}, repeats, 0.0, min(repeats, 3))
    return {name: {"median_ms": _median_ms(t), "min_ms": 1e3 * min(t), "repeats": len(t)} for name, t in times.items()}


def speed_limit_case(repeats: int) -> dict:
    settings = SpeedLimitSettings()

    def call():
        return speed_limits(BUS, (ROUTE,), settings, tail=TAIL, seats=(0.0, 4.5, 9.0))

    speed_limit.EXACT = False  # the stacked CVODES path, not busopt.exponential's
    try:
        out = _time_both(call, repeats)
    finally:
        speed_limit.EXACT = True
    out["limit"] = call().roads[0].recommended_limit
    return out


def design_scan_case(repeats: int) -> dict:
    cfg = OptimizeInputs(bus=BUS, routes=(ROUTE,), speeds=(4.0, 6.0, 8.0, 10.0), seats=(0.0, 4.5, 9.0), tail=TAIL)
    run = Run(cfg, OptimizeSettings(), progress=lambda line: None)
    out = _time_both(run.scan, repeats)
    out["designs"], out["crossings"] = int(run.scan()["designs"].shape[0]), int(run.scan()["crossings"])
    return out


def sensitivity_case(repeats: int) -> dict:
    """Forward derivatives through one stack of STACK_SIZE members at reltol 1e-8."""
    crossing = _crossing(1e-8)
    rows = tuple(sorted(OUTPUT_ROW[r] for r in ROWS))
    fn = stacked_crossing_function("halfcar", crossing.structure, stack_key(crossing.options.integrator_key), STACK_SIZE, rows)
    bus = np.repeat(np.array(pack(get_model("halfcar"), BUS))[:, None], STACK_SIZE, axis=1)
    speeds = np.linspace(2.0, 20.0, STACK_SIZE)[None, :]
    fwd = fn.forward(1)
    y = fn(bus, speeds, crossing.road)
    seed_v, seed_bus = np.ones_like(speeds), np.zeros_like(bus)
    seed_bus[4, :] = 1.0  # k_front of every member
    calls = {"plain": lambda: fn(bus, speeds, crossing.road),
             "d/dspeed (all members)": lambda: fwd(bus, speeds, crossing.road, y, 0 * bus, seed_v, 0 * crossing.road),
             "d/dk_front (all members)": lambda: fwd(bus, speeds, crossing.road, y, seed_bus, 0 * speeds, 0 * crossing.road)}
    for call in calls.values():
        call()
    times = time_interleaved(calls, repeats, 0.0, min(repeats, 3))
    plain = _median_ms(times["plain"])
    return {"members": STACK_SIZE, **{name: {"median_ms": _median_ms(t), "over_plain": _median_ms(t) / plain}
                                      for name, t in times.items()}}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="100 crossings, 5 with LSODA, 1 repeat (for the tests)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the summary")
    args = parser.parse_args(argv)
    n, n_lsoda, repeats = (100, 5, 1) if args.quick else (1000, 40, 5)
    result = {"goal": GOAL, "stack_size": STACK_SIZE, "stack_tightening": STACK_TIGHTENING,
              "batch": batch_case(n, n_lsoda, repeats), "speed_limit": speed_limit_case(repeats if args.quick else 20),
              "design_scan": design_scan_case(repeats), "sensitivities": sensitivity_case(repeats)}
    ratio = min(r["lsoda_over_stacked"] for r in result["batch"]["at_equal_error"])
    result["pass"] = bool(ratio >= 30)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print(result)
    return result


def _print(result: dict) -> None:
    b = result["batch"]
    print(f"{b['crossings']} crossings 2-20 m/s (LSODA on {b['lsoda_crossings']}); ms per crossing, worst peak error")
    for name, points in b["points"].items():
        print(f"  {name:14s}" + "".join(f"  {p['reltol']:g}: {p['ms_per_crossing']:.4f} ms {p['worst_rel_peak_error']:.1e}"
                                         for p in points))
    for r in b["at_equal_error"]:
        print(f"  at LSODA's error {r['error']:.1e}: {r['lsoda_over_stacked']:.0f}x stacked, "
              f"{r['lsoda_over_one_at_a_time']:.0f}x one at a time")
    for case in ("speed_limit", "design_scan"):
        c = result[case]
        print(f"{case}: stacked {c['stacked']['median_ms']:.1f} ms, one at a time {c['one at a time']['median_ms']:.1f} ms")
    s = result["sensitivities"]
    print("sensitivities of one stack of", s["members"], ":",
          ", ".join(f"{k} {v['median_ms']:.1f} ms ({v['over_plain']:.2f}x)" for k, v in s.items() if k != "members"))
    print("goal:", result["goal"], "->", "met" if result["pass"] else "not met")


if __name__ == "__main__":
    main()
