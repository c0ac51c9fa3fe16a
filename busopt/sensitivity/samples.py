"""Criteria of many sampled buses and speeds, batched through the crossing engine.

A :class:`CrossingSampler` turns rows of parameter values (``(N, D)``, SI units, columns named
by Bus fields and ``speed``) into the criteria of the crossings they describe (``(N, K)``): it packs
the rows into the model's parameter vectors (:func:`busopt.models.common.pack`, by name) and
evaluates them in thread-mapped batches of :class:`busopt.batch.Crossing` (``evaluate`` for the
peaks, ``comfort`` for the ISO metrics). Its :meth:`~CrossingSampler.evaluate` is the ``evaluate``
and its :meth:`~CrossingSampler.gradient` the ``gradient`` of
:mod:`busopt.sensitivity.global_analysis`.

Criteria (:class:`Criterion`): ``peak_acceleration`` (max |a| at a seat, refined between samples
with the exact jerk, as ``simulate`` reports it), ``weighted_rms`` / ``vdv`` (ISO 2631-1 at a seat,
over the whole crossing) and ``peak_deflection`` (max |z - y| at an axle, refined).

Parameters: every Bus field the model reads, ``speed`` [m/s], and any other Bus field (which the
dynamics do not read: its indices are zero, a check of the estimators). The wheelbase is part of
the road's phase plan, so the CG moves with the wheelbase fixed: a sampled ``cg_to_front_axle``
sets ``cg_to_rear_axle = L - cg_to_front_axle`` (and the other way round); sampling both is refused.

Gradients (for DGSM) come from CVODES forward sensitivities of the same crossing functions, one
augmented integration per crossing with one direction per model parameter and the speed (forward
mode, never CasADi's reverse mode: casadi#4383). A peak's gradient is the envelope-theorem one, the
sensitivity of the signal at its sampled arg-max (within one sample of the refined peak's).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..batch import BUILD_LOCK, THREADS, Crossing
from ..threads import map_threads, mapped
from ..bus import Bus, ParameterError
from ..crossing import OUTPUT_ROW, crossing_comfort_function
from ..models import contact_length, get_model
from ..models.common import pack, parameter_names, seat_mix
from ..peaks import hermite_peak
from ..phases import SolverOptions
from ..road import as_route
from ..simulate import seat_name
from ..speed_limit import road_names
from ..validation import check_on_body
from .local import peak_with_gradient

__all__ = ["QUANTITIES", "Criterion", "default_criteria", "CrossingSampler"]

#: Criterion quantities (keys of ``summary.json``) and their units.
QUANTITIES = {"peak_acceleration": "m/s^2", "weighted_rms": "m/s^2", "vdv": "m/s^1.75", "peak_deflection": "m"}
_AXLES = {"front_axle": "front", "rear_axle": "rear"}
#: Crossings per mapped gradient call: each returns (rows x samples) x (parameters + 1) numbers.
GRADIENT_CHUNK = 16
_WHEELBASE_PAIR = ("cg_to_front_axle", "cg_to_rear_axle")


@dataclass(frozen=True)
class Criterion:
    """One criterion of a crossing.

    Parameters
    ----------
    quantity : {"peak_acceleration", "weighted_rms", "vdv", "peak_deflection"}
    point : float or {"front_axle", "rear_axle"}
        A seat [m behind the front axle] for the first three, an axle for ``peak_deflection``.
    """

    quantity: str
    point: object

    def __post_init__(self):
        if self.quantity not in QUANTITIES:
            raise ParameterError(f"sensitivity criterion {self.quantity!r}; allowed: {', '.join(QUANTITIES)}")
        if self.quantity == "peak_deflection":
            if self.point not in _AXLES:
                raise ParameterError(f"peak_deflection is at front_axle or rear_axle, got {self.point!r}")
        elif isinstance(self.point, bool) or not isinstance(self.point, (int, float)):
            raise ParameterError(f"{self.quantity} is at a seat position [m behind the front axle], got {self.point!r}")

    @property
    def output(self) -> str:
        """The point's name as in ``summary.json``: ``seat@X``, ``front_axle``, ``rear_axle``."""
        return self.point if self.quantity == "peak_deflection" else seat_name(self.point)

    @property
    def label(self) -> str:
        return f"{self.output}.{self.quantity}"

    @property
    def unit(self) -> str:
        return QUANTITIES[self.quantity]


