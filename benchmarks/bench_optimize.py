#!/usr/bin/env python
"""Time one stiffness optimisation and one speed-limit recommendation against the scipy route.

Scenario (the paper's, as busopt runs it by default): Yutong ZK6105 (undamped ``halfcar``), cosine
section h = 0.03 m, s = 10.6 m, 2 periods, flat tail 20 m, seats 0, 4.5 and 9 m (the front axle,
the middle, the rear axle), default ``SolverOptions`` (CVODES Adams, reltol 1e-10, 0.05 m samples).

Case ``stiffness``: minimise the peak |a| at the rear seat (x = 9 m, the rear axle) at 6 m/s (the
paper's Table 6 speed) over (k_front, k_rear), subject to static sag in [0.05, 0.25] m and
suspension travel <= 0.08 m (busopt's defaults).

``busopt``
    ``optimize(bus, routes, speeds, OptimizeSettings(speeds=(6.0,)))``, default settings (13 x 13 scan at
    reltol 1e-6; IPOPT from the 5 best scan minima, two starts at a time, a start abandoned when it
    is 5 % above a finished one and converging there or stalled; CVODES at reltol 1e-8 inside the
    NLP).
    Timed cold (first call: builds the integrators and the NLP) and warm (median of repeats); the
    result includes the comparisons (4 more designs, simulated at reltol 1e-10) and the figure data.
``busopt fast``
    The same with a 9 x 9 scan and one IPOPT start: what the time goal would need.
``scipy DE``
    What a user would otherwise write: ``scipy.optimize.differential_evolution`` (defaults,
    ``seed=0``, polish on) over the box the sag limits allow (busopt's scan box), the objective
    one ``solve_ivp`` simulation (LSODA, rtol 1e-8, atol 1e-10, the halfcar written in numpy, phase by
    phase, ``t_eval`` on busopt's sample grid) scored by the Hermite-refined peak, plus a penalty
    1e3 x max(0, travel - 0.08) m.
``scipy NM``
    ``scipy.optimize.minimize(method="Nelder-Mead")`` from the config's bus clipped into the box:
    cheap, local.

Every optimum is re-scored by the exact matrix-exponential solution (``tests/exact.py``), so
"equal or better optimum" is judged by an oracle that shares no code with either side.

Case ``speed-limit``: the recommended limit for the same bus and road under peak |a| <= 0.5 m/s^2
at the three seats (for a rigid body the maximum over seats is at the end seats, here the axles),
speeds 1 to 20 m/s.

``busopt``
    ``speed_limits(bus, routes, SpeedLimitSettings())``: scan every 0.25 m/s in one thread-mapped batch,
    then root finding on each crossing to 0.01 m/s (busopt.band_edges: per-seat estimates, Illinois and
    bisection as safeguards).
``scipy``
    The same scan with ``solve_ivp`` (LSODA, rtol 1e-8), then ``scipy.optimize.brentq`` (xtol
    0.01) on each sign change.

Both limits are checked with the exact solution at the limit and at limit + 0.01 m/s.

Goals: an optimisation under 1 s, a speed limit under 0.1 s, and at least 10x faster than the
scipy route at an equal or better optimum. The machine is shared: the medians are reported with
the minimum and the number of repeats; only ratios measured in this one process mean anything.

Usage::

    python benchmarks/bench_optimize.py             # a few minutes (differential evolution is slow)
    python benchmarks/bench_optimize.py --quick --json
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.optimize import brentq, differential_evolution, minimize  # noqa: E402

from busopt.bus import Bus  # noqa: E402
from busopt.comfort import ComfortCriterion  # noqa: E402
from busopt.config import DEFAULT_COMPARISONS  # noqa: E402
from busopt.optimize import OptimizeInputs, OptimizeSettings, optimize  # noqa: E402
from busopt.road import CosineSection, Route  # noqa: E402
from busopt.simulate import SolverOptions  # noqa: E402
from busopt.speed_limit import SpeedLimitSettings, speed_limits  # noqa: E402
from baseline import hermite_peak  # noqa: E402
from exact import exact_halfcar, exact_peaks  # noqa: E402

H, S, PERIODS, TAIL = 0.03, 10.6, 2, 20.0
SPEED = 6.0
SEATS = (0.0, 4.5, 9.0)
SAG, TRAVEL, LIMIT = (0.05, 0.25), 0.08, 0.5
RTOL, ATOL = 1e-8, 1e-10
G = 9.81
GOAL = "optimisation < 1 s, speed limit < 0.1 s, both >= 10x faster than scipy at an equal or better optimum"


# -- the halfcar in plain numpy, as a user would write it ------------------------------------------


class ScipyCrossing:
    """Heave and pitch over the cosine section with ``solve_ivp``, phase by phase, on busopt's grid."""

    def __init__(self, bus: Bus, spacing: float = 0.05, min_samples: int = 41, method: str = "LSODA"):
        self.m, self.I = bus.mass, bus.pitch_inertia
        self.b, self.c = bus.cg_to_front_axle, bus.cg_to_rear_axle
        self.L = self.b + self.c
        ell = PERIODS * S
        self.layout = [(0.0, self.L, True, False), (self.L, ell, True, True),
                       (ell, ell + self.L, False, True), (ell + self.L, ell + self.L + TAIL, False, False)]
        self.n = [max(min_samples, math.ceil((x1 - x0) / spacing) + 1) for x0, x1, _, _ in self.layout]
        self.method = method
        self.nfev = 0

    def peaks(self, kf, kr, cf, cr, v) -> dict:
        """Hermite-refined peaks: |a| at the front and rear axle, |deflection| at each."""
        m, I, b, c, L = self.m, self.I, self.b, self.c, self.L
        w = 2 * math.pi * v / S

        def road(t, entry, on):
            if not on:
                z = np.zeros_like(t)
                return z, z, z
            phi = w * (t - entry / v)
            return H * (np.cos(phi) - 1), -H * w * np.sin(phi), -H * w * w * np.cos(phi)

        X0 = np.zeros(4)
        best = {"a_front": 0.0, "a_rear": 0.0, "d_front": 0.0, "d_rear": 0.0}
        for (x0, x1, fo, ro), n in zip(self.layout, self.n):
            def f(t, X, fo=fo, ro=ro):
                z, th, dz, dth = X
                yA = dyA = yB = dyB = 0.0
                if fo:
                    yA, dyA = H * (math.cos(w * t) - 1), -H * w * math.sin(w * t)
                if ro:
                    p = w * (t - L / v)
                    yB, dyB = H * (math.cos(p) - 1), -H * w * math.sin(p)
                FA = -kf * (z + b * th - yA) - cf * (dz + b * dth - dyA)
                FB = -kr * (z - c * th - yB) - cr * (dz - c * dth - dyB)
                return np.array([dz, dth, (FA + FB) / m, (b * FA - c * FB) / I])

            t = np.linspace(x0 / v, x1 / v, n)
            sol = solve_ivp(f, (t[0], t[-1]), X0, method=self.method, t_eval=t, rtol=RTOL, atol=ATOL)
            self.nfev += sol.nfev
            z, th, dz, dth = sol.y
            X0 = sol.y[:, -1].copy()
            yA, dyA, ddyA = road(t, 0.0, fo)
            yB, dyB, ddyB = road(t, L, ro)
            zA, zB, vA, vB = z + b * th, z - c * th, dz + b * dth, dz - c * dth
            FA = -kf * (zA - yA) - cf * (vA - dyA)
            FB = -kr * (zB - yB) - cr * (vB - dyB)
            aA, aB = (FA + FB) / m + b * (b * FA - c * FB) / I, (FA + FB) / m - c * (b * FA - c * FB) / I
            dFA = -kf * (vA - dyA) - cf * (aA - ddyA)
            dFB = -kr * (vB - dyB) - cr * (aB - ddyB)
            jA = (dFA + dFB) / m + b * (b * dFA - c * dFB) / I
            jB = (dFA + dFB) / m - c * (b * dFA - c * dFB) / I
            for key, (val, der) in {"a_front": (aA, jA), "a_rear": (aB, jB),
                                    "d_front": (zA - yA, vA - dyA), "d_rear": (zB - yB, vB - dyB)}.items():
                best[key] = max(best[key], hermite_peak(t, val, der))
        return best


