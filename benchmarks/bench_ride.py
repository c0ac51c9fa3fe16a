#!/usr/bin/env python
"""Time the spectral (frequency-domain) ride comfort against the time-domain crossing it replaces.

Scenario: city-bus-12m, ``halfcar`` and ``halfcar4``, an ISO 8608 class C road (w = 2, the ISO
band 0.011-2.83 cycles/m), the default Simpson grid (:data:`busopt.spectral.DEFAULT_FREQUENCIES`
= 601 points, uniform in ln n + n / 0.3), 12 seat rows over the body.

Methods (one process, ``time.perf_counter``, median of warm runs in interleaved blocks):

``build``
    :func:`busopt.spectral.linear_model` (A, B, C, D from the cached CasADi Jacobians, the
    eigen-decomposition) and the frequency grid: once per bus.
``one speed``
    :func:`busopt.spectral.mean_squares` at 12 m/s, every seat, seats only (a_w, r.m.s., Wf).
``one speed, 2001 log``
    The same on the grid before (2001 points uniform in ln n, the same accuracy, 1.4e-7): the
    baseline of the grid's gain.
``one speed + axles``
    The same with the axles' deflections and tyre loads.
``40 speeds``
    The 40-speed sweep 1-20 m/s (a_w against speed) by :func:`busopt.spectral.sweep`.
``40 single calls``
    The same as 40 calls of ``one speed``.
``time domain``
    The baseline: ``simulate(..., comfort=True)`` of one realisation, twice its length (the second
    period is the steady state the spectral value describes), at 12 m/s: 2 x 60 m (``--quick``) or
    2 x 100 m (longer roads cost minutes in the time domain: README, "Ride on random roads").

``ride NLP``
    One IPOPT start of ``[optimize] objective = "ride"`` (:class:`busopt.optimize.ride_design.RideRun`,
    halfcar, class C, 10 and 15 m/s, stiffness free, default constraints) from k = 300 / 400 kN/m,
    after the NLP's build (timed apart): wall and CPU time, IPOPT iterations, time in ``jac_g``.
``design scan``
    The scan of the same objective over 784 designs x 3 speeds (:func:`_design_scan`): blocked
    against design by design, CPU time in this process.

Accuracy: the time-domain a_w over the second period against the spectral a_w at the three
default seats (the line-sum quadrature and the transient's residue; ``tests/test_ride.py``).

Goals (issue 15): one speed, every seat, <= 1 ms after the build; a 40-speed sweep <= 40 ms; the
ride NLP <= 0.2 s.

Usage::

    python benchmarks/bench_ride.py                 # ~1-2 min
    python benchmarks/bench_ride.py --quick --json  # for the tests
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402

from busopt.bus import Bus, ParameterError  # noqa: E402
from busopt.crossing import seat_integrals  # noqa: E402
from busopt.ride import ensemble_records  # noqa: E402
from busopt.road import Route  # noqa: E402
from busopt.roughness import DEFAULT_BAND, Iso8608Road  # noqa: E402
from busopt.simulate import simulate  # noqa: E402
from busopt.spectral import DEFAULT_FREQUENCIES, FrequencyGrid, linear_model, mean_squares, sweep  # noqa: E402
from baseline import time_interleaved  # noqa: E402

GOAL = "one speed, every seat <= 1 ms after the build; a 40-speed sweep <= 40 ms; the ride NLP <= 0.2 s"
GOAL_ONE_MS, GOAL_SWEEP_MS = 1.0, 40.0
SPEED, FREQUENCIES, SEATS = 12.0, DEFAULT_FREQUENCIES, 12


def _spectral_calls(bus: Bus, model: str) -> dict:
    road = Iso8608Road(length=200.0, road_class="C")
    grid = FrequencyGrid.over(DEFAULT_BAND, FREQUENCIES)
    psd = road.psd(grid.n)
    lin = linear_model(bus, model)
    w = np.linspace(*bus.body_range, SEATS) / lin.wheelbase
    speeds = np.linspace(1.0, 20.0, 40)
    u = np.linspace(np.log(DEFAULT_BAND[0]), np.log(DEFAULT_BAND[1]), 2001)  # the log grid before
    simpson = np.where(np.arange(2001) % 2, 4.0, 2.0)
    simpson[[0, -1]] = 1.0
    log_grid = FrequencyGrid(np.exp(u), simpson * (u[1] - u[0]) / 3.0 * np.exp(u))
    log_psd = road.psd(log_grid.n)
    return {
        "build": lambda: (linear_model(bus, model), FrequencyGrid.over(DEFAULT_BAND, FREQUENCIES)),
        "one speed": lambda: mean_squares(lin, grid, psd, SPEED, w, axles=False),
        "one speed, 2001 log": lambda: mean_squares(lin, log_grid, log_psd, SPEED, w, axles=False),
        "one speed + axles": lambda: mean_squares(lin, grid, psd, SPEED, w),
        "40 speeds": lambda: sweep(lin, grid, psd, speeds, w),
        "40 single calls": lambda: [mean_squares(lin, grid, psd, v, w, axles=False) for v in speeds],
    }


def _time_domain(bus: Bus, length: float) -> tuple:
    """(seconds of one weighted crossing of two periods, worst |a_w time / spectral - 1|)."""
    road = Iso8608Road(length=length, road_class="C", seed=2)
    route = Route(((0.0, road), (length, road)))
    simulate(bus, route, SPEED, comfort=True, tail=0.0)  # build
    times = []
    for _ in range(2):
        result, t = _timed(lambda: simulate(bus, route, SPEED, comfort=True, tail=0.0))
        times.append(t)
    i0, i1 = np.searchsorted(result.x, [length, 2 * length])
    i1 = min(i1, result.x.size - 1)
    seats = bus.default_seats()
    spectral = {r["point"]: r["weighted_rms"] for r in ensemble_records(bus, road, [SPEED], seats)}
    errors = []
    for x in seats:
        g = seat_integrals(result.integrals, x / bus.wheelbase)
        aw = float(np.sqrt((g["aw2"][i1] - g["aw2"][i0]) / (length / SPEED)))
        errors.append(abs(aw / spectral[f"seat@{x}"] - 1))
    return min(times), max(errors)


def _ride_nlp(bus: Bus) -> dict:
    """The ride NLP: build once, then one start (three times: median, wall and CPU)."""
    from busopt.optimize import OptimizeSettings
    from busopt.optimize.design import OptimizeInputs
    from busopt.optimize.ride_design import RideRun
    route = Route.single(Iso8608Road(length=200.0, road_class="C"))
    inputs = OptimizeInputs(bus, (route,), (10.0, 15.0))
    run, build = _timed(lambda: RideRun(inputs, OptimizeSettings(objective="ride"), lambda m: None))
    design = run.p.full_design([3e5, 4e5])
    starts, cpu = [], []
    for _ in range(3):
        c0 = time.process_time()
        starts.append(_timed(lambda: run.run_start("bench", design)))
        cpu.append(time.process_time() - c0)
    stats = run.nlp.stats()  # of the last start
    return {"build_seconds": build, "seconds": statistics.median(t for _, t in starts),
            "cpu_seconds": statistics.median(cpu), "iterations": starts[0][0]["iterations"],
            "status": starts[0][0]["status"], "jac_g_seconds": stats["t_wall_nlp_jac_g"],
            "jac_g_cpu_seconds": stats["t_proc_nlp_jac_g"], "jac_g_calls": stats["n_call_nlp_jac_g"]}


def _design_scan(bus: Bus, quick: bool) -> dict:
    """The design scan of ``objective = "ride"`` (halfcar, class C, 8/12/16 m/s, springs and dampers
    free, 28 x 28 x 1 x 1 or 7 x 7 x 4 x 4 = 784 designs; ``--quick``: 7 x 7 x 2 x 2): the blocked
    :meth:`RideProblem.assess` against the design-by-design loop it replaced (a LinearModel and
    :func:`mean_squares` per design and speed), CPU seconds, in this process."""
    from busopt.optimize import OptimizeSettings
    from busopt.optimize.design import OptimizeInputs
    from busopt.optimize.ride_design import RideProblem
    from busopt.optimize.problem import DESIGN
    route = Route.single(Iso8608Road(length=200.0, road_class="C"))
    p = RideProblem(OptimizeInputs(bus, (route,), (8.0, 12.0, 16.0)), OptimizeSettings(objective="ride", free_damping=True))
    kd = 2 if quick else 4
    axes = [np.linspace(*p.box[n], 7 if n.startswith("k_") else kd) for n in DESIGN]
    designs = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
    grid = FrequencyGrid.over(DEFAULT_BAND, p.settings.ride_frequencies)
    psd = p.gd[0] * (grid.n / 0.1) ** -2.0
    fractions = np.array(p.row_seats) / p.L

    def loop():
        for d in designs:
            try:
                lin = linear_model(bus.replace(**dict(zip(DESIGN, d))), "halfcar")
            except ParameterError:  # undamped: scored infinity
                continue
            for v in p.speeds:
                mean_squares(lin, grid, psd, v, fractions)

    out = {"designs": int(designs.shape[0]), "speeds": len(p.speeds)}
    for name, fn in (("blocked_cpu_seconds", lambda: p.assess(designs, accuracy="scan")), ("loop_cpu_seconds", loop)):
        start = time.process_time()
        fn()
        out[name] = time.process_time() - start
    out["ratio"] = out["loop_cpu_seconds"] / out["blocked_cpu_seconds"]
    return out


def _cpu_ms(fn, seconds: float) -> float:
    """Mean CPU time [ms] of ``fn`` over about ``seconds`` of CPU (this process's share of a loaded
    machine does not enter it: the figure an idle machine would show, roughly)."""
    start, calls = time.process_time(), 0
    while time.process_time() - start < seconds or calls == 0:
        fn()
        calls += 1
    return 1e3 * (time.process_time() - start) / calls


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def run(quick: bool = False) -> dict:
    bus = Bus.city_bus_12m()
    cases = []
    for model in ("halfcar", "halfcar4"):
        calls = _spectral_calls(bus, model)
        for fn in calls.values():
            fn()  # warm: the CasADi Jacobian function is built once per model
        times = time_interleaved(calls, None, 0.3 if quick else 2.0, 3 if quick else 5)
        ms = {name: 1e3 * statistics.median(t) for name, t in times.items()}
        cases.append({"model": model, "median_ms": ms, "cpu_ms": {k: _cpu_ms(fn, 0.2 if quick else 1.0)
                                                                  for k, fn in calls.items()},
                      "repeats": {k: len(t) for k, t in times.items()},
                      "pass": ms["one speed"] <= GOAL_ONE_MS and ms["40 speeds"] <= GOAL_SWEEP_MS})
    length = 60.0 if quick else 100.0
    seconds, error = _time_domain(bus, length)
    one = cases[0]["median_ms"]["one speed"]
    return {"goal": GOAL, "frequencies": FREQUENCIES, "seats": SEATS, "speed": SPEED, "cases": cases,
            "ride_nlp": _ride_nlp(bus), "design_scan": _design_scan(bus, quick),
            "time_domain": {"length": 2 * length, "seconds": seconds, "worst_rel_aw_difference": error,
                            "ratio_to_one_speed": seconds / (one * 1e-3)}}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--quick", action="store_true", help="short timing budget, a 2 x 60 m baseline")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    args = parser.parse_args(argv)
    result = run(args.quick)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"goal: {GOAL}")
    for case in result["cases"]:
        cells = ", ".join(f"{k} {v:.3g} ms (CPU {case['cpu_ms'][k]:.3g})" for k, v in case["median_ms"].items())
        print(f"{case['model']}: {cells} -> {'pass' if case['pass'] else 'FAIL'}")
    nlp = result["ride_nlp"]
    calls = max(nlp["jac_g_calls"], 1)
    print(f"ride NLP: build {nlp['build_seconds']:.2f} s, one start {nlp['seconds']:.3f} s (CPU {nlp['cpu_seconds']:.3f};"
          f" {nlp['iterations']} iterations, {nlp['status']}; jac_g {1e3 * nlp['jac_g_seconds'] / calls:.1f} ms a call, "
          f"CPU {1e3 * nlp['jac_g_cpu_seconds'] / calls:.1f})")
    scan = result["design_scan"]
    print(f"design scan, {scan['designs']} designs x {scan['speeds']} speeds: CPU {scan['blocked_cpu_seconds']:.2f} s "
          f"blocked, {scan['loop_cpu_seconds']:.2f} s design by design ({scan['ratio']:.2g}x)")
    td = result["time_domain"]
    print(f"time domain, {td['length']:g} m at {SPEED:g} m/s: {td['seconds']:.2f} s "
          f"({td['ratio_to_one_speed']:.3g}x one spectral speed), a_w within {td['worst_rel_aw_difference']:.2g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
