"""Batches of crossings: one road prepared once, evaluated for many buses and speeds at once.

A :class:`Crossing` holds a road's phases and cached crossing function; :meth:`Crossing.evaluate`
integrates a batch (buses x speeds) as stacks of crossings, one ODE per stack
(:mod:`busopt.stack`), mapped over CasADi's threads; a batch of fewer than
:data:`busopt.stack.MIN_STACKED` (``halfcar4``: fewer than 2, :func:`busopt.contact_stack.stack_small`)
maps the one-crossing function over its columns instead, in chunks of at most :data:`CHUNK`
columns, dealt out to balance the threads (:func:`busopt.threads.thread_order`).
:meth:`Crossing.comfort` filters those crossings' axle accelerations through Wk
(:mod:`busopt.filtering`) for ``peak_weighted``, ``mtvv`` and ``vdv``, and maps the weighted
crossing (one per CVODES call) for ``weighted_rms``. The accuracy regimes of the scans
(:data:`SCAN_RELTOL`, :data:`SPEED_SCAN_RELTOL`, :func:`scan_options`) live here too: the speed
limits, the optimiser and the study all evaluate their batches through this module.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import threading

import casadi as ca
import numpy as np

from . import interrupt, recent_batches
from .recent_batches import forget_batches  # noqa: F401  (importable from here as before)
from .crossing import (INTEGRAL_NAMES, OUTPUT_ROW, WEIGHTED_OUTPUT_ROW, crossing_comfort_function, crossing_function,
                       model_output_row, suspension_deflection_rows, tyre_load_rows, weighted_crossing_function)
from .models import get_model
from .models.common import parameter_names, seat_mix
from .peaks import hermite_peak
from .comfort import running_rms
from .filtering import GAUSS_NODES, filter_samples
from .finer_grids import FILTERED_METRICS, filter_groups, grouped_comfort
from .phases import crossing_inputs, exposure_phases, plan_phases
from .contact_stack import stack_small, stacked_batch
from .stack import MIN_STACKED, StackedBatch, member_order, plan, stack_key, step_key
from .threads import THREADS, map_threads, mapped, thread_order

__all__ = ["THREADS", "CHUNK", "BUILD_LOCK", "SCAN_RELTOL", "SPEED_SCAN_RELTOL", "scan_options", "thread_order",
           "chunk_size", "Crossing", "forget_batches"]

#: Largest number of crossings evaluated in one mapped call (bounds the memory of a batch).
CHUNK = 128
#: Most stacks of crossings (:mod:`busopt.stack`) in one mapped call (bounds the memory of a batch).
MAX_STACKS = 40
#: CasADi objects are built one at a time (construction is not thread-safe; evaluation is, and
#: releases the GIL): every builder reachable from the optimiser's worker threads holds this lock.
#: Those threads build an NLP per exchange round (the rows it imposes grow), so the lock stays:
#: imposing every sample row instead, one NLP built before the threads, took 113 s instead of 12 s
#: on the default optimize run (12,108 rows against 385-515, 56 IPOPT iterations against 11-14)
#: and ended at a worse optimum (2.16 against 1.68 m/s^2); on the damped golden config 2.7 s
#: against 1.6 s, same optimum (measured).
BUILD_LOCK = threading.RLock()
#: reltol of the optimiser's design scans (abstol 1e-2 of it), which only rank designs.
SCAN_RELTOL = 1e-6
#: The speed scan only tells on which side of the threshold each speed lies, and every speed
#: within 1 % of it is evaluated again at the run's tolerances: for the peak criterion reltol 1e-5
#: and samples every 0.2 m (at least 11 per phase) are enough. Measured on the paper's bus
#: (undamped) and the city bus, 1-20 m/s: within 2.7e-3 relative of the run's criterion (reltol
#: 1e-6 on the run's grid: 4.2e-3), in 0.6 of the time (42 ms against 67 ms for 77 speeds). The
#: ISO metrics keep reltol 1e-6: at 1e-5 a_w was 14 % off at 2 m/s on the undamped bus (0.02
#: m/s^2; within 0.4 % from 0.1 m/s^2 up). That holds for ``weighted_rms`` (the weighted crossing);
#: ``peak_weighted``, ``mtvv`` and ``vdv`` filter the plain crossing's accelerations
#: (:meth:`Crossing.comfort`) and scan at 1e-5 like ``peak``: on three catalogue humps, both
#: presets, 1-20 m/s, the scan at 1e-5 and at 1e-6 differed from the run by the same amounts
#: (the scan's grid sets them), measured.
SPEED_SCAN_RELTOL = {"peak": 1e-5, "weighted_rms": 1e-6, "vdv": 1e-5, "peak_weighted": 1e-5, "mtvv": 1e-5}
#: The metrics :meth:`Crossing.comfort` computes from the weighted crossing's closed-form whole-crossing
#: function (differentiable), and those it computes from the weighted samples (max over time).
INTEGRAL_METRICS, SHOCK_METRICS = ("weighted_rms", "vdv"), ("peak_weighted", "mtvv")
#: Crossings filtered at once by :meth:`Crossing.filtered` (bounds the memory: ~0.3 MB per
#: crossing of 600 samples).
FILTER_BLOCK = 256
#: The rows of a crossing the filtered comfort metrics read: the axle accelerations and jerks.
ACCELERATION_ROWS = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear")
#: Output grid of the scans: samples every 0.2 m, at least 11 per phase.
SPEED_SCAN_SPACING, SPEED_SCAN_MIN_SAMPLES = 0.2, 11


def scan_options(options, reltol: float):
    """``options`` for a scan: ``reltol`` (or looser, :meth:`SolverOptions.loosened`) and the scans'
    coarser output grid (:data:`SPEED_SCAN_SPACING`, :data:`SPEED_SCAN_MIN_SAMPLES`)."""
    return dataclasses.replace(options.loosened(reltol), sample_spacing=max(options.sample_spacing, SPEED_SCAN_SPACING),
                               min_samples=min(options.min_samples, SPEED_SCAN_MIN_SAMPLES))


def chunk_size(n: int) -> int:
    """Columns per mapped call for a batch of ``n``: at most ``CHUNK``, in equal calls, so that the
    padding of the last call wastes at most one crossing per call (169 designs: 2 x 85, not 2 x 128)."""
    calls = max(1, math.ceil(n / CHUNK))
    return math.ceil(n / calls)


def as_batch(buses, speeds) -> tuple[np.ndarray, np.ndarray]:
    """``(buses (n_parameters, n), speeds (n,))`` as float arrays: one bus vector serves every speed."""
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    buses = np.asarray(buses, dtype=float)
    if buses.ndim == 1:
        buses = np.repeat(buses[:, None], speeds.size, axis=1)
    return buses, speeds


def padded_chunks(buses: np.ndarray, speeds: np.ndarray, chunk: int):
    """``(i, j, B, V)`` for each run ``i:j`` of at most ``chunk`` crossings, the last one padded
    with copies of its last crossing so that one mapped function serves every chunk."""
    for i in range(0, speeds.size, chunk):
        j = min(i + chunk, speeds.size)
        B, V = buses[:, i:j], speeds[i:j]
        if j - i < chunk:
            B = np.concatenate([B, np.repeat(B[:, -1:], chunk - (j - i), axis=1)], axis=1)
            V = np.concatenate([V, np.repeat(V[-1:], chunk - (j - i))])
        yield i, j, B, V


def call_cvodes(fn, what: str, *args):
    """``fn(*args)``; a CVODES failure becomes one line naming ``what`` (an interrupt first)."""
    try:
        return fn(*args)
    except RuntimeError as err:
        interrupt.check()
        raise RuntimeError(f"CVODES failed on a batch of {what}: {str(err).splitlines()[-1]}") from None


class _Batch:
    """A crossing function restricted to some output rows, mapped over ``n`` columns, evaluated
    through a :class:`casadi.FunctionBuffer` on numpy arrays it owns.

    Converting a large CasADi matrix to numpy costs about as much as a third of the simulations, so
    a batch returns only the rows its caller reads, written straight into a numpy buffer.
    """

    def __init__(self, function, rows: tuple, n: int):
        bus, speed, road = (ca.MX.sym(name, *function.size_in(i)) for i, name in enumerate(("bus", "v", "road")))
        out = function(bus, speed, road)
        if rows != tuple(range(out.shape[0])):
            out = out[list(rows), :]
        single = ca.Function("selected", [bus, speed, road], [ca.densify(out)])
        self.function = single if n == 1 else single.map(n, "thread", map_threads(n, THREADS))
        self.n, self.n_rows, self.n_cols = n, out.shape[0], out.shape[1]
        self.inputs = [np.zeros(self.function.nnz_in(i)) for i in range(3)]
        self.output = np.zeros(self.function.nnz_out(0))
        self.buffer, self._eval = self.function.buffer()
        for i, array in enumerate(self.inputs):
            self.buffer.set_arg(i, memoryview(array))
        self.buffer.set_res(0, memoryview(self.output))
        self.order = thread_order(n)
        self.lock = threading.Lock()  # the buffers are shared: one evaluation at a time

    def __call__(self, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray) -> np.ndarray:
        """``Y[row, column, sample]`` for ``buses`` (n_parameters, n), ``speeds`` (n,), one road vector."""
        Y = np.empty((self.n_rows, self.n, self.n_cols))
        with self.lock:
            self.inputs[0][:] = buses[:, self.order].ravel(order="F")
            self.inputs[1][:] = speeds[self.order]
            self.inputs[2][:] = np.tile(road, self.n)
            self._eval()
            interrupt.check()  # a Ctrl-C inside CVODES reads as a failed evaluation
            if self.buffer.ret() != 0:
                raise RuntimeError("the integrator failed (CVODES returned an error)")
            columns = self.output.reshape(self.n_rows, self.n * self.n_cols, order="F")
            Y[:, self.order, :] = columns.reshape(self.n_rows, self.n, self.n_cols)
        return Y


@mapped
@functools.lru_cache(maxsize=128)
def _new_batch(function, rows: tuple, n: int) -> _Batch:
    return _Batch(function, rows, n)


def _batch(function, rows: tuple, n: int) -> _Batch:
    with BUILD_LOCK:
        return _new_batch(function, rows, n)


def _stacked_batch(model: str, structure: tuple, key: tuple, size: int, rows: tuple, n_stacks: int) -> StackedBatch:
    with BUILD_LOCK:  # cached in busopt.stack
        return stacked_batch(model, structure, key, size, rows, n_stacks, THREADS, BUILD_LOCK)


@mapped
@functools.lru_cache(maxsize=64)
def _new_comfort_batch(model: str, structure: tuple, key: tuple, seats: tuple, exposure: int, n: int):
    fn = crossing_comfort_function(model, structure, key, seats, exposure)
    return fn if n == 1 else fn.map(n, "thread", map_threads(n, THREADS))


def _comfort_batch(model: str, structure: tuple, key: tuple, seats: tuple, exposure: int, n: int):
    with BUILD_LOCK:
        return _new_comfort_batch(model, structure, key, seats, exposure, n)


#: The rows of the weighted crossing a shock metric reads (Wk-weighted acceleration and its rate at
#: both axle points) and its running integrals (``int a_w^2`` products).
_SHOCK_ROWS = ("aw_front", "aw_rear", "daw_front", "daw_rear")
_SHOCK_INTEGRALS = ("aw2_ff", "aw2_fr", "aw2_rr")


@functools.lru_cache(maxsize=64)
def _shock_function(model: str, structure: tuple, key: tuple) -> ca.Function:
    """The weighted crossing restricted to :data:`_SHOCK_ROWS` then :data:`_SHOCK_INTEGRALS`:
    ``(bus, v, road) -> 7 x samples`` (one output, for :class:`_Batch`)."""
    fn = weighted_crossing_function(model, structure, key)
    bus, speed, road = (ca.MX.sym(name, *fn.size_in(i)) for i, name in enumerate(("bus", "v", "road")))
    Y, I = fn(bus, speed, road)  # noqa: E741
    out = ca.vertcat(Y[[WEIGHTED_OUTPUT_ROW[r] for r in _SHOCK_ROWS], :],
                     I[[INTEGRAL_NAMES.index(r) for r in _SHOCK_INTEGRALS], :])
    return ca.Function("shock_rows", [bus, speed, road], [ca.densify(out)], ["bus", "v", "road"], ["y"])


def _shock_batch(model: str, structure: tuple, key: tuple, n: int) -> _Batch:
    with BUILD_LOCK:
        return _new_batch(_shock_function(model, structure, key), tuple(range(7)), n)


class Crossing:
    """One road prepared once for batches: its phases, cached crossing function and sample grid.

    Parameters
    ----------
    route : Route
    wheelbase, tail : float
        [m]
    model : str
    options : SolverOptions
    name : str
    contact_length : float
        The tyres' contact length [m] (:func:`busopt.models.contact_length`), 0 for point contact.
    """

    def __init__(self, route, wheelbase: float, tail: float, model: str, options, name: str = "road",
                 contact_length: float = 0.0):
        self.route, self.name, self.model = route, name, model
        self.options, self.tail, self._scan = options, tail, {}
        self.wheelbase, self.contact_length = float(wheelbase), float(contact_length)
        self.phases = plan_phases(route, wheelbase, tail, options, contact_length)
        self.structure, self.road = crossing_inputs(self.phases)
        #: Phases over which the r.m.s. comfort values are taken (:func:`busopt.crossing.seat_comfort`).
        self.exposure_phases = exposure_phases(self.phases)
        self.function = crossing_function(model, self.structure, options.integrator_key)
        #: Row of every output of :meth:`evaluate`: the engine's and the model's own (halfcar4's wheels).
        self.rows = {**OUTPUT_ROW, **model_output_row(model)}
        self.x = np.concatenate([np.linspace(p.x_start, p.x_end, p.n_samples) for p in self.phases])
        edges = np.cumsum([0] + [p.n_samples for p in self.phases])
        self.runs = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
        self.phase_starts = frozenset(int(a) for a in edges[:-1])
        self.n_samples = int(edges[-1])
        self.start = self.phases[0].x_start  # times from the start of the crossing
        names = parameter_names(get_model(model))
        self._wheelbase_rows = [names.index("cg_to_front_axle"), names.index("cg_to_rear_axle")]

    def evaluate(self, buses, speeds, rows=None, stacked: bool = True, blocks: tuple | None = None,
                 cut: bool = False) -> np.ndarray:
        """Outputs of a batch of crossings: ``Y[row, crossing, sample]``.

        Parameters
        ----------
        buses : array_like, (n_parameters,) or (n_parameters, n)
            Parameter vectors (:func:`busopt.models.common.pack` of the model, SI units).
        speeds : array_like, (n,)
            [m/s]
        rows : sequence of str, optional
            Output rows to return (keys of :data:`busopt.crossing.OUTPUT_ROW`), default all; rows not
            asked for are filled with NaN.
        stacked : bool
            Integrate a batch of :data:`busopt.stack.MIN_STACKED` or more crossings (``halfcar4``: 2
            or more, its tail then exact) as stacks (:mod:`busopt.stack`, at the tighter tolerances of
            :func:`busopt.stack.stack_key`); False, a smaller batch, or buses of different
            wheelbases: one crossing per CVODES call, thread-mapped. A repeat of a remembered
            batch is a copy (:mod:`busopt.recent_batches`).
        blocks : tuple of int, optional
            Consecutive blocks of columns of these sizes, each cut into its own stacks (its outputs
            bit for bit those of the block alone), the stacks of all in shared calls over the
            threads (:func:`busopt.sweep.engine.evaluate_chunks`).
        cut : bool
            A batch whose columns a remembered one holds may be cut from it
            (:func:`busopt.recent_batches.recall`; the filtered metrics read the peak scan's).
        """
        buses, speeds = as_batch(buses, speeds)
        index = tuple(sorted(self.rows[r] for r in rows)) if rows is not None else tuple(range(len(self.rows)))
        road = (self.model, self.structure, self.options.integrator_key, index, bool(stacked), self.road.tobytes(),
                blocks)
        found = recent_batches.recall(road, buses, speeds, cut)
        if found is not None:
            out = np.full((len(self.rows), speeds.size, self.n_samples), np.nan)
            out[list(index)] = found
            return out
        out = self._evaluate(buses, speeds, index, stacked, blocks)
        recent_batches.remember(road, buses, speeds, out[list(index)])  # the rows asked for: the others are NaN
        return out

    def _evaluate(self, buses, speeds, index: tuple, stacked: bool, blocks: tuple | None = None) -> np.ndarray:
        """:meth:`evaluate` of the rows ``index``, computed: each block (one, without ``blocks``)
        is cut into its own stacks, or, if it is not stacked, one crossing per CVODES call."""
        out = np.full((len(self.rows), speeds.size, self.n_samples), np.nan)
        edges = np.cumsum((0, *(blocks or (speeds.size,))))
        lengths = buses[self._wheelbase_rows].sum(axis=0)  # a stack has one rear-wheel offset
        fewest = 2 if stack_small(self.model) else MIN_STACKED
        stacks: dict = {}  # stack size -> [(slots, step key of its slowest member)]
        for a, b in zip(edges[:-1], edges[1:]):
            if not (stacked and b - a >= fewest and np.all(lengths[a:b] == lengths[a])):
                self._evaluate_alone(buses[:, a:b], speeds[a:b], index, out[:, a:b])
                continue
            size, n_stacks = plan(b - a, THREADS)
            keys = step_key(self.model, buses[:, a:b], speeds[a:b])
            slots = member_order(keys, size, n_stacks, THREADS).reshape(n_stacks, size)
            stacks.setdefault(size, []).extend(zip(a + slots, keys[slots].max(axis=1)))
        for size, found in stacks.items():
            self._call_stacks(buses, speeds, index, size, found, out)
        return out

    def _evaluate_alone(self, buses, speeds, index: tuple, out: np.ndarray) -> None:
        """Crossings one per CVODES call, thread-mapped, into ``out`` (a view of the batch's)."""
        chunk = chunk_size(speeds.size)
        batch = _batch(self.function, index, chunk)
        for i, j, B, V in padded_chunks(buses, speeds, chunk):
            Y = call_cvodes(batch, f"crossings of {self.name}", B, V, self.road)
            out[list(index), i:j, :] = Y[:, : j - i, :]

    def _call_stacks(self, buses, speeds, index: tuple, size: int, stacks: list, out: np.ndarray) -> None:
        """``stacks`` (``(slots, step key of the slowest)``) of ``size`` into ``out``, at most
        :data:`MAX_STACKS` a call, dealt to the threads by decreasing cost there and back (0, 1,
        1, 0, ...; a map gives a thread a contiguous block); a stack's result is its own."""
        stacks = sorted(stacks, key=lambda s: -s[1])
        key = stack_key(self.options.integrator_key)
        for first in range(0, len(stacks), MAX_STACKS):
            part = [s for s, _ in stacks[first : first + MAX_STACKS]]
            rank, back = np.arange(len(part)) % THREADS, (np.arange(len(part)) // THREADS) % 2 == 1
            slots = np.concatenate([part[j] for j in np.argsort(np.where(back, THREADS - 1 - rank, rank), kind="stable")])
            batch = _stacked_batch(self.model, self.structure, key, size, index, len(part))
            Y = call_cvodes(batch, f"crossings of {self.name}", buses, speeds, self.road, slots)
            out[np.ix_(index, slots)] = Y

    def scan_version(self, metric: str = "peak") -> "Crossing":
        """The same road for the speed scan of ``metric``: :data:`SPEED_SCAN_RELTOL` (or the run's
        if looser) and a coarser output grid (a scan's samples are its own; nothing maps them to
        the run's)."""
        reltol = SPEED_SCAN_RELTOL[metric]
        with BUILD_LOCK:
            return self._scan_version(reltol)

    def _scan_version(self, reltol: float) -> "Crossing":
        if reltol not in self._scan:
            options = scan_options(self.options, reltol)
            self._scan[reltol] = self if options == self.options else Crossing(
                self.route, self.wheelbase, self.tail, self.model, options, self.name, self.contact_length)
        return self._scan[reltol]

    #: The default of ``filtered`` in :meth:`comfort` and :meth:`shock` (False: the in-model weighted
    #: crossing for every metric, the benchmarks' baseline in the same process).
    FILTERED = True

    def comfort(self, buses, speeds, seats, metric: str, filtered: bool | None = None) -> np.ndarray:
        """ISO 2631 metric per seat and crossing, ``(seat, crossing)``.

        ``peak_weighted`` (max |a_w| [m/s^2]), ``mtvv`` (max 1 s running r.m.s. of a_w [m/s^2])
        and ``vdv`` [m/s^1.75] come, by default (``filtered``), from the plain crossings
        (:meth:`evaluate`, stacked) with the Wk filter applied to their axle accelerations by exact
        discretisation (:func:`busopt.filtering.filter_samples`), the shock metrics refined
        between samples as :func:`busopt.comfort.comfort_metrics` does (:meth:`shock`); slow crossings
        on finer grids of the road, either way (:func:`busopt.finer_grids.filter_groups`).
        ``filtered=False``, and ``weighted_rms`` always, integrate the weighted crossing instead
        (:func:`busopt.crossing.crossing_comfort_function` for the whole-crossing metrics, thread-
        mapped one crossing per CVODES call).
        """
        buses, speeds = as_batch(buses, speeds)
        filtered = self.FILTERED if filtered is None else filtered
        groups = filter_groups(self, speeds, BUILD_LOCK) if metric in FILTERED_METRICS else None
        if groups is not None:  # the slower crossings on finer grids of this road
            return grouped_comfort(groups, buses, speeds, seats, metric, filtered)
        if metric in SHOCK_METRICS:
            return self.shock(buses, speeds, seats, metric, filtered)
        if metric == "vdv" and filtered:
            return self._filtered_vdv(buses, speeds, seats)
        out = np.empty((len(seats), speeds.size))
        chunk = chunk_size(speeds.size)
        fn = _comfort_batch(self.model, self.structure, self.options.weighted_integrator_key, tuple(seats),
                            self.exposure_phases, chunk)
        index = {"weighted_rms": 0, "vdv": 1}[metric]
        order = thread_order(chunk)
        for i, j, B, V in padded_chunks(buses, speeds, chunk):
            values = call_cvodes(fn, f"weighted crossings of {self.name}", B[:, order], V[None, order], self.road)
            block = np.empty((len(seats), chunk))
            block[:, order] = np.asarray(values[index]).reshape(len(seats), chunk)
            out[:, i:j] = block[:, : j - i]
            interrupt.check()
        return out

    def filtered(self, buses, speeds, nodes: int = GAUSS_NODES):
        """``(i, j, F)`` per block of at most :data:`FILTER_BLOCK` crossings: ``F`` the Wk filter
        of the axle accelerations of crossings ``i:j`` (:func:`busopt.filtering.filter_samples`,
        series front then rear), from :meth:`evaluate` (stacked)."""
        buses, speeds = as_batch(buses, speeds)
        for i in range(0, speeds.size, FILTER_BLOCK):
            j = min(i + FILTER_BLOCK, speeds.size)
            Y = self.evaluate(buses[:, i:j], speeds[i:j], ACCELERATION_ROWS, cut=True)
            a = np.stack([Y[self.rows["ddz_front"]], Y[self.rows["ddz_rear"]]])
            da = np.stack([Y[self.rows["jerk_front"]], Y[self.rows["jerk_rear"]]])
            yield i, j, filter_samples("Wk", self.times(speeds[i:j]), a, da, self.runs, nodes)

    def _filtered_vdv(self, buses, speeds, seats) -> np.ndarray:
        """``vdv`` per seat and crossing from :meth:`filtered`: ``(int a_w^4 dt)^(1/4)``, the seat's
        a_w at the quadrature nodes the rigid-body mix of the axles'."""
        w = np.asarray(seats, dtype=float) / self.wheelbase
        out = np.empty((len(seats), speeds.size))
        for i, j, F in self.filtered(buses, speeds):
            for k, x in enumerate(w):
                aw = seat_mix(F.nodes[0], F.nodes[1], x)
                out[k, i:j] = F.running_integral(aw**4)[:, -1] ** 0.25
        return out

    def _shock_rows(self, buses, speeds, filtered: bool, integrals: bool = True):
        """``(i, j, Y)`` per block: ``Y[row, crossing, sample]`` the rows :data:`_SHOCK_ROWS` then the
        integrals :data:`_SHOCK_INTEGRALS` of crossings ``i:j``, filtered or from the weighted
        crossing (filtered without ``integrals``: those rows are zeros)."""
        if filtered:
            for i, j, F in self.filtered(buses, speeds, GAUSS_NODES if integrals else 0):
                pairs = ((0, 0), (0, 1), (1, 1)) if integrals else ()
                products = [F.running_integral(F.nodes[p] * F.nodes[q]) for p, q in pairs] or [np.zeros_like(F.aw[0])] * 3
                yield i, j, np.stack([F.aw[0], F.aw[1], F.daw[0], F.daw[1], *products])
            return
        chunk = chunk_size(speeds.size)
        batch = _shock_batch(self.model, self.structure, self.options.weighted_integrator_key, chunk)
        for i, j, B, V in padded_chunks(buses, speeds, chunk):
            yield i, j, call_cvodes(batch, f"weighted crossings of {self.name}", B, V, self.road)[:, : j - i]

    def shock(self, buses, speeds, seats, metric: str, filtered: bool | None = None) -> np.ndarray:
        """``peak_weighted`` or ``mtvv`` per seat and crossing, ``(seat, crossing)``.

        a_w and its exact rate at both axle points and the running ``int a_w^2`` products (filtered,
        :meth:`filtered`, or from the weighted crossing); a seat's are their rigid-body
        interpolation (:func:`busopt.crossing.seat_integrals`). ``peak_weighted``: the Hermite-
        refined max |a_w| (:func:`busopt.peaks.hermite_peak`); ``mtvv``: the max of the 1 s
        running mean square (:func:`busopt.comfort.running_rms`, cubic Hermite of the integral
        with its exact slope a_w^2 at ``t0 - 1 s``), square-rooted. Neither depends on the flat
        road after the last feature once the motion has died out there.
        """
        buses, speeds = as_batch(buses, speeds)
        filtered = self.FILTERED if filtered is None else filtered
        w = (np.asarray(seats, dtype=float) / self.wheelbase)[:, None, None]
        u = 1 - w
        t_all = self.times(speeds)
        out = np.empty((len(seats), speeds.size))
        for i, j, Y in self._shock_rows(buses, speeds, filtered, metric == "mtvv"):
            aw_f, aw_r, daw_f, daw_r, i_ff, i_fr, i_rr = Y  # (crossing, sample) each
            aw, daw = seat_mix(aw_f, aw_r, w), seat_mix(daw_f, daw_r, w)  # (seat, crossing, sample)
            t = t_all[i:j]
            if metric == "peak_weighted":
                out[:, i:j] = hermite_peak(t, aw, daw, self.runs)
            else:
                integral = u * u * i_ff + 2 * u * w * i_fr + w * w * i_rr
                g, dg = running_rms(t, aw, daw, integral)
                out[:, i:j] = np.sqrt(np.maximum(hermite_peak(t, g, dg, self.runs), 0.0))
            interrupt.check()
        return out

    def times(self, speeds) -> np.ndarray:
        """Sample times [s] of each crossing, ``t[crossing, sample]``."""
        return (self.x[None, :] - self.start) / np.atleast_1d(np.asarray(speeds, dtype=float))[:, None]

    def seat_motion(self, Y: np.ndarray, x_seat: float) -> tuple[np.ndarray, np.ndarray]:
        """Acceleration and jerk of a seat [m/s^2, m/s^3] from a batch ``Y`` (rigid body)."""
        w = x_seat / self.wheelbase
        acc = seat_mix(Y[OUTPUT_ROW["ddz_front"]], Y[OUTPUT_ROW["ddz_rear"]], w)
        jerk = seat_mix(Y[OUTPUT_ROW["jerk_front"]], Y[OUTPUT_ROW["jerk_rear"]], w)
        return acc, jerk

    def deflection_rows(self) -> tuple:
        """The rows :meth:`deflection` reads, to ask :meth:`evaluate` for (``rows``)."""
        own = tuple(name for side in ("front", "rear") for name in (f"deflection_{side}", f"deflection_{side}_rate")
                    if name in self.rows)
        return own or ("z_front", "z_rear", "y_front", "y_rear", "dz_front", "dz_rear", "dy_front", "dy_rear")

    def tyre_load(self, Y: np.ndarray, axle: str) -> tuple[np.ndarray, np.ndarray]:
        """Dynamic tyre load over static, ``(demand - F0) / F0``, and its rate [1/s] at ``front``
        or ``rear`` (a model with tyres: :func:`busopt.crossing.tyre_load_rows`)."""
        return tyre_load_rows(lambda name: Y[self.rows[name]])(axle)

    def deflection(self, Y: np.ndarray, axle: str) -> tuple[np.ndarray, np.ndarray]:
        """Suspension deflection [m] and its rate [m/s] at ``front`` or ``rear``: ``z - y``, or the
        model's body-over-wheel rows (``halfcar4``)."""
        return suspension_deflection_rows(self.model, lambda name: Y[self.rows[name]])(axle)
