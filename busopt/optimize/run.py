"""The machinery of one :func:`busopt.optimize.optimize`: the batch scan, the IPOPT starts with their
exchange rounds, the a-posteriori reports of designs (:class:`Run`)."""

from __future__ import annotations

import functools
import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..speed_limit import BUILD_LOCK, KMH, THREADS, comfort_bands
from ..simulate import hermite_peak, seat_name
from .limit_search import LimitSearch
from .nlp import CANDIDATE_FRACTION, IPOPT_OK, Solver, widen
from .problem import DESIGN, SERIES_KINDS, STATIC_KINDS, Problem
from .road_holding import tyre_report

_MAX_ROUNDS = 12
#: A start is abandoned when its feasible iterate is more than ABANDON_MARGIN above a converged
#: start's objective and it is either converging there (complementarity below ABANDON_GAP of that
#: objective) or stalled (complementarity not below half its largest value of the ABANDON_WINDOW
#: iterations before): :meth:`Run.losing`.
ABANDON_MARGIN, ABANDON_GAP, ABANDON_WINDOW = 0.05, 0.05, 8
#: max-speed-limit scan: speeds per batch of the ascending first-band search.
SPEED_BLOCK = 8


def _grid(problem: Problem) -> tuple[np.ndarray, list]:
    """The scan designs (rows: free values) and the grid axes."""
    s = problem.settings
    axes = []
    for name in problem.design_names:
        lo, hi = problem.box[name]
        n = s.scan_points if name.startswith("k_") else s.scan_points_damping
        if n == 1 or lo == hi:  # one point: the bus's own value, clipped into the box
            axes.append(np.array([float(np.clip(problem.start_design[DESIGN.index(name)], lo, hi))]))
        else:
            axes.append(np.linspace(lo, hi, n))
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1), axes


def scan_merit(violation: np.ndarray, objective: np.ndarray, tolerance: float, maximise: bool) -> np.ndarray:
    """One number per design: feasible ones by objective, infeasible ones after, by violation."""
    worst = np.max(violation, axis=1, initial=0.0)
    score = -objective if maximise else objective
    span = np.nanmax(np.abs(score)) + 1.0 if np.isfinite(score).any() else 1.0
    return np.where(worst > tolerance, 10 * span + worst * span, np.nan_to_num(score, nan=10 * span))


def grid_minima(merit: np.ndarray, shape: tuple) -> list[int]:
    """Flat indices of the grid's local minima of ``merit`` (all neighbours, diagonals included), best first."""
    M = merit.reshape(shape)
    minima = []
    for idx in np.ndindex(*shape):
        value = M[idx]
        neighbours = [
            tuple(i + d for i, d in zip(idx, delta))
            for delta in np.ndindex(*(3,) * len(shape))
            for delta in [tuple(d - 1 for d in delta)]
            if any(delta)
        ]
        if all(
            not all(0 <= i < n for i, n in zip(nb, shape)) or value <= M[nb]
            for nb in neighbours
        ):
            minima.append(int(np.ravel_multi_index(idx, shape)))
    return sorted(minima, key=lambda i: merit[i])


