#!/usr/bin/env python
"""Time one crossing: busopt ``simulate`` against scipy ``solve_ivp`` and the exact expm solution.

Scenario (the paper's section): cosine section h = 0.03 m, s = 10.6 m, 2 periods, flat tail 20 m,
``halfcar`` model, speed 8 m/s, two buses: the city-bus preset (damped) and the paper's Yutong
ZK6105 (undamped). The crossing has four phases, I, II, III and tail.

Methods (all in this one process, timed with ``time.perf_counter``):

``busopt``
    ``simulate(bus, route, 8.0, tail=20.0)`` with default ``SolverOptions`` (CVODES Adams,
    reltol 1e-10, abstol 1e-12, 0.05 m samples). Timed warm: the first call builds the CasADi
    functions; it is timed on its own and reported as the build time. Peaks from
    ``SimulationResult.peak`` (cubic Hermite refinement with the jerk).
``LSODA``, ``RK45``
    ``scipy.integrate.solve_ivp`` at rtol 1e-8, atol 1e-10 on the same halfcar equations written
    here in plain numpy (state ``[z, theta, z', theta']``, time as the independent variable),
    phase by phase with the state carried across the boundaries, no Jacobian supplied, and
    ``t_eval`` on exactly busopt's sample grid (same points per phase, both ends included).
    Accelerations and jerks at the samples come from the equations of motion (not from
    differencing), and the peaks from the same cubic Hermite refinement busopt uses, written
    out again here. That is what a user wanting the peak would do: the sampled maximum alone is
    off by ~1e-3 on this grid, and ``dense_output`` interpolants are less accurate than the
    Hermite cubic through exact values and slopes.
``exact``
    ``tests/exact.py`` ``exact_halfcar`` (matrix exponential of the augmented LTI system per
    phase) with as many samples per phase as busopt's longest phase; peaks from ``exact_peaks``.

What is timed: producing the samples (states, axle accelerations, jerks, deflections and their
rates) of the whole crossing; extracting the peaks is not timed (it is the same Hermite pass
for busopt and scipy). Each method runs ``N`` times (``--repeats``, else for about ``--budget``
seconds, 2 s by default) in five interleaved blocks, with the garbage collector off while timing;
the median is reported (and the minimum, the machine being shared), with the ratio of medians.

Error: the relative error of the peak |acceleration| and peak |deflection| of the front and the
rear axle, over the whole crossing and over each phase, against the exact solution's refined
continuous peaks (``exact_halfcar`` with 2001 samples per phase, ``exact_peaks``); the worst of
these 20 numbers is reported.

Goal: busopt at least 10x faster than LSODA at <= 1e-6 relative peak error.

OPENBLAS/OMP environment variables are left as they are (the exact solution's batched products
use whatever BLAS threading the environment gives).

Usage::

    python benchmarks/bench_simulate.py              # ~2 s per method and bus, ~20 s in all
    python benchmarks/bench_simulate.py --repeats 50
    python benchmarks/bench_simulate.py --quick --json
"""

from __future__ import annotations

import argparse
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
from scipy.integrate import solve_ivp  # noqa: E402

from busopt.bus import Bus  # noqa: E402
from busopt.road import CosineSection, Route  # noqa: E402
from busopt.simulate import simulate  # noqa: E402
from baseline import hermite_peak, time_interleaved  # noqa: E402
from exact import exact_halfcar, exact_peaks  # noqa: E402

H, S, PERIODS, TAIL, SPEED = 0.03, 10.6, 2, 20.0, 8.0
RTOL, ATOL = 1e-8, 1e-10
REFERENCE_SAMPLES = 2001
GOAL_SPEEDUP, GOAL_ERROR = 10.0, 1e-6
GOAL = "busopt at least 10x faster than LSODA at <= 1e-6 relative peak error"
POINTS = ("front_axle", "rear_axle")
QUANTITIES = ("acceleration", "deflection")
METHODS = ("busopt", "LSODA", "RK45", "exact")

CASES = (
    ("city-bus-12m (damped)", Bus.city_bus_12m),
    ("yutong-zk6105 (undamped)", Bus.yutong_zk6105),
)


# -- the halfcar in plain numpy, as a user would write it ------------------------------------------