# -- the exact oracle -----------------------------------------------------------------------------


def exact(bus: Bus, kf, kr, v) -> dict:
    res = exact_halfcar(bus.mass, bus.pitch_inertia, bus.cg_to_front_axle, bus.cg_to_rear_axle, kf, kr,
                        bus.c_front, bus.c_rear, H, S, PERIODS * S, v, TAIL, n_per_phase=801)
    p = exact_peaks(res)
    return {"a_front": p["front_axle_acceleration"], "a_rear": p["rear_axle_acceleration"],
            "d_front": p["front_axle_deflection"], "d_rear": p["rear_axle_deflection"]}


# -- timing helpers ------------------------------------------------------------------------------


def timed(fn, repeats: int):
    """(last result, [seconds]) of ``repeats`` calls with the garbage collector off."""
    times, out = [], None
    for _ in range(repeats):
        gc.collect()
        gc.disable()
        try:
            t0 = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t0)
        finally:
            gc.enable()
    return out, times


def stats(times) -> dict:
    return {"median_s": statistics.median(times), "min_s": min(times), "repeats": len(times)}


# -- cases -----------------------------------------------------------------------------------------


def config(bus: Bus, speeds=(SPEED,)) -> OptimizeInputs:
    route = Route.single(CosineSection(H, S, PERIODS), "paper section")
    return OptimizeInputs(bus=bus, routes=(route,), speeds=speeds, seats=SEATS, tail=TAIL, options=SolverOptions(),
                          criterion=ComfortCriterion("peak", LIMIT))


