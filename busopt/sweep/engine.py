"""Where a sweep's tasks run: in this process, on a LocalCluster busopt starts, or on a Dask cluster.

A task is one chunk of rows (:data:`busopt.sweep.spec.DEFAULT_CHUNK` by default: a worker waits
5-45 ms between tasks). It evaluates the rows through
:class:`busopt.sensitivity.samples.CrossingSampler` (stacked crossings, thread-mapped); when CVODES
fails on the chunk, each row is evaluated alone and a row that fails alone is recorded as failed
with its message (its neighbours then carry the one-crossing accuracy of a row alone, within the
run's tolerances of the stacked values). The outcome of a chunk depends only on its rows, so every
engine gives the same rows bit for bit: in process several chunks share one evaluation, each cut
into its own stacks (:func:`evaluate_chunks`); a single-threaded worker maps on one thread.

Each worker process builds the CasADi functions once, on its first task of a problem (a cache by
the problem's hash, :func:`sampler`). Rebuilding beats shipping serialised functions
(``Function.serialize``): see ``benchmarks/bench_sweep.py`` for the measured numbers.

Dask is imported only when a cluster is asked for (the ``cluster`` extra).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import os
import pickle
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .. import interrupt, threads
from ..bus import Bus, ParameterError
from ..models.common import unpack
from ..phases import SolverOptions
from ..sensitivity.parameters import perturbed
from ..sensitivity.samples import CrossingSampler
from .spec import DEFAULT_CHUNK

__all__ = ["SweepProblem", "ChunkResult", "sampler", "evaluate_chunk", "evaluate_chunks", "run_task",
           "engine_evaluator", "InProcess", "DaskEngine",
           "trim_warning", "fingerprint", "WORKER_CONFIG", "open_engine", "require", "CONNECT_TIMEOUT", "ROW_ERRORS",
           "row_error"]

#: Seconds to wait for ``--scheduler ADDRESS`` before giving up (one line, exit 2).
CONNECT_TIMEOUT = 10.0
#: Chunks in flight per worker thread on a cluster: enough to hide the round trip, few enough
#: that a 10^7-row sweep never holds its whole task graph in the scheduler.
IN_FLIGHT = 4
#: Dask settings of the LocalCluster busopt starts. Its nanny starts each worker process with
#: ``MALLOC_TRIM_THRESHOLD_=65536`` (``distributed.nanny.pre-spawn-environ``); setting it turns
#: off glibc's dynamic mmap threshold, so every large array (a 64-row chunk's outputs, ~30 MB) is
#: a fresh mmap, zero-filled page by page: 7,300 page faults a chunk against none in process,
#: +25-30 % CPU time and +30-45 % wall time a task (benchmarks/bench_sweep.py; it was the cluster's
#: whole overhead). ``None`` leaves the variable unset. Dask's statistical profiler samples every
#: thread's stack each 10 ms: off (a chunk 4.3 s -> 3.8 s on a loaded machine).
WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                 "distributed.worker.profile.enabled": False}
#: The environment variable above, which a worker of an existing cluster may still have.
TRIM_VARIABLE = "MALLOC_TRIM_THRESHOLD_"
#: [Hz] A row whose upper body frequency is above this is evaluated alone, not stacked: a bus
#: body's modes are 1-2 Hz (wheel hop 10-15 Hz), so such a row is a non-physical extreme (mass
#: 1e-300 kg: 1e152 Hz) on which CVODES fails, and in a stack it failed only after 46 s of
#: retries (alone in ~0.1 s), holding up the whole chunk.
MAX_FREQUENCY = 1000.0
#: What a row may raise and be stored as failed: CVODES failures (RuntimeError), and float domain
#: errors of extreme but allowed values (a ValueError or ArithmeticError of numpy or math).
#: Anything else is a bug and stops the sweep.
ROW_ERRORS = (RuntimeError, ValueError, ArithmeticError)
#: CrossingSamplers kept per process (least recently used dropped): a sweep of sampled road
#: fields makes one per row, cheap to make again (the CasADi functions are cached by structure).
MAX_SAMPLERS = 64
#: The sampler's outputs read from the stacked plain crossings alone (:func:`evaluate_chunks`).
PEAK_QUANTITIES = ("peak_acceleration", "peak_deflection")


def require(module: str, feature: str = "busopt sweep"):
    """Import ``module``, or a one-line :class:`ParameterError` saying how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ParameterError(f"{feature} needs {module.split('.')[0]}: pip install 'busopt[cluster]'") from None


