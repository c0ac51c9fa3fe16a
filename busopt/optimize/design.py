"""The design API: :func:`optimize` takes the bus, roads, speeds and settings and returns a
:class:`DesignResult` (frozen; ``to_dict()`` is ``result.json``).

The run itself (scan, IPOPT starts, a-posteriori reports) is :class:`busopt.optimize.run.Run`.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from ..bus import Bus
from ..comfort import ComfortCriterion
from ..simulate import SolverOptions, seat_name
from ..speed_limit import KMH
from .problem import DESIGN, Problem
from .ride_design import RideRun
from .run import Run
from .settings import OptimizeSettings

__all__ = ["OptimizeInputs", "DesignDetails", "DesignResult", "optimize"]


def _settings_dict(settings: OptimizeSettings) -> dict:
    out = {}
    for f in dataclasses.fields(settings):
        value = getattr(settings, f.name)
        if f.name == "load_cases":
            value = [{"name": c.name, **dict(c.changes)} for c in value]
        elif f.name == "speed_limit":
            value = dataclasses.asdict(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


@dataclass(frozen=True)
class OptimizeInputs:
    """What a design must serve, as :class:`Problem` reads it: the bus, roads, speeds and seats.

    Attributes
    ----------
    bus : Bus
        The bus whose springs (and dampers) are designed; its own values are the start design.
    routes : tuple of Route
        The roads.
    speeds : tuple of float
        [m/s] (``OptimizeSettings.speeds`` overrides them).
    seats : tuple of float or None
        [m behind the front axle]; None: :meth:`Bus.default_seats`.
    model : str
    tail : float
        Flat road after the last feature [m].
    options : SolverOptions
    criterion : ComfortCriterion
    """

    bus: Bus
    routes: tuple
    speeds: tuple
    seats: tuple | None = None
    model: str = "halfcar"
    tail: float = 20.0
    options: SolverOptions = SolverOptions()
    criterion: ComfortCriterion = ComfortCriterion()

    @property
    def seat_positions(self) -> tuple:
        """``seats``, else the bus's default seats [m behind the front axle]."""
        return tuple(self.seats) if self.seats is not None else self.bus.default_seats()


@dataclass(frozen=True, eq=False)  # plain dicts and lists inside: compared by identity
class DesignDetails:
    """The rest of ``result.json`` beside a :class:`DesignResult`'s design, plain data.

    Attributes
    ----------
    objective_text, objective_unit : str
        The objective in words and its unit (``m/s^2``, the criterion's, or ``m/s``).
    iterations : int
        IPOPT iterations of the winning start; ``iterations_all_starts`` over every start.
    iterations_all_starts : int
    start_won : str
        Label of the winning start.
    starts : list of dict
        Per start, best first: label, status, iterations, rounds, seconds [s], converged,
        abandoned, feasible, objective, k_front, k_rear [N/m], c_front, c_rear [N s/m].
    scan : dict
        ``designs`` and ``crossings`` scanned, ``seconds`` [s], ``best`` design (or None).
    comparisons : list of dict
        The start design and the comparison designs, reported under the same scenarios.
    scenarios : list of dict
        Road, load case and speed [m/s] (``limit`` for max-speed-limit) of every scenario.
    objective_kmh : float or None
        The speed limit [km/h] (max-speed-limit only).
    speed_limits : list or None
        Per road, the speed limit of the design (max-speed-limit only).
    landscape, histories : dict
        The data of ``landscape.png`` and ``histories.png``.
    tyres : dict or None
        A model with tyres: the optimum's road holding per axle over every scenario,
        ``peak_dynamic_tyre_load_fraction`` (max ``|F - F0| / F0``), ``peak_dynamic_tyre_load`` [N],
        ``static_tyre_load`` [N], ``min_tyre_load`` [N], ``airborne`` (bool) and the scenarios where
        they occur, from the tyre metrics of ``busopt simulate`` (:func:`busopt.tyres.tyre_metrics`).
    ride : dict or None
        ``objective = "ride"``: the roads and roughness, the sigmas and the a_w [m/s^2] of the
        start and the optimum per ISO 8608 class (:meth:`busopt.optimize.ride_design.RideRun.ride_summary`).
    """

    objective_text: str
    objective_unit: str
    iterations: int
    iterations_all_starts: int
    start_won: str
    starts: list
    scan: dict
    comparisons: list
    scenarios: list
    objective_kmh: float | None
    speed_limits: list | None
    landscape: dict
    histories: dict
    tyres: dict | None = None
    ride: dict | None = None

    def to_dict(self) -> dict:
        """JSON-ready: every field by name, in the order above (a deep copy)."""
        return copy.deepcopy({f.name: getattr(self, f.name) for f in dataclasses.fields(self)})


