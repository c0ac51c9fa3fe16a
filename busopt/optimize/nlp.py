"""IPOPT over a selection of sample rows: the epigraph NLP of one exchange round."""

from __future__ import annotations

import casadi as ca
import numpy as np

from .. import interrupt
from ..batch import THREADS
from ..threads import map_threads
from ..crossing import (OUTPUT_ROW, crossing_comfort_function, model_output_row, suspension_deflection_rows,
                        tyre_load_rows)
from ..models.common import seat_mix
from ..peaks import hermite_basis
from .problem import DESIGN, Problem, frequencies, sags
from .road_holding import DAMPING_MIN, FREQUENCY_SQUARED_MAX, road_friendly_values
from .settings import ROAD_FRIENDLY_FREQUENCY_MAX

SCALE = {"k_front": 1e5, "k_rear": 1e5, "c_front": 1e4, "c_rear": 1e4, "gamma": 1.0}
IPOPT_OK = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: Samples join the NLP where |value| reaches this fraction of the current peak or bound (and
#: their neighbours): a peak that drifts along the samples as the design changes stays inside.
#: 0.9 took a third of the rows and 25 % fewer iterations on the paper's bus at 6 m/s, but on the
#: study's 4-speed undamped paper-model problem IPOPT then moved to designs where unselected
#: samples were 3.5x the selected ones and ran out of iterations: 0.6 it is.
CANDIDATE_FRACTION = 0.6
NEIGHBOURS = 2


def widen(idx: np.ndarray, n: int) -> set:
    """The sample indices ``idx`` and ``NEIGHBOURS`` samples either side, within ``[0, n)``."""
    out = set()
    for i in idx:
        out.update(range(max(0, i - NEIGHBOURS), min(n, i + NEIGHBOURS + 1)))
    return out


def complementarity(value, lo, hi, lam) -> float:
    """Sum over rows (or variables) of ``|multiplier|`` times the distance of ``value`` to the bound
    the multiplier pushes against (IPOPT's sign convention: positive for the upper bound). IPOPT
    drives it to zero as it converges; infinite bounds carry no multiplier and count zero."""
    dist = np.where(lam > 0, hi - value, value - lo)
    dist = np.where(np.isfinite(dist), np.maximum(dist, 0.0), 0.0)
    return float(np.sum(np.abs(lam) * dist))


class IterationWatch(ca.Callback):
    """IPOPT's iteration callback: asks ``judge(iteration, f, g, x, lam_x, lam_g)`` whether to
    stop the solve.

    ``iteration`` counts from 1 (IPOPT's iteration 0 is the start). A true answer ends the solve
    with IPOPT status ``User_Requested_Stop``.
    """

    def __init__(self, nx: int, ng: int, judge):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.judge, self.iteration = nx, ng, judge, 0
        self.construct("busopt_watch", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.iteration += 1
        if interrupt.requested():  # Ctrl-C / SIGTERM: stop here, the caller's check raises
            return [1.0]
        stop = self.judge(self.iteration, float(arg[1]), np.asarray(arg[2]).ravel(), np.asarray(arg[0]).ravel(),
                          np.asarray(arg[3]).ravel(), np.asarray(arg[4]).ravel())
        return [1.0 if stop else 0.0]


class Solver:
    """IPOPT over the currently selected rows; rebuilt when the selection grows."""

    def __init__(self, problem: Problem):
        self.p = problem
        s = problem.settings
        self.names = list(problem.design_names) + ["gamma"]
        self.scales = np.array([SCALE[n] for n in self.names])
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.hessian_approximation": "limited-memory",
            # A constant initial L-BFGS Hessian 0.1 I (scaled variables) instead of IPOPT's s'y/s's:
            # on the paper's bus at 6 m/s 36 instead of 45 iterations over the 3 converging starts,
            # and on the study's four box problems 9-25 % fewer (one that ran out of iterations
            # converged), every optimum the same; 0.03 and 0.3 gave the same within a few iterations.
            "ipopt.limited_memory_initialization": "constant",
            "ipopt.limited_memory_init_val": 0.1,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.tol": s.tol,
            "ipopt.max_iter": s.max_iter,
            "error_on_fail": False,
        }
        opts.update(s.nlpsol_options)
        self.options = opts

    def bounds(self):
        p = self.p
        lo = [p.bounds[n][0] for n in p.design_names]
        hi = [p.bounds[n][1] for n in p.design_names]
        lo.append(0.0)
        hi.append(np.inf)
        return np.array(lo) / self.scales, np.array(hi) / self.scales

    def build(self, selection: dict, max_iter: int | None = None, judge=None):
        """An nlpsol over ``selection`` {series index: sample indices}.

        ``judge(iteration, objective, feasible, gap) -> bool``, if given, is asked after every
        IPOPT iteration whether to stop (:class:`IterationWatch`): ``objective`` is the largest
        selected objective sample at the iterate (the epigraph variable less the smallest slack of
        its rows; the variable itself can sit well above it), ``feasible`` whether every row is
        within 1e-6 of its bounds, ``gap`` the complementarity (every multiplier times the distance
        of its row or variable to the bound it pushes against), which IPOPT drives to zero as it
        converges. Returns the solver, ``lbg``, ``ubg``, the row map and the watch (keep it
        referenced while the solver runs).
        """
        p = self.p
        x = ca.MX.sym("x", len(self.names))
        phys = [x[i] * self.scales[i] for i in range(len(self.names))]
        design = [ca.MX(v) for v in p.start_design]
        for i, name in enumerate(p.design_names):
            design[DESIGN.index(name)] = phys[i]
        top = phys[-1]  # gamma
        g, lbg, ubg, rows = [], [], [], []  # rows: (kind, key, scale, count) per block
        simulated = self._simulations(design, selection)
        for k in sorted(selection):
            if selection[k]:
                ser = p.series[k]
                self._bound(ser, self._selected_values(ser, selection[k], simulated), top, g, lbg, ubg, rows)
        self.design_rows(design, g, lbg, ubg, rows)
        nlp = {"x": x, "f": top, "g": ca.vertcat(*g)}
        options = dict(self.options)
        if max_iter is not None:
            options["ipopt.max_iter"] = int(max_iter)
        options.update(p.settings.nlpsol_options)
        lbg, ubg = np.array(lbg), np.array(ubg)
        watch = None
        if judge is not None:
            watch = options["iteration_callback"] = self._watch(x.shape[0], lbg, ubg, rows, judge)
        solver = ca.nlpsol("busopt_design", "ipopt", nlp, options)
        return solver, lbg, ubg, rows, watch

    def _simulations(self, design: list, selection: dict) -> dict:
        """Per (route, scenario) with selected samples: the crossing's output rows ``Y`` (the
        scenarios of a route side by side), the column offset of the scenario's samples, the
        comfort metrics ``M`` at the metric seats (or None) and the scenario's column in ``M``."""
        p = self.p
        out = {}
        for r, crossing in enumerate(p.crossings_at["nlp"]):
            active = sorted({p.series[k].scenario for k in selection if p.series[k].route == r and len(selection[k])})
            if not active:
                continue
            B = ca.horzcat(*[p.bus_vector(design, p.scenarios(r)[j][1]) for j in active])
            V = ca.horzcat(*[p.scenario_speed(r, j) for j in active])
            fn = crossing.function if len(active) == 1 else crossing.function.map(len(active), "thread", map_threads(len(active), THREADS))
            Y = fn(B, V, crossing.road)
            M = None
            if p.metric_seats:
                cf = crossing_comfort_function(p.model, crossing.structure, p.cfg.options.weighted_integrator_key,
                                               p.metric_seats, crossing.exposure_phases)
                cf = cf if len(active) == 1 else cf.map(len(active), "thread", map_threads(len(active), THREADS))
                M = cf(B, V, crossing.road)[{"weighted_rms": 0, "vdv": 1}[p.metric]]
            for pos, j in enumerate(active):
                out[(r, j)] = (Y, pos * crossing.n_samples, M, pos)
        return out

    def _selected_values(self, ser, selected, simulated: dict):
        """The series' values the NLP bounds: its comfort metric, or its selected samples followed
        by the cubic Hermite interpolant at 1/3 and 2/3 between neighbouring selected samples."""
        p = self.p
        idx = sorted(selected)
        Y, offset, M, column = simulated[(ser.route, ser.scenario)]
        crossing = p.crossings[ser.route]
        if ser.quantity[0] == "metric":
            return M[p.metric_seats.index(ser.quantity[1]), column]
        if ser.quantity[0] == "seat":
            w = ser.quantity[1] / p.L
            value = seat_mix(Y[OUTPUT_ROW["ddz_front"], :], Y[OUTPUT_ROW["ddz_rear"], :], w)
            rate = seat_mix(Y[OUTPUT_ROW["jerk_front"], :], Y[OUTPUT_ROW["jerk_rear"], :], w)
        else:
            axle = ser.quantity[1]
            row_of = {**OUTPUT_ROW, **model_output_row(p.model)}  # halfcar4: body over wheel
            if ser.quantity[0] == "deflection":
                value, rate = suspension_deflection_rows(p.model, lambda name: Y[row_of[name], :])(axle)
            else:  # the unclipped contact demand: smooth where the contact force has its kink
                value, rate = tyre_load_rows(lambda name: Y[row_of[name], :])(axle)
                value, rate = (-value, -rate) if ser.one_sided else (value, rate)
        speed = p.scenario_speed(ser.route, ser.scenario)
        val = ca.vec(value[[offset + i for i in idx]])
        # Between neighbouring selected samples of one phase, the cubic Hermite interpolant of
        # the exact value and rate at 1/3 and 2/3: the bound then holds between samples too
        # (to ~1/9 of the sampled maximum's error), which matters at low speed.
        pairs = [i for i in idx if i + 1 in selected and i + 1 not in crossing.phase_starts]
        if pairs:
            a0 = value[[offset + i for i in pairs]]
            a1 = value[[offset + i + 1 for i in pairs]]
            h = ca.DM(np.diff(crossing.x)[pairs]).T / speed
            m0 = rate[[offset + i for i in pairs]] * h
            m1 = rate[[offset + i + 1 for i in pairs]] * h
            for u in (1 / 3, 2 / 3):
                h00, h10, h01, h11 = hermite_basis(u)
                val = ca.vertcat(val, ca.vec(h00 * a0 + h10 * m0 + h01 * a1 + h11 * m1))
        return val

    @staticmethod
    def _bound(ser, val, top, g: list, lbg: list, ubg: list, rows: list) -> None:
        """Append the rows of one series: the objective's epigraph ``-top <= val <= top``, or the
        constraint ``|val| <= bound`` (``val <= bound`` if one-sided) scaled by the bound."""
        n = val.shape[0]
        if ser.kind == "objective":
            g += [val - top, val + top]
            lbg += [-np.inf] * n + [0.0] * n
            ubg += [0.0] * n + [np.inf] * n
            rows.append(("objective", ser.key, 1.0, 2 * n))
        else:
            g.append(val / ser.bound)
            lbg += [-np.inf if ser.one_sided else -1.0] * n
            ubg += [1.0] * n
            rows.append(("series", ser.key, 1.0 / ser.bound, n))

    def design_rows(self, design: list, g: list, lbg: list, ubg: list, rows: list) -> None:
        """Append the static sag and natural-frequency rows of every load case, where bounded."""
        p = self.p
        s = p.settings
        for load in range(len(p.load_vectors)):
            vec = p.bus_vector(design, load)
            if s.sag_bounds is not None:
                lo, hi = s.sag_bounds
                for axle, value in enumerate(sags(vec, p.model)):
                    g.append(value / hi)
                    lbg.append(lo / hi)
                    ubg.append(1.0)
                    rows.append(("sag", (load, axle), 1.0 / hi, 1))
            if s.frequency_bounds is not None:
                lo, hi = s.frequency_bounds
                for mode, value in enumerate(frequencies(p.model, vec)):
                    g.append(value)
                    lbg.append(lo)
                    ubg.append(hi)
                    rows.append(("frequency", (load, mode), 1.0, 1))
            if s.road_friendly:
                self._road_friendly_rows(vec, load, g, lbg, ubg, rows)

    def _road_friendly_rows(self, vec, load: int, g: list, lbg: list, ubg: list, rows: list) -> None:
        """The EU road-friendly rows of one load case (:mod:`busopt.optimize.road_holding`):
        ``F^2 / F_max^2 <= 1`` and damping ratio ``>= 0.2`` per axle. The frequency row's price
        scale is ``d(row)/dF = 2 / F_max`` [1/Hz], exact where the row is active."""
        values = road_friendly_values(self.p.model_module, vec)
        for axle in range(2):
            g += [values["frequency_squared"][axle] / FREQUENCY_SQUARED_MAX, values["damping"][axle]]
            lbg += [-np.inf, DAMPING_MIN]
            ubg += [1.0, np.inf]
            rows.append(("rf-frequency", (load, axle), 2.0 / ROAD_FRIENDLY_FREQUENCY_MAX, 1))
            rows.append(("rf-damping", (load, axle), 1.0, 1))

    def _watch(self, nx: int, lbg: np.ndarray, ubg: np.ndarray, rows: list, judge) -> IterationWatch:
        """The :class:`IterationWatch` that hands ``judge`` the iterate's objective, feasibility
        and complementarity gap (see :meth:`build`)."""
        # Slack of each objective row: top - value for the "value - top <= 0" half of a block,
        # value + top for the "value + top >= 0" half.
        index, sign, pos = [], [], 0
        for kind, _, _, n in rows:
            if kind == "objective":
                index += range(pos, pos + n)
                sign += [-1.0] * (n // 2) + [1.0] * (n // 2)
            pos += n
        index, sign = np.array(index, int), np.array(sign)

        lbx, ubx = self.bounds()

        def ask(iteration, f, gv, xv, lam_x, lam_g):
            objective = f - float(np.min(sign * gv[index])) if index.size else f
            feasible = bool(np.all(gv >= lbg - 1e-6) and np.all(gv <= ubg + 1e-6))
            gap = complementarity(gv, lbg, ubg, lam_g) + complementarity(xv, lbx, ubx, lam_x)
            return judge(iteration, objective, feasible, gap)

        return IterationWatch(nx, lbg.size, ask)

    def solve(self, solver, lbg, ubg, x0):
        lbx, ubx = self.bounds()
        x0 = np.clip(np.asarray(x0, float) / self.scales, lbx, ubx)
        result = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        interrupt.check()  # IPOPT reports an interrupted evaluation as a failed solve
        stats = solver.stats()
        return {  # IPOPT relaxes the bounds by ~1e-8 (bound_relax_factor): c_front = -1e-4 N s/m was reported
            "x": np.clip(np.asarray(result["x"]).ravel(), lbx, ubx) * self.scales,
            "lam_g": np.asarray(result["lam_g"]).ravel(),
            "lam_x": np.asarray(result["lam_x"]).ravel(),
            "status": stats["return_status"],
            "iterations": int(stats.get("iter_count", 0)),
        }

