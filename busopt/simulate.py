"""Simulate one crossing of a route at one speed, and the result as numpy arrays.

The crossing is planned by :mod:`busopt.phases` (its phases and output grid) and integrated by the
engine, :mod:`busopt.crossing` (CVODES, one cached CasADi function per model and phase structure);
everything model-specific comes from the model module (:mod:`busopt.models`). This module turns the
engine's output rows into a :class:`SimulationResult`: per body point the motion, the deflection at
the axles and, with ``comfort=True``, the ISO 2631-1 weighted accelerations and the running comfort
integrals of the weighted crossing. Its motion agrees with the plain (Adams) one to ~1e-6 of the
peak at the same tolerances (``tests/test_comfort.py``); its a_w agrees with the exact expm
solution to 1e-7..1e-6 of the peak (``benchmarks/bench_comfort.py``).

The engine's public names (``SolverOptions``, ``plan_phases``, ``crossing_function``, ...) are
importable from here too.
"""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .bus import Bus, ParameterError
from .crossing import (  # noqa: F401  (the engine's names, importable from here as before)
    INTEGRAL_NAMES, N_FILTER_STATES, OUTPUT_ROW, WEIGHTED_OUTPUT_ROW, crossing_function, evaluate,
    model_output_row, seat_integrals, suspension_deflection_rows, weighted_crossing_function,
)
from .models import check_dampers, contact_length, get_model, parameter_vector
from .models.common import seat_mix
from .phases import (  # noqa: F401
    MAX_SAMPLES_PER_CROSSING,
    SOLVER_RANGES,
    Phase,
    SolverOptions,
    check_crossing_size,
    crossing_inputs,
    plan_phases,
    sample_grid,
)
from .peaks import hermite_peak  # noqa: F401  (importable from here as before)
from .road import Route, as_route
from .tyres import contact_switches, kinked_peak, tyre_metrics, tyres_from_rows, wheels_from_rows
from .validation import check_on_body
from .validity import check_speed, response_warnings, road_warnings

__all__ = [
    "SolverOptions",
    "Phase",
    "plan_phases",
    "simulate",
    "SimulationResult",
    "PointSeries",
    "crossing_function",
    "weighted_crossing_function",
    "crossing_inputs",
    "seat_integrals",
    "INTEGRAL_NAMES",
    "OUTPUT_ROW",
    "seat_name",
    "hermite_peak",
]

# -- results -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PointSeries:
    """Motion of one body point over a crossing (numpy arrays over the samples).

    Attributes
    ----------
    x_seat : float
        Distance behind the front axle [m].
    displacement, velocity, acceleration, jerk : ndarray
        Absolute vertical motion [m, m/s, m/s^2, m/s^3], acceleration and jerk from the ODE.
    deflection, deflection_rate : ndarray or None
        Suspension deflection ``z - y`` [m] and its rate [m/s]; axle points only.
    weighted_acceleration, weighted_jerk : ndarray or None
        ISO 2631-1 Wk-weighted acceleration a_w [m/s^2] and its rate [m/s^3], outputs of the
        in-model filter (exact at the samples); None when simulated with ``comfort=False``.
    sickness_acceleration : ndarray or None
        Wf-weighted acceleration (motion sickness) [m/s^2].
    a2_integral, aw2_integral, aw4_integral, awf2_integral : ndarray or None
        Running integrals from the start of the crossing: ``int a^2 dt`` [m^2/s^3],
        ``int a_w^2 dt`` [m^2/s^3], ``int a_w^4 dt`` [m^4/s^7], ``int a_wf^2 dt`` [m^2/s^3]
        (integrated by CVODES with the motion, not from the samples).
    """

    x_seat: float
    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    deflection: np.ndarray | None = None
    deflection_rate: np.ndarray | None = None
    weighted_acceleration: np.ndarray | None = None
    weighted_jerk: np.ndarray | None = None
    sickness_acceleration: np.ndarray | None = None
    a2_integral: np.ndarray | None = None
    aw2_integral: np.ndarray | None = None
    aw4_integral: np.ndarray | None = None
    awf2_integral: np.ndarray | None = None