def run_optimize(cfg: OptimizeInputs, settings: OptimizeSettings, comparisons=()) -> dict:
    """:func:`busopt.optimize.optimize` on the case, as the ``result.json`` content."""
    return optimize(cfg.bus, cfg.routes, cfg.speeds, settings, model=cfg.model, tail=cfg.tail, options=cfg.options,
                    criterion=cfg.criterion, seats=cfg.seats, comparisons=comparisons).to_dict()


def run_speed_limit(cfg: OptimizeInputs, settings: SpeedLimitSettings) -> dict:
    """:func:`busopt.speed_limit.speed_limits` on the case, as the ``speed_limits.json`` content."""
    return speed_limits(cfg.bus, cfg.routes, settings, model=cfg.model, tail=cfg.tail, options=cfg.options,
                        criterion=cfg.criterion, seats=cfg.seat_positions).to_dict()


def stiffness_case(quick: bool, repeats: int) -> dict:
    bus = Bus.yutong_zk6105()
    cfg = config(bus)
    settings = OptimizeSettings(speeds=(SPEED,), sag_bounds=SAG, travel_max=TRAVEL)
    if quick:  # the tests' smoke run: a smaller search, same code paths
        settings = OptimizeSettings(speeds=(SPEED,), sag_bounds=SAG, travel_max=TRAVEL, scan_points=9, starts=2)
    t0 = time.perf_counter()
    cold = run_optimize(cfg, settings, comparisons=DEFAULT_COMPARISONS)
    cold_s = time.perf_counter() - t0
    # --quick: the cold run stands in for the warm ones (the builds are a small part of it)
    result, times = (cold, [cold_s]) if quick else timed(lambda: run_optimize(cfg, settings, comparisons=DEFAULT_COMPARISONS), repeats)
    box = [(bus.mass * bus.cg_to_rear_axle / bus.wheelbase * G / SAG[1], bus.mass * bus.cg_to_rear_axle / bus.wheelbase * G / SAG[0]),
           (bus.mass * bus.cg_to_front_axle / bus.wheelbase * G / SAG[1], bus.mass * bus.cg_to_front_axle / bus.wheelbase * G / SAG[0])]
    def summary(result, times, cold_s):
        return {**stats(times), "cold_s": cold_s, "k_front": result["k_front"], "k_rear": result["k_rear"],
                "objective": result["objective"], "success": result["success"],
                "evaluations": {"scan_crossings": result["scan"]["crossings"],
                                "ipopt_iterations_all_starts": result["iterations_all_starts"]},
                "start_won": result["start_won"]}

    methods = {"busopt": summary(result, times, cold_s)}
    fast = OptimizeSettings(speeds=(SPEED,), sag_bounds=SAG, travel_max=TRAVEL, scan_points=9, starts=1)
    fast_result, fast_times = timed(lambda: run_optimize(cfg, fast, comparisons=DEFAULT_COMPARISONS), repeats)
    methods["busopt fast"] = summary(fast_result, fast_times, None)
    crossing = ScipyCrossing(bus)
    g_scale = 1e5

    def objective(x):
        p = crossing.peaks(x[0] * g_scale, x[1] * g_scale, bus.c_front, bus.c_rear, SPEED)
        return p["a_rear"] + 1e3 * max(0.0, max(p["d_front"], p["d_rear"]) - TRAVEL)

    scaled_box = [(lo / g_scale, hi / g_scale) for lo, hi in box]
    crossing.nfev = 0
    t0 = time.perf_counter()
    de = differential_evolution(objective, scaled_box, seed=0, maxiter=3 if quick else 1000, polish=not quick)
    de_s = time.perf_counter() - t0
    methods["scipy DE"] = {"median_s": de_s, "min_s": de_s, "repeats": 1, "k_front": de.x[0] * g_scale,
                           "k_rear": de.x[1] * g_scale, "objective": float(de.fun), "success": bool(de.success),
                           "evaluations": {"simulations": int(de.nfev), "rhs_calls": crossing.nfev}}
    start = np.clip([bus.k_front / g_scale, bus.k_rear / g_scale], [b[0] for b in scaled_box], [b[1] for b in scaled_box])
    crossing.nfev = 0

    def bounded(x):
        inside = all(lo <= xi <= hi for xi, (lo, hi) in zip(x, scaled_box))
        return objective(x) if inside else 1e3

    t0 = time.perf_counter()
    nm = minimize(bounded, start, method="Nelder-Mead", options={"maxfev": 20 if quick else 400, "xatol": 1e-3, "fatol": 1e-5})
    nm_s = time.perf_counter() - t0
    methods["scipy NM"] = {"median_s": nm_s, "min_s": nm_s, "repeats": 1, "k_front": nm.x[0] * g_scale,
                           "k_rear": nm.x[1] * g_scale, "objective": float(nm.fun), "success": bool(nm.success),
                           "evaluations": {"simulations": int(nm.nfev), "rhs_calls": crossing.nfev}}
    for name, r in methods.items():
        e = exact(bus, r["k_front"], r["k_rear"], SPEED)
        r["objective_exact"] = e["a_rear"]
        r["travel_exact"] = max(e["d_front"], e["d_rear"])
    best_scipy = min(methods["scipy DE"]["objective_exact"], methods["scipy NM"]["objective_exact"])
    busopt = methods["busopt"]
    ratio = methods["scipy DE"]["median_s"] / busopt["median_s"]
    return {
        "case": "stiffness: peak |a| at the rear seat, 6 m/s, sag 0.05-0.25 m, travel <= 0.08 m",
        "methods": methods,
        "speedup_vs_scipy_DE": ratio,
        "busopt_error_vs_exact": abs(busopt["objective"] - busopt["objective_exact"]),
        "busopt_optimum_no_worse": bool(busopt["objective_exact"] <= best_scipy * (1 + 1e-6)),
        "pass": bool(busopt["median_s"] < 1.0 and ratio >= 10 and busopt["objective_exact"] <= best_scipy * (1 + 1e-6)),
    }


