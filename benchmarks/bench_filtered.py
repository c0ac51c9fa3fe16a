#!/usr/bin/env python
"""The filtered comfort metrics (``busopt/filtering.py``) against the in-model weighted crossing.

``Crossing.comfort`` computes ``peak_weighted``, ``mtvv`` and ``vdv`` from the plain (stacked)
crossings with the Wk filter applied to their sampled axle accelerations by exact discretisation;
the baseline, in this same process, is the path it replaces: the weighted crossing (bus + 32 filter
states + 14 integrals, CVODES BDF) thread-mapped one crossing per call, and its speed scans at
reltol 1e-6 (``Crossing.FILTERED = False``, ``SPEED_SCAN_RELTOL`` as before).

Cases (median of interleaved repeats, ``baseline.py``):

``speed_limit``
    ``speed_limits()`` of the city bus over the UK 75 mm round-top hump (the catalogue's), 1-20 m/s,
    for each metric (MTVV <= 0.63, peak |a_w| <= 0.5 g, VDV <= 1 m/s^1.75) and model (``halfcar``,
    ``halfcar4``), warm: seconds each way, the ratio, and the two limits found.
``design_scan``
    The optimiser's design scan (``Run.scan``, 13 x 13 designs, 4 speeds) with the ``comfort``
    objective under VDV <= 1 m/s^1.75 (the optimiser bounds peak, weighted_rms and vdv), city bus on the same hump.
``hump_table``
    ``hump_speed_limits`` (``halfcar4``) over three catalogue humps (``--quick``: one), the city bus
    in its three load cases and the Yutong, under peak |a| <= 0.5 g and the three criteria above
    (16 limits per hump), once each way; the worst difference of the limits.
``sobol``
    ``CrossingSampler.evaluate`` of 1000 samples (``--quick``: 64) of (mass, k_rear, speed 3-8 m/s),
    criterion VDV at the rear seat: the cost of a Sobol run's crossings.

Usage::

    python benchmarks/bench_filtered.py             # a few minutes
    python benchmarks/bench_filtered.py --quick --json
    python benchmarks/bench_filtered.py --case sobol   # one case (1000 Sobol samples)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "tests"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import numpy as np  # noqa: E402

from busopt import batch  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.comfort import G, ComfortCriterion  # noqa: E402
from busopt.hump_limits import hump_speed_limits  # noqa: E402
from busopt.humps import standard_hump  # noqa: E402
from busopt.load_cases import preset_load_cases  # noqa: E402
from busopt.optimize.design import OptimizeInputs  # noqa: E402
from busopt.optimize.run import Run  # noqa: E402
from busopt.optimize.settings import OptimizeSettings  # noqa: E402
from busopt.road import Route  # noqa: E402
from busopt.sensitivity.samples import Criterion, CrossingSampler  # noqa: E402
from busopt.speed_limit import speed_limits  # noqa: E402
from busopt.speed_limit_settings import SpeedLimitSettings  # noqa: E402
from baseline import time_interleaved  # noqa: E402

BUS = Bus.city_bus_12m()
ROUTE = Route.single(standard_hump("uk-round-top-75").feature, "uk-round-top-75")
CRITERIA = (ComfortCriterion("mtvv", 0.63), ComfortCriterion("peak_weighted", 0.5 * G), ComfortCriterion("vdv", 1.0))
#: The scan tolerances of the in-model path (before the filtered metrics scanned at 1e-5).
IN_MODEL_SCAN_RELTOL = {**batch.SPEED_SCAN_RELTOL, "vdv": 1e-6, "peak_weighted": 1e-6, "mtvv": 1e-6}
#: The hump table's humps (``--quick``: the first): a round-top, a table, a sinusoidal hump.
HUMPS = ("uk-round-top-75", "uk-table-75-1in10", "be-sinusoidal-120")
#: The cases, in the order they run (``--case`` picks some).
CASES = ("speed_limit", "design_scan", "sobol", "hump_table")
GOAL = "one speed limit <= 0.1 s (issue 14), <= 20 ms (issue 19)"


def _in_model(call):
    """``call`` run as before: the in-model weighted crossing, scans at the old tolerances, no
    remembered batches (``batch.RECENT_BATCHES = 0``)."""
    def run():
        saved = dict(batch.SPEED_SCAN_RELTOL), batch.RECENT_BATCHES
        batch.Crossing.FILTERED, batch.RECENT_BATCHES = False, 0
        batch.SPEED_SCAN_RELTOL.update(IN_MODEL_SCAN_RELTOL)
        batch.forget_batches()
        try:
            return call()
        finally:
            batch.Crossing.FILTERED, batch.RECENT_BATCHES = True, saved[1]
            batch.SPEED_SCAN_RELTOL.update(saved[0])
    return run


def _filtered(call):
    """``call`` as now, starting with no remembered batches (each repeat scans afresh)."""
    def run():
        batch.forget_batches()
        return call()
    return run


def _both(call, repeats: int) -> dict:
    calls = {"filtered": _filtered(call), "in_model": _in_model(call)}
    values = {name: fn() for name, fn in calls.items()}  # warm: every function built
    times = time_interleaved(calls, repeats, 0.0, min(repeats, 3))
    out = {name: {"median_s": float(np.median(t)), "repeats": len(t)} for name, t in times.items()}
    out["ratio"] = out["in_model"]["median_s"] / out["filtered"]["median_s"]
    return out, values


def speed_limit_case(repeats: int) -> list:
    rows = []
    for model in ("halfcar", "halfcar4"):
        for criterion in CRITERIA:
            settings = SpeedLimitSettings(metric=criterion.metric, limit=criterion.limit)

            def call(settings=settings, criterion=criterion, model=model):
                road = speed_limits(BUS, [ROUTE], settings, model=model, criterion=criterion).roads[0]
                return road.recommended_limit

            out, limits = _both(call, repeats)
            rows.append({"model": model, "criterion": criterion.describe(), **out,
                         "limit_filtered": limits["filtered"], "limit_in_model": limits["in_model"]})
    return rows


def design_scan_case(repeats: int) -> dict:
    inputs = OptimizeInputs(bus=BUS, routes=(ROUTE,), speeds=(2.0, 3.0, 4.0, 5.0), tail=20.0,
                            criterion=ComfortCriterion("vdv", 1.0))
    run = Run(inputs, OptimizeSettings(objective="comfort"), progress=lambda line: None)
    out, _ = _both(run.scan, repeats)
    out["crossings"] = int(run.scan()["crossings"])
    return out


def hump_table_case(names: tuple) -> dict:
    """``hump_speed_limits`` (halfcar4) over ``names`` for the city bus (empty, seated, full) and the
    Yutong under the four criteria: once each way."""
    buses = [(name, case, bus) for name in ("city-bus-12m", "yutong-zk6105")
             for case, bus in preset_load_cases(name).items()]
    criteria = (ComfortCriterion("peak", 0.5 * G),) + CRITERIA

    def call():
        table = hump_speed_limits(buses, criteria, names)
        return [r.recommended_limit for r in table.records]

    out, limits = _both(call, 1)
    pairs = [(a, b) for a, b in zip(limits["filtered"], limits["in_model"]) if a is not None and b is not None]
    out["limits"] = len(limits["filtered"])
    out["worst_limit_difference"] = max(abs(a - b) for a, b in pairs)
    return out


def sobol_case(n: int, repeats: int) -> dict:
    sampler = CrossingSampler(BUS, ROUTE, ("mass", "k_rear", "speed"), (Criterion("vdv", 8.8),))
    rng = np.random.default_rng(1)
    lo, hi = np.array([11000.0, 0.9 * BUS.k_rear, 3.0]), np.array([17000.0, 1.1 * BUS.k_rear, 8.0])
    X = lo + (hi - lo) * rng.random((n, 3))
    out, values = _both(lambda: sampler.evaluate(X), repeats)
    out["samples"] = n
    out["worst_relative_difference"] = float(np.max(np.abs(values["filtered"] / values["in_model"] - 1)))
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one repeat, 64 Sobol samples (for the tests)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the summary")
    parser.add_argument("--case", action="append", choices=CASES, help="run only this case (repeatable)")
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else 3
    cases = {"speed_limit": lambda: speed_limit_case(repeats), "design_scan": lambda: design_scan_case(repeats),
             "sobol": lambda: sobol_case(64 if args.quick else 1000, 1),
             "hump_table": lambda: hump_table_case(HUMPS[:1] if args.quick else HUMPS)}
    result = {"goal": GOAL, **{name: run() for name, run in cases.items() if name in (args.case or CASES)}}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print(result)
    return result


def _print(result: dict) -> None:
    for row in result.get("speed_limit", ()):
        print(f"speed limit {row['model']:9s} {row['criterion']:28s} filtered {row['filtered']['median_s']:.3f} s, "
              f"in-model {row['in_model']['median_s']:.3f} s ({row['ratio']:.1f}x); limits "
              f"{row['limit_filtered']:.4f} / {row['limit_in_model']:.4f} m/s")
    if "hump_table" in result:
        r = result["hump_table"]
        print(f"hump table ({r['limits']} limits, halfcar4): filtered {r['filtered']['median_s']:.1f} s, in-model "
              f"{r['in_model']['median_s']:.1f} s ({r['ratio']:.1f}x), limits within {r['worst_limit_difference']:.1e} m/s")
    for name in ("design_scan", "sobol"):
        if name not in result:
            continue
        r = result[name]
        print(f"{name}: filtered {r['filtered']['median_s']:.2f} s, in-model {r['in_model']['median_s']:.2f} s "
              f"({r['ratio']:.1f}x)" + (f", worst difference {r['worst_relative_difference']:.1e}" if name == "sobol" else ""))

if __name__ == "__main__":
    main()
