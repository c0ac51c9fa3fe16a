"""``max-speed-limit``: the design whose verified recommended speed limit is largest.

The limit ``L(d)`` of a design ``d`` is the top of the comfortable band that starts at ``v_min``
(:func:`busopt.speed_limit.comfort_bands`), the worst over the roads. It is piecewise smooth: where
the first crossing of the threshold moves with the design, ``L`` moves smoothly (the implicit
function theorem gives ``dL/dd = -(dC/dd) / (dC/dv)`` at the crossing); where a lower resonance
hump of the criterion ``C(v)`` rises through the threshold, ``L`` drops by the width of the band
above it. On the undamped paper bus the smooth pieces are 2-8 % of the stiffness wide and the drops
0.3-0.7 m/s, and the best designs sit at the edge of a piece, just before a hump reaches the
threshold.

A speed variable inside an NLP of sampled rows (comfort at ``v_lim`` and at fixed hump speeds) did
not cope with this: as ``v_lim`` moves, the binding sample changes every ~0.05 m/s, and IPOPT
crawled from one to the next and ran out of iterations on every start of the default config. The
search here is a trust-region method on ``L`` itself:

1. At the current design: ``L`` per road (verified by the speed-limit search, to
   ``LIMIT_TOLERANCE``), the humps of ``C(v)`` below it that reach ``HUMP_FRACTION`` of the
   threshold (their peak speed refined by a parabola through the scan), travel at the limit, and the
   gradients of all of them by central differences of the refined peaks (a batch of crossings).
2. A linear model: maximise ``t`` subject to ``t <= L_r + dL_r . s`` per road, every hump kept at
   most ``1 - HUMP_MARGIN`` of the threshold (so that the step stays on the current piece), travel
   and natural frequencies linearised (violations allowed at a price ``PENALTY``), the stiffness
   box and the trust region ``|s_i| <= radius_i``. IPOPT solves this small LP. The road-holding
   keys enter the same way: the peak dynamic tyre load ``max |F - F0| / F0 <= r``
   (``dynamic_tyre_load_max``) and the unloading ``max (F0 - F) / F0 <= 1`` (``no_lift_off``) at
   the limit like travel (the bus is allowed that speed; both from the unclipped contact demand,
   refined between samples), and the EU road-friendly frequency and damping
   (``road_friendly``) like the natural frequencies (closed form in the design).
3. The step is verified by the speed-limit search at the new design. It is taken if the verified
   gain (limit less ``PENALTY`` times the worst violation) is at least a tenth of the predicted one;
   the region grows after good steps and shrinks by 4 after rejected ones.

The search has converged when the model predicts less than ``GAIN_TOLERANCE`` m/s of gain, or the
region is below ``RADIUS_MIN`` of the box: a local maximum of the verified limit.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import interrupt
from ..models.common import rate_name
from ..peaks import hermite_max
from ..simulate import hermite_peak
from ..speed_limit import BUILD_LOCK, comfort_bands
from .problem import DESIGN, frequencies
from .road_holding import DAMPING_MIN, FREQUENCY_SQUARED_MAX, road_friendly_values

#: Humps of the criterion below the limit that reach this fraction of the threshold are modelled.
HUMP_FRACTION = 0.8
#: The model keeps every hump this far (relative) below the threshold.
HUMP_MARGIN = 2e-3
#: Price of constraint violation [m/s per unit relative violation] in the merit of a design.
PENALTY = 20.0
#: Trust region: starting, largest and smallest half-width, as fractions of the box.
RADIUS_START, RADIUS_MAX, RADIUS_MIN = 0.05, 0.25, 1e-3
#: Converged when the model promises less than this [m/s].
GAIN_TOLERANCE = 1e-3
#: Limits inside the search are located to this [m/s]; ratio tests need it well below the gains.
LIMIT_TOLERANCE = 1e-4
#: Central-difference steps: relative for the design, absolute [m/s] for the speed.
STEP_DESIGN, STEP_SPEED = 1e-4, 1e-3
#: Trust-region iterations of one start at most.
MAX_STEPS = 40

_ROWS = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear", "z_front", "z_rear", "y_front", "y_rear",
         "dz_front", "dz_rear", "dy_front", "dy_rear")
#: The rows of a model with tyres that the tyre-load and lift-off rows read.
_TYRE_ROWS = tuple(name for axle in ("front", "rear") for name in
                   (f"contact_demand_{axle}", rate_name(f"contact_demand_{axle}"), f"static_tyre_load_{axle}"))


@dataclass
class Point:
    """A design with its verified limit and what the local model needs."""

    free: np.ndarray  # free variables [SI]
    design: np.ndarray  # the 4-vector
    limits: list  # per road [m/s], None where not comfortable at v_min
    per_road: list  # comfort_bands results
    violation: float  # worst relative violation of travel (at the limit) and frequencies, >= 0
    merit: float

    @property
    def limit(self):
        return None if any(v is None for v in self.limits) else min(self.limits)


class LimitSearch:
    """The trust-region search of one run (shared by its starts; holds no per-start state)."""

    def __init__(self, run):
        self.p = p = run.p
        self.names = p.design_names
        self.lo = np.array([p.box[n][0] for n in self.names], float)
        self.hi = np.array([p.box[n][1] for n in self.names], float)
        self.width = np.maximum(self.hi - self.lo, 1e-9 * np.maximum(np.abs(self.hi), 1.0))
        self.sl = dataclasses.replace(p.settings.speed_limit, tolerance=min(LIMIT_TOLERANCE, p.settings.speed_limit.tolerance))
        self.limit = p.criterion.limit
        self.travel_max = p.settings.travel_max
        s = p.settings
        #: The constraints on the crossing at the limit, by kind, and their bounds.
        bounds = (("travel", s.travel_max), ("tyre-load", s.dynamic_tyre_load_max),
                  ("lift-off", 1.0 if s.no_lift_off else None))
        self.at_limit = {kind: bound for kind, bound in bounds if bound is not None}

    # -- evaluation -------------------------------------------------------------------------------
    def peaks(self, r: int, designs: np.ndarray, speeds: np.ndarray) -> tuple[np.ndarray, dict]:
        """Criterion (worst seat and load case, refined) and each constraint of :attr:`at_limit`
        (worst axle and load case, refined: travel [m], the tyre load and the unloading [1]) of
        road ``r`` for pairs of designs and speeds, at the NLP's accuracy."""
        p = self.p
        crossing = p.crossings_at["nlp"][r]
        speeds = np.asarray(speeds, float)
        t = crossing.times(speeds)
        crit = np.zeros(speeds.size)
        rows = {kind: np.full(speeds.size, -np.inf) for kind in self.at_limit}
        needed = (crossing.deflection_rows() if "travel" in rows else ()) + (
            _TYRE_ROWS if {"tyre-load", "lift-off"} & set(rows) else ())
        for load in range(len(p.load_vectors)):
            B = np.stack([p.bus_vector(d, load) for d in designs], axis=1)
            if p.metric == "peak":
                Y = crossing.evaluate(B, speeds, _ROWS[:4] + needed)
                for seat in p.binding_seats:
                    f, df = crossing.seat_motion(Y, seat)
                    crit = np.maximum(crit, hermite_peak(t, f, df, crossing.runs))
            else:
                crit = np.maximum(crit, np.max(crossing.comfort(B, speeds, p.binding_seats, p.metric), axis=0))
                Y = crossing.evaluate(B, speeds, needed) if needed else None
            for axle in ("front", "rear") if rows else ():
                for kind in rows:
                    if kind == "travel":
                        value = hermite_peak(t, *crossing.deflection(Y, axle), crossing.runs)
                    else:  # the dynamic tyre load |demand - F0| / F0, or the unloading (F0 - demand) / F0
                        f, df = crossing.tyre_load(Y, axle)
                        value = (hermite_peak(t, f, df, crossing.runs) if kind == "tyre-load"
                                 else hermite_max(t, -f, -df, crossing.runs))
                    rows[kind] = np.maximum(rows[kind], value)
        return crit, rows

    def evaluate(self, free) -> Point:
        """The verified limit of a design and the violation of its other constraints."""
        p = self.p
        free = np.clip(np.asarray(free, float), self.lo, self.hi)
        design = p.full_design(free)
        buses = [p.bus_vector(design, load) for load in range(len(p.load_vectors))]
        per_road = [comfort_bands(c, buses, p.comfort_seats, self.sl, self.limit, p.metric) for c in p.crossings]
        limits = [r["recommended_limit"] for r in per_road]
        violation = 0.0
        if self.at_limit and all(v is not None for v in limits):
            for r, v in enumerate(limits):
                _, rows = self.peaks(r, design[None, :], np.array([v]))
                violation = max(violation, *(rows[kind][0] / bound - 1 for kind, bound in self.at_limit.items()))
        violation = max(violation, self._frequency_violation(free), self._road_friendly_violation(free))
        if any(v is None for v in limits):
            # Not comfortable even at v_min: rank by how far above the threshold it is there.
            excess = max(r["criterion_at_v_min"] / self.limit - 1 for r in per_road)
            merit = p.v_range[0] - PENALTY * (excess + violation)
        else:
            merit = min(limits) - PENALTY * violation
        return Point(free, design, limits, per_road, violation, merit)

    def _frequencies(self, free) -> np.ndarray:
        p = self.p
        design = p.full_design(free)
        return np.array([frequencies(p.model, p.bus_vector(design, load)) for load in range(len(p.load_vectors))]).ravel()

    def _frequency_violation(self, free) -> float:
        bounds = self.p.settings.frequency_bounds
        if bounds is None:
            return 0.0
        f = self._frequencies(free)
        return float(max(0.0, np.max((bounds[0] - f) / bounds[0]), np.max((f - bounds[1]) / bounds[1])))

    def _road_friendly(self, free) -> tuple[np.ndarray, np.ndarray]:
        """The road-friendly rows of every load case and axle, scaled to their bounds: ``F^2 /
        F^2_max`` (must be <= 1) and the damping ratio over its minimum (must be >= 1)."""
        p = self.p
        design = p.full_design(free)
        values = [road_friendly_values(p.model_module, p.bus_vector(design, load))
                  for load in range(len(p.load_vectors))]
        return (np.array([v["frequency_squared"] for v in values], float).ravel() / FREQUENCY_SQUARED_MAX,
                np.array([v["damping"] for v in values], float).ravel() / DAMPING_MIN)

    def _road_friendly_violation(self, free) -> float:
        if not self.p.settings.road_friendly:
            return 0.0
        upper, lower = self._road_friendly(free)
        return float(max(0.0, np.max(upper - 1), np.max(1 - lower)))

    # -- the local model ----------------------------------------------------------------------------
    def humps(self, found: dict, below: float) -> list[float]:
        """Speeds of the scan's local maxima of the criterion below ``below`` that reach
        ``HUMP_FRACTION`` of the threshold, each refined by the parabola through its neighbours."""
        v = np.asarray(found["scan"]["speed"])
        c = np.asarray(found["scan"]["criterion"])
        out = []
        for k in range(1, v.size - 1):
            if v[k] < below and c[k] >= c[k - 1] and c[k] >= c[k + 1] and c[k] >= HUMP_FRACTION * self.limit:
                curvature = c[k - 1] - 2 * c[k] + c[k + 1]
                shift = 0.5 * (c[k - 1] - c[k + 1]) / curvature if curvature < 0 else 0.0
                out.append(float(np.clip(v[k] + shift * (v[k + 1] - v[k]), v[k - 1], min(v[k + 1], below))))
        return out

    def model(self, point: Point) -> dict:
        """Values and gradients (per unit of the free variables [SI]) of the limit per road, the
        humps, travel at the limit and the frequencies, by central differences."""
        n = len(self.names)
        h = STEP_DESIGN * np.maximum(np.abs(point.free), 1e-3 * self.width)
        offsets = [np.zeros(n)] + [s * h[i] * np.eye(n)[i] for i in range(n) for s in (1.0, -1.0)]
        roads = []
        for r, found in enumerate(point.per_road):
            L = point.limits[r]
            if L is None:
                return {}
            humps = self.humps(found, L)
            at_top = found["limited_by"] == "v_max"
            # Pairs: the design stencil at the limit and at every hump, and the speed stencil at the limit.
            speeds = [L] + humps
            designs = [point.free + o for _ in speeds for o in offsets]
            V = [u for u in speeds for _ in offsets]
            designs += [point.free, point.free]
            V += [L + STEP_SPEED, L - STEP_SPEED]
            D = np.array([self.p.full_design(f) for f in designs])
            crit, rows = self.peaks(r, D, np.array(V))
            m = len(offsets)
            grad = lambda y, j: np.array([(y[j * m + 1 + 2 * i] - y[j * m + 2 + 2 * i]) / (2 * h[i]) for i in range(n)])
            dC_dv = (crit[-2] - crit[-1]) / (2 * STEP_SPEED)
            dC_dd = grad(crit, 0)
            if at_top or dC_dv <= 0:
                # At v_max, or a crossing the criterion only touches: no smooth first-crossing model.
                dL = np.zeros(n)
            else:
                dL = -dC_dd / dC_dv
            road = {"limit": L, "dlimit": dL, "dC_dv": dC_dv,
                    "humps": [(crit[j * m], grad(crit, j)) for j in range(1, len(speeds))]}
            # Each constraint at the limit: its value, gradient and rate with the speed [unit, unit/(m/s)].
            road["at_limit"] = {kind: (y[0], grad(y, 0), (y[-2] - y[-1]) / (2 * STEP_SPEED))
                                for kind, y in rows.items()}
            roads.append(road)
        out = {"roads": roads}

        def linear(fn):  # value and Jacobian of a closed-form function of the design by central differences
            return fn(point.free), np.stack([(np.asarray(fn(point.free + h[i] * np.eye(n)[i]))
                                              - np.asarray(fn(point.free - h[i] * np.eye(n)[i]))) / (2 * h[i])
                                             for i in range(n)], axis=-1)

        if self.p.settings.frequency_bounds is not None:
            out["frequency"] = linear(self._frequencies)
        if self.p.settings.road_friendly:
            (upper, J_upper), (lower, J_lower) = (linear(lambda f, k=k: self._road_friendly(f)[k]) for k in (0, 1))
            out["road_friendly"] = (upper, J_upper, lower, J_lower)
        return out

    def step(self, point: Point, model: dict, radius: np.ndarray) -> tuple[np.ndarray, float]:
        """The linear model's best step within the trust region, and the gain it predicts [m/s]."""
        n = len(self.names)
        scale = self.width  # variables of the LP: the step in units of the box
        s = ca.SX.sym("s", n)
        t = ca.SX.sym("t")
        g, lbg, ubg, slacks = [], [], [], []
        for road in model["roads"]:
            g.append(t - ca.dot(ca.DM(road["dlimit"] * scale), s))
            lbg.append(-np.inf)
            ubg.append(road["limit"])
            for value, grad in road["humps"]:
                g.append(ca.dot(ca.DM(grad * scale), s) / self.limit)
                lbg.append(-np.inf)
                ubg.append(max(1 - HUMP_MARGIN, value / self.limit) - value / self.limit)
            for kind, (value, grad, rate) in road["at_limit"].items():
                # Evaluated at the road's verified limit L(d): the total derivative along it, not at
                # the LP's t (a t below L would promise relief that no design delivers).
                e = ca.SX.sym(f"e{len(slacks)}")
                slacks.append(e)
                total = ca.DM((grad + rate * road["dlimit"]) * scale)
                g.append((value + ca.dot(total, s)) / self.at_limit[kind] - e)
                lbg.append(-np.inf)
                ubg.append(1.0)
        if "frequency" in model:
            f0, J = model["frequency"]
            lo, hi = self.p.settings.frequency_bounds
            for k in range(f0.size):
                e = ca.SX.sym(f"e{len(slacks)}")
                slacks.append(e)
                value = f0[k] + ca.dot(ca.DM(J[k] * scale), s)
                g += [value / lo + e, value / hi - e]
                lbg += [1.0, -np.inf]
                ubg += [np.inf, 1.0]
        if "road_friendly" in model:  # F^2 / F^2_max <= 1 and damping / minimum >= 1, both scaled already
            upper, J_upper, lower, J_lower = model["road_friendly"]
            for k in range(upper.size):
                e = ca.SX.sym(f"e{len(slacks)}")
                slacks.append(e)
                g += [upper[k] + ca.dot(ca.DM(J_upper[k] * scale), s) - e,
                      lower[k] + ca.dot(ca.DM(J_lower[k] * scale), s) + e]
                lbg += [-np.inf, 1.0]
                ubg += [1.0, np.inf]
        e = ca.vertcat(*slacks) if slacks else ca.SX(0, 1)
        x = ca.vertcat(s, t, e)
        f = -t + PENALTY * ca.sum1(e) if slacks else -t
        with BUILD_LOCK:  # the starts run in threads
            solver = ca.nlpsol("busopt_limit_step", "ipopt", {"x": x, "f": f, "g": ca.vertcat(*g)},
                               {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "error_on_fail": False})
        z = point.free / scale
        lbx = np.r_[np.maximum(self.lo / scale - z, -radius), -np.inf, np.zeros(len(slacks))]
        ubx = np.r_[np.minimum(self.hi / scale - z, radius), self.p.v_range[1], np.full(len(slacks), np.inf)]
        res = solver(x0=np.zeros(x.shape[0]), lbx=lbx, ubx=ubx, lbg=np.array(lbg), ubg=np.array(ubg))
        interrupt.check()  # IPOPT reports an interrupted evaluation as a failed solve
        if not solver.stats()["success"]:
            return np.zeros(n), 0.0
        sol = np.asarray(res["x"]).ravel()
        return sol[:n] * scale, -float(res["f"]) - point.merit

    def threshold_price(self, point: Point, model: dict) -> float | None:
        """What raising the comfort threshold by one unit of the criterion would add to the limit
        [m/s per m/s^2]: ``1 / (dC/dv)`` on the binding road (implicit function theorem), or None
        where the limit is not set by comfort."""
        if not model or point.limit is None:
            return None
        r = int(np.argmin(point.limits))
        if point.per_road[r]["limited_by"] != "comfort" or model["roads"][r]["dC_dv"] <= 0:
            return None
        return 1.0 / model["roads"][r]["dC_dv"]

    # -- one start ---------------------------------------------------------------------------------
    def run_start(self, label: str, design: np.ndarray, progress) -> dict:
        """Climb from ``design`` to a local maximum of the verified limit."""
        t0 = time.perf_counter()
        free = np.array([design[DESIGN.index(n)] for n in self.names])
        point = self.evaluate(free)
        radius = RADIUS_START * np.ones(len(self.names))
        status, steps, rejected = "Maximum_Iterations_Exceeded", 0, 0
        model = self.model(point)
        while steps < MAX_STEPS:
            if not model:
                status = "Infeasible_At_v_min"
                break
            step, gain = self.step(point, model, radius)
            steps += 1
            if gain < GAIN_TOLERANCE:
                status = "Solve_Succeeded"
                break
            trial = self.evaluate(point.free + step)
            ratio = (trial.merit - point.merit) / gain
            if ratio >= 0.1:
                if ratio >= 0.75 and np.max(np.abs(step) / self.width / radius) > 0.99:
                    radius = np.minimum(2 * radius, RADIUS_MAX)
                point = trial
                model = self.model(point)
            else:
                rejected += 1
                radius = 0.25 * np.maximum(np.abs(step) / self.width, RADIUS_MIN / 4)
                if np.all(radius < RADIUS_MIN):
                    status = "Solve_Succeeded"
                    break
        seconds = time.perf_counter() - t0
        converged = status == "Solve_Succeeded" and point.limit is not None and point.violation <= self.p.settings.constraint_tolerance
        progress(f"optimize: start {label}: limit {point.limit if point.limit is not None else float('nan'):.4f} m/s, "
                 f"{status} after {steps} trust-region steps ({rejected} rejected) in {seconds:.2f} s")
        return {
            "label": label, "design": point.design, "v_lim": point.limit, "status": status, "iterations": steps,
            "rounds": steps, "seconds": seconds, "converged": converged, "abandoned": None,
            "threshold_price": self.threshold_price(point, model),
        }
