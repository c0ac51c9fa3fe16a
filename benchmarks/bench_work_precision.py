#!/usr/bin/env python
"""Work-precision diagram of one crossing: time against peak error, busopt and scipy, tolerances swept.

``bench_simulate.py`` compares busopt and LSODA each at one tolerance, which do not give the same
error; this benchmark compares them at the same error instead. Scenario and error measure are
``bench_simulate.py``'s (its code is imported, not copied): the paper's cosine section
h = 0.03 m, s = 10.6 m, 2 periods, flat tail 20 m, ``halfcar``, 8 m/s, two buses (city-bus-12m,
damped; yutong-zk6105, undamped); error = the worst relative error of the 20 Hermite-refined peaks
(front/rear axle |acceleration| and |deflection|, whole crossing and per phase) against
``tests/exact.py`` (matrix exponential, 2001 samples per phase).

That error has a floor common to every method: the cubic Hermite pass through exact values and
slopes on busopt's 0.05 m grid is itself off by 8.9e-9 (city bus) and 7.3e-9 (Yutong) from the
continuous peaks, so every curve turns vertical there and 1e-8 lies just above it. A second
measure removes the floor: the same peaks against the exact solution sampled on the same grid and
refined by the same Hermite pass ("integration error"; it goes down to ~1e-12). Both are
reported, with equal-error ratios for each; the diagram has one row per measure.

Methods, each at a sweep of tolerances (relative ``tol``, absolute ``tol / 100`` in m and m/s,
the ratio of busopt's defaults 1e-10/1e-12):

``busopt Adams``, ``busopt BDF``
    ``simulate(bus, route, 8.0, tail=20.0, options=SolverOptions(reltol=tol, abstol=tol/100,
    method=...))`` (CVODES); peaks from ``SimulationResult.peak``.
``LSODA``, ``DOP853``, ``RK45``
    ``scipy.integrate.solve_ivp`` on the numpy halfcar of ``bench_simulate.py``, phase by phase,
    ``t_eval`` on busopt's sample grid, no Jacobian, peaks by the same Hermite refinement.

Timing as in ``bench_simulate.py``: one process, ``time.perf_counter``, warm (one untimed call per
method and tolerance first: it builds busopt's integrator for that tolerance), all (method,
tolerance) pairs interleaved in blocks, the garbage collector off, the median reported. What is
timed: producing the samples of the whole crossing (not the peak extraction).

Equal-error comparison: a method's time at a target error E is read off its work-precision
curve taken in the order of its tolerances, loosest first: at the first tolerance whose error is
<= E, log(time) is interpolated linearly in log(error) between that point and the one before
(the tolerance one step looser). No extrapolation: if the loosest tolerance is already below E,
or no tolerance reaches E, the time at E is reported as missing (null). Reported: the ratio
LSODA / busopt (Adams, the default, and BDF) and best scipy / best busopt, at E = 1e-6 and 1e-8,
of the median times; LSODA / busopt Adams also of the minimum times (on a loaded machine the
~3 ms busopt calls are inflated by preemption more, relatively, than the ~30 ms scipy ones).

Goal: busopt at least 10x faster than LSODA at equal peak error (1e-6 and 1e-8; ratio of medians).

Usage::

    python benchmarks/bench_work_precision.py            # ~0.5 s per method and tolerance, 1-2 min in all
    python benchmarks/bench_work_precision.py --save runs/bench/wp.json   # + runs/bench/wp.png
    python benchmarks/bench_work_precision.py --plot wp.png --repeats 20
    python benchmarks/bench_work_precision.py --quick --json             # for the tests, ~15 s
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "tests", ROOT / "benchmarks"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402

from bench_simulate import (CASES, H, PERIODS, POINTS, QUANTITIES, REFERENCE_SAMPLES, S,  # noqa: E402
                            SPEED, TAIL, busopt_peaks, exact_args, make_scipy, peaks_of_exact, phase_layout,
                            relative_peak_errors)
from baseline import hermite_peak, time_interleaved  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.road import CosineSection, Route  # noqa: E402
from busopt.simulate import SolverOptions, simulate  # noqa: E402
from exact import exact_halfcar  # noqa: E402

ABSTOL_OVER_RELTOL = 1e-2
TARGET_ERRORS = (1e-6, 1e-8)
GOAL_SPEEDUP = 10.0
GOAL = "busopt at least 10x faster than LSODA at equal peak error (1e-6 and 1e-8)"
BUSOPT_METHODS = {"busopt Adams": "adams", "busopt BDF": "bdf"}
SCIPY_METHODS = ("LSODA", "DOP853", "RK45")
METHODS = (*BUSOPT_METHODS, *SCIPY_METHODS)


def decades(loosest: int, tightest: int, step: int = 1) -> list[float]:
    """Tolerances 10**-loosest, ..., 10**-tightest, loosest first."""
    return [10.0 ** -k for k in range(loosest, tightest + 1, step)]


# Wide enough that each curve brackets both target errors (busopt's peak error is ~100x its
# reltol on this crossing, scipy's ~1-10x); RK45 stops at 1e-11, where it takes ~0.3 s.
FULL_TOLERANCES = {"busopt Adams": decades(4, 13), "busopt BDF": decades(4, 13),
                   "LSODA": decades(4, 12), "DOP853": decades(4, 12), "RK45": decades(4, 11)}
# 100x apart, so that the errors must fall from one to the next (the tests check they do), and
# still bracketing 1e-6 and 1e-8 for busopt and LSODA (RK45 stops at 1e-8: 0.1 s a call).
QUICK_TOLERANCES = {"busopt Adams": decades(5, 11, 2), "busopt BDF": decades(5, 11, 2),
                    "LSODA": decades(4, 10, 2), "DOP853": decades(4, 10, 2), "RK45": decades(4, 8, 2)}


def same_grid_peaks(bus: Bus, grid: list[int], x: np.ndarray, windows: list[str]) -> dict:
    """(point, quantity, window) -> peak of the exact solution sampled on busopt's grid and refined
    by the same cubic Hermite pass as the methods (``baseline.hermite_peak``, exact slopes).

    Against these, a method's peaks differ only by its integration error: the Hermite pass's own
    error on the 0.05 m grid (a few 1e-9 here), common to every method, cancels.
    """
    per_phase = {}
    k0 = 0
    for k, (label, n) in enumerate(zip(windows[1:], grid)):
        seg = exact_halfcar(**exact_args(bus), n_per_phase=n)["_segments"][k]
        assert seg["label"] == label, (seg["label"], label)
        assert np.allclose(np.linspace(seg["x0"], seg["x1"], n), x[k0:k0 + n], rtol=0, atol=1e-9), label
        k0 += n
        for p in POINTS:
            for q in QUANTITIES:
                row = seg["rows"][f"{p}_{q}"]
                # q = row . X and X' = A X exactly, so q' = (row A) . X
                per_phase[(p, q, label)] = hermite_peak(seg["t"], seg["X"] @ row, seg["X"] @ (row @ seg["A"]))
    out = dict(per_phase)
    for p in POINTS:
        for q in QUANTITIES:
            out[(p, q, "all")] = max(per_phase[(p, q, w)] for w in windows[1:])
    return out


def time_at_error(points: list[dict], measure: str, target: float, time_key: str = "median_ms") -> float | None:
    """Time [ms] (``time_key``: ``median_ms`` or ``min_ms``) of a method at error ``target`` of
    ``measure``, or None.

    ``points`` in tolerance order, loosest first, each with ``measure`` (an error) and
    ``time_key``. At the first point whose error is <= ``target``, log(time) is interpolated
    linearly in log(error) between it and the point before; None when the first point is already
    below the target or no point reaches it (no extrapolation).
    """
    for k, p in enumerate(points):
        if p[measure] <= target:
            if k == 0:
                return None
            q = points[k - 1]
            e0, e1 = math.log(q[measure]), math.log(max(p[measure], 1e-300))
            t0, t1 = math.log(q[time_key]), math.log(p[time_key])
            return math.exp(t0 + (math.log(target) - e0) * (t1 - t0) / (e1 - e0))
    return None


def ratio(numerator: float | None, denominator: float | None) -> float | None:
    return None if numerator is None or denominator is None else numerator / denominator


def equal_error_comparison(curves: dict, measure: str) -> dict:
    """Times at each target error of ``measure`` and the ratios LSODA/busopt, best scipy/best busopt
    (of the median times; the ratio of the minimum times too, less hit by the shared machine)."""
    out = {}
    for target in TARGET_ERRORS:
        t = {m: time_at_error(points, measure, target) for m, points in curves.items()}
        t_min = {m: time_at_error(points, measure, target, "min_ms") for m, points in curves.items()}
        best_busopt = min((t[m] for m in BUSOPT_METHODS if t[m] is not None), default=None)
        best_scipy = min((t[m] for m in SCIPY_METHODS if t[m] is not None), default=None)
        out[f"{target:g}"] = {
            "time_ms": t,
            "lsoda_over_busopt_adams": ratio(t["LSODA"], t["busopt Adams"]),
            "lsoda_over_busopt_bdf": ratio(t["LSODA"], t["busopt BDF"]),
            "best_scipy_over_best_busopt": ratio(best_scipy, best_busopt),
            "min_time_ms": t_min,
            "lsoda_over_busopt_adams_by_min": ratio(t_min["LSODA"], t_min["busopt Adams"]),
        }
    return out


def make_busopt(bus: Bus, route: Route, method: str, tol: float, windows: list[str]):
    """A solve function for busopt at ``tol`` with CVODES ``method``, and its peak function."""
    options = SolverOptions(reltol=tol, abstol=tol * ABSTOL_OVER_RELTOL, method=method)

    def solve():
        return simulate(bus, route, SPEED, model="halfcar", tail=TAIL, options=options)

    return solve, lambda r: busopt_peaks(r, windows)


def worst(errors: dict) -> tuple[float, str]:
    key = max(errors, key=errors.get)
    return errors[key], key


def run_case(name: str, bus: Bus, tolerances: dict, repeats: int | None, budget: float, blocks: int) -> dict:
    """Errors and median times of every method at every tolerance on one bus, and the ratios."""
    route = Route.single(CosineSection(H, S, PERIODS))
    layout = simulate(bus, route, SPEED, model="halfcar", tail=TAIL)
    windows = layout.windows
    grid = [int(np.sum(layout.phase_index == k)) for k in range(int(layout.phase_index.max()) + 1)]
    assert windows[1:] == [p[0] for p in phase_layout(bus.wheelbase)], windows
    reference = peaks_of_exact(exact_halfcar(**exact_args(bus), n_per_phase=REFERENCE_SAMPLES), windows)
    same_grid = same_grid_peaks(bus, grid, layout.x, windows)
    floor, floor_at = worst(relative_peak_errors(same_grid, reference))

    entries = {}  # (method, tol) -> (solve, peaks, stats)
    for method in METHODS:
        for tol in tolerances[method]:
            if method in BUSOPT_METHODS:
                entries[(method, tol)] = (*make_busopt(bus, route, BUSOPT_METHODS[method], tol, windows), {})
            else:
                entries[(method, tol)] = make_scipy(bus, method, grid, rtol=tol, atol=tol * ABSTOL_OVER_RELTOL)

    # One untimed call each: builds busopt's integrator for the tolerance; the peaks come from it.
    peaks = {key: peak_fn(solve()) for key, (solve, peak_fn, _) in entries.items()}
    times = time_interleaved({key: solve for key, (solve, _, _) in entries.items()}, repeats, budget, blocks)

    curves = {}
    for method in METHODS:
        points = []
        for tol in tolerances[method]:
            got, stats, t = peaks[(method, tol)], entries[(method, tol)][2], times[(method, tol)]
            peak_error, peak_at = worst(relative_peak_errors(got, reference))
            integration_error, integration_at = worst(
                {f"{p} {q} {w}": abs(got[(p, q, w)] - same_grid[(p, q, w)]) / abs(ref)
                 for (p, q, w), ref in reference.items()})
            points.append({
                "reltol": tol,
                "abstol": tol * ABSTOL_OVER_RELTOL,
                "repeats": len(t),
                "median_ms": float(np.median(t)) * 1e3,
                "min_ms": float(np.min(t)) * 1e3,
                "worst_rel_peak_error": peak_error,
                "worst_at": peak_at,
                "worst_rel_integration_error": integration_error,
                "integration_worst_at": integration_at,
                **({"nfev": stats["nfev"]} if "nfev" in stats else {}),
            })
        curves[method] = points

    at_error = equal_error_comparison(curves, "worst_rel_peak_error")
    return {
        "case": name,
        "samples": int(layout.x.size),
        "samples_per_phase": dict(zip(windows[1:], grid)),
        "hermite_floor": {"worst_rel_peak_error": floor, "worst_at": floor_at},
        "methods": curves,
        "at_error": at_error,
        "at_integration_error": equal_error_comparison(curves, "worst_rel_integration_error"),
        "pass": all(a["lsoda_over_busopt_adams"] is not None and a["lsoda_over_busopt_adams"] >= GOAL_SPEEDUP
                    for a in at_error.values()),
    }


MEASURES = (("worst_rel_peak_error", "worst relative peak error (vs exact continuous peaks)"),
            ("worst_rel_integration_error", "worst relative peak error vs exact on the same grid"))


def plot_work_precision(results: dict, path: Path) -> Path:
    """Write the work-precision diagram as PNG: log-log, time against error, one line per method;
    one column per case, one row per error measure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = results["cases"]
    fig, axes = plt.subplots(len(MEASURES), len(cases), figsize=(6.0 * len(cases), 4.6 * len(MEASURES)),
                             squeeze=False)
    styles = {"busopt Adams": ("C0", "o", "-"), "busopt BDF": ("C1", "s", "-"),
              "LSODA": ("C2", "^", "--"), "DOP853": ("C3", "D", "--"), "RK45": ("C4", "v", "--")}
    for row, (measure, label) in zip(axes, MEASURES):
        for ax, case in zip(row, cases):
            for method, points in case["methods"].items():
                colour, marker, line = styles.get(method, ("k", ".", ":"))
                ax.loglog([p[measure] for p in points], [p["median_ms"] for p in points],
                          color=colour, marker=marker, linestyle=line, label=method)
            for target in TARGET_ERRORS:
                ax.axvline(target, color="0.6", linewidth=0.8, linestyle=":")
            if measure == "worst_rel_peak_error":
                ax.axvline(case["hermite_floor"]["worst_rel_peak_error"], color="k", linewidth=0.8,
                           linestyle="-.", label="Hermite floor (0.05 m grid)")
            ax.set_title(case["case"], fontsize="medium")
            ax.set_xlabel(label)
            ax.set_ylabel("time per crossing [ms] (median)")
            ax.invert_xaxis()  # more precise to the right
            ax.grid(True, which="both", linewidth=0.3)
            ax.legend(fontsize="x-small")
    fig.suptitle("work-precision, one crossing: halfcar, cosine section h = 0.03 m, s = 10.6 m, 2 periods, "
                 "8 m/s; one point per tolerance tol (abstol = tol/100), loosest on the left", fontsize="small")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def report_comparison(comparison: dict, measure: str) -> list[str]:
    lines = []
    for target, a in comparison.items():
        times = ", ".join(f"{m} {fmt(t, '.2f')}" for m, t in a["time_ms"].items())
        lines.append(f"   {measure} {target}: ms {times}")
        lines.append(f"      LSODA/busopt Adams {fmt(a['lsoda_over_busopt_adams'], '.1f')}x, "
                     f"LSODA/busopt BDF {fmt(a['lsoda_over_busopt_bdf'], '.1f')}x, "
                     f"best scipy/best busopt {fmt(a['best_scipy_over_best_busopt'], '.1f')}x; "
                     f"by min times LSODA/busopt Adams {fmt(a['lsoda_over_busopt_adams_by_min'], '.1f')}x")
    return lines