@dataclass(frozen=True)
class SweepProblem:
    """What every row computes: the nominal bus, the roads, the varied columns and the outputs.

    Attributes
    ----------
    bus : Bus
    routes : tuple of Route
    parameters : tuple of str
        The columns of a row (Bus fields and ``speed``, SI units).
    criteria : tuple of Criterion
    model : str
    tail : float
        [m]
    options : SolverOptions
    speed : float or None
        [m/s] of every row when ``speed`` is not a column.
    choices : tuple of (str, tuple of str, tuple)
        The name parameters: ``(column, names, variants)``, a Route per name for ``road``, a Bus
        per name for ``load_case``; a row holds the index of its name in that column.
    road_fields : tuple of busopt.sensitivity.parameters.Parameter
        The ``road.<field>`` columns (of the single route's single feature), in column order.
    search : busopt.sweep.limits.LimitSearch, busopt.sweep.optima.Optimisation or None
        Each row is a speed-limit search or an optimisation (its outputs), not a crossing.
    """

    bus: Bus
    routes: tuple
    parameters: tuple
    criteria: tuple
    model: str = "halfcar"
    tail: float = 20.0
    options: SolverOptions = SolverOptions()
    speed: float | None = None
    choices: tuple = ()
    road_fields: tuple = ()
    search: object = None

    @property
    def grouping(self) -> list:
        """The columns that choose a row's road or bus: the name parameters, then the road fields."""
        return [c for c, _, _ in self.choices] + [p.name for p in self.road_fields]

    @property
    def numeric(self) -> list:
        """Positions of the columns a row's crossing reads (not a name index nor a road field)."""
        grouping = set(self.grouping)
        return [j for j, name in enumerate(self.parameters) if name not in grouping]

    def variant(self, key: tuple) -> "SweepProblem":
        """The problem of one road and load case (``key``: an index per choice, then a value per
        road field; ParameterError when the fields make no valid feature), numbers only."""
        bus, routes = self.bus, self.routes
        for (column, _, variants), index in zip(self.choices, key):
            if column == "road":
                routes = (variants[int(index)],)
            else:
                bus = variants[int(index)]
        for parameter, value in zip(self.road_fields, key[len(self.choices):]):
            routes = (perturbed(bus, routes[0], 1.0, parameter, float(value))[1],)
        return dataclasses.replace(self, bus=bus, routes=routes, choices=(), road_fields=(),
                                   parameters=tuple(self.parameters[j] for j in self.numeric))

    def nominal(self) -> "SweepProblem":
        """The variant of the first name of each choice and the config's road fields."""
        return self.variant((0,) * len(self.choices) + tuple(p.value for p in self.road_fields))

    def groups(self, X: np.ndarray):
        """``(key, row positions)`` of the rows ``X`` by road, load case and road fields, in order
        (``key`` for :meth:`variant`; None: every row, the problem itself)."""
        if not self.grouping:
            yield None, np.arange(X.shape[0])
            return
        keys = X[:, [self.parameters.index(c) for c in self.grouping]]
        for key in dict.fromkeys(map(tuple, keys)):
            yield key, np.flatnonzero((keys == key).all(axis=1))

    def outputs(self) -> tuple:
        """The label of each output column (a limit search's, or the crossing sampler's)."""
        if self.search is not None:
            return self.search.outputs(self.routes)
        return sampler(self).outputs

    def payload(self) -> bytes:
        """The problem pickled: what a worker receives (a few kB; the CasADi functions are rebuilt).
        A road profile holds a spline closure, which only cloudpickle (Dask's) pickles."""
        try:
            return pickle.dumps(self, protocol=pickle.HIGHEST_PROTOCOL)
        except (AttributeError, pickle.PicklingError):
            return require("cloudpickle").dumps(self, protocol=pickle.HIGHEST_PROTOCOL)

    def describe(self) -> dict:
        """JSON-ready description for the store's manifest (the roads as a SHA-256 of their pickle)."""
        return {"bus": dataclasses.asdict(self.bus), "parameters": list(self.parameters),
                "outputs": [c.label for c in self.criteria], "model": self.model, "tail": self.tail,
                "options": dataclasses.asdict(self.options), "speed": self.speed,
                "roads_sha256": fingerprint(self.routes),
                **({"choices": {c: list(names) for c, names, _ in self.choices},
                    "choices_sha256": fingerprint(self.choices)} if self.choices else {}),
                **({"search": self.search.describe()} if self.search is not None else {})}

    def key(self) -> str:
        """SHA-256 of :meth:`describe`: the cache key of the built functions in every process."""
        return hashlib.sha256(json.dumps(self.describe(), sort_keys=True).encode()).hexdigest()


