"""Speed-limit tables for the standard humps: each catalogue entry x bus x criterion, one limit.

:func:`hump_speed_limits` runs :func:`busopt.speed_limit.speed_limits` once per bus, chosen hump of
:mod:`busopt.humps` (each hump its own road) and criterion, the criteria of a hump in turn (they
share its scan), the humps on worker threads, and returns flat records, one per (hump, bus,
criterion), beside the speed the hump's source publishes. ``busopt humps``
writes them (``humps.json``, ``humps.md``, ``humps.csv``, a figure per criterion).

The criteria are :class:`busopt.comfort.ComfortCriterion` objects. The defaults are the hump-design
practice of a 0.5 g peak vertical acceleration at the seats (:data:`HUMP_DESIGN_PEAK`; the Belgian
CRR's sinusoidal humps: a V85 of 30 km/h at 0.5 g), the ISO 2631-1 shock measure MTVV at the upper
end of "a little uncomfortable", 0.63 m/s^2 (:data:`HUMP_MTVV`), and the config's ``[comfort]``
criterion (by default the paper's peak |a| <= 0.5 m/s^2: strict, over any hump it leaves only
walking pace). No criterion depends on the flat ``tail`` after the hump (``weighted_rms`` averages
over the exposure, until the rear wheel has left the hump: :mod:`busopt.criteria`).
"""

from __future__ import annotations

import dataclasses
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .batch import THREADS, Crossing
from .bus import Bus, ParameterError
from .comfort import G, ComfortCriterion
from .humps import CATALOGUE, standard_hump
from .models import MODELS, contact_length, get_model
from .models.common import output_rows, pack
from .phases import SolverOptions
from .road import Route
from .speed_limit import KMH, speed_limits
from .speed_limit_settings import SpeedLimitSettings
from .tyres import tyre_metrics, tyres_from_rows
from .validation import check_keys, choice

__all__ = ["G", "HUMP_DESIGN_PEAK", "HUMP_MTVV", "DEFAULT_HUMP_CRITERIA", "HumpSettings", "HumpRecord", "HumpTable", "hump_speed_limits"]

#: The hump-design peak criterion: peak |a| <= 0.5 g (4.903 m/s^2) at the seats.
HUMP_DESIGN_PEAK = ComfortCriterion("peak", 0.5 * G)
#: The shock comfort criterion: MTVV <= 0.63 m/s^2, the upper end of ISO 2631-1 Annex C's
#: "a little uncomfortable".
HUMP_MTVV = ComfortCriterion("mtvv", "a little uncomfortable")
#: ``busopt humps``' criteria when ``[humps] criteria`` is not given (the config's ``[comfort]`` follows).
DEFAULT_HUMP_CRITERIA = (HUMP_DESIGN_PEAK, HUMP_MTVV)


@dataclass(frozen=True)
class HumpSettings:
    """The ``[humps]`` section of a config.

    Parameters
    ----------
    names : tuple of str or None
        Catalogue entries to tabulate (default all, in catalogue order).
    presets : tuple of str
        Bus presets tabulated beside the config's bus (default none), each in its load cases
        (:func:`busopt.load_cases.preset_load_cases`: empty, seated, full where the preset has them).
    criteria : tuple of ComfortCriterion or None
        Default: :data:`DEFAULT_HUMP_CRITERIA` and the config's ``[comfort]`` criterion.
    model : str
        The model of the tables (default ``halfcar4``: over a hump the wheels can leave the road,
        and every bus has tyre data, its preset's or the defaults of :class:`busopt.bus.Bus`);
        ``[run] model`` is the other commands'.
    """

    names: tuple | None = None
    presets: tuple = ()
    criteria: tuple | None = None
    model: str = "halfcar4"

    def __post_init__(self):
        choice("humps", "model", self.model, MODELS)
        if self.names is not None:
            if not self.names:
                raise ParameterError("humps.names must name at least one catalogue entry")
            for name in self.names:
                standard_hump(name)
        for name in self.presets:
            Bus.preset(name)

    @classmethod
    def from_table(cls, table: dict | None) -> "HumpSettings":
        """The settings of a ``[humps]`` TOML table (None: the defaults); unknown keys are errors.

        ``criteria`` is an array of ``{metric = ..., limit = ..., passes = ...}`` tables
        (``passes``: ``vdv`` only, default 1).
        """
        if table is None:
            return cls()
        check_keys("humps", table, {"names", "presets", "criteria", "model"})
        criteria = table.get("criteria")
        if criteria is not None:
            if not isinstance(criteria, list) or not criteria or not all(isinstance(c, dict) for c in criteria):
                raise ParameterError("humps.criteria must be a non-empty array of {metric, limit} tables")
            criteria = tuple(_criterion(c) for c in criteria)
        for key in ("names", "presets"):
            if key in table and (not isinstance(table[key], list) or not all(isinstance(v, str) for v in table[key])):
                raise ParameterError(f"humps.{key} must be an array of names, got {table[key]!r}")
        names = tuple(table["names"]) if "names" in table else None
        return cls(names=names, presets=tuple(table.get("presets", ())), criteria=criteria,
                   model=table.get("model", cls.model))


