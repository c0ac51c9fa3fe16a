#!/usr/bin/env python
"""``busopt sweep`` throughput: in-process threads against a LocalCluster of 1 and 2 workers.

Scenario: the paper's section (cosine, h = 0.03 m, s = 10.6 m, 2 periods, tail 20 m), the Yutong
ZK6105 (``halfcar``), default solver options, outputs peak |a| at the rear seat and the front
deflection; a grid of k_front x k_rear x speed (2-20 m/s) of ``N`` crossings (10^4; ``--quick``
128), chunks of ``busopt.sweep.spec.DEFAULT_CHUNK`` = 256 rows (``--chunk``; 64 for the smaller
tasks' figures in the README).

Cases, timed in turns (``--rounds``, best wall time kept) in this process, one engine open at a
time, each a fresh store through busopt.sweep.run_sweep:

``in-process``
    The default engine: chunks one after another, each thread-mapped by CasADi (THREADS).
``in-process-1``
    The same on one core: every CasADi map on one thread (``busopt.threads.limit_map_threads(1)``).
``cluster-1``, ``cluster-2``
    busopt's LocalCluster of 1 and 2 single-threaded worker processes: a worker is one core, its
    CasADi maps run on one thread (``busopt.sweep.engine.run_task``). Start-up not timed; every
    worker is warmed by two chunks a worker first (in process too: the CasADi functions are built once per
    process).
``cluster-1-dask-env`` (not with ``--quick``; started last, since Dask's nanny leaves its
    environment in this process)
    1 worker started with Dask's own defaults: ``MALLOC_TRIM_THRESHOLD_=65536`` (see
    ``busopt.sweep.engine.WORKER_CONFIG``), the cause of the cluster's former overhead.

Every case's rows are checked equal to the in-process rows bit for bit (the stacks are cut for
``busopt.batch.THREADS`` threads whatever runs them; ``max_rel_difference``). Wall time and CPU
time are both reported (CPU: of the tasks' worker processes; in-process: of this process), since
the machine is shared: ``load_average`` before and after.

Ratios, each between engines on the same cores: ``speedup_2_over_1`` = rate(cluster-2) /
rate(cluster-1) (goal >= 1.7); the cluster's overhead ``overhead_1_vs_in_process`` =
time(cluster-1) / time(in-process-1) - 1 on one core (goal <= 10 %), also in CPU time
(``cpu_overhead_1_vs_in_process``), and ``overhead_2_vs_in_process`` = time(cluster-2) /
time(in-process) - 1 on two (negative: the cluster is faster; a chunk's thread-mapped stacks
leave a core idle part of the time, two workers do not).

``per_task_overhead_ms``: the round trip of 400 no-op tasks through the 2-worker cluster, per task.
``serialize`` (not with ``--quick``): one fresh process builds the stacked crossing function of a
64-row chunk and its ``Function.serialize`` bytes; another fresh process deserialises them; both
times are compared (the engine rebuilds in each worker: see ``busopt/sweep/engine.py``).

Usage::

    python benchmarks/bench_sweep.py               # a few minutes
    python benchmarks/bench_sweep.py --quick --json
"""

from __future__ import annotations

import argparse
import contextlib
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

from busopt import batch, threads  # noqa: E402
from busopt.batch import THREADS  # noqa: E402
from busopt.bus import Bus  # noqa: E402
from busopt.road import CosineSection, Route  # noqa: E402
from busopt.sensitivity.samples import Criterion  # noqa: E402
from busopt.sweep import Store, SweepProblem, load, open_engine, run_sweep, sweep_config  # noqa: E402
from busopt.sweep.engine import DaskEngine, InProcess  # noqa: E402
from busopt.sweep.spec import DEFAULT_CHUNK  # noqa: E402

CHUNK = DEFAULT_CHUNK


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


def timed_sweep(problem, X, engine, folder: Path) -> dict:
    """One sweep of the rows ``X`` into a fresh store at ``folder``: wall and CPU seconds."""
    store = Store(folder, sweep_config(problem, problem.parameters, X, CHUNK))
    batch.forget_batches()  # in process, the last batches are remembered: time no cache hits
    started, cpu = time.perf_counter(), time.process_time()
    summary = run_sweep(problem, X, store, engine, chunk=CHUNK)
    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
    assert summary.failed == 0
    return {"seconds": seconds, "cpu_s": cpu if isinstance(engine, InProcess) else summary.task_cpu_seconds,
            "task_compute_s": summary.task_seconds, "client_cpu_s": cpu}


@contextlib.contextmanager
def dask_default_cluster(workers: int):
    """A LocalCluster with Dask's own nanny environment (MALLOC_TRIM_THRESHOLD_ set)."""
    import dask
    import distributed

    with dask.config.set({"distributed.worker.profile.enabled": False}):
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=":0")
    with cluster, distributed.Client(cluster) as client:
        yield DaskEngine(client, f"LocalCluster of {workers} workers, Dask's environment")


@contextlib.contextmanager
def one_core():
    """The in-process engine with every CasADi map on one thread."""
    threads.limit_map_threads(1)
    try:
        with open_engine() as engine:
            yield engine
    finally:
        threads.limit_map_threads(None)


def open_case(name: str):
    """The engine of one case (a context manager)."""
    if name == "cluster-1-dask-env":
        return dask_default_cluster(1)
    if name == "in-process-1":
        return one_core()
    return open_engine(**({"workers": int(name.split("-")[1])} if name.startswith("cluster") else {}))


def case_names(quick: bool) -> list:
    """The cases, the Dask-environment one last (its nanny leaves the variable in this process)."""
    return ["in-process", "in-process-1", "cluster-1", "cluster-2"] + ([] if quick else ["cluster-1-dask-env"])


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