@dataclass(frozen=True)
class DesignResult:
    """The design :func:`optimize` found (or the best point, when it found none).

    Attributes
    ----------
    success : bool
        Converged, feasible after the a-posteriori check, with an objective.
    status : str
        IPOPT's return status of the winning start.
    message : str
        One line; on failure it names the constraint that could not be met (or IPOPT's status).
    objective : float or None
        m/s^2 (``peak``, ``comfort``: the criterion's unit) or m/s (``max-speed-limit``).
    k_front, k_rear : float
        Spring stiffnesses [N/m]; ``ratio`` = k_rear / k_front.
    c_front, c_rear : float
        Damping [N s/m].
    constraints : tuple of dict
        Per constraint: name, kind, value, bound, unit, sense, satisfied, active, multiplier.
    settings : OptimizeSettings
    bus : Bus
        The bus of the inputs (the start design).
    model : str
    criterion : ComfortCriterion
    objective_seats, comfort_seats : tuple of float
        [m behind the front axle]
    seconds : float
        Wall time [s].
    details : DesignDetails
        The rest of ``result.json``: ``objective_text``, ``iterations``, ``starts``, ``scan``,
        ``comparisons``, ``scenarios``, ``landscape``, ``histories``, ... (see :meth:`to_dict`).
    """

    success: bool
    status: str
    message: str
    objective: float | None
    k_front: float
    k_rear: float
    ratio: float
    c_front: float
    c_rear: float
    constraints: tuple
    settings: OptimizeSettings
    bus: Bus
    model: str
    criterion: ComfortCriterion
    objective_seats: tuple
    comfort_seats: tuple
    seconds: float
    details: DesignDetails = dataclasses.field(compare=False)

    def to_dict(self) -> dict:
        """JSON-ready: the content of ``result.json`` (a deep copy)."""
        d = self.details.to_dict()
        out = {
            "success": self.success, "status": self.status, "message": self.message,
            "objective_name": self.settings.objective, "objective_text": d["objective_text"],
            "objective": self.objective, "objective_unit": d["objective_unit"],
            "k_front": self.k_front, "k_rear": self.k_rear, "ratio": self.ratio,
            "c_front": self.c_front, "c_rear": self.c_rear,
            "constraints": copy.deepcopy(list(self.constraints)),
            "iterations": d["iterations"], "iterations_all_starts": d["iterations_all_starts"],
            "seconds": self.seconds,
            **{k: d[k] for k in ("start_won", "starts", "scan", "comparisons", "scenarios")},
            "model": self.model,
            "bus": dataclasses.asdict(self.bus),
            "seats": {"objective": [seat_name(x) for x in self.objective_seats],
                      "comfort": [seat_name(x) for x in self.comfort_seats]},
            "criterion": self.criterion.to_dict(),
            "units": {"k": "N/m", "c": "N s/m", "objective": d["objective_unit"],
                      "multiplier": "objective improvement per unit relaxation of the bound"},
            "settings": _settings_dict(self.settings),
        }
        if self.settings.objective == "max-speed-limit":
            out["objective_kmh"] = d["objective_kmh"]
            out["speed_limits"] = d["speed_limits"]
        if d["tyres"] is not None:
            out["tyres"] = d["tyres"]
        if d["ride"] is not None:
            out["ride"] = d["ride"]
        out["landscape"] = d["landscape"]
        out["histories"] = d["histories"]
        return out


def _start_designs(run: Run, scan: dict) -> list:
    """(label, design) of every start: the scan's best local minima, then the bus itself."""
    p, settings = run.p, run.s
    starts = [(f"scan {rank}", scan["designs"][i]) for rank, i in enumerate(scan["minima"][: settings.starts], start=1)]
    if settings.start_from_bus:
        # The config's bus, clipped into the scan box (the bounds and what the sag limits allow):
        # the paper's own springs sag far beyond any bus, and IPOPT wanders from there.
        start = p.start_design.copy()
        for name in p.design_names:
            i = DESIGN.index(name)
            start[i] = float(np.clip(start[i], *p.box[name]))
        starts.append(("bus", start))
    return starts


