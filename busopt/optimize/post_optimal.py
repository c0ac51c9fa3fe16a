"""Post-optimal (parametric) sensitivity of a design optimum: how ``k_front*``, ``k_rear*``,
``ratio*``, (``c_front*``, ``c_rear*``) and the objective move with the problem's parameters.

Method
------
The optimum of :func:`busopt.optimize.optimize` (``peak`` and ``comfort`` objectives) solves the
epigraph NLP ``min gamma`` s.t. ``c_i(x, p) <= 0`` over sample rows (:mod:`busopt.optimize.nlp`).
Here the same rows are written again with the parameters ``p`` as CasADi symbols (mass, pitch
inertia, CG position, the bus's damping, every scenario speed, the comfort limit, the travel,
dynamic tyre load and sag bounds; the rows of ``no_lift_off`` and ``road_friendly`` too, with
their fixed bounds: :mod:`busopt.optimize.post_optimal_rows`) and the NLP is solved once more from the optimum at ``p0`` to a tight tolerance. Its
active set ``A`` is the rows whose multiplier exceeds :data:`MIN_LAMBDA` and the active variable
bounds. The active sample rows of each hump are then replaced by the hump's continuous maximum
(:mod:`busopt.optimize.post_optimal_peaks`: the refined peak that ``optimize`` reports; a sampled
row's derivative carries the signal's slope at its sample and its activity jumps to a neighbour
within a fraction of a sample), and Newton's method on the KKT equations of that refined problem
moves the solution to its KKT point (a few iterations). Its KKT system is differentiated:

``[H  J_A'; J_A  0] [dx/dp; dlam/dp] = -[H_xp; dc_A/dp]``, ``H = sum lam_i d2c_i/dx2``.

``J`` and the second derivatives are CVODES *forward* sensitivities (forward over forward; never
reverse mode, casadi#4383). The objective's derivative is the epigraph variable's.

A derivative holds while the active set does: per parameter, the linearised range where an
inactive row (or bound) first reaches its bound or an active multiplier zero, ``p_j`` moved alone.
An active hump's own rows are not watched (its maximum moves along them), nor rows below
``CANDIDATE_FRACTION`` of their bound (not in the NLP).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..bus import ParameterError
from ..crossing import crossing_comfort_function
from ..models.common import parameter_names
from .nlp import SCALE
from .problem import DESIGN
from .post_optimal_peaks import HumpRows
from .post_optimal_rows import row_label, series_signal, static_rows
from .post_optimal_result import PostOptimalResult
from .run import Run

__all__ = ["MIN_LAMBDA", "PostOptimalResult", "PostOptimal", "post_optimal"]

#: Multipliers below this count as inactive (IPOPT leaves tiny multipliers on inactive rows; with
#: them the KKT system is rank-deficient, the ``min_lam`` of CasADi's nlpsol sensitivities).
MIN_LAMBDA = 1e-6
#: IPOPT tolerance of the re-solve at the optimum (the derivatives need the KKT point itself).
RESOLVE_TOL = 1e-11
#: Bus fields that may be parameters (the CG moves with the wheelbase fixed).
BUS_PARAMETERS = ("mass", "pitch_inertia", "cg_to_front_axle", "c_front", "c_rear")
_UNITS = {"mass": "kg", "pitch_inertia": "kg m^2", "cg_to_front_axle": "m", "c_front": "N s/m", "c_rear": "N s/m",
          "travel_max": "m", "sag_min": "m", "sag_max": "m", "frequency_min": "Hz", "frequency_max": "Hz",
          "dynamic_tyre_load_max": "1"}


class PostOptimal:
    """The optimum's NLP with the problem's parameters as symbols (built once), its re-solve and
    its KKT derivatives.

    Parameters
    ----------
    inputs : OptimizeInputs
    settings : OptimizeSettings
        ``peak`` or ``comfort`` objective.
    design : sequence of float
        The optimum's ``(k_front, k_rear, c_front, c_rear)`` [SI] (``DesignResult`` fields).
    """

    def __init__(self, inputs, settings, design):
        if settings.objective in ("max-speed-limit", "ride"):
            raise ParameterError("post-optimal sensitivity supports optimize.objective = peak or comfort, "
                                 f"not {settings.objective}")
        self.run = Run(inputs, settings, lambda message: None)
        self.p, self.solver = self.run.p, self.run.solver
        self.design = np.asarray(design, dtype=float)
        self._define_parameters(inputs)
        sims = self.p.simulate_designs(self.design[None, :], accuracy="nlp")
        self.top = self.run.objective_top(sims)
        self.selection = {k: v for k, v in self.run.select(sims, self.top, None)[0].items() if v}
        self.X = ca.MX.sym("x", len(self.solver.names))
        self.signals, self._functions, self._hessians = {}, {}, {}
        self.P = ca.MX.sym("p", len(self.names))
        self.c, self.rows = self._rows()
        self.function = ca.Function("post_optimal_rows", [self.X, self.P], [self.c])
        nlp = {"x": self.X, "p": self.P, "f": self.X[-1] * SCALE["gamma"], "g": self.c}
        opts = dict(self.solver.options, **{"ipopt.tol": RESOLVE_TOL, "ipopt.max_iter": 500})
        self.nlp = ca.nlpsol("post_optimal", "ipopt", nlp, opts)

    # -- parameters --------------------------------------------------------------------------------
    def _define_parameters(self, inputs):
        p, s = self.p, self.p.settings
        names, values = [], []
        read = parameter_names(p.model_module)
        for name in BUS_PARAMETERS:
            if name in read and name not in p.design_names:
                names.append(name)
                values.append(getattr(inputs.bus, name))
        for v in p.speeds:
            names.append(f"speed@{v:g}")
            values.append(v)
        if p.comfort_limit is not None:
            names.append("comfort_limit")
            values.append(p.comfort_limit)
        for key in ("travel_max", "dynamic_tyre_load_max"):
            if getattr(s, key) is not None:
                names.append(key)
                values.append(getattr(s, key))
        for key, pair in (("sag", s.sag_bounds), ("frequency", s.frequency_bounds)):
            if pair is not None:
                names += [f"{key}_min", f"{key}_max"]
                values += list(pair)
        self.names, self.values = tuple(names), np.array(values, dtype=float)
        self.units = tuple(_UNITS.get(n, "m/s" if n.startswith("speed@") else p.criterion.unit) for n in names)
        # Bus fields a load case sets itself do not follow the parameter in that load case.
        own = [set()] if s.include_config_load else []
        own += [{field for field, _ in case.changes} for case in s.load_cases]
        self.own_fields = own

    def _param(self, name: str, P):
        return P[self.names.index(name)]

    def parameter(self, name: str):
        """The symbol of parameter ``name`` (``travel_max``, ``sag_min``, ...)."""
        return self._param(name, self.P)

    def bus_vector(self, design, load: int, P):
        """The model's parameter vector of a design under a load case, with the parameters ``P``."""
        vec = self.p.bus_vector(design, load)
        read = parameter_names(self.p.model_module)
        parts = [vec[i] for i in range(len(read))]
        for name in BUS_PARAMETERS:
            if name in self.names and name not in self.own_fields[load]:
                parts[read.index(name)] = self._param(name, P)
                if name == "cg_to_front_axle":
                    parts[read.index("cg_to_rear_axle")] = self.p.L - self._param(name, P)
        return ca.vertcat(*parts)

    def speed(self, r: int, j: int, P):
        value, _ = self.p.scenarios(r)[j]
        return self._param(f"speed@{value:g}", P)

    def bound(self, kind: str, P):
        """The bound of a series kind: a parameter, or the unloading's fixed 1 (no lift-off)."""
        if kind == "lift-off":
            return 1.0
        return self._param({"comfort": "comfort_limit", "travel": "travel_max"}.get(kind, "dynamic_tyre_load_max"), P)

    # -- rows ----------------------------------------------------------------------------------------
    def _rows(self):
        """Every selected row as ``c(x, p) <= 0`` (the rows of :class:`busopt.optimize.nlp.Solver`,
        the same scaling) and what each row is."""
        p, scales = self.p, self.solver.scales
        phys = [self.X[i] * scales[i] for i in range(len(scales))]
        design = [ca.MX(v) for v in p.start_design]
        for i, name in enumerate(p.design_names):
            design[DESIGN.index(name)] = phys[i]
        sims = self._scenario_outputs(design)
        c, rows = [], []
        for k in sorted(self.selection):
            ser = p.series[k]
            Y, M, speed = sims[(ser.route, ser.scenario)]
            if ser.quantity[0] == "metric":
                values, positions = M[p.metric_seats.index(ser.quantity[1])], [None]
            else:
                values, positions = self._sample_values(k, Y, speed)
            for sign in (1.0,) if ser.one_sided else (1.0, -1.0):
                if ser.kind == "objective":
                    c.append(sign * values - phys[-1])
                else:
                    # (value - bound) / nominal bound: the NLP's value / bound - 1 at p0, linear in the bound
                    c.append((sign * values - self.bound(ser.kind, self.P)) / ser.bound)
                rows += [{"kind": ser.kind, "series": k, "position": pos, "sign": sign} for pos in positions]
        for load in range(len(p.load_vectors)):
            static_rows(self, self.bus_vector(design, load, self.P), load, c, rows)
        return ca.vertcat(*c), rows

    def _scenario_outputs(self, design) -> dict:
        """``(Y, M, speed)`` of every scenario some selected series belongs to, with the parameters."""
        p, out = self.p, {}
        for r, crossing in enumerate(p.crossings_at["nlp"]):
            for j in sorted({p.series[k].scenario for k in self.selection if p.series[k].route == r}):
                B, V = self.bus_vector(design, p.scenarios(r)[j][1], self.P), self.speed(r, j, self.P)
                M = None
                if p.metric_seats:
                    cf = crossing_comfort_function(p.model, crossing.structure, p.cfg.options.weighted_integrator_key,
                                                   p.metric_seats, crossing.exposure_phases)
                    M = cf(B, V, crossing.road)[{"weighted_rms": 0, "vdv": 1}[p.metric]]
                out[(r, j)] = (crossing.function(B, V, crossing.road), M, V)
        return out

    def _sample_values(self, k: int, Y, speed):
        """A sampled series at its selected samples, and between selected neighbours the cubic
        Hermite interpolant at 1/3 and 2/3 (as the NLP imposes it); positions in samples."""
        ser, crossing = self.p.series[k], self.p.crossings[self.p.series[k].route]
        idx = sorted(self.selection[k])
        value, rate = series_signal(self.p, ser, Y)
        self.signals[k] = (value, rate, speed)
        values, positions = [ca.vec(value[idx])], [float(i) for i in idx]
        pairs = [i for i in idx if i + 1 in self.selection[k] and i + 1 not in crossing.phase_starts]
        if pairs:
            a0, a1 = value[pairs], value[[i + 1 for i in pairs]]
            h = ca.DM(np.diff(crossing.x)[pairs]).T / speed
            m0, m1 = rate[pairs] * h, rate[[i + 1 for i in pairs]] * h
            for u in (1 / 3, 2 / 3):
                h00, h10 = (2 * u - 3) * u * u + 1, ((u - 2) * u + 1) * u
                h01, h11 = (3 - 2 * u) * u * u, (u - 1) * u * u
                values.append(ca.vec(h00 * a0 + h10 * m0 + h01 * a1 + h11 * m1))
                positions += [i + u for i in pairs]
        return ca.vertcat(*values), positions

    # -- solve and differentiate ---------------------------------------------------------------------
    def solve(self, values=None, x0=None) -> dict:
        """Re-solve the parametric NLP at parameter ``values`` [SI] (default the nominal ones) from
        ``x0`` (scaled variables; default the design and its epigraph value)."""
        values = self.values if values is None else np.asarray(values, dtype=float)
        if x0 is None:
            free = [self.design[DESIGN.index(n)] for n in self.p.design_names]
            x0 = np.r_[free, self.top] / self.solver.scales
        lbx, ubx = self.solver.bounds()
        n = self.c.shape[0]
        res = self.nlp(x0=x0, p=values, lbx=lbx, ubx=ubx, lbg=-np.inf * np.ones(n), ubg=np.zeros(n))
        stats = self.nlp.stats()
        x = np.asarray(res["x"]).ravel()
        return {"x": x, "physical": x * self.solver.scales, "lam_g": np.asarray(res["lam_g"]).ravel(),
                "lam_x": np.asarray(res["lam_x"]).ravel(), "g": np.asarray(res["g"]).ravel(),
                "status": stats["return_status"], "values": values}

    def active_set(self, sol: dict) -> tuple[list, list, list]:
        """Active rows (multiplier > :data:`MIN_LAMBDA`), active bounds as ``(variable, +1 upper /
        -1 lower)``, and degenerate rows (at the bound, multiplier below it)."""
        lam, g = sol["lam_g"], sol["g"]
        rows = [i for i in range(lam.size) if lam[i] > MIN_LAMBDA]
        bounds = [(i, 1.0 if sol["lam_x"][i] > 0 else -1.0) for i in range(sol["lam_x"].size)
                  if abs(sol["lam_x"][i]) > MIN_LAMBDA]
        degenerate = [i for i in range(lam.size) if i not in rows and abs(g[i]) < 1e-8]
        return rows, bounds, degenerate

    def _z_function(self, active: list, directions=None) -> ca.Function:
        """``(z, lam) -> (c_A, dc_A/dz, d2(lam' c_A)/dz2)`` in forward mode over forward mode, or with
        ``directions`` ``(z, D) -> dc/dz D`` for every row (``z = [x; p]``); built once per key."""
        key = (tuple(active), directions)
        if key not in self._functions:
            self._functions[key] = self._new_z_function(active, directions)
        return self._functions[key]

    def _new_z_function(self, active: list, directions=None) -> ca.Function:
        nx = self.X.shape[0]
        z = ca.MX.sym("z", nx + self.P.shape[0])
        c = self.function(z[:nx], z[nx:])
        if directions is not None and directions != "first":
            D = ca.MX.sym("D", z.shape[0], directions)
            return ca.Function("row_rates", [z, D], [ca.jtimes(c, z, D, False)])
        eye = ca.DM.eye(z.shape[0])
        cA = c[active]
        lam = ca.MX.sym("lam", len(active))
        J = ca.jtimes(cA, z, eye, False)
        if directions == "first":
            return ca.Function("kkt_first", [z, lam], [cA, J, ca.DM.zeros(z.shape[0], z.shape[0])])
        H = ca.jtimes(ca.mtimes(J.T, lam), z, eye, False)
        return ca.Function("kkt_blocks", [z, lam], [cA, J, H])

    def kkt_blocks(self, x, values, rows: list, humps: HumpRows, bounds: list, lam, hessian: bool = True) -> tuple:
        """Active constraints ``g (m,)``, their Jacobian ``(m, nz)`` in ``z = [x; p]`` and the
        Lagrangian's Hessian ``(nz, nz)`` (zero unless ``hessian``): the active NLP rows not merged
        into a hump, the humps' refined maxima, the active bounds, ``lam`` their multipliers in that
        order."""
        z = np.r_[x, values]
        plain = [i for i in rows if i not in humps.merged]
        m1, m2 = len(plain), len(humps.groups)
        g, J, H = [], [], np.zeros((z.size, z.size))
        if plain:
            fn = self._z_function(plain, None if hessian else "first")
            gp, Jp, Hp = (np.asarray(a) for a in fn(z, lam[:m1]))
            g.append(gp.ravel())
            J.append(Jp)
            H += Hp
        if m2:
            gh, Jh, Hh, _ = humps.blocks(z, hessian)
            g.append(gh)
            J.append(Jh)
            H += np.einsum("i,ijk->jk", lam[m1:m1 + m2], Hh)
        lbx, ubx = self.solver.bounds()
        for i, sign in bounds:  # an active bound: sign (x_i - bound) <= 0
            g.append([sign * (x[i] - (ubx[i] if sign > 0 else lbx[i]))])
            J.append(sign * np.eye(z.size)[i][None, :])
        return np.concatenate(g), np.vstack(J), H

    def _kkt_matrix(self, J: np.ndarray, H: np.ndarray) -> np.ndarray:
        nx, m = self.X.shape[0], J.shape[0]
        return np.block([[H[:nx, :nx], J[:, :nx].T], [J[:, :nx], np.zeros((m, m))]])

    @staticmethod
    def _solve(K: np.ndarray, rhs: np.ndarray, warnings: list) -> np.ndarray:
        if np.linalg.cond(K) > 1e12:
            warnings.append(f"the KKT matrix is singular (condition {np.linalg.cond(K):.1e}): the active "
                            "constraints are not independent; least-squares derivatives")
            return np.linalg.lstsq(K, rhs, rcond=None)[0]
        return np.linalg.solve(K, rhs)

    def refine(self, sol: dict, rows: list, bounds: list, warnings: list) -> tuple:
        """The KKT point of the refined problem (each active hump's continuous maximum instead of
        its sample rows) by Newton's method from the NLP's solution, with the active set fixed.
        Returns ``(humps, x, lam)`` (scaled variables; multipliers as in :meth:`kkt_blocks`)."""
        humps = HumpRows(self, rows)
        plain = [i for i in rows if i not in humps.merged]
        lam = np.r_[sol["lam_g"][plain], [np.sum(sol["lam_g"][g["rows"]]) for g in humps.groups],
                    [abs(sol["lam_x"][i]) for i, _ in bounds]]
        x, nx = sol["x"].copy(), sol["x"].size
        grad_f = np.eye(nx)[-1] * SCALE["gamma"]
        # The chord method: the Hessian of the first solve with this active set (second derivatives
        # cost ~10x the first), the residual and the Jacobian anew at each step. The solution
        # solves the residual equations, whatever the iteration matrix; from the NLP's solution it
        # converges in a handful of steps.
        key = (tuple(plain), tuple((g["series"], g["sign"], int(g["run"][0])) for g in humps.groups), tuple(bounds))
        if key not in self._hessians:
            self._hessians[key] = self.kkt_blocks(x, sol["values"], rows, humps, bounds, lam)[2]
        H = self._hessians[key]
        for _ in range(30):
            g, J, _ = self.kkt_blocks(x, sol["values"], rows, humps, bounds, lam, hessian=False)
            residual = np.r_[grad_f + J[:, :nx].T @ lam, g]
            if np.max(np.abs(residual)) < 1e-10:
                break
            step = self._solve(self._kkt_matrix(J, H), -residual, [])
            x, lam = x + step[:nx], lam + step[nx:]
        else:
            warnings.append(f"the refined KKT point did not converge (residual {np.max(np.abs(residual)):.1e})")
        if np.any(lam < 0):
            warnings.append("a multiplier of the refined problem is negative: its active set differs from the NLP's")
        return humps, x, lam

    def kkt(self, x, values, rows: list, humps: HumpRows, bounds: list, lam, warnings: list) -> tuple:
        """``dx/dp`` (scaled variables x parameters) and ``dlam/dp`` from the KKT system."""
        nx = self.X.shape[0]
        _, J, H = self.kkt_blocks(x, values, rows, humps, bounds, lam)
        rhs = -np.vstack([H[:nx, nx:], J[:, nx:]])
        solution = self._solve(self._kkt_matrix(J, H), rhs, warnings)
        return solution[:nx], solution[nx:]

    # -- reporting ------------------------------------------------------------------------------------
    def label(self, i: int) -> str:
        """What row ``i`` imposes, in words (:func:`busopt.optimize.post_optimal_rows.row_label`)."""
        return row_label(self, i)

    def _same_hump(self, rows: list) -> set:
        """Rows of the same series, sign and contiguous run of selected samples as an active row."""
        out = set()
        for i in rows:
            row = self.rows[i]
            if row.get("position") is None:
                continue
            idx = sorted(self.selection[row["series"]])
            runs = np.split(np.array(idx), np.flatnonzero(np.diff(idx) > 1) + 1)
            run = next(r for r in runs if r[0] <= int(row["position"]) <= r[-1])
            out |= {j for j, other in enumerate(self.rows) if other.get("series") == row["series"]
                    and other["sign"] == row["sign"] and other["position"] is not None
                    and run[0] <= int(other["position"]) <= run[-1]}
        return out

    def ranges(self, x, values, skip: set, active: list, dx: np.ndarray, dlam: np.ndarray) -> list[dict]:
        """Per parameter, the linearised range over which the active set holds (see the module).

        ``skip``: rows not to watch (active, or of an active hump); ``active``: ``(name, multiplier)``
        of every active constraint in the order of ``dlam``'s rows.
        """
        npar = self.P.shape[0]
        g = np.asarray(self.function(x, values)).ravel()
        rates = np.asarray(self._z_function([], directions=npar)(np.r_[x, values], np.vstack([dx, np.eye(npar)])))
        lbx, ubx = self.solver.bounds()
        bound_vars = {int(n.split()[1]) for n, _ in active if n.startswith("bound ")}
        out = []
        for j in range(npar):
            steps = [(-g[i] / rates[i, j], f"{self.label(i)} becomes active")
                     for i in range(len(self.rows)) if i not in skip and rates[i, j] != 0]
            for i in set(range(dx.shape[0])) - bound_vars:
                edge = ubx[i] if dx[i, j] > 0 else lbx[i]
                if dx[i, j] != 0 and np.isfinite(edge):
                    steps.append(((edge - x[i]) / dx[i, j], f"bound {self.solver.names[i]} becomes active"))
            steps += [(-lam / dlam[a, j], f"the multiplier of {name} reaches zero")
                      for a, (name, lam) in enumerate(active) if dlam[a, j] != 0]
            # every parameter is positive: a change that needs a value <= 0 does not happen
            steps = [(s, why) for s, why in steps if values[j] + s > 0]
            up = min(((s, why) for s, why in steps if s > 0), default=(np.inf, None))
            down = max(((s, why) for s, why in steps if s < 0), default=(-np.inf, None))
            out.append({"parameter": self.names[j], "low": float(values[j] + down[0]), "low_reason": down[1],
                        "high": float(values[j] + up[0]), "high_reason": up[1]})
        return out

    def optimum_at(self, values=None, x0=None) -> dict:
        """The refined optimum at parameter ``values`` [SI]: NLP re-solve, active set, Newton
        correction. ``x`` (scaled), ``physical``, ``lam``, the active constraints and warnings."""
        sol = self.solve(values, x0)
        warnings = [] if sol["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level") else [
            f"the re-solve at the optimum ended with IPOPT {sol['status']}"]
        rows, bounds, degenerate = self.active_set(sol)
        humps, x, lam = self.refine(sol, rows, bounds, warnings)
        plain = [i for i in rows if i not in humps.merged]
        skip = set(rows) | self._same_hump(rows)
        warnings += [f"{self.label(i)} is at its bound with multiplier {sol['lam_g'][i]:.1e} <= {MIN_LAMBDA:g} "
                     "(weakly active): its derivatives are one-sided" for i in degenerate if i not in skip]
        where = humps.blocks(np.r_[x, sol["values"]], hessian=False)[3] if humps.groups else []
        names = [self.label(i) for i in plain]
        for group, (a, s) in zip(humps.groups, where):
            names.append(self.label(group["rows"][0]).split(", x =")[0] + " (refined peak)")
        names += [f"bound {i} {self.solver.names[i]} ({'upper' if sign > 0 else 'lower'})" for i, sign in bounds]
        return {"sol": sol, "x": x, "physical": x * self.solver.scales, "lam": lam, "rows": rows, "bounds": bounds,
                "humps": humps, "skip": skip, "active": list(zip(names, map(float, lam))), "warnings": warnings}

    def sensitivities(self) -> PostOptimalResult:
        """Refined optimum at the nominal parameters, its KKT derivatives, the active-set ranges."""
        started = time.perf_counter()
        opt = self.optimum_at()
        warnings = opt["warnings"]
        moved = np.max(np.abs(opt["physical"][:-1] - [self.design[DESIGN.index(n)] for n in self.p.design_names])
                       / np.abs(opt["physical"][:-1]))
        if moved > 1e-2:
            warnings.append(f"the refined optimum is {moved:.1e} (relative) from the given design: the given design "
                            "is not this problem's optimum; derivatives are those of the refined one")
        dx, dlam = self.kkt(opt["x"], self.values, opt["rows"], opt["humps"], opt["bounds"], opt["lam"], warnings)
        ranges = self.ranges(opt["x"], self.values, opt["skip"], opt["active"], dx, dlam)
        outputs, optimum, derivatives = self._outputs(opt["physical"], dx)
        with np.errstate(divide="ignore", invalid="ignore"):
            y = np.array([optimum[o] for o in outputs])
            elasticities = derivatives * self.values[None, :] / y[:, None]
        active = [{"name": name.replace(f"bound {name.split()[1]} ", "bound ") if name.startswith("bound ") else name,
                   "multiplier": lam} for name, lam in opt["active"]]
        return PostOptimalResult(self.names, tuple(map(float, self.values)), self.units, outputs, optimum, derivatives,
                                 elasticities, tuple(active), tuple(ranges), tuple(warnings),
                                 time.perf_counter() - started)

    def _outputs(self, x: np.ndarray, dx: np.ndarray) -> tuple[tuple, dict, np.ndarray]:
        """The design, ratio and objective at the optimum ``x`` [SI] and their derivatives."""
        d = dx * self.solver.scales[:, None]
        names = list(self.p.design_names)
        kf, kr = x[names.index("k_front")], x[names.index("k_rear")]
        dkf, dkr = d[names.index("k_front")], d[names.index("k_rear")]
        outputs = tuple(names + ["ratio", "objective"])
        optimum = {n: float(x[i]) for i, n in enumerate(names)}
        optimum.update(ratio=float(kr / kf), objective=float(x[-1]))
        derivatives = np.vstack([d[:-1], (dkr * kf - kr * dkf) / kf**2, d[-1]])
        return outputs, optimum, derivatives