def default_criteria(seats, comfort_metric: str = "peak") -> tuple:
    """The criterion of ``[comfort]`` at every seat, peak |a| at the rear-most seat, and the peak
    deflection of both axles (``comfort_metric``: ``peak``, ``weighted_rms`` or ``vdv``)."""
    quantity = {"peak": "peak_acceleration", "weighted_rms": "weighted_rms", "vdv": "vdv"}[comfort_metric]
    out = [Criterion(quantity, float(x)) for x in seats]
    rear = Criterion("peak_acceleration", float(max(seats)))
    if rear not in out:
        out.append(rear)
    return tuple(out + [Criterion("peak_deflection", axle) for axle in _AXLES])


@mapped
@functools.lru_cache(maxsize=32)
def _new_gradient_function(function, rows: tuple, seeds: tuple, n: int):
    """``(bus, v, road) -> (Y[rows], dY[rows]/d[bus; v] S)`` by forward sensitivities along the
    columns of ``S`` (``seeds``, rows of it as tuples), mapped over ``n``."""
    S = ca.DM(np.array(seeds, dtype=float))
    bus, speed = ca.MX.sym("bus", S.shape[0] - 1), ca.MX.sym("v")
    road = ca.MX.sym("road", function.size1_in(2))
    Y = function(bus, speed, road)[list(rows), :]
    z = ca.vertcat(bus, speed)
    dY = ca.jtimes(ca.vec(Y), z, S, False)  # forward mode, one direction per column
    single = ca.Function("crossing_gradient", [bus, speed, road], [Y, dY])
    return single if n == 1 else single.map(n, "thread", map_threads(n, THREADS))


@mapped
@functools.lru_cache(maxsize=32)
def _new_comfort_gradient_function(model: str, structure: tuple, key: tuple, seats: tuple, exposure: int,
                                    seeds: tuple, n: int):
    """``(bus, v, road) -> (a_w, VDV, d a_w/d[bus; v] S, d VDV/d[bus; v] S)`` (forward mode), mapped."""
    fn = crossing_comfort_function(model, structure, key, seats, exposure)
    S = ca.DM(np.array(seeds, dtype=float))
    bus, speed = ca.MX.sym("bus", S.shape[0] - 1), ca.MX.sym("v")
    road = ca.MX.sym("road", fn.size1_in(2))
    aw, vdv = fn(bus, speed, road)[:2]
    z, seeds = ca.vertcat(bus, speed), S
    single = ca.Function("comfort_gradient", [bus, speed, road],
                         [aw, vdv, ca.jtimes(aw, z, seeds, False), ca.jtimes(vdv, z, seeds, False)])
    return single if n == 1 else single.map(n, "thread", map_threads(n, THREADS))


