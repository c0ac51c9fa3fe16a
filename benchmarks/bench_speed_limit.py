#!/usr/bin/env python
"""One speed limit (``speed_limits()``, ``halfcar``, peak |a|): where its time goes, against the
same search through CVODES and against the previous root finding in the same process, and
against brute force.

Cases (default settings: 1-20 m/s, scan step 0.25 m/s, tolerance 0.01 m/s; default
``SolverOptions``; flat tail 20 m):

``paper``
    The Yutong ZK6105 (undamped) over the paper's cosine section (h 0.03 m, s 10.6 m, 2 periods),
    peak |a| <= 0.5 m/s^2 at the default seats.
``city-hump``
    city-bus-12m over a 75 mm x 3.7 m round-top hump, peak |a| <= 0.5 g.

Per case, timed interleaved (median of warm runs; ``baseline.py``), the remembered batches and
road inputs cleared before every call (a fresh search):

``current``
    ``speed_limits()`` as it is: its crossings by exact discretisation (``busopt.exponential``).
``cvodes``
    The same search with ``speed_limit.EXACT = False``: the engine's CVODES batches (the scan
    stacked at its tolerance, the root-finding pairs at the run's).
``regula falsi``
    ``current`` with the root finding's estimates from the bracket ends only (Illinois regula
    falsi, bisection-safeguarded: the method before the interpolated estimates).

and CPU time per call (``time.process_time``: both threads), and the breakdown of one call: the
scan (speeds, ms) and each root-finding step (crossings, ms). Accuracy: the limit against a
bisection to 1e-4 m/s on independent ``simulate()`` crossings (CVODES) at the same solver options
(it must lie within the tolerance below the brute-force edge, and be comfortable there).
Goal (issue 19): <= 20 ms.

Usage::

    python benchmarks/bench_speed_limit.py            # about a minute
    python benchmarks/bench_speed_limit.py --quick --json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "benchmarks"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402

from baseline import time_interleaved  # noqa: E402
from busopt import band_edges, batch, exponential, speed_limit  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.comfort import ComfortCriterion  # noqa: E402
from busopt.road import CosineSection, Hump, Route  # noqa: E402
from busopt.simulate import simulate  # noqa: E402
from busopt.speed_limit_settings import SpeedLimitSettings  # noqa: E402

GOAL_MS = 20.0
TAIL = 20.0
CASES = {
    "paper": (Bus.yutong_zk6105(), Route.single(CosineSection(0.03, 10.6, 2), "paper section"), 0.5),
    "city-hump": (Bus.city_bus_12m(), Route.single(Hump(0.075, 3.7), "75 mm hump"), 0.5 * 9.81),
}


def _call(bus, route, limit):
    batch.forget_batches()  # a fresh search every call
    exponential.road_inputs.cache_clear()
    return speed_limit.speed_limits(bus, (route,), SpeedLimitSettings(), tail=TAIL,
                                    criterion=ComfortCriterion("peak", limit))


def _cvodes(bus, route, limit):
    """``_call`` through the engine's CVODES batches."""
    speed_limit.EXACT = False
    try:
        return _call(bus, route, limit)
    finally:
        speed_limit.EXACT = True


def _regula_falsi(bus, route, limit):
    """``_call`` with the interpolated estimates switched off (``_trials`` falls back on regula falsi)."""
    interpolated = band_edges._first_root
    band_edges._first_root = lambda lo, hi, ends, extra: None
    try:
        return _call(bus, route, limit)
    finally:
        band_edges._first_root = interpolated


METHODS = {"current": _call, "cvodes": _cvodes, "regula falsi": _regula_falsi}


def breakdown(bus, route, limit, method=_call) -> list:
    """``[(crossings, samples, ms)]`` of every evaluation of the criterion's crossings in one call."""
    log, accelerations = [], speed_limit._accelerations

    def timed(crossing, bus_vector, speeds):
        t0 = time.perf_counter()
        out = accelerations(crossing, bus_vector, speeds)
        log.append((int(np.size(speeds)), crossing.n_samples, 1e3 * (time.perf_counter() - t0)))
        return out

    speed_limit._accelerations = timed
    try:
        method(bus, route, limit)
    finally:
        speed_limit._accelerations = accelerations
    return log