def fingerprint(value) -> str:
    """SHA-256 of a value's content: dataclasses by their declared fields (a road profile's derived
    spline is not one), arrays by their bytes, numbers by ``repr``; the same in every process."""
    digest = hashlib.sha256()

    def feed(item) -> None:
        if dataclasses.is_dataclass(item) and not isinstance(item, type):
            digest.update(type(item).__qualname__.encode())
            for f in dataclasses.fields(item):
                feed(getattr(item, f.name))
        elif isinstance(item, np.ndarray):
            digest.update(repr((item.dtype.str, item.shape)).encode() + np.ascontiguousarray(item).tobytes())
        elif isinstance(item, (tuple, list)):
            digest.update(f"[{len(item)}".encode())
            for element in item:
                feed(element)
        else:
            digest.update(repr(item).encode())

    feed(value)
    return digest.hexdigest()


_SAMPLERS: OrderedDict = OrderedDict()


def sampler(problem: SweepProblem) -> CrossingSampler:
    """The problem's :class:`CrossingSampler`, kept per process (the last :data:`MAX_SAMPLERS`;
    the CasADi functions are cached by the crossing's structure)."""
    if problem.choices or problem.road_fields:  # the outputs of every variant are the nominal one's
        return sampler(problem.nominal())
    key = problem.key()
    if key in _SAMPLERS:
        _SAMPLERS.move_to_end(key)
    else:
        _SAMPLERS[key] = CrossingSampler(problem.bus, list(problem.routes), problem.parameters, problem.criteria,
                                         speed=problem.speed, model=problem.model, tail=problem.tail,
                                         options=problem.options)
        while len(_SAMPLERS) > MAX_SAMPLERS:
            _SAMPLERS.popitem(last=False)
    return _SAMPLERS[key]


@dataclass(frozen=True)
class ChunkResult:
    """The outcome of one chunk: ``values (n, K)`` (NaN where failed), ``errors`` ('' where ok), the
    wall ``seconds`` and the CPU seconds ``cpu`` of its process (all threads) while it ran."""

    values: np.ndarray
    errors: tuple
    seconds: float
    cpu: float = 0.0


def evaluate_chunk(problem: SweepProblem, X: np.ndarray) -> ChunkResult:
    """The outputs of the rows ``X (n, D)``; a row CVODES fails on is recorded, not raised.

    Rows are grouped by their road, load case and road fields (:meth:`SweepProblem.groups`; a
    group whose road fields make no valid feature is failed); in a group the ordinary rows are
    evaluated together (stacked); a row whose body frequency is beyond :data:`MAX_FREQUENCY`
    [Hz], and every row of a batch that failed, alone. A search sweep's rows are limit searches
    or optimisations (:class:`busopt.sweep.limits.LimitSearch`, :class:`busopt.sweep.optima.Optimisation`).
    """
    started, cpu = time.perf_counter(), time.process_time()
    values, errors = np.full((X.shape[0], len(problem.outputs())), np.nan), [""] * X.shape[0]
    evaluate = problem.search.evaluate if problem.search is not None else _evaluate_rows
    for key, rows in problem.groups(X):
        try:
            variant = problem if key is None else problem.variant(key)
        except ROW_ERRORS as err:
            group_errors = [row_error(err)] * rows.size
        else:
            values[rows], group_errors = evaluate(variant, X[np.ix_(rows, problem.numeric)])
        for i, error in zip(rows, group_errors):
            errors[i] = error
    return ChunkResult(values, tuple(errors), time.perf_counter() - started, time.process_time() - cpu)


