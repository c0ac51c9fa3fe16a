"""Speed-limit recommendations: where in ``[v_min, v_max]`` a bus crosses a road comfortably.

For a design and a road the *comfort criterion* ``C(v)`` is the largest metric (peak ``|a|`` unless
told otherwise, :mod:`busopt.criteria`; peaks refined between samples) over the listed seats (and
load cases) of a crossing at constant speed ``v``. ``C`` is continuous in ``v`` but not monotone (resonance), so the admissible speeds
``{v : C(v) <= limit}`` are a union of *bands*. The recommended limit is the top of the band that
starts at ``v_min``: every slower speed is comfortable too.

Method
------
1. Batch scan: ``C`` on a uniform grid of step ``scan_step`` over ``[v_min, v_max]``, every speed in
   one thread-mapped call of the cached crossing function (speed is an ordinary parameter of the
   phase integrators, so one compiled function serves every speed). The scan only has to tell on
   which side of the threshold each speed lies: it runs at looser tolerances on a coarser output
   grid (:data:`SPEED_SCAN_RELTOL`), and the speeds within 1 % of the threshold are evaluated again
   at the run's tolerances.
2. Root finding on every sign change of ``C(v) - limit`` between neighbouring scan speeds, by a
   bracketing method (:mod:`busopt.band_edges`: each step evaluates a pair of speeds 0.9
   ``tolerance`` apart around an estimate interpolated seat by seat and load case by load case,
   safeguarded by Illinois regula falsi and bisection), all brackets advanced together in one
   mapped call per step, until each bracket is at most ``tolerance`` wide.
3. Every band edge is reported as the *admissible* end of its final bracket: a reported band lies
   inside the comfortable set, and the true edge is less than ``tolerance`` beyond it.

A band or a gap narrower than the scan step can be missed by the scan; the step is reported with
the result (default 0.25 m/s).

The batches of crossings (:class:`busopt.batch.Crossing`, threads, scan tolerances) are the engine's;
for the peak criterion of an affine model (``halfcar``, ``paper``) on closed-form roads they are
solved by exact discretisation instead (:mod:`busopt.exponential`, :data:`EXACT`): within 1e-11
of the exact oracle where CVODES at the scan's tolerance is 3 % off at 1 m/s, and 4x faster.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from .batch import (  # noqa: F401  (the engine's batch names, importable from here as before)
    BUILD_LOCK,
    CHUNK,
    SCAN_RELTOL,
    SPEED_SCAN_MIN_SAMPLES,
    SPEED_SCAN_RELTOL,
    SPEED_SCAN_SPACING,
    THREADS,
    Crossing,
    scan_options,
    thread_order,
)
from . import exponential
from .band_edges import refine_crossings
from .bus import ParameterError
from .comfort import ComfortCriterion
from .models import contact_length, parameter_vector
from .simulate import hermite_peak, seat_name
from .validation import check_on_body
from .phases import SolverOptions
from .speed_limit_settings import (  # noqa: F401  (importable from here as before)
    MAX_SCAN_SPEEDS,
    METRICS,
    MIN_SCAN_STEP,
    MIN_TOLERANCE,
    SpeedLimitSettings,
    check_scan_size,
    scan_size,
)
from .validity import road_warnings


__all__ = ["SpeedLimitSettings", "Crossing", "road_names", "comfort_bands", "RoadLimit", "SpeedLimitResult",
           "speed_limits", "KMH"]

KMH = 3.6  # km/h per m/s
#: Speeds per block of the scan: progress is reported between blocks, and a block holds at most
#: :data:`BLOCK_SAMPLES` output samples (12 rows of 8 bytes: 384 MB) however long the crossing.
SCAN_BLOCK, BLOCK_SAMPLES = 1024, 4_000_000
#: A scan that has run this long [s] reports its progress after every block.
PROGRESS_AFTER = 2.0


def road_names(routes) -> list[str]:
    """A unique display name per route: its feature names joined by ``+`` (``#2`` on repeats)."""
    names, seen = [], {}
    for route in routes:
        base = "+".join(route.names)
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f"{base}#{seen[base]}")
    return names


# -- the comfort criterion against speed -----------------------------------------------------------


