#!/usr/bin/env python
"""``busopt sweep`` throughput: in-process threads against a LocalCluster of 1 and 2 workers.

Scenario: the paper's section (cosine, h = 0.03 m, s = 10.6 m, 2 periods, tail 20 m), the Yutong
ZK6105 (``halfcar``), default solver options, outputs peak |a| at the rear seat and the front
deflection; a grid of k_front x k_rear x speed (2-20 m/s) of ``N`` crossings (10^4; ``--quick``
640), chunks of 64 rows (>= 50 crossings per task).

Cases, every one timed in this process (busopt.sweep.run_sweep into a fresh store each):

``in-process``
    The default engine: chunks one after another, each thread-mapped by CasADi (THREADS).
``cluster-1``, ``cluster-2``
    A LocalCluster of 1 and 2 single-threaded worker processes (each still thread-maps its
    chunk). Its start-up is not timed; every worker is warmed by one chunk first, so the build of
    the CasADi functions (once per process) is reported apart (``build_s``).

Ratios: ``speedup_2_over_1`` = rate(cluster-2) / rate(cluster-1) (goal >= 1.7) and
``overhead_1_vs_in_process`` = time(cluster-1) / time(in-process) - 1 (goal <= 10 %). The
machine has 2 cores shared with other jobs: the rates are noisy and the goals may be missed on a
loaded machine; ``load_average`` is reported with them.

``per_task_overhead_ms``: the round trip of 400 no-op tasks through the 2-worker cluster, per task.
``serialize``: one fresh process builds the stacked crossing function of a 64-row chunk and its
``Function.serialize`` bytes; another fresh process deserialises them; both times are compared
(the engine rebuilds in each worker: see ``busopt/sweep/engine.py``).

Usage::

    python benchmarks/bench_sweep.py               # a few minutes
    python benchmarks/bench_sweep.py --quick --json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from busopt.bus import Bus  # noqa: E402
from busopt.road import CosineSection, Route  # noqa: E402
from busopt.sensitivity.samples import Criterion  # noqa: E402
from busopt.sweep import Store, SweepProblem, open_engine, run_sweep, sweep_config  # noqa: E402

CHUNK = 64


def problem_and_rows(n: int):
    bus = Bus.yutong_zk6105()
    problem = SweepProblem(bus, (Route.single(CosineSection(0.03, 10.6, 2), "paper section"),),
                           ("k_front", "k_rear", "speed"),
                           (Criterion("peak_acceleration", bus.wheelbase), Criterion("peak_deflection", "front_axle")))
    per = int(round((n / 40) ** 0.5))
    k = np.linspace(1e5, 2e5, per)
    speeds = np.linspace(2.0, 20.0, 40)
    X = np.array([(a, b, v) for a in k for b in k for v in speeds])[:n]
    return problem, X


def timed_sweep(problem, X, engine, folder: Path) -> float:
    store = Store(folder, sweep_config(problem, problem.parameters, X, CHUNK))
    started = time.perf_counter()
    summary = run_sweep(problem, X, store, engine, chunk=CHUNK)
    seconds = time.perf_counter() - started
    assert summary.failed == 0
    return seconds, summary.task_seconds


def warm(problem, X, engine, folder: Path) -> float:
    """One chunk per worker (the per-process build), timed."""
    started = time.perf_counter()
    timed_sweep(problem, X[: CHUNK * engine.workers], engine, folder)[0]
    return time.perf_counter() - started


def noop(x):
    return x


def per_task_overhead(engine, n: int = 400) -> float:
    """[ms] per no-op task, submitted at once and gathered."""
    started = time.perf_counter()
    engine.client.gather(engine.client.map(noop, range(n), pure=False))
    return (time.perf_counter() - started) / n * 1e3


_BUILD = """
import sys, time, casadi as ca
sys.path.insert(0, {root!r})
from benchmarks.bench_sweep import problem_and_rows
from busopt.batch import Crossing, THREADS
from busopt.crossing import OUTPUT_ROW
from busopt.stack import plan, stack_key, stacked_crossing_function
problem, X = problem_and_rows(64)
route = problem.routes[0]
crossing = Crossing(route, problem.bus.wheelbase, problem.tail, problem.model, problem.options)
rows = tuple(sorted(OUTPUT_ROW[r] for r in ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear", "z_front", "y_front",
                                             "dz_front", "dy_front")))
