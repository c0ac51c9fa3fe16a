#!/usr/bin/env python
"""Work-precision of the filtered comfort path (``busopt/filtering.py``): stacked against one crossing
per CVODES call, peak |a_w| error against time per crossing, tolerances swept.

Scenario: city-bus-12m (damped ``halfcar``) over a 75 mm table with 1 m ramps and a 4 m plateau
(its slope steps make the acceleration jump: a shock, with a fast Wk transient after each step),
flat tail 8 m, default 0.05 m output grid, seats -2, 4 and 9 m. A batch of ``N`` speeds evenly
spread over 3-20 m/s (50; ``--quick`` 10). Metric: ``Crossing.comfort(..., "peak_weighted")``,
the Hermite-refined peak |a_w| per seat, from the plain crossings' axle accelerations filtered
through Wk by exact discretisation.

Methods, at reltol 1e-5 ... 1e-10 (abstol reltol / 100):

``stacked``
    ``Crossing.comfort`` as it is: the batch's crossings stacked (a stack runs 100x tighter).
``one at a time``
    The same with ``Crossing.evaluate(..., stacked=False)``: one crossing per CVODES call.

Timing: one process, warm, the two methods interleaved (``baseline.py``), the remembered batches
cleared before every call; the median per crossing. Errors, worst relative over seats and speeds:
``fine_error`` against one crossing at a time at reltol 1e-13 on a 5 mm grid (within 3e-8 of
``tests/exact.py``'s continuous peak, ``tests/test_shock_criteria.py``; the exact oracle itself
takes minutes per speed here): includes the floor of the cubic input between the 0.05 m samples
across the Wk transient after each slope step (``floor_grid_vs_fine``); ``worst_rel_peak_error``
against one crossing at a time at reltol 1e-13 on the same grid (the integration error alone).
``at_equal_error``: for each one-at-a-time point, the stacked time at its same-grid error, log-log
between the stacked points (``bench_stacked.py``).

Usage::

    python benchmarks/bench_filtered_work_precision.py                 # a minute or two
    python benchmarks/bench_filtered_work_precision.py --plot wp_filtered.png
    python benchmarks/bench_filtered_work_precision.py --quick --json  # for the tests
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for _p in (ROOT, ROOT / "benchmarks"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import dataclasses  # noqa: E402

import numpy as np  # noqa: E402

from baseline import time_interleaved  # noqa: E402
from bench_stacked import _at_error  # noqa: E402
from busopt import batch  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.models import parameter_vector  # noqa: E402
from busopt.phases import SolverOptions  # noqa: E402
from busopt.road import Route, Table  # noqa: E402

BUS = Bus.city_bus_12m()
TABLE = dict(height=0.075, ramp_length=1.0, plateau_length=4.0)
ROUTE = Route.single(Table(**TABLE), "75 mm table")
TAIL = 8.0
SEATS = (-2.0, 4.0, 9.0)
#: Output grid [m] of the reference that includes the grid's own error.
FINE_SPACING = 0.005
TOLERANCES = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)


def _crossing(reltol: float, spacing: float = SolverOptions().sample_spacing) -> batch.Crossing:
    options = dataclasses.replace(SolverOptions(reltol=reltol, abstol=reltol * 1e-2), sample_spacing=spacing)
    return batch.Crossing(ROUTE, BUS.wheelbase, TAIL, "halfcar", options)


def _peaks(crossing: batch.Crossing, speeds, stacked: bool) -> np.ndarray:
    """Filtered peak |a_w| (seat, speed), the crossings stacked or not, computed afresh."""
    plain = batch.Crossing.evaluate
    if not stacked:
        batch.Crossing.evaluate = functools.partialmethod(plain, stacked=False)
    try:
        batch.forget_batches()
        return crossing.comfort(np.asarray(parameter_vector(BUS, "halfcar"), float), speeds, SEATS, "peak_weighted")
    finally:
        batch.Crossing.evaluate = plain


def run(n: int, tolerances: tuple, repeats: int) -> dict:
    speeds = np.linspace(3.0, 20.0, n)
    fine = _peaks(_crossing(1e-13, FINE_SPACING), speeds, stacked=False)
    grid = _peaks(_crossing(1e-13), speeds, stacked=False)
    points = {"stacked": [], "one at a time": []}
    for reltol in tolerances:
        crossing = _crossing(reltol)
        calls = {name: functools.partial(_peaks, crossing, speeds, name == "stacked") for name in points}
        values = {name: call() for name, call in calls.items()}  # builds
        times = time_interleaved(calls, repeats, 0.0, min(repeats, 3))
        for name, peaks in values.items():
            points[name].append({"reltol": reltol, "ms_per_crossing": 1e3 * float(np.median(times[name])) / n,
                                 "fine_error": float(np.max(np.abs(peaks / fine - 1))),
                                 "worst_rel_peak_error": float(np.max(np.abs(peaks / grid - 1))),
                                 "repeats": len(times[name])})
    ratios = [{"reltol": p["reltol"], "grid_error": p["worst_rel_peak_error"],
               "single_over_stacked": p["ms_per_crossing"] / _at_error(points["stacked"], p["worst_rel_peak_error"])}
              for p in points["one at a time"]]
    return {"crossings": n, "speeds": [float(speeds[0]), float(speeds[-1])], "seats": list(SEATS),
            "load_average": list(os.getloadavg()), "floor_grid_vs_fine": float(np.max(np.abs(grid / fine - 1))),
            "points": points, "at_equal_error": ratios}


def plot(result: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, key, title in zip(axes, ("fine_error", "worst_rel_peak_error"),
                              ("against reltol 1e-13 on a 5 mm grid", "against reltol 1e-13 on the same grid")):
        for name, pts in result["points"].items():
            ax.loglog([p[key] for p in pts], [p["ms_per_crossing"] for p in pts], "o-", label=name)
        ax.set_xlabel("worst relative error of peak |a_w| [-]")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("time per crossing [ms]")
    axes[0].legend()
    fig.suptitle(f"filtered peak |a_w|, {result['crossings']} crossings 3-20 m/s, city bus over a 75 mm table")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 speeds, reltol 1e-6 and 1e-9, 1 repeat (for the tests)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of the summary")
    parser.add_argument("--plot", help="write the work-precision diagram to this PNG")
    args = parser.parse_args(argv)
    result = run(10, (1e-6, 1e-9), 1) if args.quick else run(50, TOLERANCES, 5)
    if args.plot:
        plot(result, args.plot)
    if args.json:
        print(json.dumps(result, indent=2))
        return result
    print(f"{result['crossings']} crossings 3-20 m/s, load {result['load_average'][0]:.1f}; 0.05 m grid against "
          f"the 5 mm grid {result['floor_grid_vs_fine']:.1e}")
    for name, pts in result["points"].items():
        print(f"  {name:13s}" + "".join(f"  {p['reltol']:g}: {p['ms_per_crossing']:.3f} ms {p['worst_rel_peak_error']:.1e}"
                                        f" ({p['fine_error']:.1e})" for p in pts))
    for r in result["at_equal_error"]:
        print(f"  at one-at-a-time's error {r['grid_error']:.1e} (reltol {r['reltol']:g}): stacked "
              f"{r['single_over_stacked']:.1f}x faster")
    return result


if __name__ == "__main__":
    main()