def speed_limit_case(quick: bool, repeats: int) -> dict:
    bus = Bus.yutong_zk6105()
    cfg = config(bus)
    settings = SpeedLimitSettings(v_min=1.0, v_max=20.0, scan_step=0.25, tolerance=0.01)
    t0 = time.perf_counter()
    run_speed_limit(cfg, settings)
    cold_s = time.perf_counter() - t0
    result, times = timed(lambda: run_speed_limit(cfg, settings), repeats)
    road = result["roads"][0]
    methods = {"busopt": {**stats(times), "cold_s": cold_s, "limit": road["recommended_limit"], "bands": road["bands"],
                          "evaluations": {"simulations": road["evaluations"]}}}
    crossing = ScipyCrossing(bus)
    speeds = settings.scan_speeds if not quick else settings.scan_speeds[::4]
    count = {"n": 0}

    def crit(v):
        count["n"] += 1
        p = crossing.peaks(bus.k_front, bus.k_rear, bus.c_front, bus.c_rear, float(v))
        return max(p["a_front"], p["a_rear"]) - LIMIT

    t0 = time.perf_counter()
    values = np.array([crit(v) for v in speeds])
    ok = values <= 0
    limit = float(speeds[-1])
    bands_edges = []
    for i in np.flatnonzero(ok[:-1] != ok[1:]):
        bands_edges.append(brentq(crit, speeds[i], speeds[i + 1], xtol=0.01))
    if ok[0]:
        limit = bands_edges[0] if bands_edges else float(speeds[-1])
    sc_s = time.perf_counter() - t0
    methods["scipy"] = {"median_s": sc_s, "min_s": sc_s, "repeats": 1, "limit": limit, "edges": bands_edges,
                        "evaluations": {"simulations": count["n"], "rhs_calls": crossing.nfev}}
    for r in methods.values():
        at = exact(bus, bus.k_front, bus.k_rear, r["limit"])
        above = exact(bus, bus.k_front, bus.k_rear, r["limit"] + 0.01)
        r["criterion_exact_at_limit"] = max(at["a_front"], at["a_rear"])
        r["criterion_exact_at_limit_plus_tol"] = max(above["a_front"], above["a_rear"])
    b = methods["busopt"]
    ratio = methods["scipy"]["median_s"] / b["median_s"]
    bracketed = b["criterion_exact_at_limit"] <= LIMIT * (1 + 1e-6) and b["criterion_exact_at_limit_plus_tol"] > LIMIT
    return {
        "case": "speed limit: peak |a| <= 0.5 m/s^2 at seats 0, 4.5, 9 m, 1-20 m/s, tolerance 0.01 m/s",
        "methods": methods,
        "speedup_vs_scipy": ratio,
        "busopt_limit_bracketed_by_exact": bool(bracketed),
        "limits_agree": bool(abs(b["limit"] - methods["scipy"]["limit"]) <= 0.02),
        "pass": bool(b["median_s"] < 0.1 and ratio >= 10 and bracketed),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="one repeat, a 9 x 9 scan with 2 starts, truncated scipy runs (for the tests)")
    parser.add_argument("--repeats", type=int, default=None, help="warm busopt repeats (default 3, quick 1)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    out = {"goal": GOAL, "quick": args.quick,
           "cases": [stiffness_case(args.quick, repeats), speed_limit_case(args.quick, repeats)]}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for case in out["cases"]:
        print(case["case"])
        for name, r in case["methods"].items():
            extra = (f"objective {r['objective']:.5f} (exact {r['objective_exact']:.5f}) m/s^2 at "
                     f"k = {r['k_front']:.0f} / {r['k_rear']:.0f} N/m" if "objective" in r
                     else f"limit {r['limit']:.3f} m/s (exact criterion {r['criterion_exact_at_limit']:.4f} at it, "
                          f"{r['criterion_exact_at_limit_plus_tol']:.4f} 0.01 above)")
            cold = f", cold {r['cold_s']:.3f} s" if r.get("cold_s") is not None else ""
            print(f"  {name:11s} median {r['median_s']:.3f} s (min {r['min_s']:.3f}, n={r['repeats']}{cold}); "
                  f"{r['evaluations']}; {extra}")
        ratio = case.get("speedup_vs_scipy_DE", case.get("speedup_vs_scipy"))
        print(f"  speed-up {ratio:.1f}x; pass: {case['pass']}")
    print(f"goal: {GOAL}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