size, _ = plan(64, THREADS)
t = time.perf_counter()
fn = stacked_crossing_function(problem.model, crossing.structure, stack_key(problem.options.integrator_key), size, rows)
build = time.perf_counter() - t
t = time.perf_counter()
data = fn.serialize()
ser = time.perf_counter() - t
open({path!r}, "w").write(data)
print(build, ser, len(data))
"""
_LOAD = """
import time, casadi as ca
data = open({path!r}).read()
t = time.perf_counter()
fn = ca.Function.deserialize(data)
print(time.perf_counter() - t)
"""


def serialize_against_rebuild() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "fn.casadi")
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        out = subprocess.run([sys.executable, "-c", _BUILD.format(root=str(ROOT), path=path)], env=env,
                             capture_output=True, text=True, check=True).stdout.split()
        build, ser, size = float(out[-3]), float(out[-2]), int(out[-1])
        load = float(subprocess.run([sys.executable, "-c", _LOAD.format(path=path)], env=env, capture_output=True,
                                    text=True, check=True).stdout.split()[-1])
    return {"build_s": build, "serialize_s": ser, "deserialize_s": load, "bytes": size,
            "faster": "rebuild" if build <= load else "deserialize"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    n = 640 if args.quick else 10_000
    problem, X = problem_and_rows(n)
    n = X.shape[0]
    result = {"crossings": n, "chunk": CHUNK, "cases": {}, "load_average": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        engines = [("in-process", {}), ("cluster-1", {"workers": 1}), ("cluster-2", {"workers": 2})]
        for name, kwargs in engines:
            with open_engine(**kwargs) as engine:
                build = warm(problem, X, engine, tmp / f"warm-{name}")
                seconds, busy = timed_sweep(problem, X, engine, tmp / name)
                case = {"seconds": seconds, "crossings_per_s": n / seconds, "warm_up_s": build,
                        "task_compute_s": busy}
                if name == "cluster-2":
                    case["per_task_overhead_ms"] = per_task_overhead(engine)
                result["cases"][name] = case
    cases = result["cases"]
    result["speedup_2_over_1"] = cases["cluster-2"]["crossings_per_s"] / cases["cluster-1"]["crossings_per_s"]
    result["overhead_1_vs_in_process"] = cases["cluster-1"]["seconds"] / cases["in-process"]["seconds"] - 1
    result["per_task_s"] = cases["cluster-1"]["seconds"] / -(-n // CHUNK)
    result["serialize"] = serialize_against_rebuild()
    result["load_average_after"] = os.getloadavg()
    result["goals"] = {"speedup_2_over_1 >= 1.7": result["speedup_2_over_1"] >= 1.7,
                       "overhead_1_vs_in_process <= 0.10": result["overhead_1_vs_in_process"] <= 0.10}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for name, case in cases.items():
            print(f"{name:12s} {case['seconds']:8.2f} s  {case['crossings_per_s']:8.0f} crossings/s  "
                  f"(warm-up {case['warm_up_s']:.1f} s, tasks' own compute {case['task_compute_s']:.2f} s)")
        s = result["serialize"]
        print(f"2 workers / 1 worker: {result['speedup_2_over_1']:.2f}x (goal >= 1.7); cluster-1 overhead against "
              f"in-process {100 * result['overhead_1_vs_in_process']:+.1f} % (goal <= 10 %); per task "
              f"{1e3 * result['per_task_s']:.0f} ms, Dask no-op round trip "
              f"{cases['cluster-2']['per_task_overhead_ms']:.2f} ms/task")
        print(f"stacked function: build {s['build_s']:.2f} s, serialize {s['serialize_s']:.3f} s, deserialize "
              f"{s['deserialize_s']:.2f} s ({s['bytes'] / 1e3:.0f} kB): {s['faster']} is faster; load "
              f"{result['load_average']} -> {result['load_average_after']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