class CrossingSampler:
    """The criteria of sampled buses and speeds on one or more roads, batched.

    Parameters
    ----------
    bus : Bus
        The nominal bus: fields not sampled keep its values.
    routes : Route, feature, or sequence of them
    parameters : sequence of str
        The sampled columns: Bus field names and ``speed``.
    criteria : sequence of Criterion
    speed : float, optional
        [m/s] when ``speed`` is not sampled.
    model : str
    tail : float
        Flat road after the last feature [m].
    options : SolverOptions
    progress : callable(str), optional
        Told the crossings done and their rate after each batch.

    Attributes
    ----------
    outputs : tuple of str
        Label of each output column (``seat@9.peak_acceleration``; ``ROAD:`` in front with several roads).
    records : tuple of dict
        ``road``, ``output``, ``quantity``, ``unit`` of each column.
    inert : tuple of str
        Sampled Bus fields the model does not read.
    crossings : int
        Crossings evaluated so far (a weighted and a plain crossing of one row count once each).
    """

    def __init__(self, bus: Bus, routes, parameters, criteria, *, speed: float | None = None, model: str = "halfcar",
                 tail: float = 20.0, options: SolverOptions = SolverOptions(), progress=None):
        routes = [as_route(r) for r in (routes if isinstance(routes, (list, tuple)) else [routes])]
        self.bus, self.model, self.speed, self.progress = bus, model, speed, progress
        self.module = get_model(model)
        self.parameters = tuple(parameters)
        self.criteria = tuple(criteria)
        if not self.criteria:
            raise ParameterError("sensitivity needs at least one criterion")
        check_on_body([c.point for c in self.criteria if c.quantity != "peak_deflection"], bus.body_range,
                      "sensitivity.criteria")
        self._check_parameters()
        names = road_names(routes)
        length = contact_length(bus, model)
        self.crossing_list = [Crossing(r, bus.wheelbase, tail, model, options, n, length) for r, n in zip(routes, names)]
        prefix = len(routes) > 1
        self.records = tuple({"road": n, "output": c.output, "quantity": c.quantity, "unit": c.unit}
                             for n in names for c in self.criteria)
        self.outputs = tuple((f"{r['road']}:" if prefix else "") + f"{r['output']}.{r['quantity']}" for r in self.records)
        self.crossings, self.seconds = 0, 0.0

    def _check_parameters(self):
        model_names = parameter_names(self.module)
        fields = {f.name for f in dataclasses.fields(Bus)}
        if len(set(self.parameters)) != len(self.parameters):
            raise ParameterError(f"sensitivity parameters list a name twice: {', '.join(self.parameters)}")
        for name in self.parameters:
            if name != "speed" and name not in fields:
                raise ParameterError(f"sensitivity parameter {name!r} is unknown; allowed: speed, "
                                     f"{', '.join(sorted(fields))}")
        if all(n in self.parameters for n in _WHEELBASE_PAIR):
            raise ParameterError("sensitivity parameters: sample cg_to_front_axle or cg_to_rear_axle, not both "
                                 "(the wheelbase is fixed; the other follows)")
        if "speed" not in self.parameters and (self.speed is None or not self.speed > 0):
            raise ParameterError(f"sensitivity needs a speed > 0 m/s when speed is not sampled, got {self.speed!r}")
        self.inert = tuple(n for n in self.parameters if n != "speed" and n not in model_names)

    def check_bounds(self, bounds) -> None:
        """:class:`ParameterError` (one line) when a range reaches outside a Bus field's allowed range."""
        for name, (lo, hi) in zip(self.parameters, bounds):
            if name != "speed":
                for value in (lo, hi):
                    Bus.check_field(name, float(value), "sensitivity.ranges")
            elif lo <= 0:
                raise ParameterError(f"sensitivity.ranges.speed = [{lo:g}, {hi:g}] m/s must be > 0")

    # -- parameter rows -> model vectors ---------------------------------------------------------
    def columns(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Model parameter vectors ``(n_bus, N)`` and speeds ``(N,)`` of parameter rows ``X (N, D)``."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != len(self.parameters):
            raise ValueError(f"{X.shape[1]} columns for {len(self.parameters)} parameters")
        names = parameter_names(self.module)
        B = np.repeat(np.asarray(pack(self.module, self.bus), float)[:, None], X.shape[0], axis=1)
        L = self.bus.wheelbase
        for j, name in enumerate(self.parameters):
            if name in names:
                B[names.index(name)] = X[:, j]
            if name in _WHEELBASE_PAIR:
                other = _WHEELBASE_PAIR[1 - _WHEELBASE_PAIR.index(name)]
                B[names.index(other)] = L - X[:, j]
        V = X[:, self.parameters.index("speed")] if "speed" in self.parameters else np.full(X.shape[0], float(self.speed))
        return B, V

    def chain(self) -> np.ndarray:
        """``d[bus; v]/dX`` ``(n_bus + 1, D)``: how each sampled column moves the model's inputs."""
        names = parameter_names(self.module)
        T = np.zeros((len(names) + 1, len(self.parameters)))
        for j, name in enumerate(self.parameters):
            if name == "speed":
                T[-1, j] = 1.0
            elif name in names:
                T[names.index(name), j] = 1.0
            if name in _WHEELBASE_PAIR:
                T[names.index(_WHEELBASE_PAIR[1 - _WHEELBASE_PAIR.index(name)]), j] = -1.0
        return T

    # -- values ------------------------------------------------------------------------------------
    def evaluate(self, X, blocks: tuple | None = None) -> np.ndarray:
        """The criteria ``(N, K)`` of parameter rows ``X (N, D)``, in the order of :attr:`outputs`
        (``blocks``: consecutive blocks of rows, each stacked as if alone, :meth:`Crossing.evaluate`)."""
        started = time.perf_counter()
        B, V = self.columns(X)
        out = [self._route_values(crossing, B, V, blocks) for crossing in self.crossing_list]
        self._count(B.shape[1], started)
        return np.concatenate(out, axis=1)

    def _route_values(self, crossing: Crossing, B, V, blocks: tuple | None = None) -> np.ndarray:
        values = np.empty((B.shape[1], len(self.criteria)))
        peaks = [i for i, c in enumerate(self.criteria) if c.quantity in ("peak_acceleration", "peak_deflection")]
        if peaks:
            Y = crossing.evaluate(B, V, rows=self._peak_rows(crossing), blocks=blocks)
            t = crossing.times(V)
            for i in peaks:
                f, df = self._signal(crossing, Y, self.criteria[i])
                values[:, i] = hermite_peak(t, f, df, crossing.runs)
        for metric in ("weighted_rms", "vdv"):
            idx = [i for i, c in enumerate(self.criteria) if c.quantity == metric]
            if idx:
                M = crossing.comfort(B, V, tuple(float(self.criteria[i].point) for i in idx), metric)
                values[:, idx] = M.T
        return values

    def _peak_rows(self, crossing: Crossing) -> tuple:
        """The rows the peak criteria read (a model's own deflection rows where it has them)."""
        rows = set()
        for c in self.criteria:
            if c.quantity == "peak_acceleration":
                rows |= {"ddz_front", "ddz_rear", "jerk_front", "jerk_rear"}
            elif c.quantity == "peak_deflection":
                rows |= set(crossing.deflection_rows())
        return tuple(sorted(rows, key=crossing.rows.get))

    @staticmethod
    def _signal(crossing: Crossing, Y, criterion: Criterion):
        if criterion.quantity == "peak_acceleration":
            return crossing.seat_motion(Y, float(criterion.point))
        return crossing.deflection(Y, _AXLES[criterion.point])

    def _count(self, n: int, started: float) -> None:
        self.crossings += n * len(self.crossing_list)
        self.seconds += time.perf_counter() - started
        if self.progress is not None:
            self.progress(f"crossings: {self.crossings} in {self.seconds:.1f} s "
                          f"({self.crossings / max(self.seconds, 1e-9):.0f}/s)")

    # -- gradients ---------------------------------------------------------------------------------
    def gradient(self, X) -> tuple[np.ndarray, np.ndarray]:
        """Criteria ``(N, K)`` and their gradients ``(N, K, D)`` with respect to the sampled columns.

        Forward sensitivities of every crossing (one direction per model parameter and the speed);
        a peak's gradient is the signal's sensitivity at its sampled arg-max (envelope theorem).
        Columns the model does not read get exact zeros.
        """
        started = time.perf_counter()
        B, V = self.columns(X)
        T = self.chain()
        live = np.flatnonzero(np.any(T != 0, axis=0))  # one CVODES direction per column the model reads
        values, grads = [], []
        for crossing in self.crossing_list:
            f, g = self._route_gradient(crossing, B, V, T[:, live])
            full = np.zeros(g.shape[:2] + (len(self.parameters),))
            full[:, :, live] = g
            values.append(f)
            grads.append(full)
        self._count(B.shape[1], started)
        return np.concatenate(values, axis=1), np.concatenate(grads, axis=1)

    def _route_gradient(self, crossing: Crossing, B, V, T) -> tuple[np.ndarray, np.ndarray]:
        """Values ``(N, C)`` and gradients ``(N, C, d)`` of the criteria on one road along the
        ``d`` columns of ``T`` (directions in ``[bus; v]``)."""
        n, seeds = B.shape[1], tuple(map(tuple, T))
        values, grads = np.empty((n, len(self.criteria))), np.empty((n, len(self.criteria), T.shape[1]))
        if T.shape[1] == 0:
            return self._route_values(crossing, B, V), grads
        peaks = [i for i, c in enumerate(self.criteria) if c.quantity in ("peak_acceleration", "peak_deflection")]
        if peaks:
            self._peak_gradients(crossing, B, V, peaks, values, grads, seeds)
        seats = tuple(float(c.point) for c in self.criteria if c.quantity in ("weighted_rms", "vdv"))
        if seats:
            self._comfort_gradients(crossing, B, V, tuple(sorted(set(seats))), values, grads, seeds)
        return values, grads

    def _peak_gradients(self, crossing: Crossing, B, V, peaks, values, grads, seeds) -> None:
        rows = self._peak_rows(crossing)
        index = tuple(crossing.rows[r] for r in rows)
        nd, ns, chunk = len(seeds[0]), crossing.n_samples, min(GRADIENT_CHUNK, B.shape[1])
        with BUILD_LOCK:
            fn = _new_gradient_function(crossing.function, index, seeds, chunk)
        t = crossing.times(V)
        for start in range(0, B.shape[1], chunk):
            stop = min(start + chunk, B.shape[1])
            Bc, Vc = _padded(B[:, start:stop], V[start:stop], chunk)
            Y, dY = (np.asarray(a) for a in fn(Bc, Vc[None, :], crossing.road))
            # Mapped outputs sit side by side: Y (rows, crossing * ns + sample); dY (sample * rows
            # + row, crossing * nz + direction), vec() being column-major.
            Y = Y.reshape(len(rows), chunk, ns)[:, : stop - start, :]
            dY = dY.reshape(ns, len(rows), chunk, nd).transpose(1, 0, 2, 3)[:, :, : stop - start, :]
            full = np.full((len(crossing.rows), stop - start, ns), np.nan)
            full[list(index)] = Y
            dfull = np.zeros((len(crossing.rows), ns, stop - start, nd))
            dfull[list(index)] = dY
            for i in peaks:
                crit = self.criteria[i]
                f, df = self._signal(crossing, full, crit)
                values[start:stop, i] = hermite_peak(t[start:stop], f, df, crossing.runs)
                dsignal, drate = self._signal_sensitivity(crossing, dfull, crit)  # (ns, n, nz)
                for row in range(f.shape[0]):
                    grads[start + row, i, :] = _peak_gradient(t[start + row], f[row], df[row], dsignal[:, row],
                                                              drate[:, row], crossing.runs, Vc[row], seeds[-1])

    @staticmethod
    def _signal_sensitivity(crossing: Crossing, dfull, criterion: Criterion):
        """Sensitivities ``(sample, crossing, direction)`` of the criterion's signal and of its rate."""
        if criterion.quantity == "peak_acceleration":
            w = float(criterion.point) / crossing.wheelbase
            return (seat_mix(dfull[OUTPUT_ROW["ddz_front"]], dfull[OUTPUT_ROW["ddz_rear"]], w),
                    seat_mix(dfull[OUTPUT_ROW["jerk_front"]], dfull[OUTPUT_ROW["jerk_rear"]], w))
        return crossing.deflection(dfull, _AXLES[criterion.point])

    def _comfort_gradients(self, crossing: Crossing, B, V, seats, values, grads, seeds) -> None:
        nd, chunk = len(seeds[0]), min(GRADIENT_CHUNK, B.shape[1])
        with BUILD_LOCK:
            fn = _new_comfort_gradient_function(self.model, crossing.structure, crossing.options.weighted_integrator_key,
                                                seats, crossing.exposure_phases, seeds, chunk)
        for start in range(0, B.shape[1], chunk):
            stop = min(start + chunk, B.shape[1])
            Bc, Vc = _padded(B[:, start:stop], V[start:stop], chunk)
            aw, vdv, daw, dvdv = (np.asarray(a) for a in fn(Bc, Vc[None, :], crossing.road))
            metric = {"weighted_rms": (aw, daw), "vdv": (vdv, dvdv)}
            for i, c in enumerate(self.criteria):
                if c.quantity in metric:
                    value, d = metric[c.quantity]
                    s = seats.index(float(c.point))
                    values[start:stop, i] = value[s, : stop - start]
                    grads[start:stop, i, :] = d[s].reshape(chunk, nd)[: stop - start]


def _padded(B, V, n: int):
    """Columns padded to ``n`` by repeating the last one (one mapped function serves every chunk)."""
    extra = n - B.shape[1]
    if extra <= 0:
        return B, V
    return np.concatenate([B, np.repeat(B[:, -1:], extra, axis=1)], axis=1), np.concatenate([V, np.repeat(V[-1:], extra)])


def _peak_gradient(t, f, df, dsignal, drate, runs, speed: float, speed_seed) -> np.ndarray:
    """Gradient of the refined peak ``max |H(s)|`` of one crossing along the seeds' directions:
    :func:`busopt.sensitivity.local.peak_with_gradient` (envelope theorem) with sample times
    ``t = x / v`` whose derivatives come from the speed's row of the seeds, ``speed_seed``."""
    dt = -np.outer(t, np.asarray(speed_seed, dtype=float)) / speed
    return peak_with_gradient(t, dt, f, df, lambda k: (dsignal[k], drate[k]), runs).gradient
