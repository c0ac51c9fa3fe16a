#!/usr/bin/env python
"""``busopt humps`` tables (``hump_speed_limits``, ``halfcar4``): the whole catalogue, and the
current path against the one it replaces, in this same process.

The current path integrates ``halfcar4``'s stacks in contact as matrix products, the flat tail in
closed form (``busopt.flat_tail``), and re-runs only the members that lift off
(``busopt.contact_stack``: the head clipped, the tail exact again where both wheels stay on the
road along it); stacks batches of 2 or more; runs every criterion of a hump in turn so that they
share its scan (the filtered metrics cut their faster speeds from the peak scan's batch,
``busopt.recent_batches``), merges finer-grid groups of one speed, and computes the humps on one
worker thread per core. The old path, reproduced here: every member through the clipped equations,
tail included (``CONTACT_PATH = False``: no exact tail, small batches one crossing at a time), the
finer-grid groups as they come (``MIN_GROUP = 1``), one worker, and every criterion over every hump
in turn with the remembered batches forgotten between criteria.

Buses: the city bus in its three load cases (``busopt.load_cases``) and the Yutong as given, with
30 seated passengers, and with 60 standing besides (68 kg each, the city bus's zones and heights
relative to its body: the benchmark's own load cases, not a preset's). Criteria: peak |a| <= 0.5 g,
MTVV <= 0.63 m/s^2, peak |a_w| <= 0.5 g, VDV <= 1 m/s^1.75.

Cases (``--case``, default both; wall and CPU seconds, CPU counting every thread):

``table``
    The whole catalogue (13 humps) x 6 buses x 4 criteria = 312 limits, current path, built
    functions warm (``--quick``: 1 hump x 2 buses).
``ratio``
    Three humps (a round-top, a table, a sinusoidal hump; ``--quick``: one) x the 6 buses (``--quick``:
    2) x 4 criteria, old and current path after a warm-up of each; the worst difference of the limits.
``one_limit``
    ``speed_limits`` of the full city bus over the 75 mm round-top, per criterion, warm, median of
    3 (``--quick``: 1) each way.

Usage::

    python benchmarks/bench_humps.py --case ratio      # ~3 min on a loaded machine
    python benchmarks/bench_humps.py --case table --save runs/bench/humps.json
    python benchmarks/bench_humps.py --quick --json
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from busopt import batch, finer_grids, stack  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.comfort import G, ComfortCriterion  # noqa: E402
from busopt.hump_limits import hump_speed_limits  # noqa: E402
from busopt.humps import CATALOGUE, standard_hump  # noqa: E402
from busopt.load_cases import PASSENGER_MASS, passenger_load, preset_load_cases  # noqa: E402
from busopt.road import Route  # noqa: E402
from busopt.speed_limit import speed_limits  # noqa: E402
from busopt.speed_limit_settings import SpeedLimitSettings  # noqa: E402

CRITERIA = (ComfortCriterion("peak", 0.5 * G), ComfortCriterion("mtvv", 0.63),
            ComfortCriterion("peak_weighted", 0.5 * G), ComfortCriterion("vdv", 1.0))
MIN_GROUP = finer_grids.MIN_GROUP
HUMPS = ("uk-round-top-75", "uk-table-75-1in10", "be-sinusoidal-120")
GOAL = "the catalogue table, 2 buses x 3 load cases x 4 criteria, <= 30 s on 2 cores; one limit <= 0.1 s (issue 14)"


def buses() -> list:
    """(name, load case, Bus): the city bus's three load cases and the Yutong's (see the docstring)."""
    out = [("city-bus-12m", case, bus) for case, bus in preset_load_cases("city-bus-12m").items()]
    yutong = Bus.yutong_zk6105()
    lo, hi = yutong.body_range
    seated = passenger_load(yutong, 30 * PASSENGER_MASS, lo + 1.5, hi - 0.5, 1.0)
    full = passenger_load(seated, 60 * PASSENGER_MASS, 0.0, yutong.wheelbase, 1.2)
    return out + [("yutong-zk6105", "as given", yutong), ("yutong-zk6105", "seated", seated),
                  ("yutong-zk6105", "full", full)]


@contextlib.contextmanager
def old_path():
    """Every ``halfcar4`` member through the clipped equations, tail included, and the finer-grid
    groups as they come (the path before the contact stacks: without them the exact tail and the
    stacking of small batches are off too)."""
    stack.CONTACT_PATH, finer_grids.MIN_GROUP = False, 1
    try:
        yield
    finally:
        stack.CONTACT_PATH, finer_grids.MIN_GROUP = True, MIN_GROUP


def timed(fn):
    """``(result, wall s, CPU s)`` of ``fn()`` from no remembered batches."""
    batch.forget_batches()
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def _limits(table) -> list:
    return [r.recommended_limit for r in table.records]


def current_table(names, fleet, save: str | None = None):
    table = hump_speed_limits(fleet, CRITERIA, names)
    if save:
        Path(save).write_text(json.dumps(table.to_dict(), indent=1))
    return _limits(table)


def old_table(names, fleet):
    """The old order: criterion by criterion over every hump, nothing remembered between criteria."""
    per = []
    with old_path():
        for criterion in CRITERIA:
            batch.forget_batches()
            per.append(hump_speed_limits(fleet, (criterion,), names, workers=1).records)
    # The current table's order: bus (load case), criterion, hump.
    n = len(names)
    return [per[c][b * n + h].recommended_limit for b in range(len(fleet)) for c in range(len(CRITERIA)) for h in range(n)]


def _seconds(wall, cpu) -> dict:
    return {"wall_s": wall, "cpu_s": cpu}


def table_case(quick: bool, save: str | None = None, bus: str | None = None) -> dict:
    names, fleet = (tuple(CATALOGUE)[:1], buses()[::3]) if quick else (tuple(CATALOGUE), buses())
    fleet = [b for b in fleet if bus in (None, b[0])]
    current_table(names[:1], fleet[:1])  # warm: the engine's functions (each hump still builds its own)
    limits, wall, cpu = timed(lambda: current_table(names, fleet, save))
    return {"humps": len(names), "buses": len(fleet), "criteria": len(CRITERIA), "limits": len(limits),
            "missing": sum(v is None for v in limits), **_seconds(wall, cpu), "per_limit_wall_s": wall / len(limits)}


def ratio_case(quick: bool) -> dict:
    names, fleet = (HUMPS[:1], buses()[::3]) if quick else (HUMPS, buses())
    runs = {"old": lambda: old_table(names, fleet), "current": lambda: current_table(names, fleet)}
    for fn in runs.values():
        fn()  # warm: every function of these humps built
    out, limits = {}, {}
    for name, fn in runs.items():
        limits[name], wall, cpu = timed(fn)
        out[name] = _seconds(wall, cpu)
    pairs = [(a, b) for a, b in zip(limits["old"], limits["current"]) if a is not None and b is not None]
    same_missing = [a is None for a in limits["old"]] == [b is None for b in limits["current"]]
    return {"humps": list(names), "limits": len(limits["current"]), **out,
            "wall_ratio": out["old"]["wall_s"] / out["current"]["wall_s"],
            "cpu_ratio": out["old"]["cpu_s"] / out["current"]["cpu_s"],
            "worst_limit_difference": max(abs(a - b) for a, b in pairs), "same_missing": same_missing}


def one_limit_case(repeats: int) -> list:
    bus = preset_load_cases("city-bus-12m")["full"]
    route = Route.single(standard_hump("uk-round-top-75").feature, "uk-round-top-75")
    rows = []
    for criterion in CRITERIA:
        settings = SpeedLimitSettings(metric=criterion.metric, limit=criterion.limit)

        def call(settings=settings, criterion=criterion):
            return speed_limits(bus, [route], settings, model="halfcar4", criterion=criterion).roads[0].recommended_limit

        row = {"criterion": criterion.describe()}
        for name, context in (("old", old_path), ("current", contextlib.nullcontext)):
            with context():
                call()  # warm
                got = [timed(call) for _ in range(repeats)]
            row[name] = {"wall_s": float(np.median([g[1] for g in got])), "cpu_s": float(np.median([g[2] for g in got])),
                         "limit": got[0][0]}
        row["wall_ratio"] = row["old"]["wall_s"] / row["current"]["wall_s"]
        rows.append(row)
    return rows


def _print(result: dict) -> None:
    if "table" in result:
        r = result["table"]
        print(f"table: {r['humps']} humps x {r['buses']} buses x {r['criteria']} criteria = {r['limits']} limits "
              f"({r['missing']} without): {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU")
    if "ratio" in result:
        r = result["ratio"]
        print(f"ratio ({r['limits']} limits): old {r['old']['wall_s']:.1f} s wall / {r['old']['cpu_s']:.1f} s CPU, "
              f"current {r['current']['wall_s']:.1f} / {r['current']['cpu_s']:.1f} s: {r['wall_ratio']:.2f}x wall, "
              f"{r['cpu_ratio']:.2f}x CPU; limits within {r['worst_limit_difference']:.1e} m/s")
    for row in result.get("one_limit", []):
        print(f"one limit {row['criterion']:28s} old {row['old']['wall_s']:.3f} s, current {row['current']['wall_s']:.3f} s "
              f"wall ({row['current']['cpu_s']:.3f} s CPU; {row['wall_ratio']:.2f}x); limits "
              f"{row['old']['limit']:.4f} / {row['current']['limit']:.4f} m/s")


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one hump, two buses, one repeat (for the tests)")
    parser.add_argument("--case", choices=("table", "ratio", "one_limit"), action="append",
                        help="run only these cases (repeatable; default all)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the summary")
    parser.add_argument("--save", metavar="PATH", help="write the table's humps.json content there (case table)")
    parser.add_argument("--bus", choices=("city-bus-12m", "yutong-zk6105"),
                        help="case table for this bus's three load cases only (a run of half the time)")
    args = parser.parse_args(argv)
    cases = args.case or ["table", "ratio", "one_limit"]
    result = {"goal": GOAL}
    if "one_limit" in cases:
        result["one_limit"] = one_limit_case(1 if args.quick else 3)
    if "ratio" in cases:
        result["ratio"] = ratio_case(args.quick)
    if "table" in cases:
        result["table"] = table_case(args.quick, args.save, args.bus)
    print(json.dumps(result, indent=2)) if args.json else _print(result)
    return result


if __name__ == "__main__":
    main()