class HalfCar:
    """Heave and pitch on a spring and damper per axle; road y = h (cos(2 pi x / s) - 1) on
    0 <= x <= periods * s under each wheel, front wheel at x = v t, rear wheel at x - L."""

    def __init__(self, bus: Bus):
        self.m, self.I = bus.mass, bus.pitch_inertia
        self.b, self.c = bus.cg_to_front_axle, bus.cg_to_rear_axle
        self.kf, self.kr, self.cf, self.cr = bus.k_front, bus.k_rear, bus.c_front, bus.c_rear
        self.L = self.b + self.c
        self.omega = 2 * math.pi * SPEED / S  # road frequency [rad/s]
        self.ell = PERIODS * S

    def road(self, t, entry, on):
        """y, dy/dt, d2y/dt2 under a wheel that meets the section at front-wheel travel ``entry``."""
        if not on:
            zero = 0.0 * t
            return zero, zero, zero
        phi = self.omega * (t - entry / SPEED)
        w = self.omega
        return H * (np.cos(phi) - 1), -H * w * np.sin(phi), -H * w * w * np.cos(phi)

    def rhs(self, front_on: bool, rear_on: bool):
        """dX/dt of one phase (which wheels are on the section is fixed inside a phase)."""
        m, I, b, c = self.m, self.I, self.b, self.c
        kf, kr, cf, cr = self.kf, self.kr, self.cf, self.cr
        w, L = self.omega, self.L

        def f(t, X):
            z, th, dz, dth = X
            yA = dyA = yB = dyB = 0.0
            if front_on:
                phi = w * t
                yA, dyA = H * (math.cos(phi) - 1), -H * w * math.sin(phi)
            if rear_on:
                phi = w * (t - L / SPEED)
                yB, dyB = H * (math.cos(phi) - 1), -H * w * math.sin(phi)
            FA = -kf * (z + b * th - yA) - cf * (dz + b * dth - dyA)
            FB = -kr * (z - c * th - yB) - cr * (dz - c * dth - dyB)
            return np.array([dz, dth, (FA + FB) / m, (b * FA - c * FB) / I])

        return f

    def outputs(self, t, X, front_on, rear_on) -> dict:
        """Axle accelerations, jerks, deflections and deflection rates at the samples (vectorised)."""
        m, I, b, c = self.m, self.I, self.b, self.c
        z, th, dz, dth = X
        yA, dyA, ddyA = self.road(t, 0.0, front_on)
        yB, dyB, ddyB = self.road(t, self.L, rear_on)
        zA, zB, vA, vB = z + b * th, z - c * th, dz + b * dth, dz - c * dth
        FA = -self.kf * (zA - yA) - self.cf * (vA - dyA)
        FB = -self.kr * (zB - yB) - self.cr * (vB - dyB)
        ddz, ddth = (FA + FB) / m, (b * FA - c * FB) / I
        aA, aB = ddz + b * ddth, ddz - c * ddth
        dFA = -self.kf * (vA - dyA) - self.cf * (aA - ddyA)
        dFB = -self.kr * (vB - dyB) - self.cr * (aB - ddyB)
        dddz, dddth = (dFA + dFB) / m, (b * dFA - c * dFB) / I
        return {
            "front_axle": {"acceleration": (aA, dddz + b * dddth), "deflection": (zA - yA, vA - dyA)},
            "rear_axle": {"acceleration": (aB, dddz - c * dddth), "deflection": (zB - yB, vB - dyB)},
        }


# -- methods ----------------------------------------------------------------------------------------


def phase_layout(L: float):
    """(label, x0, x1, front_on, rear_on) of the crossing (section longer than the wheelbase)."""
    ell = PERIODS * S
    assert ell > L, "the benchmark's section is longer than either wheelbase"
    return [("I", 0.0, L, True, False), ("II", L, ell, True, True),
            ("III", ell, ell + L, False, True), ("tail", ell + L, ell + L + TAIL, False, False)]


