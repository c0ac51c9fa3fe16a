"""The ``ride`` objective of :func:`busopt.optimize.optimize`: the suspension that minimises the exact
ensemble ride comfort on ISO 8608 random roads.

Objective: the largest stationary a_w [m/s^2] (ISO 2631-1 Wk, :func:`busopt.spectral.mean_squares`)
at the objective seat (``objective_seat``, else the worst comfort seat) over every road, speed and
load case. a_w^2 at a body point ``w = x / L`` is ``E|(1 - w) a_A + w a_B|^2``, a convex quadratic in
``w``: the worst of the comfort seats is the front-most or the rear-most, and only those two are
rows (exact). Every mean square is proportional to Gd(n0), so of ``ride_classes`` the roughest sets
every row; the others are reported scaled by ``sqrt(Gd_k / Gd)``.

Constraints (each over every scenario): ``ride_sigmas`` standard deviations of the suspension
deflection within ``travel_max``; for ``halfcar4`` ``ride_sigmas sigma_F <= dynamic_tyre_load_max
F0`` and, with ``no_lift_off``, ``ride_sigmas sigma_F <= F0`` (F0 the static tyre load); with
``comfort_constraint`` a_w below the ``[comfort]`` limit (``weighted_rms`` only) at the comfort
seats; and the closed-form sag, natural-frequency and road-friendly rows of the other objectives
(:meth:`busopt.optimize.nlp.Solver.design_rows`).

Method: a scan of the design box evaluated in numpy (:func:`busopt.spectral.mean_squares`, the
eigen-decomposition of :data:`ASSESS_BLOCK` designs at once) seeds IPOPT from its best local
minima; the NLP is the epigraph ``min gamma`` with the a_w rows ``<= gamma``, each scenario's rows a
:class:`busopt.spectral_derivatives.SpectralRows` (numpy on ``ride_frequencies`` Simpson points)
whose Jacobian is the exact sum over the frequencies of the resolvent identity; every design
reported is evaluated afresh in numpy on :data:`REPORT_FREQUENCIES` points.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from ..bus import ParameterError
from ..criteria import ComfortCriterion
from ..models import check_dampers, contact_length, get_model
from ..models.common import output_rows, pack, parameter_index, unpack
from ..ride import RIDE_LIMIT, ride_road
from ..roughness import CLASSES
from ..simulate import seat_name
from ..spectral import DEFAULT_FREQUENCIES, FrequencyGrid, linear_models, mean_squares
from ..spectral_derivatives import SpectralRows
from ..speed_limit import road_names
from ..validation import check_on_body
from .nlp import IPOPT_OK, Solver
from .problem import DESIGN, STATIC_KINDS, Entry, Problem
from .road_holding import check_road_holding
from .run import grid_minima, scan_merit

__all__ = ["RIDE_KINDS", "REPORT_FREQUENCIES", "RideProblem", "RideRun"]

#: Entry kinds of the spectral rows (values: the worst scenario's).
RIDE_KINDS = ("ride-comfort", "ride-travel", "ride-tyre-load", "ride-lift-off")
#: Simpson points of every reported value (r.m.s. within 1.3e-7 of a 40 001-point grid, measured).
REPORT_FREQUENCIES = DEFAULT_FREQUENCIES
#: Designs evaluated at once by :meth:`RideProblem.assess` (a block holds ~ block x 8 x 601
#: complex numbers per array: ~8 MB for halfcar4).
ASSESS_BLOCK = 128


class RideProblem(Problem):
    """A :class:`Problem` whose scenarios are ISO 8608 roads seen in the frequency domain: no
    crossings, the design variables, bounds, load cases and closed-form entries of the other
    objectives, and the spectral entries of :data:`RIDE_KINDS`."""

    def __init__(self, cfg, settings):  # noqa: D107  (Problem's crossings are not built)
        self.cfg, self.settings = cfg, settings
        bus = cfg.bus
        self.model, self.L, self.max_speed = cfg.model, bus.wheelbase, False
        self.model_module = get_model(self.model)
        check_dampers(self.model_module, bus.c_front, bus.c_rear, "run.model", free=settings.free_damping)
        check_road_holding(self.model_module, settings)
        if not self.model_module.accepts_dampers:
            raise ParameterError(f"optimize.objective = 'ride' needs a damped model, not run.model = {self.model!r}: "
                                 "its stationary response to a random road is unbounded; use 'halfcar' or 'halfcar4'")
        if not settings.free_damping and not (bus.c_front > 0 and bus.c_rear > 0):
            raise ParameterError(f"optimize.objective = 'ride' with bus.c_front = {bus.c_front:g}, c_rear = "
                                 f"{bus.c_rear:g} N s/m: an undamped axle rides unboundedly on a random road; "
                                 "set optimize.free_damping = true or damp the bus")
        self.roads = [ride_road(route, "optimize.objective = 'ride'") for route in cfg.routes]
        self.road_names = road_names(cfg.routes)
        classes = settings.ride_classes
        self.gd = [max(CLASSES[k] for k in classes) if classes else road.roughness for road in self.roads]
        self.criterion, self.comfort_limit = self._comfort(cfg.criterion, settings.comfort_constraint)
        self.criterion_note = self._criterion_note(cfg.criterion)
        self.metric = self.objective_metric = "weighted_rms"
        comfort_seats = tuple(settings.comfort_seats or cfg.seat_positions)
        check_on_body(comfort_seats, bus.body_range, "optimize.comfort_seats", range_unit="m")
        check_on_body((settings.objective_seat,), bus.body_range, "optimize.objective_seat", range_unit="m")
        self.comfort_seats = comfort_seats
        self.binding_seats = tuple(sorted({min(comfort_seats), max(comfort_seats)}))
        self.objective_seats = ((settings.objective_seat,) if settings.objective_seat is not None
                                else self.binding_seats)
        self.row_seats = tuple(sorted(set(self.objective_seats) | set(self.binding_seats)))
        loads = ([("config", bus)] if settings.include_config_load else []) + [
            (case.name, case.apply(bus)) for case in settings.load_cases]
        self.load_names = [name for name, _ in loads]
        self.load_buses = [b for _, b in loads]
        for b in self.load_buses:  # a footprint needs tyres (one line)
            contact_length(b, self.model_module)
        self.load_vectors = [np.asarray(pack(self.model_module, b), float) for b in self.load_buses]
        self.set_variables(bus, self.load_buses)
        self.speeds = tuple(settings.speeds or cfg.speeds)
        self.series, self.entries = [], []
        self._ride_entries()
        self.add_design_entries()

    @staticmethod
    def _comfort(criterion: ComfortCriterion, constrained: bool) -> tuple:
        """The criterion reported (a_w) and the comfort limit [m/s^2] if imposed."""
        if criterion.metric == "weighted_rms":
            return criterion, (criterion.limit if constrained else None)
        if constrained:
            raise ParameterError(f"optimize.comfort_constraint with objective 'ride' bounds the ensemble a_w: set "
                                 f"comfort.metric = 'weighted_rms' (not {criterion.metric!r})")
        return ComfortCriterion("weighted_rms", RIDE_LIMIT), None

    def _criterion_note(self, run_criterion: ComfortCriterion) -> str:
        """What ``result.json``'s ``criterion`` is for this run: imposed, or only reported."""
        if self.comfort_limit is not None:
            return f"imposed: a_w <= {self.comfort_limit:g} m/s^2 at the comfort seats (optimize.comfort_constraint)"
        if run_criterion.metric == "weighted_rms":
            return f"the run's criterion ({run_criterion.describe()}), reported, not imposed (comfort_constraint = false)"
        return (f"not imposed: the run's criterion ({run_criterion.describe()}) has no ensemble value on a random road, "
                f"so the criterion reported is a_w with ISO 2631-1's 'not uncomfortable' {RIDE_LIMIT:g} m/s^2 as a "
                "reference only")

    def _ride_entries(self) -> None:
        s, k = self.settings, self.settings.ride_sigmas
        if self.comfort_limit is not None:
            for x in self.binding_seats:
                self.entries.append(Entry(f"comfort: a_w at {seat_name(x)}, every scenario", "ride-comfort", "<=",
                                          self.comfort_limit, "m/s^2", index=self.row_seats.index(x)))
        for axle, side in enumerate(("front", "rear")):
            if s.travel_max is not None:
                self.entries.append(Entry(f"travel: {k:g} sigma of the deflection at the {side} axle, every scenario",
                                          "ride-travel", "<=", s.travel_max, "m", index=axle))
            if s.dynamic_tyre_load_max is not None:
                self.entries.append(Entry(f"dynamic tyre load: {k:g} sigma / F0 at the {side} axle, every scenario",
                                          "ride-tyre-load", "<=", s.dynamic_tyre_load_max, "1", index=axle))
            if s.no_lift_off:
                self.entries.append(Entry(f"no lift-off: {k:g} sigma / F0 at the {side} axle, every scenario",
                                          "ride-lift-off", "<=", 1.0, "1", index=axle))

    # -- structure -------------------------------------------------------------------------------
    def scenarios(self, r: int) -> list:
        """(speed [m/s], load) of every scenario of road ``r``."""
        return [(v, load) for v in self.speeds for load in range(len(self.load_vectors))]

    def objective_text(self) -> str:
        where = (seat_name(self.objective_seats[0]) if self.settings.objective_seat is not None
                 else "the worst seat")
        return f"ensemble a_w (ISO 2631-1 Wk) at {where}"

    def objective_unit(self) -> str:
        return "m/s^2"

    def rows(self, aw, deflection, tyre, static) -> tuple:
        """``(objective values, [(entry index, value / bound)])`` of one scenario from its a_w at
        :attr:`row_seats`, r.m.s. deflections and tyre loads (per axle) and static tyre loads
        [N]: numbers or CasADi expressions alike."""
        k = self.settings.ride_sigmas
        objective = [aw[self.row_seats.index(x)] for x in self.objective_seats]
        out = []
        for e, entry in enumerate(self.entries):
            if entry.kind == "ride-comfort":
                value = aw[entry.index]
            elif entry.kind == "ride-travel":
                value = k * deflection[entry.index]
            elif entry.kind in ("ride-tyre-load", "ride-lift-off"):
                value = k * tyre[entry.index] / static[entry.index]
            else:
                continue
            out.append((e, value / entry.bound))
        return objective, out

    def static_tyre_loads(self, load: int) -> list:
        """Static tyre loads [N] (front, rear) of a load case (ones: a model without tyres has no
        tyre rows to scale)."""
        module = self.model_module
        if not hasattr(module, "static_tyre_loads"):
            return [1.0, 1.0]
        return [float(f) for f in module.static_tyre_loads(unpack(module, self.load_vectors[load]))]

    # -- numeric evaluation ----------------------------------------------------------------------
    def assess(self, designs, v_lims=None, sims=None, accuracy: str = "run") -> dict:
        """Objective and every entry's value per design (numpy, :data:`REPORT_FREQUENCIES` points;
        ``scan``: ``ride_frequencies``); an undamped design scores infinity."""
        designs = np.atleast_2d(np.asarray(designs, float))
        points = self.settings.ride_frequencies if accuracy == "scan" else REPORT_FREQUENCIES
        values = np.full((designs.shape[0], len(self.entries)), -np.inf)
        objective = np.full(designs.shape[0], -np.inf)
        static = self.static_values(designs)
        for r, road in enumerate(self.roads):
            grid = FrequencyGrid.over(road.band, points)
            psd = self.gd[r] * (grid.n / 0.1) ** (-road.waviness)
            for load in range(len(self.load_buses)):
                for i in range(0, designs.shape[0], ASSESS_BLOCK):
                    block = slice(i, i + ASSESS_BLOCK)
                    self._spectral_rows(designs[block], grid, psd, load, objective[block], values[block])
        for e, entry in enumerate(self.entries):
            if entry.kind in STATIC_KINDS:
                values[:, e] = static[entry.kind][:, entry.load, entry.index]
            elif entry.kind == "bound":
                values[:, e] = designs[:, DESIGN.index(self.design_names[entry.index])]
        values[~np.isfinite(objective)] = np.inf
        return {"objective": objective, "values": values, "violation": self.violation(values)}

    def _spectral_rows(self, designs, grid, psd, load: int, objective, values) -> None:
        """Raise ``objective`` and the spectral entries' ``values`` (views of the designs' rows, in
        place) to the scenarios' of one load case on one road, every design of the block at once
        (:func:`busopt.spectral.linear_models`); an undamped design's objective becomes infinity."""
        vectors = np.array([self.bus_vector(d, load) for d in designs], float)
        lin, usable = linear_models(self.model, vectors, self.L, self.load_buses[load].tyre_contact_length)
        objective[~usable] = np.inf
        loads = self.static_tyre_loads(load)
        fractions = np.array(self.row_seats) / self.L
        for v in self.speeds:
            ms = mean_squares(lin, grid, psd, float(v), fractions)
            tyre = np.sqrt(ms["tyre_load2"]) if lin.has_tyres else np.zeros((designs.shape[0], 2))
            obj, rows = self.rows(np.sqrt(ms["aw2"]).T, np.sqrt(ms["deflection2"]).T, tyre.T, loads)
            objective[usable] = np.maximum(objective, np.max(obj, axis=0))[usable]
            for e, ratio in rows:
                values[usable, e] = np.maximum(values[:, e], ratio * self.entries[e].bound)[usable]

    def class_values(self, design) -> dict:
        """The objective per ISO 8608 class [m/s^2] (``sqrt(Gd_k / Gd)`` times the roughest's)."""
        top = float(self.assess(design[None, :])["objective"][0])
        worst = max(self.gd)
        return {k: top * math.sqrt(g / worst) for k, g in CLASSES.items()}