def _judged(run: Run, results: list) -> list:
    """(start result, report) of every start, best first: converged and feasible by objective,
    then the rest by their worst relative violation (every start judged by a fresh simulation)."""
    p = run.p
    judged = [(res, run.report_design(res["label"], res["design"], res["v_lim"], run.multipliers(res)))
              for res in results]

    def score(item):
        res, report = item
        worst = max((-1e300, *[
            (c["value"] - c["bound"]) / max(abs(c["bound"]), 1e-12) * (1 if c["sense"] == "<=" else -1)
            for c in report["constraints"] if c["kind"] not in ("bound", "bound-v")
        ]))
        ok = res["converged"] and report["feasible"] and report["objective"] is not None
        obj = report["objective"]
        obj_score = (-obj if p.max_speed else obj) if obj is not None else math.inf
        return (0 if ok else 1, max(worst, 0.0) if not ok else 0.0, obj_score)

    return sorted(judged, key=score)


def _message(run: Run, best_res: dict, best: dict, success: bool) -> str:
    """The one-line outcome: the optimum, or what could not be met (the worst failing constraint)."""
    p, settings = run.p, run.s
    failing = [c for c in best["constraints"] if not c["satisfied"] and c["kind"] not in ("bound", "bound-v")]
    design_text = (f"k_front = {best['k_front']:.4g} N/m, k_rear = {best['k_rear']:.4g} N/m"
                   + (f", c_front = {best['c_front']:.4g}, c_rear = {best['c_rear']:.4g} N s/m" if settings.free_damping else ""))
    if success:
        if p.max_speed:
            return (f"optimum found: speed limit {best['objective']:.3f} m/s ({best['objective'] * KMH:.1f} km/h) "
                    f"at {design_text}, ratio {best['ratio']:.3f}")
        return (f"optimum found: {p.objective_text()} {best['objective']:.4g} {p.objective_unit()} at "
                f"{design_text}, ratio {best['ratio']:.3f}")
    if p.max_speed and best["objective"] is None:
        return (f"infeasible: no design found comfortable even at v_min = {p.v_range[0]:g} m/s "
                f"(speed_limit.limit {p.comfort_limit:g} m/s^2); best point {design_text}")
    if failing:
        worst = max(failing, key=lambda c: (c["value"] - c["bound"]) / max(abs(c["bound"]), 1e-12)
                    * (1 if c["sense"] == "<=" else -1))
        return (f"infeasible: {worst['name']} cannot be met: {worst['value']:.4g} {worst['unit']} "
                f"{'>' if worst['sense'] == '<=' else '<'} {worst['bound']:g} {worst['unit']} at the best point "
                f"({design_text}; IPOPT {best_res['status']})")
    return (f"not converged: IPOPT {best_res['status']} after {best_res['iterations']} iterations from start "
            f"{best_res['label']}; best point {design_text}")


def _scenario_list(p: Problem) -> list[dict]:
    """Every scenario as road, load case and speed (``limit`` for max-speed-limit)."""
    out = []
    for r in range(len(p.road_names)):
        for value, load in p.scenarios(r):
            out.append({"road": p.road_names[r], "load_case": p.load_names[load],
                        "speed": "limit" if value is None else float(value)})
    return out