def evaluate_chunks(problem: SweepProblem, chunks: list) -> list:
    """:func:`evaluate_chunk` of each of ``chunks`` (row arrays), the same results bit for bit.

    The chunks of a plain sweep of peaks (one road and bus, peak outputs, no extreme rows) are one
    evaluation whose stacks are each chunk's own (``blocks`` of :meth:`Crossing.evaluate`), so
    that the threads of the map share the chunks' slow and fast stacks (a chunk alone leaves a
    thread idle much of the time); any other, or a failure, one chunk at a time.
    """
    plain = problem.search is None and not problem.grouping and len(chunks) > 1
    s = sampler(problem) if plain else None
    if s is None or not all(c.quantity in PEAK_QUANTITIES for c in s.criteria):
        return [evaluate_chunk(problem, X) for X in chunks]
    rows = [X[:, problem.numeric] for X in chunks]
    if any(_extreme(s, X).any() for X in rows):
        return [evaluate_chunk(problem, X) for X in chunks]
    sizes = [X.shape[0] for X in rows]
    started, cpu = time.perf_counter(), time.process_time()
    try:
        values = s.evaluate(np.concatenate(rows), blocks=tuple(sizes))
    except ROW_ERRORS:
        interrupt.check()
        return [evaluate_chunk(problem, X) for X in chunks]
    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
    share = np.array(sizes) / sum(sizes)  # the time, shared by rows
    parts = np.split(values, np.cumsum(sizes)[:-1])
    return [ChunkResult(v, ("",) * v.shape[0], seconds * f, cpu * f) for v, f in zip(parts, share)]


def row_error(err: Exception) -> str:
    """A failed row's message: the error's last line (a CVODES error's as it is, others by type)."""
    text = str(err).splitlines()[-1] if str(err) else ""
    return text if isinstance(err, RuntimeError) else f"{type(err).__name__}: {text}"


def _evaluate_rows(problem: SweepProblem, X: np.ndarray) -> tuple[np.ndarray, list]:
    """Values ``(n, K)`` (NaN where failed) and error texts of rows of one road and bus."""
    s = sampler(problem)
    values, errors = np.full((X.shape[0], len(s.outputs)), np.nan), [""] * X.shape[0]
    ordinary = np.flatnonzero(~_extreme(s, X))
    try:
        values[ordinary] = s.evaluate(X[ordinary])
        alone = np.setdiff1d(np.arange(X.shape[0]), ordinary)
    except ROW_ERRORS:
        interrupt.check()
        alone = np.arange(X.shape[0])
    for i in alone:
        try:
            values[i] = s.evaluate(X[i : i + 1])[0]
        except ROW_ERRORS as err:
            interrupt.check()
            errors[i] = row_error(err)
    return values, errors


def _extreme(s: CrossingSampler, X: np.ndarray) -> np.ndarray:
    """Rows whose upper body frequency exceeds :data:`MAX_FREQUENCY` (or is not a number)."""
    if X.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    B, _ = s.columns(X)
    upper = np.array([s.module.natural_frequencies(unpack(s.module, column))[-1] for column in B.T])
    return ~(upper <= MAX_FREQUENCY)


def run_task(payload: bytes, X: np.ndarray) -> ChunkResult:
    """A worker's task: the pickled problem (unpickled and cached per process) and its rows.

    A single-threaded worker is one core (busopt's LocalCluster starts one per core; README,
    Large sweeps): its CasADi maps run on one thread (:data:`busopt.threads.MAP_THREAD_LIMIT`), so
    that N workers on N cores do not run N x THREADS threads. The rows do not change.
    """
    threads.limit_map_threads(1 if _worker_threads() == 1 else None)
    return evaluate_chunk(_problem(payload), X)


def _worker_threads() -> int | None:
    """The Dask threads of the worker running this task (None outside a worker)."""
    try:
        return require("distributed").get_worker().state.nthreads
    except ValueError:  # not in a worker
        return None


_PROBLEMS: dict = {}


def _problem(payload: bytes) -> SweepProblem:
    digest = hashlib.sha256(payload).hexdigest()
    if digest not in _PROBLEMS:
        _PROBLEMS[digest] = pickle.loads(payload)
    return _PROBLEMS[digest]