def measure(problem, X, rounds: int, quick: bool, tmp: Path) -> dict:
    """Every case timed ``rounds`` times in turns (best wall kept, its CPU with it); rows checked.
    One engine is open at a time: idle LocalClusters in this process (their nannies' monitors and
    schedulers' event loops, on the GIL) made the in-process case 1.9x slower (measured)."""
    result = {}
    for round_ in range(rounds):
        for name in case_names(quick):
            with open_case(name) as engine:
                # The build, on rows in another order: Crossing.evaluate keeps its last batches,
                # so warming on the timed chunks themselves would time cache hits.
                timed_sweep(problem, X[::-1][: 2 * CHUNK * engine.workers], engine, tmp / f"warm-{name}-{round_}")
                case = timed_sweep(problem, X, engine, tmp / f"{name}-{round_}")
                if name == "cluster-2" and round_ == 0:
                    case["per_task_overhead_ms"] = per_task_overhead(engine)
            case["load_average"] = os.getloadavg()[0]
            if name not in result or case["seconds"] < result[name]["seconds"]:
                result[name] = {**result.get(name, {}), **case, "crossings_per_s": X.shape[0] / case["seconds"]}
            difference = _difference(load(tmp / f"{name}-{round_}"), load(tmp / "in-process-0"))
            assert difference == 0.0, (name, difference)
            result[name]["max_rel_difference"] = max(difference, result[name].get("max_rel_difference", 0.0))
    return result


def _difference(a, b) -> float:
    """Largest relative difference of two stores' outputs (0.0: equal bit for bit, every column)."""
    worst = 0.0
    for column in a.columns:
        x, y = a[column].to_numpy(), b[column].to_numpy()
        if x.dtype.kind != "f":
            assert (x == y).all(), column
        elif not np.array_equal(x.view(np.int64), y.view(np.int64)):
            worst = max(worst, float(np.max(np.abs(x - y) / np.maximum(np.abs(y), 1e-300))))
    return worst


def ratios(cases: dict) -> dict:
    one, two, alone, alone_1 = cases["cluster-1"], cases["cluster-2"], cases["in-process"], cases["in-process-1"]
    out = {"speedup_2_over_1": two["crossings_per_s"] / one["crossings_per_s"],
           "overhead_1_vs_in_process": one["seconds"] / alone_1["seconds"] - 1,
           "cpu_overhead_1_vs_in_process": one["cpu_s"] / alone_1["cpu_s"] - 1,
           "overhead_2_vs_in_process": two["seconds"] / alone["seconds"] - 1,
           "in_process_threads_speedup": alone_1["seconds"] / alone["seconds"]}
    if "cluster-1-dask-env" in cases:
        dask_env = cases["cluster-1-dask-env"]
        out["dask_env_slowdown"] = dask_env["seconds"] / one["seconds"]
        out["dask_env_cpu_ratio"] = dask_env["cpu_s"] / one["cpu_s"]
    return out


def report(result: dict) -> None:
    for name, case in result["cases"].items():
        print(f"{name:19s} {case['seconds']:8.2f} s  {case['crossings_per_s']:8.0f} crossings/s  CPU {case['cpu_s']:7.2f} s"
              f"  (load {case['load_average']:.1f})")
    r = result["ratios"]
    print(f"2 workers / 1 worker: {r['speedup_2_over_1']:.2f}x (goal >= 1.7); cluster-1 against in-process-1 "
          f"{100 * r['overhead_1_vs_in_process']:+.1f} % wall, {100 * r['cpu_overhead_1_vs_in_process']:+.1f} % CPU "
          f"(goal <= 10 %); cluster-2 against in-process {100 * r['overhead_2_vs_in_process']:+.1f} % wall; "
          f"in-process on {THREADS} threads / on 1: {r['in_process_threads_speedup']:.2f}x; "
          f"Dask no-op round trip {result['cases']['cluster-2']['per_task_overhead_ms']:.2f} ms/task")
    if "dask_env_slowdown" in r:
        print(f"Dask's nanny environment: {r['dask_env_slowdown']:.2f}x wall, {r['dask_env_cpu_ratio']:.2f}x CPU")
    if "serialize" in result:
        s = result["serialize"]
        print(f"stacked function: build {s['build_s']:.2f} s, serialize {s['serialize_s']:.3f} s, deserialize "
              f"{s['deserialize_s']:.2f} s ({s['bytes'] / 1e3:.0f} kB): {s['faster']} is faster")
    print(f"load {result['load_average']} -> {result['load_average_after']}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--quick", action="store_true", help="128 crossings, 4 cases, one round (a test runs it)")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--chunk", type=int, default=DEFAULT_CHUNK, help="rows per task (default %(default)s)")
    parser.add_argument("--rounds", type=int, default=None, help="turns of every case (default 2; --quick 1)")
    args = parser.parse_args(argv)
    global CHUNK
    CHUNK = args.chunk
    problem, X = problem_and_rows(128 if args.quick else 10_000)
    rounds = args.rounds or (1 if args.quick else 2)
    result = {"crossings": int(X.shape[0]), "chunk": CHUNK, "rounds": rounds, "load_average": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        result["cases"] = measure(problem, X, rounds, args.quick, Path(tmp))
    result["ratios"] = ratios(result["cases"])
    if not args.quick:
        result["serialize"] = serialize_against_rebuild()
    result["load_average_after"] = os.getloadavg()
    result["goals"] = {"speedup_2_over_1 >= 1.7": result["ratios"]["speedup_2_over_1"] >= 1.7,
                       "overhead_1_vs_in_process <= 0.10": result["ratios"]["overhead_1_vs_in_process"] <= 0.10}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        report(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