_ACCELERATION_ROWS = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear")
#: Evaluate the peak criterion of an affine model on closed-form roads by exact discretisation
#: (:mod:`busopt.exponential`) rather than CVODES; False: the engine's batches (the benchmarks'
#: baseline in the same process).
EXACT = True


def _accelerations(crossing: Crossing, bus_vector, speeds) -> np.ndarray:
    """The rows the peak criterion reads (:data:`_ACCELERATION_ROWS`), ``Y[row, speed, sample]``:
    by exact discretisation where :func:`busopt.exponential.exact_path` allows (and while
    :data:`EXACT`), else from the engine's batch (CVODES)."""
    if EXACT and exponential.exact_path(crossing):
        Y = exponential.evaluate(crossing, bus_vector, speeds, _ACCELERATION_ROWS)
        if Y is not None:
            return Y
    return crossing.evaluate(bus_vector, speeds, _ACCELERATION_ROWS)


def _components(crossing: Crossing, buses: list, seats, speeds, metric: str = "peak") -> np.ndarray:
    """The metric of every load case and seat that can be the largest, ``(component, speed)``
    (peaks refined): their maximum is C(v), and each is smoother in ``v`` than C, which has a kink
    wherever the largest changes hands (the root finding interpolates them one by one)."""
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    if metric != "peak":
        return np.concatenate([crossing.comfort(bus_vector, speeds, seats, metric) for bus_vector in buses])
    t = crossing.times(speeds)
    # A seat's acceleration, and its Hermite interpolant, are linear in the seat position: |a| is
    # convex in it, so the largest peak over the seats is at the front-most or the rear-most one.
    extremes = sorted({min(seats), max(seats)})
    out = []
    for bus_vector in buses:
        Y = _accelerations(crossing, bus_vector, speeds)
        for x_seat in extremes:
            acc, jerk = crossing.seat_motion(Y, x_seat)
            out.append(hermite_peak(t, acc, jerk, crossing.runs))
    return np.stack(out)


def _criterion(crossing: Crossing, buses: list, seats, speeds, metric: str = "peak") -> np.ndarray:
    """C(v): the largest metric over seats and load cases, at each speed (peaks refined)."""
    return np.max(_components(crossing, buses, seats, speeds, metric), axis=0)