def make_scipy(bus: Bus, method: str, grid: list[int], rtol: float = RTOL, atol: float = ATOL):
    """A solve function for solve_ivp ``method`` on the grid (samples per phase) at ``rtol`` and
    ``atol`` (state units, m and m/s), its peak function, and its stats (RHS calls)."""
    car = HalfCar(bus)
    phases = [(label, x0 / SPEED, x1 / SPEED, fo, ro, car.rhs(fo, ro), n)
              for (label, x0, x1, fo, ro), n in zip(phase_layout(car.L), grid)]
    stats = {}

    def solve():
        X0 = np.zeros(4)
        out = []
        nfev = 0
        for label, t0, t1, fo, ro, f, n in phases:
            t_eval = np.linspace(t0, t1, n)
            sol = solve_ivp(f, (t0, t1), X0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
            if not sol.success:
                raise RuntimeError(f"solve_ivp {method} failed in phase {label}: {sol.message}")
            nfev += sol.nfev
            out.append((label, t_eval, car.outputs(t_eval, sol.y, fo, ro)))
            X0 = sol.y[:, -1]
        stats["nfev"] = nfev
        return out

    def peaks(out) -> dict:
        res = {}
        for point in POINTS:
            for q in QUANTITIES:
                per = {label: hermite_peak(t, *o[point][q]) for label, t, o in out}
                res.update({(point, q, w): v for w, v in per.items()})
                res[(point, q, "all")] = max(per.values())
        return res

    return solve, peaks, stats


def exact_args(bus: Bus) -> dict:
    return dict(m=bus.mass, I=bus.pitch_inertia, b=bus.cg_to_front_axle, c=bus.cg_to_rear_axle,
                k_f=bus.k_front, k_r=bus.k_rear, c_f=bus.c_front, c_r=bus.c_rear,
                h=H, s=S, section_length=PERIODS * S, v=SPEED, tail=TAIL)


def relative_peak_errors(got: dict, reference: dict) -> dict:
    """``"point quantity window"`` -> |got - reference| / |reference| (absolute where the reference is 0)."""
    return {f"{p} {q} {w}": abs(got[(p, q, w)] - ref) / abs(ref) if ref else abs(got[(p, q, w)])
            for (p, q, w), ref in reference.items()}


def busopt_peaks(result, windows) -> dict:
    """(point, quantity, window) -> peak of a busopt ``SimulationResult`` (Hermite-refined)."""
    return {(p, q, w): result.peak(p, q, w) for p in POINTS for q in QUANTITIES for w in windows}


def peaks_of_exact(res, windows) -> dict:
    out = {}
    for w in windows:
        pk = exact_peaks(res, None if w == "all" else w, quantities=[f"{p}_{q}" for p in POINTS for q in QUANTITIES])
        out.update({(p, q, w): pk[f"{p}_{q}"] for p in POINTS for q in QUANTITIES})
    return out


# -- timing -----------------------------------------------------------------------------------------


def run_case(name: str, bus: Bus, repeats: int | None, budget: float, blocks: int) -> dict:
    route = Route.single(CosineSection(H, S, PERIODS))

    def run_busopt():
        return simulate(bus, route, SPEED, model="halfcar", tail=TAIL)

    t0 = time.perf_counter()
    res = run_busopt()  # builds (or fetches from the cache) the CasADi functions
    first_call = time.perf_counter() - t0
    windows = res.windows
    grid = [int(np.sum(res.phase_index == k)) for k in range(int(res.phase_index.max()) + 1)]
    assert windows[1:] == [p[0] for p in phase_layout(bus.wheelbase)], windows

    reference = peaks_of_exact(exact_halfcar(**exact_args(bus), n_per_phase=REFERENCE_SAMPLES), windows)

    n_exact = max(grid)
    solvers = {
        "busopt": (run_busopt, lambda r: busopt_peaks(r, windows), {}),
        "LSODA": make_scipy(bus, "LSODA", grid),
        "RK45": make_scipy(bus, "RK45", grid),
        "exact": (lambda: exact_halfcar(**exact_args(bus), n_per_phase=n_exact),
                  lambda r: peaks_of_exact(r, windows), {}),
    }

    # One call each that is not timed (warm-up; the peaks come from it), then the timed repeats.
    errors = {}
    for method, (solve, peaks, _) in solvers.items():
        got = peaks(solve())
        errors[method] = relative_peak_errors(got, reference)
    times = time_interleaved({m: solve for m, (solve, _, _) in solvers.items()}, repeats, budget, blocks)

    medians = {m: float(np.median(times[m])) for m in solvers}
    methods = {}
    for m, (_, _, stats) in solvers.items():
        worst_key = max(errors[m], key=errors[m].get)
        methods[m] = {
            "repeats": len(times[m]),
            "median_ms": medians[m] * 1e3,
            "min_ms": float(np.min(times[m])) * 1e3,
            "worst_rel_peak_error": errors[m][worst_key],
            "worst_at": worst_key,
            "ratio_to_busopt": medians[m] / medians["busopt"],
            "min_ratio_to_busopt": min(times[m]) / min(times["busopt"]),
            "errors": errors[m],
            **({"nfev": stats["nfev"]} if "nfev" in stats else {}),
        }
    methods["exact"]["samples_per_phase"] = n_exact
    speedup = medians["LSODA"] / medians["busopt"]
    busopt_error = methods["busopt"]["worst_rel_peak_error"]
    return {
        "case": name,
        "samples": int(res.x.size),
        "samples_per_phase": dict(zip(windows[1:], grid)),
        "busopt_first_call_ms": first_call * 1e3,
        "busopt_build_ms": (first_call - medians["busopt"]) * 1e3,
        "methods": methods,
        "lsoda_over_busopt": speedup,
        "pass": bool(speedup >= GOAL_SPEEDUP and busopt_error <= GOAL_ERROR),
    }


def report(results: dict) -> str:
    lines = [
        "busopt simulate benchmark: halfcar, cosine section h = 0.03 m, s = 10.6 m, 2 periods, "
        "tail 20 m, v = 8 m/s",
        f"scipy solve_ivp rtol {RTOL:g}, atol {ATOL:g}, numpy RHS, t_eval on busopt's grid, Hermite-refined peaks; "
        "exact = tests/exact.py expm; times: median of N warm runs",
        f"peak error: worst relative error of front/rear axle peak |acceleration| and |deflection|, "
        f"all + per phase, vs exact refined peaks ({REFERENCE_SAMPLES} samples/phase)",
        "",
    ]
    header = (f"{'method':<8} {'N':>6} {'median ms':>10} {'min ms':>8} {'worst rel peak err':>19} "
              f"{'time/busopt':>12}  worst at")
    for case in results["cases"]:
        lines.append(f"== {case['case']}: {case['samples']} samples, per phase {case['samples_per_phase']}")
        lines.append(f"   busopt first call {case['busopt_first_call_ms']:.1f} ms "
                     f"(CasADi build about {case['busopt_build_ms']:.1f} ms + one run)")
        lines.append(header)
        for m, r in case["methods"].items():
            label = m
            extra = f" ({r['nfev']} RHS calls)" if "nfev" in r else ""
            if m == "exact":
                extra = f" ({r['samples_per_phase']} samples/phase)"
            lines.append(f"{label:<8} {r['repeats']:>6} {r['median_ms']:>10.3f} {r['min_ms']:>8.3f} "
                         f"{r['worst_rel_peak_error']:>19.2e} {r['ratio_to_busopt']:>12.2f}  {r['worst_at']}{extra}")
        verdict = "PASS" if case["pass"] else "MISS"
        lines.append(f"   goal: {GOAL}: LSODA/busopt = {case['lsoda_over_busopt']:.1f}x, busopt error "
                     f"{case['methods']['busopt']['worst_rel_peak_error']:.1e} -> {verdict}")
        lines.append("")
    lines.append(f"GOAL {GOAL}: {'PASS' if results['pass'] else 'MISS'} (all cases)")
    return "\n".join(lines)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=None,
                        help="timed runs per method (default: enough for --budget seconds each)")
    parser.add_argument("--budget", type=float, default=2.0, help="seconds per method and bus when --repeats is not given")
    parser.add_argument("--quick", action="store_true", help="3 repeats per method (for the tests)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the table")
    args = parser.parse_args(argv)
    if args.repeats is not None and args.repeats < 1:
        parser.error("--repeats must be >= 1")
    repeats = 3 if args.quick and args.repeats is None else args.repeats
    blocks = 5 if repeats is None else min(5, repeats)
    cases = [run_case(name, make(), repeats, args.budget, blocks) for name, make in CASES]
    results = {
        "scenario": {"model": "halfcar", "h": H, "s": S, "periods": PERIODS, "tail": TAIL, "speed": SPEED,
                     "scipy_rtol": RTOL, "scipy_atol": ATOL, "reference_samples_per_phase": REFERENCE_SAMPLES},
        "goal": GOAL,
        "cases": cases,
        "pass": all(c["pass"] for c in cases),
    }
    if args.json:
        print(json.dumps(results, indent=1))
    else:
        print(report(results))
    return results


if __name__ == "__main__":
    main()