def report(results: dict) -> str:
    lines = [
        "busopt work-precision benchmark: halfcar, cosine section h = 0.03 m, s = 10.6 m, 2 periods, "
        "tail 20 m, v = 8 m/s",
        "peak err: worst relative error of the 20 Hermite-refined peaks vs tests/exact.py's continuous peaks; "
        "integ err: the same vs the exact solution on the same grid through the same Hermite pass",
        "time: median of N warm runs (ratios also of the minima); time at an error: log-log interpolation "
        "between the bracketing tolerances",
        "",
    ]
    for case in results["cases"]:
        floor = case["hermite_floor"]
        lines.append(f"== {case['case']}: {case['samples']} samples, per phase {case['samples_per_phase']}; "
                     f"Hermite floor of the grid {floor['worst_rel_peak_error']:.2e} ({floor['worst_at']})")
        lines.append(f"{'method':<13} {'tol':>7} {'N':>5} {'median ms':>10} {'min ms':>8} {'peak err':>9} "
                     f"{'integ err':>9}  worst at")
        for method, points in case["methods"].items():
            for p in points:
                extra = f" ({p['nfev']} RHS calls)" if "nfev" in p else ""
                lines.append(f"{method:<13} {p['reltol']:>7.0e} {p['repeats']:>5} {p['median_ms']:>10.3f} "
                             f"{p['min_ms']:>8.3f} {p['worst_rel_peak_error']:>9.2e} "
                             f"{p['worst_rel_integration_error']:>9.2e}  {p['worst_at']}{extra}")
        lines += report_comparison(case["at_error"], "at peak err")
        lines += report_comparison(case["at_integration_error"], "at integ err")
        lines.append(f"   goal: {GOAL}: {'PASS' if case['pass'] else 'MISS'}")
        lines.append("")
    lines.append(f"GOAL {GOAL}: {'PASS' if results['pass'] else 'MISS'} (all cases)")
    if results.get("plot"):
        lines.append(f"diagram: {results['plot']}")
    return "\n".join(lines)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=None,
                        help="timed runs per method and tolerance (default: enough for --budget seconds each)")
    parser.add_argument("--budget", type=float, default=0.5,
                        help="seconds per method, tolerance and bus when --repeats is not given")
    parser.add_argument("--quick", action="store_true",
                        help="3-4 tolerances 100x apart per method, 2 repeats each (for the tests)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the table")
    parser.add_argument("--save", type=Path, default=None, metavar="FILE.json",
                        help="also write the JSON results to this file (the diagram goes next to it)")
    parser.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                        help="write the work-precision diagram here (default: next to --save, else none)")
    args = parser.parse_args(argv)
    if args.repeats is not None and args.repeats < 1:
        parser.error("--repeats must be >= 1")
    repeats = 2 if args.quick and args.repeats is None else args.repeats
    blocks = 5 if repeats is None else min(5, repeats)
    tolerances = QUICK_TOLERANCES if args.quick else FULL_TOLERANCES
    cases = [run_case(name, make(), tolerances, repeats, args.budget, blocks) for name, make in CASES]
    results = {
        "scenario": {"model": "halfcar", "h": H, "s": S, "periods": PERIODS, "tail": TAIL, "speed": SPEED,
                     "abstol_over_reltol": ABSTOL_OVER_RELTOL, "reference_samples_per_phase": REFERENCE_SAMPLES,
                     "target_errors": list(TARGET_ERRORS)},
        "interpolation": "log(time) linear in log(error) between the first tolerance whose worst error is "
                         "<= the target and the one before it (loosest first); no extrapolation (null)",
        "goal": GOAL,
        "cases": cases,
        "pass": all(c["pass"] for c in cases),
    }
    plot_path = args.plot or (args.save.with_suffix(".png") if args.save else None)
    if plot_path is not None:
        results["plot"] = str(plot_work_precision(results, plot_path))
    if args.save is not None:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        args.save.write_text(json.dumps(results, indent=1) + "\n")
    if args.json:
        print(json.dumps(results, indent=1))
    else:
        print(report(results))
    return results


if __name__ == "__main__":
    main()