def engine_evaluator(engine, problem: SweepProblem, chunk: int = DEFAULT_CHUNK):
    """``evaluate(X) -> (N, K)``: the rows ``X (N, D)`` in chunks of ``chunk`` on ``engine`` (the
    ``evaluate`` of :mod:`busopt.sensitivity.global_analysis`); a failed row raises (an index
    estimator cannot skip one)."""
    def evaluate(X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        out = np.empty((X.shape[0], len(problem.outputs())))
        tasks = [(first, X[first : first + chunk]) for first in range(0, X.shape[0], chunk)]
        for first, result in engine.map(problem, tasks):
            bad = next((e for e in result.errors if e), None)
            if bad is not None:
                raise RuntimeError(f"a sample row failed on {engine.name}: {bad}")
            out[first : first + result.values.shape[0]] = result.values
        return out
    return evaluate


class InProcess:
    """Tasks run one after another in this process (each is thread-mapped by CasADi)."""

    name = "in-process"
    workers = 1
    dashboard = warning = None

    def map(self, problem: SweepProblem, tasks):
        """``(index, ChunkResult)`` of each ``(index, X)`` of ``tasks``, in order,
        :data:`busopt.threads.THREADS` chunks at a time (:func:`evaluate_chunks`)."""
        tasks = iter(tasks)
        while group := list(itertools.islice(tasks, threads.THREADS)):
            for (index, _), result in zip(group, evaluate_chunks(problem, [X for _, X in group])):
                yield index, result
            interrupt.check()


class DaskEngine:
    """Tasks on a dask.distributed cluster, at most :data:`IN_FLIGHT` per worker thread at a time."""

    def __init__(self, client, name: str):
        self.client, self.name = client, name
        self.workers = max(1, sum(client.nthreads().values()))
        self.dashboard = getattr(client, "dashboard_link", None) if _has_bokeh() else None
        self.warning = trim_warning(client.run(environment, TRIM_VARIABLE))

    def map(self, problem: SweepProblem, tasks):
        """``(index, ChunkResult)`` as tasks finish (any order); Dask retries a task whose worker died."""
        distributed = require("distributed")
        # A key of its own (hash=False): an earlier map releasing the same content must not drop it.
        payload = self.client.scatter(problem.payload(), broadcast=True, hash=False)
        tasks, window, index_of = iter(tasks), self.workers * IN_FLIGHT, {}
        pending = distributed.as_completed()

        def submit(count: int) -> None:
            for index, X in itertools.islice(tasks, count):
                future = self.client.submit(run_task, payload, X, pure=False, retries=3)
                index_of[future.key] = index
                pending.add(future)

        submit(window)
        for future in pending:
            yield index_of.pop(future.key), future.result()
            interrupt.check()
            submit(1)


def environment(name: str) -> str | None:
    """The variable ``name`` of this process's environment (a worker's, through ``client.run``: a
    bound ``os.environ.get`` would carry the client's environment along in its pickle)."""
    return os.environ.get(name)


def trim_warning(values: dict) -> str | None:
    """One line when workers (``{address: value of MALLOC_TRIM_THRESHOLD_ or None}``) run with
    the variable set (see :data:`WORKER_CONFIG`), else None."""
    trimmed = sorted(v for v in values.values() if v is not None)
    if not trimmed:
        return None
    return (f"{len(trimmed)} of {len(values)} workers run with {TRIM_VARIABLE}={trimmed[0]} (the Dask nanny's "
            f"default), which makes busopt's tasks ~1.3x slower; start them with "
            f"DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON='{{\"{TRIM_VARIABLE}\": None}}' (README, Large sweeps)")


def _has_bokeh() -> bool:
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


@contextlib.contextmanager
def open_engine(workers: int | None = None, scheduler: str | None = None, timeout: float = CONNECT_TIMEOUT):
    """The engine of ``--workers N`` (a LocalCluster of N single-threaded worker processes, closed
    at the end), ``--scheduler ADDRESS`` (an existing cluster, reached within ``timeout`` [s]), or
    neither (in-process)."""
    if workers is not None and scheduler is not None:
        raise ParameterError("give --workers N or --scheduler ADDRESS, not both")
    if workers is None and scheduler is None:
        yield InProcess()
        return
    distributed = require("distributed", "busopt sweep --workers/--scheduler")
    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as err:
            raise ParameterError(f"--scheduler {scheduler!r} cannot be reached within {timeout:g} s "
                                 f"({type(err).__name__}); start one with `dask scheduler`") from None
        with client:
            yield DaskEngine(client, f"scheduler {scheduler}")
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"--workers = {workers!r} must be a whole number >= 1")
    with require("dask").config.set(WORKER_CONFIG):
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           dashboard_address=":0")  # a free port: never another cluster's
    with cluster, distributed.Client(cluster) as client:
        yield DaskEngine(client, f"LocalCluster of {workers} workers")