class Run:
    """One :func:`busopt.optimize.optimize`: the problem, its NLP builder, the scan and the starts.

    Parameters
    ----------
    cfg : busopt.optimize.design.OptimizeInputs
        (or any object with its attributes)
    settings : OptimizeSettings
    progress : callable(str)
    """

    def __init__(self, cfg, settings, progress):
        self.p = Problem(cfg, settings)
        self.s = settings
        self.progress = progress
        self.solver = None if self.p.max_speed else Solver(self.p)
        self.started = time.perf_counter()
        self.build_lock, self.best_lock = BUILD_LOCK, threading.Lock()
        self.best_finished = math.inf  # the best final objective of a converged start so far
        self.limit_search = LimitSearch(self) if self.p.max_speed else None

    # -- max-speed-limit helpers -------------------------------------------------------------------
    def speed_ratios(self, designs, speeds) -> np.ndarray:
        """Worst ratio value/bound of comfort and travel over roads and load cases, per design and
        speed, ``(design, speed)`` (refined peaks, at the speed scan's accuracy and output grid,
        :meth:`busopt.speed_limit.Crossing.scan_version`)."""
        p = self.p
        n = designs.shape[0]
        ratio = np.zeros((n, speeds.size))
        checks = [("seat" if p.metric == "peak" else "metric", x, p.comfort_limit) for x in p.binding_seats]
        if self.s.travel_max is not None:
            checks += [("deflection", axle, self.s.travel_max) for axle in ("front", "rear")]
        for road in p.crossings:
            crossing = road.scan_version(p.metric)
            for load in range(len(p.load_vectors)):
                B = np.stack([p.bus_vector(d, load) for d in designs for _ in speeds], axis=1)
                V = np.tile(speeds, n)
                Y = crossing.evaluate(B, V)
                t = crossing.times(V)
                for kind, where, bound in checks:
                    if kind == "metric":
                        peak = crossing.comfort(B, V, (where,), p.metric)[0].reshape(n, speeds.size)
                    else:
                        f, df = crossing.seat_motion(Y, where) if kind == "seat" else crossing.deflection(Y, where)
                        peak = hermite_peak(t, f, df, crossing.runs).reshape(n, speeds.size)
                    ratio = np.maximum(ratio, peak / bound)
        return ratio

    def approximate_limits(self, designs, report: bool = False) -> tuple[np.ndarray, np.ndarray, int]:
        """Approximate recommended limit [m/s] per design, the violation at ``v_min`` and the
        crossings simulated.

        Only the first band matters: the speeds of the speed-limit scan (``scan_step`` from
        ``v_min``) are taken in ascending blocks (``v_min`` alone, then ``SPEED_BLOCK`` at a time),
        each design until its first speed where comfort or travel (:meth:`speed_ratios`) is
        exceeded; the limit is interpolated linearly between that speed and the one before
        (``v_min`` where it is exceeded already). ``report``: a progress line per block.
        """
        speeds = self.s.speed_limit.scan_speeds
        n = designs.shape[0]
        limits, v0_violation, last = np.full(n, speeds[-1]), np.zeros(n), np.zeros(n)
        alive, crossings = np.arange(n), 0
        for first in [0, *range(1, speeds.size, SPEED_BLOCK)]:
            block = speeds[first:first + SPEED_BLOCK] if first else speeds[:1]
            ratio = self.speed_ratios(designs[alive], block)
            crossings += ratio.size * len(self.p.load_vectors) * len(self.p.crossings)
            if first == 0:
                v0_violation[alive] = ratio[:, 0] - 1
            before = np.concatenate([last[alive][:, None], ratio[:, :-1]], axis=1)
            over = ratio > 1
            hit = over.any(axis=1)
            for row in np.flatnonzero(hit):
                j = int(np.argmax(over[row]))
                if first + j == 0:
                    limits[alive[row]] = speeds[0]
                else:
                    f0, f1 = before[row, j] - 1, ratio[row, j] - 1
                    limits[alive[row]] = block[j] - (block[j] - speeds[first + j - 1]) * f1 / (f1 - f0)
            last[alive] = ratio[:, -1]
            alive = alive[~hit]
            if report:
                self.progress(f"optimize: scan: {n - alive.size} of {n} designs limited by {block[-1]:.2f} m/s "
                              f"({crossings} crossings, {time.perf_counter() - self.started:.1f} s)")
            if not alive.size:
                break
        return limits, v0_violation, crossings

    def true_limit(self, design) -> tuple[float | None, dict]:
        """The recommended limit of a design: the worst road's, from the speed-limit search."""
        p = self.p
        sl = p.settings.speed_limit
        seats = p.comfort_seats
        buses = [p.bus_vector(design, load) for load in range(len(p.load_vectors))]
        per_road, limits = {}, []
        for r, crossing in enumerate(p.crossings):
            found = comfort_bands(crossing, buses, seats, sl, p.criterion.limit, p.metric)
            per_road[p.road_names[r]] = found
            limits.append(found["recommended_limit"])
        if any(lim is None for lim in limits):
            return None, per_road
        return min(limits), per_road

    # -- scan ------------------------------------------------------------------------------------
    def scan(self):
        p = self.p
        t0 = time.perf_counter()
        free, axes = _grid(p)
        designs = np.array([p.full_design(v) for v in free])
        if p.max_speed:
            limits, v0_violation, n_sims = self.approximate_limits(designs, report=True)
            viol = np.concatenate([p.static_violation(designs), np.maximum(v0_violation, 0)[:, None]], axis=1)
            objective = limits
        else:
            assessed = p.assess(designs, accuracy="scan")
            viol, objective = assessed["violation"], assessed["objective"]
        merit = scan_merit(viol, objective, self.s.constraint_tolerance, p.max_speed)
        shape = tuple(a.size for a in axes)
        minima = grid_minima(merit, shape)
        if not p.max_speed:
            n_sims = designs.shape[0] * len(p.scenarios(0)) * len(p.crossings)
        seconds = time.perf_counter() - t0
        self.progress(f"optimize: scanned {designs.shape[0]} designs ({n_sims} crossings) in {seconds:.2f} s; "
                      f"{len(minima)} local minima")
        return {
            "free": free, "designs": designs, "axes": axes, "objective": objective, "violation": viol,
            "merit": merit, "minima": minima, "seconds": seconds, "crossings": n_sims,
        }

    # -- one start ---------------------------------------------------------------------------------
    def select(self, sims, top: float, selection: dict | None) -> tuple[dict, bool]:
        """Grow ``selection`` by the samples near the local maxima of every series; report whether a
        sample beyond the current bounds was outside the selection (the exchange is not done)."""
        p = self.p
        selection = {k: set(v) for k, v in (selection or {}).items()}
        violated = False
        for k, ser in enumerate(p.series):
            f, _ = p.series_values(sims, k, refined=False)
            v = f[0] if ser.one_sided else np.abs(f[0])
            bound = top if ser.kind == "objective" else ser.bound
            chosen = selection.setdefault(k, set())
            if ser.quantity[0] == "metric":
                chosen.add(0)
                continue
            over = np.flatnonzero(v > bound * (1 + 1e-7) + 1e-12)
            if over.size and not set(over.tolist()) <= chosen:
                violated = True
            cand = np.flatnonzero(v >= CANDIDATE_FRACTION * bound)
            chosen |= widen(cand, v.size)
            chosen |= widen(over, v.size) if over.size else set()
        return selection, violated

    def run_start(self, label: str, design: np.ndarray) -> dict:
        """IPOPT from ``design`` with exchange rounds (``max-speed-limit``: :class:`LimitSearch`)."""
        if self.p.max_speed:
            return self.limit_search.run_start(label, design, self.progress)
        p, solver = self.p, self.solver
        t0 = time.perf_counter()
        free = np.array([design[DESIGN.index(n)] for n in p.design_names])
        lo, hi = (b * solver.scales for b in solver.bounds())
        free = np.clip(free, lo[:-1], hi[:-1])
        design = p.full_design(free)
        sims = p.simulate_designs(design[None, :], accuracy="nlp")
        top = self.objective_top(sims)
        selection, _ = self.select(sims, top, None)
        iterations, rounds, status = 0, 0, "not started"
        x = np.r_[free, top]
        res, violated, abandoned = None, True, None
        gaps = []  # the complementarity at every IPOPT iteration, over the rounds (:meth:`losing`)
        while rounds < _MAX_ROUNDS:
            rounds += 1
            budget = self.s.max_iter - iterations
            if budget <= 0:
                status = "Maximum_Iterations_Exceeded"
                break
            judge = functools.partial(self.losing, gaps=gaps)
            with self.build_lock:  # CasADi objects are built one at a time; they run in parallel
                nlp, lbg, ubg, rows, _watch = solver.build({k: v for k, v in selection.items() if v}, budget, judge)
            res = solver.solve(nlp, lbg, ubg, x)
            iterations += res["iterations"]
            status = res["status"]
            x = res["x"]
            design = p.full_design(x[:-1])
            sims = p.simulate_designs(design[None, :], accuracy="nlp")
            if status == "User_Requested_Stop":  # abandoned by :meth:`losing`
                why = "converging there" if gaps[-1] < ABANDON_GAP * self.best_finished else "stalled"
                abandoned = (f"abandoned after {iterations} iterations at objective {self.objective_top(sims):.4g}, "
                             f"more than {ABANDON_MARGIN:.0%} above a finished start's {self.best_finished:.4g} and {why}")
                break
            selection, violated = self.select(sims, x[-1], selection)
            x = np.r_[x[:-1], max(x[-1], self.objective_top(sims))]
            if not violated:
                break
        n_rows = sum(len(v) for v in selection.values())
        seconds = time.perf_counter() - t0
        converged = status in IPOPT_OK and not violated
        if converged:
            with self.best_lock:
                self.best_finished = min(self.best_finished, float(x[-1]))
        outcome = abandoned or f"IPOPT {status} after {iterations} iterations"
        self.progress(f"optimize: start {label}: {outcome} ({rounds} round(s), {n_rows} sample rows) in {seconds:.2f} s")
        return {
            "label": label, "design": design, "v_lim": None,
            "status": status, "iterations": iterations, "rounds": rounds, "seconds": seconds,
            "converged": converged, "abandoned": abandoned, "lam_g": res["lam_g"], "lam_x": res["lam_x"],
            "rows": rows, "x_scaled": x / solver.scales, "sample_rows": n_rows,
        }

    def losing(self, iteration: int, objective: float, feasible: bool, gap: float, gaps: list) -> bool:
        """Whether a start should be abandoned at this IPOPT iteration (``peak`` and ``comfort``).

        A start whose iterate is feasible and whose objective (the largest selected sample there)
        is more than ``ABANDON_MARGIN`` above the final objective of a start that has already
        converged is abandoned when it is converging to that worse point (its complementarity
        ``gap`` is below ``ABANDON_GAP`` of the finished objective) or stalled (``gap`` is not below
        half its largest value over the ``ABANDON_WINDOW`` iterations before; ``gaps`` holds the
        start's gaps over its rounds, this one appended here). ``iteration`` is IPOPT's count of
        the current round, unused.

        The objective alone is no guide early on: with free damping (city bus, 4 and 8 m/s) the
        eventual winner was 13 % above its final value from IPOPT iteration 5 to 9, so abandoning at
        5 % from iteration 6 (the rule of session 2) could drop it. Measured over 19 starts of four
        problems (paper bus at 6 m/s and on the default 4 speeds, city bus at 6 m/s, city bus with
        free damping): wherever a start that ended within 5 % of the best was more than 5 % above
        it, its gap was at least 31 % of the best and below half its largest of the 8 iterations
        before (it rises in the first iterations, from IPOPT's start multipliers); the worse
        starts reached gaps of 0.2-6 % while still 11-37 % above, or stalled with gaps of 30 % and
        87 % for 20-40 iterations (one crawling along a stiffness bound, never converging).
        """
        gaps.append(gap)
        if not (feasible and math.isfinite(self.best_finished) and objective > self.best_finished * (1 + ABANDON_MARGIN)):
            return False
        stalled = len(gaps) > ABANDON_WINDOW and gap > 0.5 * max(gaps[-1 - ABANDON_WINDOW:-1])
        return gap < ABANDON_GAP * self.best_finished or stalled

    def run_starts(self, starts: list) -> list[dict]:
        """Every start, ``THREADS`` at a time (CasADi releases the GIL while IPOPT and CVODES run)."""
        if THREADS == 1 or len(starts) < 2:
            return [self.run_start(*start) for start in starts]
        # One evaluation first builds the single-crossing batches here, not in two threads at once.
        if self.p.max_speed:
            self.limit_search.model(self.limit_search.evaluate(starts[0][1][[DESIGN.index(n) for n in self.p.design_names]]))
        else:
            self.p.simulate_designs(starts[0][1][None, :], accuracy="nlp")
        with ThreadPoolExecutor(max_workers=min(THREADS, len(starts))) as pool:
            return list(pool.map(lambda start: self.run_start(*start), starts))

    def objective_top(self, sims) -> float:
        """Largest sampled |value| of the objective series (the epigraph variable's floor)."""
        p = self.p
        return max(float(np.max(np.abs(p.series_values(sims, k, False)[0])))
                   for k, s in enumerate(p.series) if s.kind == "objective")

    # -- reporting ---------------------------------------------------------------------------------
    def multipliers(self, start: dict) -> np.ndarray:
        """Price of each entry: objective improvement per unit relaxation of its bound."""
        p, solver = self.p, self.solver
        if p.max_speed:
            return self.limit_prices(start)
        out = np.zeros(len(p.entries))
        lam = start["lam_g"]
        pos = 0
        by_series = {}
        static = {}
        for kind, key, scale, n in start["rows"]:
            block = lam[pos:pos + n]
            pos += n
            if kind == "series":
                by_series[key] = by_series.get(key, 0.0) + float(np.sum(np.abs(block))) * scale
            elif kind in STATIC_KINDS:
                static[(kind, key)] = float(block[0]) * scale
        for e, entry in enumerate(p.entries):
            if entry.kind in SERIES_KINDS:
                out[e] = by_series.get(entry.series, 0.0)
            elif entry.kind in STATIC_KINDS:
                lam_e = static.get((entry.kind, (entry.load, entry.index)), 0.0)
                out[e] = max(lam_e, 0.0) if entry.sense == "<=" else max(-lam_e, 0.0)
            elif entry.kind in ("bound", "bound-v"):
                i = entry.index if entry.kind == "bound" else len(solver.names) - 1
                lam_x = float(start["lam_x"][i]) / solver.scales[i]
                out[e] = max(lam_x, 0.0) if entry.sense == "<=" else max(-lam_x, 0.0)
            elif entry.kind == "comfort-objective":
                i = len(solver.names) - 1
                out[e] = max(float(start["lam_x"][i]), 0.0)
        return out

    def limit_prices(self, start: dict) -> list:
        """:meth:`multipliers` for ``max-speed-limit``: the comfort entry that sets the limit (the
        largest comfort value at the limit) is priced by the search's ``threshold_price`` [m/s per
        unit of the criterion]; the search computes no other prices (None)."""
        p = self.p
        out = [None] * len(p.entries)
        comfort = [e for e, entry in enumerate(p.entries) if entry.kind == "comfort"]
        if start["v_lim"] is None or start["threshold_price"] is None or not comfort:
            return out
        values = p.assess(start["design"][None, :], v_lims=np.array([start["v_lim"]]))["values"][0]
        out[max(comfort, key=lambda e: values[e])] = start["threshold_price"]
        return out

    def entry_names(self, v_lim=None) -> list[str]:
        p = self.p
        names = []
        for entry in p.entries:
            if entry.series is not None:
                ser = p.series[p.series_index[entry.series]]
                names.append(f"{entry.name}, {p.scenario_label(ser.route, ser.scenario, v_lim)}")
            else:
                names.append(entry.name)
        return names

    def report_design(self, label: str, design, v_lim=None, multipliers=None) -> dict:
        """Objective, constraints and (a model with tyres) road holding of one design (fresh
        simulation, refined peaks; max-speed-limit: at the limit)."""
        p = self.p
        tol = self.s.constraint_tolerance
        v_lims = None
        if p.max_speed:
            limit, per_road = self.true_limit(design)
            v_eval = limit if limit is not None else p.v_range[0]
            v_lims = np.array([v_eval])
        sims = p.simulate_designs(design[None, :], v_lims)
        assessed = p.assess(design[None, :], v_lims=v_lims, sims=sims)
        objective = limit if p.max_speed else float(assessed["objective"][0])
        values, violation = assessed["values"][0], assessed["violation"][0]
        names = self.entry_names(v_eval if p.max_speed else None)
        constraints = []
        for e, entry in enumerate(p.entries):
            if entry.kind == "bound-v" and objective is None:
                continue
            value = float(values[e])
            viol = float(violation[e])
            item = {
                "name": names[e],
                "kind": entry.kind,
                "value": value,
                "sense": entry.sense,
                "bound": entry.bound,
                "unit": entry.unit,
                "active": bool(abs(viol) <= max(tol, 1e-6)),
                "satisfied": bool(viol <= tol),
            }
            if multipliers is not None:
                item["multiplier"] = None if multipliers[e] is None else float(multipliers[e])
            constraints.append(item)
        if p.max_speed and objective is not None and any(r["limited_by"] == "comfort" for r in per_road.values()):
            # The limit is where comfort reaches the threshold: that entry binds, although at the
            # admissible end of the limit's final bracket it is up to tolerance x dC/dv below it.
            binding = max((c for c in constraints if c["kind"] == "comfort"), key=lambda c: c["value"], default=None)
            if binding is not None:
                binding["active"] = True
        design_dict = {name: float(design[i]) for i, name in enumerate(DESIGN)}
        out = {
            "name": label,
            **design_dict,
            "ratio": design_dict["k_rear"] / design_dict["k_front"],
            "objective": objective,
            "feasible": all(c["satisfied"] for c in constraints if c["kind"] not in ("bound", "bound-v")),
            "constraints": constraints,
            **({"tyres": tyres} if (tyres := tyre_report(p, sims)) else {}),
        }
        if p.max_speed:
            out["objective_kmh"] = None if objective is None else objective * KMH
            out["speed_limits"] = {name: r["recommended_limit"] for name, r in per_road.items()}
        return out

    def histories(self, start_design, best_design, best_report) -> dict:
        """Time histories of the objective (or limiting) seat at the optimum's worst scenario."""
        p = self.p
        if p.max_speed:
            v = best_report["objective"] or p.v_range[0]
            limits = best_report["speed_limits"]
            r = min(range(len(p.crossings)), key=lambda i: (limits[p.road_names[i]] or 0.0))
            # The seat and load case whose comfort sets the limit on that road.
            peaks = p.assess(best_design[None, :], v_lims=np.array([v]))["peaks"][0]
            k = max((k for k, ser in enumerate(p.series) if ser.kind == "comfort" and ser.route == r),
                    key=lambda k: peaks[k])
            seat, load = p.series[k].quantity[1], p.scenarios(r)[p.series[k].scenario][1]
            speed = v
        else:
            assessed = p.assess(best_design[None, :])
            peaks = assessed["peaks"][0]
            k = max((k for k, s in enumerate(p.series) if s.kind == "objective"), key=lambda k: peaks[k])
            ser = p.series[k]
            r, seat = ser.route, ser.quantity[1]
            speed, load = p.scenarios(r)[ser.scenario]
        crossing = p.crossings[r]
        out = {"road": p.road_names[r], "speed": float(speed), "load_case": p.load_names[load], "seat": seat_name(seat)}
        for key, design in (("start", start_design), ("optimum", best_design)):
            Y = crossing.evaluate(p.bus_vector(design, load), [speed])
            acc, _ = crossing.seat_motion(Y, seat)
            out[key] = {
                "t": crossing.times([speed])[0].tolist(),
                "acceleration": acc[0].tolist(),
                "deflection_front": crossing.deflection(Y, "front")[0][0].tolist(),
                "deflection_rear": crossing.deflection(Y, "rear")[0][0].tolist(),
            }
        return out

    def landscape(self, scan: dict, best_design) -> dict:
        """Objective over the (k_front, k_rear) plane with feasibility, from the scan (or a fresh
        2-D scan at the optimum's damping when damping is free)."""
        p = self.p
        if len(p.design_names) == 2:
            kf, kr = scan["axes"]
            objective = np.asarray(scan["objective"], float).reshape(kf.size, kr.size)
            worst = np.max(scan["violation"], axis=1, initial=0.0).reshape(kf.size, kr.size)
        else:
            kf = np.linspace(*p.box["k_front"], self.s.scan_points)
            kr = np.linspace(*p.box["k_rear"], self.s.scan_points)
            designs = np.array([[a, b, best_design[2], best_design[3]] for a in kf for b in kr])
            if p.max_speed:
                objective, v0, _ = self.approximate_limits(designs)
                worst = np.maximum(v0, 0.0)
            else:
                assessed = p.assess(designs, accuracy="scan")
                objective = assessed["objective"]
                worst = np.max(assessed["violation"], axis=1, initial=0.0)
            objective = objective.reshape(kf.size, kr.size)
            worst = worst.reshape(kf.size, kr.size)
        return {
            "k_front": kf.tolist(),
            "k_rear": kr.tolist(),
            "objective": [[float(v) if math.isfinite(v) else None for v in row] for row in objective],
            "feasible": (worst <= self.s.constraint_tolerance).tolist(),
            "c_front": float(best_design[2]),
            "c_rear": float(best_design[3]),
            "note": "refined objective on the scan grid (approximate speed limit for max-speed-limit)",
        }