def post_optimal(inputs, settings, result=None, *, progress=None) -> PostOptimalResult:
    """Post-optimal sensitivity of the optimum of ``optimize(inputs, settings)``.

    Parameters
    ----------
    inputs : OptimizeInputs
        The bus, roads, speeds, seats, model, tail, solver options and criterion of the run.
    settings : OptimizeSettings
        ``peak`` or ``comfort`` objective.
    result : DesignResult, optional
        The optimum (default: :func:`busopt.optimize.optimize` is run first). It must be a success.
    progress : callable(str), optional

    Raises
    ------
    ParameterError
        ``max-speed-limit``, or a result that is not a converged, feasible optimum.
    """
    from .design import optimize

    progress = progress or (lambda message: None)
    if result is None:
        result = optimize(inputs.bus, inputs.routes, inputs.speeds, settings, model=inputs.model, tail=inputs.tail,
                          options=inputs.options, criterion=inputs.criterion, seats=inputs.seats, progress=progress)
    if not result.success:
        raise ParameterError(f"post-optimal sensitivity needs an optimum; optimize reported: {result.message}")
    progress("post-optimal: re-solving at the optimum and differentiating its KKT system")
    out = PostOptimal(inputs, settings, [getattr(result, n) for n in DESIGN]).sensitivities()
    progress(f"post-optimal: {len(out.parameters)} parameters in {out.seconds:.2f} s")
    return out