def _scan_criterion(crossing: Crossing, buses: list, seats, speeds, metric: str, progress=None) -> np.ndarray:
    """:func:`_components` over a scan, in blocks of at most :data:`SCAN_BLOCK` speeds and
    :data:`BLOCK_SAMPLES` samples; after :data:`PROGRESS_AFTER` s each block reports its progress."""
    block = max(1, min(SCAN_BLOCK, BLOCK_SAMPLES // crossing.n_samples))
    if speeds.size <= block:
        return _components(crossing, buses, seats, speeds, metric)
    block = math.ceil(speeds.size / math.ceil(speeds.size / block))  # equal blocks: one batch size
    started = time.perf_counter()
    out = []
    for i in range(0, speeds.size, block):
        j = min(i + block, speeds.size)
        out.append(_components(crossing, buses, seats, speeds[i:j], metric))
        elapsed = time.perf_counter() - started
        if progress is not None and elapsed > PROGRESS_AFTER and j < speeds.size:
            progress(f"speed-limit {crossing.name}: scanned {j:,}/{speeds.size:,} speeds "
                     f"(up to {speeds[j - 1]:g} m/s) in {elapsed:.1f} s")
    return np.concatenate(out, axis=1)


def comfort_bands(crossing: Crossing, buses: list, seats, settings: SpeedLimitSettings, limit: float,
                  metric: str = "peak", progress=None) -> dict:
    """Admissible speed bands of one road and the recommended limit.

    Parameters
    ----------
    crossing : Crossing
    buses : list of parameter vectors
        One per load case; the criterion takes the worst.
    seats : sequence of float
        [m behind the front axle]
    settings : SpeedLimitSettings
        Range, scan step and tolerance.
    limit : float
        The threshold on the criterion (unit of the metric).
    metric : {"peak", "peak_weighted", "mtvv", "vdv", "weighted_rms"}
    progress : callable(str), optional
        Receives a line per block of a scan that takes more than :data:`PROGRESS_AFTER` s.

    Returns
    -------
    dict
        ``recommended_limit`` [m/s] or None, ``bands`` (list of [lo, hi] m/s), ``limited_by``,
        ``scan`` (speeds and criterion), ``evaluations`` (crossings simulated).
    """
    check_scan_size(settings)
    speeds = settings.scan_speeds
    components, evaluations = _scan_checked(crossing, buses, seats, speeds, limit, metric, progress)
    crit = components.max(axis=0)
    ok = crit <= limit
    change = np.flatnonzero(ok[:-1] != ok[1:])
    edges, steps = np.empty(0), 0
    if change.size:
        def fun(v):
            nonlocal evaluations
            evaluations += v.size * len(buses)
            return _components(crossing, buses, seats, v, metric) - limit

        edges, steps = _band_edges(fun, speeds, components - limit, ok, change, settings)
    bands = _bands(speeds, ok, change, edges)
    recommended = bands[0][1] if ok[0] else None
    if recommended is None:
        limited_by = "v_min"
    elif ok[0] and (change.size == 0):
        limited_by = "v_max"
    else:
        limited_by = "comfort"
    return {
        "recommended_limit": None if recommended is None else float(recommended),
        "bands": bands,
        "limited_by": limited_by,
        "criterion_at_v_min": float(crit[0]),
        "scan": {"speed": speeds.tolist(), "criterion": crit.tolist()},
        "evaluations": evaluations,
        "root_finding_steps": steps,
    }


def _scan_checked(crossing: Crossing, buses: list, seats, speeds, limit: float, metric: str, progress):
    """The criterion's components (:func:`_components`) on the scan speeds, and the crossings
    simulated for them. The scan only decides on which side of the threshold each speed lies: it
    runs at looser tolerances, and the speeds within 1 % of the threshold are evaluated again at
    the run's."""
    components = _scan_criterion(crossing.scan_version(metric), buses, seats, speeds, metric, progress)
    close = np.flatnonzero(np.abs(components.max(axis=0) - limit) <= 0.01 * limit)
    if close.size:
        components[:, close] = _components(crossing, buses, seats, speeds[close], metric)
    return components, (speeds.size + close.size) * len(buses)


def _band_edges(fun, speeds, excess, ok, change, settings: SpeedLimitSettings):
    """The admissible end of every bracket of a sign change ``change`` of the criterion over the
    threshold (its components ``excess``, ``(component, speed)``), refined to
    ``settings.tolerance`` [m/s], and the batched root-finding steps taken."""
    # Each bracket as (admissible end, inadmissible end).
    first, second = change, change + 1
    lo = np.where(ok[change], speeds[first], speeds[second])
    hi = np.where(ok[change], speeds[second], speeds[first])
    f_lo = np.where(ok[change], excess[:, first], excess[:, second])
    f_hi = np.where(ok[change], excess[:, second], excess[:, first])
    # The scan's values beside each bracket: with its ends, a cubic per component, whose first
    # root from the admissible end is the first estimate.
    extra = [[(speeds[k], excess[:, k]) for k in (c - 1, c + 2) if 0 <= k < speeds.size] for c in change]
    edges, _, steps = refine_crossings(fun, lo, hi, f_lo, f_hi, settings.tolerance, settings.max_iterations, extra)
    return edges, steps


def _bands(speeds, ok, change, edges) -> list:
    """The comfortable bands [[lo, hi] m/s] from the scan's admissibility ``ok``, its sign
    changes and their refined edges."""
    bands, start = [], (speeds[0] if ok[0] else None)
    for k, i in enumerate(change):
        if ok[i]:  # admissible -> inadmissible: a band ends
            bands.append([float(start), float(edges[k])])
            start = None
        else:  # a band begins
            start = edges[k]
    if start is not None:
        bands.append([float(start), float(speeds[-1])])
    return bands


# -- the API -------------------------------------------------------------------------------------


def _criterion_seats(bus, seats) -> tuple:
    """The criterion's seats (None: :meth:`Bus.default_seats`), checked on the body of ``bus``."""
    if seats is None:
        seats = bus.default_seats()
    if not seats:
        raise ParameterError("speed_limit needs at least one seat: set [seats] positions or speed_limit.seats")
    check_on_body(seats, bus.body_range, "speed_limit.seats", range_unit="m")
    return tuple(seats)


METHOD = ("batch scan of the refined peak, then bracketed root finding on each crossing (pairs of speeds around "
          "estimates interpolated per seat and load case, safeguarded by Illinois regula falsi and bisection); "
          "band edges are the admissible ends of brackets at most `tolerance` wide")


@dataclass(frozen=True, eq=False)  # arrays inside: compared by identity
class RoadLimit:
    """The speed limit of one road (one entry of ``speed_limits.json``'s ``roads``).

    Attributes
    ----------
    name : str
        Display name (:func:`road_names`).
    recommended_limit : float or None
        [m/s]; None when ``v_min`` itself is uncomfortable.
    bands : tuple of (float, float)
        Comfortable speed bands [m/s], each edge the admissible end of a bracket ``tolerance`` wide.
    limited_by : {"comfort", "v_max", "v_min"}
    criterion_at_v_min : float
        The criterion at ``v_min`` (unit of the metric).
    evaluations : int
        Crossings simulated for this road.
    scan_speeds, scan_criterion : ndarray
        The scan grid [m/s] and the criterion on it.
    warnings : tuple of RangeWarning
        The road's range warnings (they hold at every speed).
    """

    name: str
    recommended_limit: float | None
    bands: tuple
    limited_by: str
    criterion_at_v_min: float
    evaluations: int
    scan_speeds: np.ndarray
    scan_criterion: np.ndarray
    warnings: tuple = ()

    def to_dict(self, tolerance: float, criterion: ComfortCriterion) -> dict:
        """JSON-ready, as in ``speed_limits.json`` (speeds also in km/h)."""
        limit = self.recommended_limit
        return {
            "name": self.name,
            "recommended_limit": limit,
            "recommended_limit_kmh": None if limit is None else limit * KMH,
            "bands": [list(band) for band in self.bands],
            "bands_kmh": [[lo * KMH, hi * KMH] for lo, hi in self.bands],
            "tolerance": tolerance,
            "limit": criterion.limit,
            "metric": criterion.metric,
            "limited_by": self.limited_by,
            "criterion_at_v_min": self.criterion_at_v_min,
            "evaluations": self.evaluations,
            "scan": {"speed": self.scan_speeds.tolist(), "criterion": self.scan_criterion.tolist()},
            "warnings": [w.to_dict() for w in self.warnings],
        }


@dataclass(frozen=True, eq=False)  # arrays inside: compared by identity
class SpeedLimitResult:
    """What :func:`speed_limits` found: a limit per road, or why there is none.

    Attributes
    ----------
    success : bool
        Every road has a recommended limit.
    status : {"ok", "uncomfortable_at_v_min"}
    message : str
        One line; on failure it names the first road without a limit and its criterion at ``v_min``.
    roads : tuple of RoadLimit
    bus : Bus
    model : str
    seats : tuple of float
        The seats the criterion takes the maximum over [m behind the front axle].
    criterion : ComfortCriterion
        The criterion in force (metric and limit).
    settings : SpeedLimitSettings
    evaluations : int
        Crossings simulated in all.
    seconds : float
        Wall time [s].
    """

    success: bool
    status: str
    message: str
    roads: tuple
    bus: object
    model: str
    seats: tuple
    criterion: ComfortCriterion
    settings: SpeedLimitSettings
    evaluations: int
    seconds: float

    def to_dict(self) -> dict:
        """JSON-ready: the content of ``speed_limits.json``."""
        criterion, settings = self.criterion, self.settings
        return {
            "success": self.success,
            "message": self.message,
            "units": {"speed": "m/s", "speed_kmh": "km/h", "limit": criterion.unit, "tolerance": "m/s"},
            "model": self.model,
            "bus": dataclasses.asdict(self.bus),
            "seats": [seat_name(s) for s in self.seats],
            "metric": criterion.metric,
            "limit": criterion.limit,
            "criterion": criterion.describe(),
            "v_min": settings.v_min,
            "v_max": settings.v_max,
            "scan_step": settings.scan_step,
            "tolerance": settings.tolerance,
            "method": METHOD,
            "roads": [road.to_dict(settings.tolerance, criterion) for road in self.roads],
            "evaluations": self.evaluations,
            "seconds": self.seconds,
        }


def speed_limits(bus, routes, settings: SpeedLimitSettings = SpeedLimitSettings(), *, model: str = "halfcar",
                 tail: float = 20.0, options: SolverOptions = SolverOptions(),
                 criterion: ComfortCriterion = ComfortCriterion(), seats=None, progress=None) -> SpeedLimitResult:
    """Recommended speed limit of ``bus`` on each of ``routes``.

    Parameters
    ----------
    bus : Bus
    routes : sequence of Route
        The roads, each crossed at constant speed.
    settings : SpeedLimitSettings
        Speed range [m/s], scan step, tolerance; its ``metric``, ``limit`` and ``seats`` override
        ``criterion`` and ``seats``.
    model : {"halfcar", "paper"}
    tail : float
        Flat road after the last feature [m].
    options : SolverOptions
        Integrator tolerances and output grid of the run (the scan loosens them).
    criterion : ComfortCriterion
        The run's comfort criterion (metric, limit), unless ``settings`` gives its own.
    seats : sequence of float, optional
        Seats [m behind the front axle] the criterion takes the maximum over when ``settings.seats``
        is None; default :meth:`Bus.default_seats`.
    progress : callable(str), optional
        Receives one line per road (and per block of a long scan).

    Returns
    -------
    SpeedLimitResult
        ``success`` False (``status`` ``uncomfortable_at_v_min``) when some road is uncomfortable
        already at ``v_min``: that road's ``recommended_limit`` is None.

    Raises
    ------
    ParameterError
        A seat off the body, no seat, or a scan of more than :data:`MAX_SCAN_SPEEDS` speeds.
    """
    progress = progress or (lambda message: None)
    check_scan_size(settings)
    seats = _criterion_seats(bus, settings.seats if settings.seats is not None else seats)
    criterion = settings.criterion(criterion)
    started = time.perf_counter()
    buses, length = [np.asarray(parameter_vector(bus, model), float)], contact_length(bus, model)
    crossing_of = lambda route, name: Crossing(route, bus.wheelbase, tail, model, options, name, length)  # noqa: E731
    roads, failures = [], []
    for name, route in zip(road_names(routes), routes):
        road, failure = _road_limit(crossing_of, name, route, buses, seats, settings, criterion, progress)
        roads.append(road)
        failures += [failure] if failure else []
    return SpeedLimitResult(
        success=not failures,
        status="uncomfortable_at_v_min" if failures else "ok",
        message=failures[0] if failures else "speed limits found on every road",
        roads=tuple(roads), bus=bus, model=model, seats=seats, criterion=criterion, settings=settings,
        evaluations=sum(road.evaluations for road in roads), seconds=time.perf_counter() - started,
    )


def _road_limit(crossing_of, name: str, route, buses, seats, settings: SpeedLimitSettings,
                criterion: ComfortCriterion, progress):
    """The :class:`RoadLimit` of one road (its crossing ``crossing_of(route, name)``), a line of
    progress, and the one-line reason when ``v_min`` is already uncomfortable (else None)."""
    t0 = time.perf_counter()
    # The daily dose of N passes is N^(1/4) times one pass's VDV: bound one pass by limit / that.
    dose = criterion.dose_factor
    found = comfort_bands(crossing_of(route, name), buses, seats, settings, criterion.limit / dose, criterion.metric,
                          progress)
    limit = found["recommended_limit"]
    road = RoadLimit(
        name=name, recommended_limit=limit, bands=tuple(tuple(band) for band in found["bands"]),
        limited_by=found["limited_by"], criterion_at_v_min=found["criterion_at_v_min"] * dose,
        evaluations=found["evaluations"], scan_speeds=np.asarray(found["scan"]["speed"]),
        scan_criterion=np.asarray(found["scan"]["criterion"]) * dose, warnings=tuple(road_warnings(route)),
    )
    if limit is not None:
        progress(f"speed-limit {name}: {limit:.2f} m/s ({limit * KMH:.1f} km/h), "
                 f"{len(found['bands'])} band(s), in {time.perf_counter() - t0:.2f} s")
        return road, None
    progress(f"speed-limit {name}: uncomfortable already at v_min = {settings.v_min:g} m/s "
             f"({time.perf_counter() - t0:.2f} s)")
    return road, (f"road {name!r}: {criterion.describe().split(' <=')[0]} is {road.criterion_at_v_min:.3g} "
                  f"{criterion.unit} > {criterion.limit:g} {criterion.unit} already at v_min = {settings.v_min:g} m/s; "
                  "no speed limit can be recommended")