class RideRun:
    """The ``ride`` objective's run, with the interface of :class:`busopt.optimize.run.Run` that
    :func:`busopt.optimize.optimize` uses (scan, starts, reports)."""

    def __init__(self, cfg, settings, progress):
        self.p = RideProblem(cfg, settings)
        self.s, self.progress = settings, progress
        self.solver = Solver(self.p)
        self.started = time.perf_counter()
        self.nlp, self.lbg, self.ubg, self.row_map, self.rows_function = self._build()

    def _build(self) -> tuple:
        """The one NLP of the run: ``min gamma`` over the scaled design and ``gamma``; also its rows
        as a function of ``x`` (``ride_rows``, for the derivative checks)."""
        p, solver = self.p, self.solver
        x = ca.MX.sym("x", len(solver.names))
        design = [ca.MX(v) for v in p.start_design]
        for i, name in enumerate(p.design_names):
            design[DESIGN.index(name)] = x[i] * solver.scales[i]
        gamma = x[-1]
        g, lbg, ubg, row_map = [], [], [], []  # row_map: the entry of each constraint row (None: objective)
        w = np.array(p.row_seats) / p.L
        columns = [parameter_index(p.model_module, name) for name in DESIGN]
        tyres = "tyre_force_front" in output_rows(p.model_module)
        self.callbacks = []  # CasADi keeps no reference to a Python callback
        for r, road in enumerate(p.roads):
            grid = FrequencyGrid.over(road.band, self.s.ride_frequencies)
            psd = p.gd[r] * (grid.n / 0.1) ** (-road.waviness)
            for v, load in p.scenarios(r):
                self.callbacks.append(SpectralRows(
                    f"ride_rows_{r}_{len(self.callbacks)}", p.model, p.load_vectors[load], columns, grid, psd, v, w,
                    p.L, p.load_buses[load].tyre_contact_length, tyres))
                aw, deflection, tyre = self.callbacks[-1](ca.vertcat(*design))
                objective, rows = p.rows(aw, deflection, tyre, p.static_tyre_loads(load))
                for value in objective:
                    g.append(value - gamma)
                    lbg.append(-np.inf)
                    ubg.append(0.0)
                    row_map.append(None)
                for e, ratio in rows:
                    g.append(ratio)
                    lbg.append(-np.inf)
                    ubg.append(1.0)
                    row_map.append(e)
        static = []
        solver.design_rows(design, g, lbg, ubg, static)
        nlp = {"x": x, "f": gamma, "g": ca.vertcat(*g)}
        return (ca.nlpsol("busopt_ride_design", "ipopt", nlp, solver.options), np.array(lbg), np.array(ubg),
                (row_map, static), ca.Function("ride_rows", [x], [nlp["g"]], ["x"], ["g"]))

    def scan(self) -> dict:
        p, s = self.p, self.s
        t0 = time.perf_counter()
        axes = []
        for name in p.design_names:
            lo, hi = p.box[name]
            n = s.scan_points if name.startswith("k_") else s.scan_points_damping
            axes.append(np.linspace(lo, hi, n) if n > 1 and lo < hi else
                        np.array([float(np.clip(p.start_design[DESIGN.index(name)], lo, hi))]))
        free = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
        designs = np.array([p.full_design(v) for v in free])
        assessed = p.assess(designs, accuracy="scan")
        violation = np.nan_to_num(assessed["violation"], nan=np.inf, posinf=1e300)
        objective = np.where(np.isfinite(assessed["objective"]), assessed["objective"], np.nan)
        merit = scan_merit(violation, objective, s.constraint_tolerance, False)
        minima = grid_minima(merit, tuple(a.size for a in axes))
        seconds = time.perf_counter() - t0
        evaluations = designs.shape[0] * len(p.speeds) * len(p.load_vectors) * len(p.roads)
        self.progress(f"optimize: scanned {designs.shape[0]} designs ({evaluations} spectral evaluations) in "
                      f"{seconds:.2f} s; {len(minima)} local minima")
        return {"free": free, "designs": designs, "axes": axes, "objective": assessed["objective"],
                "violation": violation, "merit": merit, "minima": minima, "seconds": seconds,
                "crossings": evaluations}

    def run_start(self, label: str, design) -> dict:
        p, solver = self.p, self.solver
        t0 = time.perf_counter()
        free = np.array([design[DESIGN.index(n)] for n in p.design_names])
        top = float(p.assess(p.full_design(free)[None, :], accuracy="scan")["objective"][0])
        res = solver.solve(self.nlp, self.lbg, self.ubg, np.r_[free, top if math.isfinite(top) else 1.0])
        converged = res["status"] in IPOPT_OK
        seconds = time.perf_counter() - t0
        self.progress(f"optimize: start {label}: IPOPT {res['status']} after {res['iterations']} iterations "
                      f"in {seconds:.2f} s")
        return {"label": label, "design": p.full_design(res["x"][:-1]), "v_lim": None, "status": res["status"],
                "iterations": res["iterations"], "rounds": 1, "seconds": seconds, "converged": converged,
                "abandoned": None, "lam_g": res["lam_g"], "lam_x": res["lam_x"], "x_scaled": res["x"] / solver.scales}

    def run_starts(self, starts: list) -> list:
        """Every start in turn (one NLP, built once; a start costs tenths of a second)."""
        return [self.run_start(*start) for start in starts]

    def multipliers(self, start: dict) -> np.ndarray:
        """Price of each entry: objective improvement per unit relaxation of its bound."""
        p, solver = self.p, self.solver
        out = np.zeros(len(p.entries))
        row_map, static = self.row_map
        lam = start["lam_g"]
        for row, e in enumerate(row_map):
            if e is not None:
                out[e] += abs(float(lam[row])) / p.entries[e].bound
        prices, pos = {}, len(row_map)
        for kind, key, scale, n in static:
            prices[(kind, key)] = float(lam[pos]) * scale
            pos += n
        for e, entry in enumerate(p.entries):
            if entry.kind in STATIC_KINDS:
                lam_e = prices.get((entry.kind, (entry.load, entry.index)), 0.0)
                out[e] = max(lam_e, 0.0) if entry.sense == "<=" else max(-lam_e, 0.0)
            elif entry.kind == "bound":
                lam_x = float(start["lam_x"][entry.index]) / solver.scales[entry.index]
                out[e] = max(lam_x, 0.0) if entry.sense == "<=" else max(-lam_x, 0.0)
        return out

    def report_design(self, label: str, design, v_lim=None, multipliers=None) -> dict:
        """Objective and constraints of one design (numpy, :data:`REPORT_FREQUENCIES` points)."""
        p, tol = self.p, self.s.constraint_tolerance
        assessed = p.assess(np.asarray(design, float)[None, :])
        values, violation = assessed["values"][0], assessed["violation"][0]
        constraints = []
        for e, entry in enumerate(p.entries):
            item = {"name": entry.name, "kind": entry.kind, "value": float(values[e]), "sense": entry.sense,
                    "bound": entry.bound, "unit": entry.unit, "active": bool(abs(violation[e]) <= max(tol, 1e-6)),
                    "satisfied": bool(violation[e] <= tol)}
            if multipliers is not None:
                item["multiplier"] = float(multipliers[e])
            constraints.append(item)
        objective = float(assessed["objective"][0])
        values = {name: float(design[i]) for i, name in enumerate(DESIGN)}
        return {"name": label, **values, "ratio": values["k_rear"] / values["k_front"],
                "objective": objective if math.isfinite(objective) else None,
                "feasible": all(c["satisfied"] for c in constraints if c["kind"] != "bound"),
                "constraints": constraints}

    def landscape(self, scan: dict, best_design) -> dict:
        """a_w over the (k_front, k_rear) plane at the optimum's damping, with feasibility."""
        p = self.p
        kf = np.linspace(*p.box["k_front"], self.s.scan_points)
        kr = np.linspace(*p.box["k_rear"], self.s.scan_points)
        designs = np.array([[a, b, best_design[2], best_design[3]] for a in kf for b in kr])
        assessed = p.assess(designs, accuracy="scan")
        objective = assessed["objective"].reshape(kf.size, kr.size)
        worst = np.max(assessed["violation"], axis=1, initial=0.0).reshape(kf.size, kr.size)
        return {"k_front": kf.tolist(), "k_rear": kr.tolist(),
                "objective": [[float(v) if math.isfinite(v) else None for v in row] for row in objective],
                "feasible": (worst <= self.s.constraint_tolerance).tolist(),
                "c_front": float(best_design[2]), "c_rear": float(best_design[3]),
                "note": f"ensemble a_w on {self.s.ride_frequencies} frequencies at the optimum's damping"}

    def histories(self, start_design, best_design, best_report) -> dict:
        """No time histories on a random road: the ride's own section instead (``ride`` in
        ``result.json``, :meth:`ride_summary`); empty."""
        return {}

    def ride_summary(self, start_design, best_design) -> dict:
        """``result.json``'s ``ride``: the roads, the roughness used, the sigmas, and the objective
        of the start and the optimum per ISO 8608 class [m/s^2]."""
        p = self.p
        return {"roads": [{"name": name, "class": road.label, "gd": road.roughness, "waviness": road.waviness,
                           "band": list(road.band), "gd_used": gd}
                          for name, road, gd in zip(p.road_names, p.roads, p.gd)],
                "classes": list(self.s.ride_classes) if self.s.ride_classes else None,
                "criterion_note": p.criterion_note,
                "sigmas": self.s.ride_sigmas, "nlp_frequencies": self.s.ride_frequencies,
                "report_frequencies": REPORT_FREQUENCIES,
                "by_class": {"start": p.class_values(start_design), "optimum": p.class_values(best_design)},
                "units": {"gd": "m^3 at n0 = 0.1 cycles/m", "band": "cycles/m", "by_class": "m/s^2 (a_w, Wk)"}}
