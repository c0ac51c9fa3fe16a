#!/usr/bin/env python
"""A Sobol analysis of N = 1024 samples, its crossings stacked (``busopt/stack.py``) and not.

The scenario of ``bench_sensitivity_global.py`` (city-bus-12m, damped ``halfcar``, over a 75 mm x
3.7 m hump; D = 10 parameters, ``N (D + 2)`` crossings; peak |a| at the rear seat and the peak
suspension deflection at both axles; default ``SolverOptions``, reltol 1e-10) in this one process,
``stacked`` (the default, ``Crossing.evaluate``) and ``one at a time`` (``Crossing.evaluate(...,
stacked=False)``: one crossing per CVODES call, thread-mapped: the path before stacking), each
twice (the first run builds the mapped functions: ``cold_seconds``). Wall and CPU time of each (the machine is shared: the ratio is what counts),
and the largest relative difference of the criteria and of the total indices ST between them.

Usage::

    python benchmarks/bench_sobol_stacked.py            # N = 1024: 4 x 12,288 crossings (minutes)
    python benchmarks/bench_sobol_stacked.py --quick --json   # N = 16
"""

from __future__ import annotations

import argparse
import functools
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

from bench_sensitivity_global import SEAT, problem  # noqa: E402
from busopt import batch  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.road import Hump, Route  # noqa: E402
from busopt.sensitivity.global_analysis import sobol_indices  # noqa: E402
from busopt.sensitivity.samples import Criterion, CrossingSampler  # noqa: E402
from busopt.simulate import SolverOptions  # noqa: E402


def _one_run(n: int, reltol: float, stacked: bool) -> dict:
    """One Sobol analysis; the criteria of every sampled row kept for the comparison."""
    bus = Bus.city_bus_12m()
    names, bounds = problem(bus)
    criteria = (Criterion("peak_acceleration", SEAT), Criterion("peak_deflection", "front_axle"),
                Criterion("peak_deflection", "rear_axle"))
    sampler = CrossingSampler(bus, Route.single(Hump(0.075, 3.7)), names, criteria,
                              options=SolverOptions(reltol=reltol, abstol=reltol * 1e-2))
    rows = []

    def evaluate(X):
        rows.append(sampler.evaluate(X))
        return rows[-1]

    plain = batch.Crossing.evaluate
    if not stacked:
        batch.Crossing.evaluate = functools.partialmethod(plain, stacked=False)
    try:
        t0 = time.perf_counter()
        sobol_indices(sampler.evaluate, names, bounds, n, seed=0, outputs=sampler.outputs)  # builds every batch
        cold = time.perf_counter() - t0
        batch.forget_batches()
        t0, cpu0 = time.perf_counter(), time.process_time()
        result = sobol_indices(evaluate, names, bounds, n, seed=0, outputs=sampler.outputs)
        seconds, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    finally:
        batch.Crossing.evaluate = plain
    values = np.concatenate(rows)
    return {"seconds": seconds, "cpu_seconds": cpu, "cold_seconds": cold, "crossings": values.shape[0],
            "crossings_per_second": values.shape[0] / seconds, "values": values, "ST": result.ST}


def run(n: int, reltol: float) -> dict:
    """Both runs and their comparison."""
    load = list(os.getloadavg())
    runs = {name: _one_run(n, reltol, name == "stacked") for name in ("stacked", "one at a time")}
    a, b = runs["stacked"], runs["one at a time"]
    out = {"case": "city-bus-12m over a 75 mm hump, D = 10, 3 criteria, Sobol", "n": n, "reltol": reltol,
           "threads": batch.THREADS, "load_average_before": load, "load_average_after": list(os.getloadavg()),
           "max_relative_difference": float(np.max(np.abs(a["values"] - b["values"]) / np.abs(b["values"]))),
           "max_ST_difference": float(np.max(np.abs(a["ST"] - b["ST"]))),
           "speedup_wall": b["seconds"] / a["seconds"], "speedup_cpu": b["cpu_seconds"] / a["cpu_seconds"]}
    for name, r in runs.items():
        out[name] = {k: v for k, v in r.items() if k not in ("values", "ST")}
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 16 (a smoke run, for the tests)")
    parser.add_argument("--json", action="store_true", help="print the JSON report only")
    parser.add_argument("--reltol", type=float, default=SolverOptions().reltol, help="CVODES reltol (abstol 1e-2 of it)")
    args = parser.parse_args(argv)
    report = run(16 if args.quick else 1024, args.reltol)
    if args.json:
        print(json.dumps(report, indent=1))
        return report
    print(f"{report['case']}, N = {report['n']}, reltol {report['reltol']:g}, load {report['load_average_before'][0]:.1f}")
    for name in ("stacked", "one at a time"):
        r = report[name]
        print(f"  {name:13s}: {r['crossings']} crossings in {r['seconds']:.1f} s (CPU {r['cpu_seconds']:.1f} s, "
              f"{r['crossings_per_second']:.0f}/s)")
    print(f"  stacked is {report['speedup_wall']:.1f}x (wall), {report['speedup_cpu']:.1f}x (CPU); criteria within "
          f"{report['max_relative_difference']:.1e} relative, ST within {report['max_ST_difference']:.1e}")
    return report


if __name__ == "__main__":
    main()