def _criterion(table: dict) -> ComfortCriterion:
    check_keys("humps.criteria", table, {"metric", "limit", "passes"})
    if "limit" not in table:
        raise ParameterError(f"humps.criteria entry {table!r} needs a limit")
    return ComfortCriterion(**table)


@dataclass(frozen=True)
class HumpRecord:
    """One speed limit: a hump, a bus, a criterion. Speeds in m/s unless ``_kmh``."""

    hump: str
    bus: str
    load_case: str
    criterion: str
    metric: str
    limit: float
    recommended_limit: float | None
    limited_by: str
    published_speed_kmh: tuple
    #: Least tyre load [N] of either axle at the recommended speed (0: a wheel leaves the road),
    #: None without tyres (or without a limit).
    min_tyre_load: float | None = None

    @property
    def recommended_limit_kmh(self) -> float | None:
        return None if self.recommended_limit is None else self.recommended_limit * KMH

    def to_dict(self) -> dict:
        """The flat record of ``humps.json`` (and a row of ``humps.csv``)."""
        return {
            "hump": self.hump, "bus": self.bus, "load_case": self.load_case, "criterion": self.criterion,
            "metric": self.metric, "limit": self.limit, "recommended_limit": self.recommended_limit,
            "recommended_limit_kmh": self.recommended_limit_kmh,
            # the published figure; a range's upper end (the range itself beside it)
            "published_design_speed_kmh": self.published_speed_kmh[1],
            "published_speed_kmh": list(self.published_speed_kmh), "limited_by": self.limited_by,
            "min_tyre_load": self.min_tyre_load,
            "lift_off": None if self.min_tyre_load is None else self.min_tyre_load <= 0.0,
        }


@dataclass(frozen=True)
class HumpTable:
    """Every limit :func:`hump_speed_limits` found, and what it ran."""

    records: tuple
    model: str
    tail: float
    settings: SpeedLimitSettings
    evaluations: int
    #: Wall time of the whole table [s].
    seconds: float

    @property
    def success(self) -> bool:
        """True when every (hump, bus, criterion) has a limit."""
        return all(r.recommended_limit is not None for r in self.records)

    @property
    def message(self) -> str:
        missing = sum(r.recommended_limit is None for r in self.records)
        return "a limit for every hump" if not missing else (
            f"{missing} of {len(self.records)} limits missing: the criterion fails already at v_min "
            f"= {self.settings.v_min:g} m/s")

    def to_dict(self) -> dict:
        """The content of ``humps.json``."""
        return {
            "success": self.success, "message": self.message, "model": self.model, "tail": self.tail,
            "units": {"limit": "m/s^2 (peak, peak_weighted, mtvv, weighted_rms) or m/s^1.75 (vdv)", "recommended_limit": "m/s",
                      "recommended_limit_kmh": "km/h", "published_design_speed_kmh": "km/h"},
            "v_min": self.settings.v_min, "v_max": self.settings.v_max, "tolerance": self.settings.tolerance,
            "records": [r.to_dict() for r in self.records],
            "evaluations": self.evaluations, "seconds": self.seconds,
        }