_DERIVATIVE = {
    "displacement": "velocity",
    "velocity": "acceleration",
    "acceleration": "jerk",
    "deflection": "deflection_rate",
    "weighted_acceleration": "weighted_jerk",
}


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One crossing at one speed: plain numpy arrays, picklable, no CasADi inside.

    Attributes
    ----------
    model : str
        ``"halfcar"`` or ``"paper"``.
    speed : float
        v [m/s].
    wheelbase : float
        L [m].
    x, t : ndarray
        Front-wheel travel [m] and time since the front wheel met the first feature [s]. A phase
        boundary appears twice, once as the last sample of a phase and once as the first of the next.
    phase : ndarray of str
        Phase label of each sample (``I``, ``II``, ``III``, ``between``, ``tail``; with several
        features ``1:III+2:I``, ``gap 1-2``, ...); each label is one contiguous run of samples.
    phase_index : ndarray of int
        Index of the integration phase of each sample.
    road_front, road_rear : ndarray
        Road height under the front and the rear wheel [m].
    pitch, pitch_rate : ndarray
        Body pitch angle [rad], positive nose-up, and its rate [rad/s].
    points : dict of str to PointSeries
        ``front_axle``, ``rear_axle`` and ``seat@X`` for each seat.
    integrals : dict of str to ndarray
        The running axle integrals :data:`INTEGRAL_NAMES` of the weighted crossing (empty when
        simulated with ``comfort=False``); :meth:`point_at` turns them into any point's.
    warnings : tuple of busopt.validity.RangeWarning
        Where the crossing leaves the range of the linear model (an axle at ``|a| >= g``, a
        deflection beyond the suspension travel, an implausible road); empty when it does not.
    tyres : dict of str to busopt.tyres.TyreSeries
        ``front_axle``, ``rear_axle`` for a model with tyres (``halfcar4``), else empty; its points
        then include ``front_wheel`` and ``rear_wheel`` (the unsprung masses).
    """

    model: str
    speed: float
    wheelbase: float
    x: np.ndarray
    t: np.ndarray
    phase: np.ndarray
    phase_index: np.ndarray
    road_front: np.ndarray
    road_rear: np.ndarray
    pitch: np.ndarray
    pitch_rate: np.ndarray
    points: dict = field(default_factory=dict)
    integrals: dict = field(default_factory=dict)
    warnings: tuple = ()
    tyres: dict = field(default_factory=dict)

    @property
    def has_comfort(self) -> bool:
        """Whether the crossing carried the weighting filters (``simulate(comfort=True)``)."""
        return bool(self.integrals)

    @property
    def windows(self) -> list[str]:
        """``all`` and every phase label, in the order they occur."""
        return ["all"] + list(dict.fromkeys(self.phase.tolist()))

    def _runs(self, mask: np.ndarray) -> list[slice]:
        """Slices of consecutive selected samples that belong to one integration phase."""
        runs = []
        for k in np.unique(self.phase_index[mask]):
            idx = np.flatnonzero(mask & (self.phase_index == k))
            runs.append(slice(idx[0], idx[-1] + 1))
        return runs

    def window_runs(self, window: str = "all") -> list[slice]:
        """The sample slices (one per integration phase) that make up a window."""
        mask = np.ones(self.x.size, bool) if window == "all" else self.phase == window
        if not mask.any():
            raise ParameterError(f"unknown window {window!r}; this crossing has {', '.join(self.windows)}")
        return self._runs(mask)

    def exposure_runs(self, window: str = "all") -> list[slice]:
        """The runs a window's r.m.s. values average over: for ``all`` every phase but the flat
        ``tail`` (:func:`busopt.crossing.seat_comfort`), else the window's own."""
        tail = self.phase == "tail"
        return self._runs(~tail) if window == "all" and not tail.all() else self.window_runs(window)

    def point_at(self, x_seat: float) -> PointSeries:
        """The motion of any body point ``x_seat`` [m behind the front axle], from the axle points.

        A rigid body's point moves as ``(1 - w) front + w rear`` with ``w = x_seat / L``; its
        weighted accelerations are the same interpolation (the filters are linear) and its
        integrals the binomial combinations of the axle integrals (:func:`seat_integrals`).
        """
        front, rear = self.points["front_axle"], self.points["rear_axle"]
        w = float(x_seat) / self.wheelbase
        mix = lambda a, b: seat_mix(a, b, w)  # noqa: E731
        extra = {}
        if self.integrals:
            extra = {f"{k}_integral": v for k, v in seat_integrals(self.integrals, w).items()}
        return PointSeries(
            x_seat=float(x_seat),
            displacement=mix(front.displacement, rear.displacement),
            velocity=mix(front.velocity, rear.velocity),
            acceleration=mix(front.acceleration, rear.acceleration),
            jerk=mix(front.jerk, rear.jerk),
            weighted_acceleration=mix(front.weighted_acceleration, rear.weighted_acceleration),
            weighted_jerk=mix(front.weighted_jerk, rear.weighted_jerk),
            sickness_acceleration=mix(front.sickness_acceleration, rear.sickness_acceleration),
            **extra,
        )

    def peak(self, point: str, quantity: str, window: str = "all") -> float:
        """Continuous peak of |quantity| at a point over a window (refined between samples).

        Parameters
        ----------
        point : str
            ``front_axle``, ``rear_axle`` or ``seat@X``.
        quantity : {"acceleration", "displacement", "velocity", "deflection", "weighted_acceleration"}
        window : str
            ``all`` or a phase label (:attr:`windows`).

        Raises
        ------
        ParameterError
            An unknown point, quantity or window (the message lists the allowed ones), or a
            quantity the point does not have (deflection off the axles, weighted quantities
            without ``comfort=True``).
        """
        series = self.series(point)
        if quantity not in _DERIVATIVE:
            raise ParameterError(f"unknown quantity {quantity!r}; allowed values are {', '.join(_DERIVATIVE)}")
        f, df = getattr(series, quantity), getattr(series, _DERIVATIVE[quantity])
        if f is None:
            why = ("axle points only" if quantity == "deflection"
                   else "simulate with comfort=True for the ISO 2631-1 weighted quantities")
            raise ParameterError(f"{point} has no {quantity} ({why})")
        axle = point.replace("_wheel", "_axle")
        if point.endswith("_wheel") and axle in self.tyres:  # the wheels' slopes jump at lift-off
            return kinked_peak(self.t, f, df, self.window_runs(window), contact_switches(self.t, self.tyres[axle]))
        return hermite_peak(self.t, f, df, self.window_runs(window))

    def series(self, point: str) -> PointSeries:
        """The :class:`PointSeries` of a point by name (``front_axle``, ``rear_axle``, ``seat@X``).

        Raises
        ------
        ParameterError
            For a name the crossing does not have, listing those it has.
        """
        try:
            return self.points[point]
        except (KeyError, TypeError):
            raise ParameterError(
                f"no point {point!r} in this crossing; it has {', '.join(self.points)} "
                "(result.point_at(x) gives the motion of any body point x m behind the front axle)"
            ) from None

    def summary(self, criterion=None) -> dict:
        """Peaks and comfort metrics per point and window, the ``points`` part of ``summary.json``.

        Parameters
        ----------
        criterion : busopt.comfort.ComfortCriterion, optional
            What ``meets_limit`` tests (default: the paper's peak |a| <= 0.5 m/s^2).

        Every window of every point has ``peak_acceleration``, ``peak_displacement`` (and
        ``peak_deflection`` at the axles). A crossing simulated with ``comfort=True`` adds the
        keys of :func:`busopt.comfort.comfort_metrics` (``rms_acceleration``, ``weighted_rms``,
        ``vdv``, ``mtvv``, ``crest_factor``, ``msdv``, ``comfort_label``, ``meets_limit``, ...);
        like ``peak_deflection``, keys appear only where the crossing has the data.
        """
        if self.has_comfort:
            from .comfort import METRIC_KEYS, comfort_metrics_by_window  # comfort builds on simulate

        out = {}
        for name, series in self.points.items():
            entry = {"x_seat": series.x_seat}
            weighted = self.has_comfort and series.aw2_integral is not None  # not at the wheels
            comfort = comfort_metrics_by_window(self, name, self.windows, criterion) if weighted else {}
            for window in self.windows:
                peaks = {
                    "peak_acceleration": self.peak(name, "acceleration", window),
                    "peak_displacement": self.peak(name, "displacement", window),
                }
                if series.deflection is not None:
                    peaks["peak_deflection"] = self.peak(name, "deflection", window)
                if comfort:
                    peaks.update({k: comfort[window][k] for k in METRIC_KEYS})
                if name in self.tyres:
                    peaks.update(tyre_metrics(self.t, self.tyres[name], self.window_runs(window)))
                entry[window] = peaks
            out[name] = entry
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """Every time series as named columns (name carries the unit)."""
        cols = {
            "x [m]": self.x,
            "t [s]": self.t,
            "phase": self.phase,
            "road_front [m]": self.road_front,
            "road_rear [m]": self.road_rear,
            "pitch [rad]": self.pitch,
        }
        for name, s in self.points.items():
            cols[f"{name} displacement [m]"] = s.displacement
            cols[f"{name} velocity [m/s]"] = s.velocity
            cols[f"{name} acceleration [m/s^2]"] = s.acceleration
            if s.deflection is not None:
                cols[f"{name} deflection [m]"] = s.deflection
            if s.weighted_acceleration is not None:
                cols[f"{name} weighted acceleration Wk [m/s^2]"] = s.weighted_acceleration
        for name, tyre in self.tyres.items():
            cols[f"{name} tyre deflection [m]"] = tyre.deflection
            cols[f"{name} tyre force [N]"] = tyre.force
        return cols

    def to_dict(self) -> dict:
        """JSON-ready: metadata, the series as lists, and the peak summary."""
        return {
            "model": self.model,
            "speed": self.speed,
            "wheelbase": self.wheelbase,
            "series": {k: v.tolist() for k, v in self.columns().items()},
            "points": self.summary(),
            "warnings": [w.to_dict() for w in self.warnings],
        }

    def to_csv(self, path) -> None:
        """Write every time series to a CSV file, one row per sample."""
        cols = self.columns()
        with open(path, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(cols)
            for row in zip(*cols.values()):
                writer.writerow([v if isinstance(v, str) else f"{v:.10g}" for v in row])


def seat_name(position) -> str:
    """``seat@X`` with X as the user wrote it (``4.5`` -> ``seat@4.5``)."""
    return f"seat@{position}"




def simulate(
    bus: Bus,
    route: Route,
    speed: float,
    *,
    seats=(),
    model: str = "halfcar",
    tail: float = 20.0,
    options: SolverOptions = SolverOptions(),
    comfort: bool = False,
) -> SimulationResult:
    """Simulate one crossing of ``route`` at constant ``speed``.

    Parameters
    ----------
    bus : Bus
    route : Route or road feature
        The road; a single feature (``Hump(0.075, 3.7)``, ...) is placed at x = 0.
    speed : float
        v [m/s], ``0 < v <= busopt.validity.MAX_SPEED`` (40 m/s).
    seats : sequence of float
        Seat positions, distance behind the front axle [m], on the body.
    model : {"halfcar", "paper"}
    tail : float
        Flat road [m] after the rear wheel leaves the last feature (free vibration).
    options : SolverOptions
    comfort : bool
        ``True``: integrate the ISO 2631-1 weightings and the comfort integrals with the motion
        (the weighted crossing: BDF, 3-4x the time of the plain one, motion within ~1e-6 of the
        peak of the plain one; see ``benchmarks/bench_comfort.py``). ``False``
        (default): only the bus ODE (``options.method``, Adams by default), as fast and as
        accurate as before; the result has the same fields, the comfort ones None.

    Returns
    -------
    SimulationResult
        With ``warnings`` where the crossing leaves the linear model's range
        (:mod:`busopt.validity`: axle ``|a| >= g``, deflection > 0.08 m, implausible road).

    Raises
    ------
    ParameterError
        A bad model, speed, seat or road (one line naming it).
    """
    model_module = get_model(model)
    speed = check_speed(speed, "speed")
    route = as_route(route)
    check_dampers(model_module, bus.c_front, bus.c_rear)
    check_on_body(seats, bus.body_range)
    phases = plan_phases(route, bus.wheelbase, tail, options, contact_length(bus, model_module))
    Y, integrals = _integrate(bus, model, phases, speed, options, comfort)
    result = _crossing_result(bus.wheelbase, route, speed, model, phases, Y, integrals)
    for pos in seats:
        result.points[seat_name(pos)] = result.point_at(pos)
    return dataclasses.replace(result, warnings=road_warnings(route) + response_warnings(result))


def _integrate(bus: Bus, model: str, phases, speed: float, options: SolverOptions, comfort: bool):
    """The engine's output rows ``Y`` (one column per sample) of the crossing, and with ``comfort``
    the running axle integrals :data:`INTEGRAL_NAMES` by name (else an empty dict)."""
    structure, road_vec = crossing_inputs(phases)
    integrals = {}
    try:
        if comfort:
            fn = weighted_crossing_function(model, structure, options.weighted_integrator_key)
            Y, I = evaluate(fn, parameter_vector(bus, model), speed, road_vec)  # noqa: E741
            integrals = {name: I[k] for k, name in enumerate(INTEGRAL_NAMES)}
        else:
            fn = crossing_function(model, structure, options.integrator_key)
            (Y,) = evaluate(fn, parameter_vector(bus, model), speed, road_vec)
    except RuntimeError as err:
        raise RuntimeError(f"CVODES failed on the crossing at {speed:g} m/s: {str(err).splitlines()[-1]}") from None
    return Y, integrals


def _output_row(Y, name: str) -> np.ndarray:
    """The engine's output row ``name`` (:data:`WEIGHTED_OUTPUT_ROW`; the plain crossing's rows
    are its first ones)."""
    return Y[WEIGHTED_OUTPUT_ROW[name]]


def _axle_series(Y, integrals: dict, model: str, model_rows: dict, which: str, x_seat: float, pair: str) -> PointSeries:
    """The :class:`PointSeries` of the ``which`` (``front``/``rear``) axle at ``x_seat`` [m] from
    the output rows (``model_rows``: the model's own, :func:`busopt.crossing.model_output_row`);
    its integrals are the axle's own (``pair`` ``ff`` or ``rr``) when the crossing carried the
    weighting filters (``integrals`` not empty). The deflection is the suspension's: body over
    road, or body over wheel for a model with wheels."""
    comfort = bool(integrals)
    row = lambda name: _output_row(Y, name)  # noqa: E731
    weighted = lambda name: _output_row(Y, name) if comfort else None  # noqa: E731
    z, dz = row(f"z_{which}"), row(f"dz_{which}")
    any_row = lambda name: Y[model_rows[name]] if name in model_rows else row(name)  # noqa: E731
    susp, susp_rate = suspension_deflection_rows(model, any_row)(which)
    extra = {}
    if comfort:
        extra = {f"{k}_integral": integrals[f"{k}_{pair}"] for k in ("a2", "aw2", "awf2")}
        extra["aw4_integral"] = integrals["aw4_40" if pair == "ff" else "aw4_04"]
    return PointSeries(
        x_seat=x_seat,
        displacement=z,
        velocity=dz,
        acceleration=row(f"ddz_{which}"),
        jerk=row(f"jerk_{which}"),
        deflection=susp,
        deflection_rate=susp_rate,
        weighted_acceleration=weighted(f"aw_{which}"),
        weighted_jerk=weighted(f"daw_{which}"),
        sickness_acceleration=weighted(f"awf_{which}"),
        **extra,
    )


def _crossing_result(L: float, route: Route, speed: float, model: str, phases, Y, integrals: dict) -> SimulationResult:
    """The :class:`SimulationResult` of the output rows: the sample grid, the road, the pitch and
    the axle points (no seats, no warnings yet)."""
    x, phase, phase_index = sample_grid(tuple((p.label, p.x_start, p.x_end, p.n_samples) for p in phases))
    model_rows = model_output_row(model, bool(integrals))
    front = _axle_series(Y, integrals, model, model_rows, "front", 0.0, "ff")
    rear = _axle_series(Y, integrals, model, model_rows, "rear", L, "rr")
    result = SimulationResult(
        model=model,
        speed=float(speed),
        wheelbase=L,
        x=x,
        t=(x - phases[0].x_start) / speed,  # from the start of the crossing (the footprint's edge)
        phase=phase,
        phase_index=phase_index,
        road_front=_output_row(Y, "y_front"),
        road_rear=_output_row(Y, "y_rear"),
        pitch=(front.displacement - rear.displacement) / L,
        pitch_rate=(front.velocity - rear.velocity) / L,
        points={"front_axle": front, "rear_axle": rear},
        integrals=integrals,
        tyres=tyres_from_rows(Y, model_rows),
    )
    result.points.update({name: PointSeries(**arrays) for name, arrays in wheels_from_rows(Y, model_rows, L).items()})
    return result