def optimize(bus: Bus, routes, speeds, settings: OptimizeSettings = OptimizeSettings(), *, model: str = "halfcar",
             tail: float = 20.0, options: SolverOptions = SolverOptions(),
             criterion: ComfortCriterion = ComfortCriterion(), seats=None, comparisons=(),
             progress=None) -> DesignResult:
    """Optimise the suspension of ``bus`` over roads x speeds x load cases.

    Parameters
    ----------
    bus : Bus
        The bus whose springs (and dampers) are designed; its values are the start design.
    routes : sequence of Route
        The roads.
    speeds : sequence of float
        Crossing speeds [m/s] (``settings.speeds`` overrides them; unused by ``max-speed-limit``).
    settings : OptimizeSettings
        Objective, bounds, constraints, load cases, scan and IPOPT settings.
    model : {"halfcar", "paper"}
    tail : float
        Flat road after the last feature [m].
    options : SolverOptions
        Integrator tolerances and output grid of the reported simulations.
    criterion : ComfortCriterion
        The comfort criterion (``comfort`` objective and constraint).
    seats : sequence of float, optional
        Seats [m behind the front axle]; default :meth:`Bus.default_seats`.
    comparisons : sequence of (name, k_front [N/m], k_rear [N/m])
        Designs reported beside the optimum under the same scenarios (after the starting design),
        with the bus's damping (the CLI passes :data:`busopt.config.DEFAULT_COMPARISONS`).
    progress : callable(str), optional
        Receives progress lines (scan, each IPOPT start, the outcome).

    Returns
    -------
    DesignResult
        With ``success`` False the design fields hold the best point found.

    Raises
    ------
    ParameterError
        Settings that contradict the inputs (seats off the body, bounds the sag limits exclude).
    """
    inputs = OptimizeInputs(bus, tuple(routes), tuple(speeds), None if seats is None else tuple(seats), model, tail,
                            options, criterion)
    progress = progress or (lambda message: None)
    run = (RideRun if settings.objective == "ride" else Run)(inputs, settings, progress)
    scan = run.scan()
    results = run.run_starts(_start_designs(run, scan))
    judged = _judged(run, results)
    best_res, best = judged[0]
    success = bool(best_res["converged"] and best["feasible"] and best["objective"] is not None)
    message = _message(run, best_res, best, success)
    progress(f"optimize: {message}")
    details = _details(run, scan, results, judged, comparisons)
    return DesignResult(
        success=success, status=best_res["status"], message=message, objective=best["objective"],
        k_front=best["k_front"], k_rear=best["k_rear"], ratio=best["ratio"], c_front=best["c_front"],
        c_rear=best["c_rear"], constraints=tuple(best["constraints"]), settings=settings, bus=bus, model=model,
        criterion=run.p.criterion, objective_seats=tuple(run.p.objective_seats),
        comfort_seats=tuple(run.p.comfort_seats), seconds=time.perf_counter() - run.started, details=details,
    )


def _start_summary(res: dict, report: dict) -> dict:
    """One start of ``result.json``'s ``starts``: how IPOPT ended and what the design reports."""
    return {"label": res["label"], "status": res["status"], "iterations": res["iterations"], "rounds": res["rounds"],
            "seconds": res["seconds"], "converged": res["converged"], "abandoned": res["abandoned"],
            "feasible": report["feasible"],
            "objective": report["objective"], "k_front": report["k_front"], "k_rear": report["k_rear"],
            "c_front": report["c_front"], "c_rear": report["c_rear"]}


def _scan_summary(scan: dict) -> dict:
    """The seeding scan in ``result.json``: its size, time and best design."""
    return {"designs": int(scan["designs"].shape[0]), "crossings": scan["crossings"], "seconds": scan["seconds"],
            "best": {name: float(scan["designs"][scan["minima"][0]][i]) for i, name in enumerate(DESIGN)}
            if scan["minima"] else None}


def _details(run: Run, scan: dict, results: list, judged: list, comparisons) -> DesignDetails:
    """Everything of ``result.json`` beside the design: the starts, the scan, the comparison
    designs (simulated here, after the start design), the scenarios, the landscape and histories."""
    p = run.p
    best_res, best = judged[0]
    bus_design = p.start_design
    compared = [run.report_design("start (config bus)", bus_design)]
    for name, kf, kr in comparisons:
        compared.append(run.report_design(name, np.array([kf, kr, bus_design[2], bus_design[3]])))
    best_design = np.array([best[n] for n in DESIGN])
    return DesignDetails(
        objective_text=p.objective_text(),
        objective_unit=p.objective_unit(),
        iterations=best_res["iterations"],
        iterations_all_starts=sum(r["iterations"] for r in results),
        start_won=best_res["label"],
        starts=[_start_summary(res, rep) for res, rep in judged],
        scan=_scan_summary(scan),
        comparisons=compared,
        scenarios=_scenario_list(p),
        objective_kmh=best.get("objective_kmh"),
        speed_limits=best.get("speed_limits"),
        landscape=run.landscape(scan, best_design),
        histories=run.histories(bus_design, best_design, best),
        tyres=best.get("tyres"),
        ride=run.ride_summary(bus_design, best_design) if isinstance(run, RideRun) else None,
    )