def hump_speed_limits(buses, criteria, names=None, *, settings: SpeedLimitSettings = SpeedLimitSettings(),
                      model: str = "halfcar4", tail: float = 20.0, options: SolverOptions = SolverOptions(),
                      seats: dict | None = None, progress=None, workers: int = THREADS) -> HumpTable:
    """Speed limits of every bus over every named standard hump, under every criterion.

    Parameters
    ----------
    buses : sequence of (str, str, Bus)
        The buses as (name, load case, bus); the records carry the names.
    criteria : sequence of ComfortCriterion
    names : sequence of str, optional
        Catalogue entries (default all).
    settings : SpeedLimitSettings
        Speed range [m/s] and tolerances; its ``metric`` and ``limit`` are replaced by each criterion.
    model : str
        Default ``halfcar4`` (wheel lift-off): the records then carry the least tyre load at their
        recommended speed.
    tail : float
        Flat road after each hump [m] (for the decay of the motion; no criterion depends on it
        once that has died out).
    options : SolverOptions
    seats : dict of str -> tuple of float, optional
        Seats per bus name [m behind the front axle]; default each bus's :meth:`Bus.default_seats`.
    progress : callable(str), optional
    workers : int
        Humps computed at once, in threads (default one per core, :data:`busopt.batch.THREADS`).

    Returns
    -------
    HumpTable
    """
    progress = progress or (lambda message: None)
    started = time.perf_counter()
    entries = [standard_hump(n) for n in (names or CATALOGUE)]
    routes = [Route.single(e.feature, e.name) for e in entries]

    def task(b: int, h: int) -> tuple[list, int]:
        bus_name, load_case, _ = buses[b]
        if h == 0:
            progress(f"humps: {bus_name} ({load_case}), {len(criteria)} criteria x {len(entries)} humps")
        return _bus_hump_records(buses[b], entries[h], routes[h], criteria, settings, model, tail, options,
                                 (seats or {}).get(bus_name))

    # Bus by bus, a hump per worker thread: CasADi releases the GIL inside CVODES, so one worker's
    # Python (filtering, peaks, root finding) runs beside another's integrations; workers never
    # share a hump's batches (each holds a lock).
    tasks = [(b, h) for b in range(len(buses)) for h in range(len(entries))]
    if workers <= 1:
        done = [task(*t) for t in tasks]
    else:
        with ThreadPoolExecutor(max_workers=min(workers, len(tasks))) as pool:
            done = list(pool.map(lambda t: task(*t), tasks))
    found = {t: records for t, (records, _) in zip(tasks, done)}
    # The records in the table's order: bus (load case), criterion, hump.
    records = [found[b, h][c] for b in range(len(buses)) for c in range(len(criteria)) for h in range(len(entries))]
    if "tyre_force_front" in output_rows(get_model(model)):
        records = _with_tyre_loads(records, buses, entries, routes, model, tail, options)
    return HumpTable(tuple(records), model, tail, settings, sum(n for _, n in done), time.perf_counter() - started)


def _bus_hump_records(bus_entry, entry, route, criteria, settings, model, tail, options, seats) -> tuple[list, int]:
    """The records of one ``(name, load case, bus)`` over one hump under every criterion, and the
    crossings run. Every criterion in turn: their scans read the same crossings, which the batches
    remember (:meth:`busopt.batch.Crossing.evaluate`: a few batches), so the hump's scan runs once."""
    bus_name, load_case, bus = bus_entry
    out, evaluations = [], 0
    for criterion in criteria:
        run = dataclasses.replace(settings, metric=criterion.metric, limit=criterion.limit, passes=criterion.passes)
        result = speed_limits(bus, [route], run, model=model, tail=tail, options=options, criterion=criterion,
                              seats=seats)
        evaluations += result.evaluations
        road = result.roads[0]
        out.append(HumpRecord(entry.name, bus_name, load_case, criterion.describe(), criterion.metric, criterion.limit,
                              road.recommended_limit, road.limited_by, entry.published_speed_kmh))
    return out, evaluations


def _with_tyre_loads(records, buses, entries, routes, model, tail, options) -> list:
    """The records with the least tyre load at their recommended speed: per bus and hump, one
    batch of crossings at the distinct speeds (:meth:`busopt.batch.Crossing.evaluate`)."""
    load = {}
    for bus_name, load_case, bus in buses:
        vector = np.asarray(pack(get_model(model), bus), float)
        for entry, route in zip(entries, routes):
            speeds = sorted({r.recommended_limit for r in records if r.hump == entry.name and r.bus == bus_name
                             and r.load_case == load_case and r.recommended_limit is not None})
            if not speeds:
                continue
            crossing = Crossing(route, bus.wheelbase, tail, model, options, entry.name, contact_length(bus, model))
            Y, t = crossing.evaluate(vector, speeds), crossing.times(speeds)
            for k, v in enumerate(speeds):
                tyres = tyres_from_rows(Y[:, k, :], crossing.rows).values()
                load[entry.name, bus_name, load_case, v] = min(
                    tyre_metrics(t[k], tyre, crossing.runs)["min_tyre_load"] for tyre in tyres)
    return [dataclasses.replace(r, min_tyre_load=load.get((r.hump, r.bus, r.load_case, r.recommended_limit)))
            for r in records]