def _cpu_ms(method, bus, route, limit, repeats: int) -> float:
    cpu0 = time.process_time()
    for _ in range(repeats):
        method(bus, route, limit)
    return 1e3 * (time.process_time() - cpu0) / repeats


def _criterion(bus, route, v: float) -> float:
    """Max refined peak |a| over the default seats of one independent simulation."""
    seats = bus.default_seats()
    res = simulate(bus, route, float(v), seats=seats, tail=TAIL)
    return max(res.peak(f"seat@{s}", "acceleration") for s in seats)


def brute_edge(bus, route, limit, guess: float, width: float = 0.05) -> float:
    """The first crossing of the threshold near ``guess`` by bisection on independent simulations."""
    lo, hi = guess - width, guess + width
    assert _criterion(bus, route, lo) <= limit < _criterion(bus, route, hi), "bracket the brute force"
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _criterion(bus, route, mid) <= limit else (lo, mid)
    return lo


def case(name: str, repeats: int) -> dict:
    bus, route, limit = CASES[name]
    found = {method: fn(bus, route, limit) for method, fn in METHODS.items()}  # builds
    times = time_interleaved({m: (lambda fn=fn: fn(bus, route, limit)) for m, fn in METHODS.items()},
                             repeats, 0.0, min(repeats, 3))
    out = {"tolerance": SpeedLimitSettings().tolerance, "threshold": limit}
    edge = brute_edge(bus, route, limit, found["current"].roads[0].recommended_limit)
    out["brute_force_edge"] = edge
    for method, result in found.items():
        road = result.roads[0]
        out[method] = {"median_ms": 1e3 * float(np.median(times[method])), "min_ms": 1e3 * min(times[method]),
                       "cpu_ms": _cpu_ms(METHODS[method], bus, route, limit, repeats),
                       "repeats": len(times[method]), "limit": road.recommended_limit, "crossings": road.evaluations,
                       "below_brute_force_by": edge - road.recommended_limit,
                       "criterion_at_limit": _criterion(bus, route, road.recommended_limit)}
    out["steps"] = [{"crossings": n, "samples": k, "ms": ms} for n, k, ms in breakdown(bus, route, limit)]
    out["cvodes_steps"] = [{"crossings": n, "samples": k, "ms": ms} for n, k, ms in breakdown(bus, route, limit, _cvodes)]
    out["speedup_over_cvodes"] = out["cvodes"]["median_ms"] / out["current"]["median_ms"]
    out["speedup"] = out["regula falsi"]["median_ms"] / out["current"]["median_ms"]
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 repeats (for the tests)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the summary")
    args = parser.parse_args(argv)
    repeats = 3 if args.quick else 20
    result = {"goal": f"one speed limit <= {GOAL_MS:g} ms", "load_average": list(os.getloadavg()),
              "cases": {name: case(name, repeats) for name in CASES}}
    result["pass"] = all(c["current"]["median_ms"] <= GOAL_MS for c in result["cases"].values())
    if args.json:
        print(json.dumps(result, indent=2))
        return result
    print(f"load average {result['load_average'][0]:.1f}")
    for name, c in result["cases"].items():
        print(f"{name}: brute-force edge {c['brute_force_edge']:.4f} m/s")
        for method in METHODS:
            m = c[method]
            print(f"  {method:12s} {m['median_ms']:6.1f} ms (min {m['min_ms']:.1f}, CPU {m['cpu_ms']:.1f}) against "
                  f"{GOAL_MS:g} ms, limit {m['limit']:.4f} m/s ({m['below_brute_force_by']:+.4f} below the edge), "
                  f"{m['crossings']} crossings")
        for label, key in (("one call", "steps"), ("cvodes", "cvodes_steps")):
            print(f"  {label}: " + ", ".join(f"{s['crossings']} x {s['samples']} samples: {s['ms']:.1f} ms"
                                             for s in c[key]))
        print(f"  current is {c['speedup_over_cvodes']:.2f}x cvodes, {c['speedup']:.2f}x the regula falsi")
    print("goal:", result["goal"], "->", "met" if result["pass"] else "not met")
    return result


if __name__ == "__main__":
    main()
