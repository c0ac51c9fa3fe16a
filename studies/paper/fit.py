"""Estimate the paper's unstated wavelength ``s`` and stiffness ``k`` from Tables 3–5, with IPOPT.

The paper never gives ``s`` or ``k`` for §3–§4 (``h = 0.03 m`` is implied by the ≈ 6 cm = 2h front
net displacement). This module fits them by least squares against the printed cells of Tables 3–5,
for two readings of the paper's model:

``closed_form``
    the printed Eqs. 16, 21, 26 (what the paper says it evaluated "with MATLAB");
``paper``
    the CVODES solution of the paper's own ODE, Eq. 11 (what those equations should have been).

and for both readings of the tables' "acceleration" column: ``net`` (d²δ/dt², δ = u − y) and
``absolute`` (d²u/dt²).

Parameterisation
----------------
``theta = (s, k)`` with ``k_front = k_rear = k``; IPOPT works on ``(ln s, ln k)``. The section length
is the paper's ``2ns`` with a whole number of waves ``P = 2n``: ``P`` is not a continuous
parameter, so each ``P`` in ``periods`` is fitted separately (and ``P s > L`` is required so that
road condition II exists). For the closed forms the clock of Eq. 26 (``absolute`` or ``phase``, see
:mod:`busopt_studies.paper.closed_form`) is a further discrete choice.

Residuals and the non-smooth maximum
------------------------------------
Residual of a cell: ``r = (model − printed)/printed`` (relative, so centimetres and m/s² weigh
alike). A model value is the maximum of ``|q|`` over the samples of a road condition; that maximum
is not smooth. Each road condition is integrated on a fixed grid of ``n`` samples in the normalised
coordinate ``tau in [0, 1]`` (``x = x0 + tau (x1 − x0)``: the phase boundaries ``L``, ``P s`` and
``P s + L`` move with ``s``, so every sample is a smooth function of ``(s, k)``, and CVODES gives its
derivative exactly). IPOPT then minimises ``sum r^2`` with every maximum replaced by the sample at
the current argmax (a one-hot, signed selection passed as an NLP parameter); after each solve the
argmax is recomputed and the solve repeated until it no longer moves. The result is verified with
the dense, refined peaks of :mod:`busopt_studies.paper.models` (``SimulationResult.peak`` for the ODE,
``paper_peak_table`` for the closed forms): the reported residuals are those verified values.

Seeds and reachability
----------------------
IPOPT is seeded from the best points of a brute-force grid over a box of ``(s, k)``. The same grid
gives, for every cell, the range of values the model can produce anywhere in the box: a printed
value outside that range (widened by the tolerance) cannot be reached by any parameter choice.
A (front, rear) pair is tested the same way on its rear/front ratio; in the paper's model the net
quantities are locked at ``delta_B = (b/c) delta_A`` (Eq. 13), so a printed pair whose ratio is not
``b/c`` cannot be matched by any parameters.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from busopt import interrupt
from busopt.bus import Bus
from busopt.models import get_model
from busopt.models.common import pack
from busopt.simulate import SolverOptions, crossing_function, crossing_inputs, plan_phases
from busopt.simulate import OUTPUT_ROW as _ROW  # row of each output of crossing_function

from .models import CONDITIONS, RoadParameters, model_peaks
from .values import TableEntry

__all__ = [
    "FitSpec",
    "FitResult",
    "GridScan",
    "READINGS",
    "column_quantity",
    "fit",
    "grid_scan",
    "sample_function",
    "symbolic_road_vector",
    "verify",
]

#: Model quantity behind each table column, per reading of "acceleration".
READINGS = {
    "net": {"net_front_cm": "net_front_cm", "net_rear_cm": "net_rear_cm", "acc_front": "netacc_front", "acc_rear": "netacc_rear"},
    "absolute": {"net_front_cm": "net_front_cm", "net_rear_cm": "net_rear_cm", "acc_front": "absacc_front", "acc_rear": "absacc_rear"},
}
#: Rows of a sample matrix (see :func:`sample_function`).
SAMPLE_ROWS = ("net_front_cm", "net_rear_cm", "netacc_front", "netacc_rear", "absacc_front", "absacc_rear")


def column_quantity(reading: str, column: str) -> str:
    """The model quantity a table column is compared with under a reading."""
    return READINGS[reading][column]


@dataclass(frozen=True)
class FitSpec:
    """One way of reading the paper: model, acceleration reading, number of waves, Eq. 26 clock."""

    model: str  # "closed_form" or "paper"
    reading: str  # "net" or "absolute"
    periods: int
    clock: str = "absolute"  # closed forms only

    @property
    def name(self) -> str:
        model = {"closed_form": "printed closed forms", "paper": "paper ODE"}[self.model]
        clock = f", Eq. 26 clock {self.clock}" if self.model == "closed_form" else ""
        return f"{model}, {self.reading} acceleration, P = {self.periods}{clock}"

    @property
    def key(self) -> str:
        clock = f"-{self.clock}" if self.model == "closed_form" else ""
        return f"{self.model}-{self.reading}-P{self.periods}{clock}"

    def to_dict(self) -> dict:
        return {"model": self.model, "reading": self.reading, "periods": self.periods,
                "clock": self.clock if self.model == "closed_form" else None, "key": self.key}


# -- sample functions ---------------------------------------------------------------------------------


def symbolic_road_vector(s, h: float, periods: int, wheelbase: float):
    """The road vector of ``crossing_inputs`` for the paper's section, as an expression in ``s``.

    Phases I ``[0, L]``, II ``[L, P s]``, III ``[P s, P s + L]`` (no tail); per phase
    ``[x0, x1, front start, front theta | 0, rear start, rear theta | 0]`` with theta = (h, s) on
    the section and nothing on the flat road (busopt's layout, checked against ``crossing_inputs``
    in the tests). Valid while ``P s > L``.
    """
    L, lam = wheelbase, periods * s
    wave = [0.0, h, s]  # a cosine segment starting at x = 0 with theta = (h, s)
    flat = [0.0]
    parts = [0.0, L, *wave, *flat, L, lam, *wave, *wave, lam, lam + L, *flat, *wave]
    return ca.vertcat(*parts)


def _reference_phases(bus: Bus, h: float, periods: int, n: int, integrator_key):
    """Planned phases of a reference section (fixed ``n`` samples per phase)."""
    L = bus.wheelbase
    options = SolverOptions(reltol=integrator_key[0], abstol=integrator_key[1], method=integrator_key[2],
                            sample_spacing=1e9, min_samples=n)
    ref = RoadParameters(h, 1.5 * L / periods, 1.0, periods)
    phases = plan_phases(ref.route(), L, 0.0, options)
    if [p.label for p in phases] != list(CONDITIONS):
        raise RuntimeError(f"unexpected phase plan {[p.label for p in phases]}")
    return phases


@functools.lru_cache(maxsize=None)
def sample_function(model: str, bus: Bus, h: float, periods: int, n: int, clock: str = "absolute",
                    integrator_key: tuple = (1e-9, 1e-11, "adams")) -> ca.Function:
    """``(theta = [s, k], v) -> Q``: the six quantities on ``n`` samples per road condition.

    ``Q`` is ``6 x 3n``: rows :data:`SAMPLE_ROWS` (displacements in cm, accelerations in m/s²),
    columns condition I (``n`` samples on ``x in [0, L]``), II (``[L, P s]``), III
    (``[P s, P s + L]``), equally spaced in each. Built once per structure and cached.
    """
    if model == "closed_form":
        # Explicit formulas: SX (the function can still be called with MX or numbers).
        th, vv = ca.SX.sym("theta", 2), ca.SX.sym("v")
        q = _closed_form_samples(bus, h, periods, n, clock, th[0], th[1], vv)
        return ca.Function(f"samples_{model}", [th, vv], [q], ["theta", "v"], ["q"])
    theta, v = ca.MX.sym("theta", 2), ca.MX.sym("v")
    if model != "paper":
        raise ValueError(f"unknown fit model {model!r}; allowed values are closed_form, paper")
    phases = _reference_phases(bus, h, periods, n, integrator_key)
    structure, _ = crossing_inputs(phases)
    fn = crossing_function("paper", structure, integrator_key)
    s, k = theta[0], theta[1]
    bus_vec = pack(get_model("paper"), bus, k_front=k, k_rear=k)  # the model's parameters, by name
    Y = fn(bus_vec, v, symbolic_road_vector(s, h, periods, bus.wheelbase))
    kv2 = (2 * ca.pi / s * v) ** 2
    on_front = ca.DM(np.r_[np.ones(2 * n), np.zeros(n)]).T
    on_rear = ca.DM(np.r_[np.zeros(n), np.ones(2 * n)]).T
    row = lambda name: Y[_ROW[name], :]  # noqa: E731
    ddy_front = -kv2 * (row("y_front") + h) * on_front
    ddy_rear = -kv2 * (row("y_rear") + h) * on_rear
    q = ca.vertcat(
        100 * (row("z_front") - row("y_front")),
        100 * (row("z_rear") - row("y_rear")),
        row("ddz_front") - ddy_front,
        row("ddz_rear") - ddy_rear,
        row("ddz_front"),
        row("ddz_rear"),
    )
    return ca.Function(f"samples_{model}", [theta, v], [q], ["theta", "v"], ["q"])


def _closed_form_samples(bus: Bus, h: float, periods: int, n: int, clock: str, s, k, v):
    """The printed Eqs. 16, 21, 26 and their time derivatives, symbolically (see the module of the
    closed forms for the derivation; the tests check this against ``closed_form``).

    Every printed form is ``u_A = y_A + g``, ``u_B = y_B + (b/c) g``; the net displacement is ``g``.
    """
    b, c, m = bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.mass
    L, lam = b + c, periods * s
    kap = 2 * ca.pi / s
    om = L / math.sqrt(b * b + c * c) * ca.sqrt(k / m)
    tau = ca.DM(np.linspace(0.0, 1.0, n)).T
    ratio = b / c

    def decaying(x, t):
        # g = h (1 - cos kx) cos(om t) and its second time derivative (x = v t inside p).
        p, q = 1 - ca.cos(kap * x), ca.cos(om * t)
        g = h * p * q
        g2 = h * ((kap * v) ** 2 * ca.cos(kap * x) * q - 2 * kap * v * om * ca.sin(kap * x) * ca.sin(om * t) - om**2 * p * q)
        return g, g2

    def road_acc(x):
        return -h * (kap * v) ** 2 * ca.cos(kap * x)

    blocks = []
    # I: 0 <= x <= L, Eq. 16; y_B flat.
    x = tau * L
    g, g2 = decaying(x, x / v)
    blocks.append((g, g2, road_acc(x), 0 * x))
    # II: L <= x <= P s, Eq. 21 in its simplified form (c/b) h [1 - cos(2pi(Lam - L)/s)] cos(om (t - Lam/v)).
    x = L + tau * (lam - L)
    amp = (c / b) * h * (1 - ca.cos(2 * ca.pi * (lam - L) / s))
    g = amp * ca.cos(om * (x / v - lam / v))
    blocks.append((g, -(om**2) * g, road_acc(x), road_acc(x - L)))
    # III: P s <= x <= P s + L, Eq. 26; y_A flat.
    x = lam + tau * L
    t = x / v if clock == "absolute" else (x - lam) / v
    g, g2 = decaying(x, t)
    blocks.append((g, g2, 0 * x, road_acc(x - L)))

    rows = [[], [], [], [], [], []]
    for g, g2, ddy_a, ddy_b in blocks:
        rows[0].append(100 * g)
        rows[1].append(100 * ratio * g)
        rows[2].append(g2)
        rows[3].append(ratio * g2)
        rows[4].append(ddy_a + g2)
        rows[5].append(ddy_b + ratio * g2)
    return ca.vertcat(*[ca.horzcat(*r) for r in rows])


# -- the cells as selections of the sample matrix ----------------------------------------------------


def _cell_layout(entries, reading: str, speeds) -> list[tuple[int, int, int]]:
    """Per cell: (speed index, sample row, condition index)."""
    out = []
    for e in entries:
        out.append((speeds.index(e.v), SAMPLE_ROWS.index(column_quantity(reading, e.quantity)), CONDITIONS.index(e.condition)))
    return out


def _sampled_peaks(Qs, layout, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Peaks, argmax index within the condition block, and the sign there, per cell."""
    peaks, idx, sign = [], [], []
    for iv, row, j in layout:
        block = Qs[iv][row, j * n : (j + 1) * n]
        i = int(np.argmax(np.abs(block)))
        peaks.append(abs(block[i]))
        idx.append(i)
        sign.append(1.0 if block[i] >= 0 else -1.0)
    return np.array(peaks), np.array(idx), np.array(sign)


# -- grid ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GridScan:
    """A brute-force scan of one model over a box of ``(s, k)``.

    Attributes
    ----------
    s, k : ndarray
        Grid axes [m, N/m].
    samples : dict of float to ndarray
        Speed -> sample matrices, shape ``(n_s, n_k, 6, 3 n)``.
    n : int
        Samples per condition.
    """

    model: str
    periods: int
    clock: str
    s: np.ndarray
    k: np.ndarray
    samples: dict = field(repr=False)
    n: int = 0

    def cell_values(self, entries, reading: str) -> np.ndarray:
        """Sampled peak of every cell at every grid point, shape ``(n_s, n_k, n_cells)``."""
        out = np.empty((self.s.size, self.k.size, len(entries)))
        n = self.n
        for c, e in enumerate(entries):
            row = SAMPLE_ROWS.index(column_quantity(reading, e.quantity))
            j = CONDITIONS.index(e.condition)
            out[:, :, c] = np.abs(self.samples[e.v][:, :, row, j * n : (j + 1) * n]).max(axis=-1)
        return out


def grid_scan(model: str, bus: Bus, h: float, periods: int, s_axis, k_axis, speeds, *, n: int,
              clock: str = "absolute", integrator_key=(1e-8, 1e-10, "adams")) -> GridScan:
    """Evaluate the sample matrices on the grid ``s_axis x k_axis`` at every speed (threads)."""
    fn = sample_function(model, bus, h, periods, n, clock, tuple(integrator_key))
    S, K = np.meshgrid(np.asarray(s_axis, float), np.asarray(k_axis, float), indexing="ij")
    thetas = np.vstack([S.ravel(), K.ravel()])
    count = thetas.shape[1]
    batch = fn.map(count, "thread", 2)
    out = {}
    for v in speeds:
        Q = np.asarray(batch(thetas, np.full((1, count), float(v))))  # 6 x (count * 3n)
        out[float(v)] = Q.reshape(6, count, 3 * n).transpose(1, 0, 2).reshape(S.shape + (6, 3 * n))
    return GridScan(model, periods, clock, np.asarray(s_axis, float), np.asarray(k_axis, float), out, n)


# -- IPOPT ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitResult:
    """A least-squares estimate of (s, k), verified with dense peaks.

    Attributes
    ----------
    spec : FitSpec
    cells : list of str
        Keys of the cells fitted.
    s, k : float
        Estimate [m, N/m].
    verified : dict of str to float
        Cell key -> model value at the estimate (dense, refined peaks; paper units).
    residuals : dict of str to float
        Cell key -> relative residual (model − printed)/printed, verified.
    rms, max_abs : float
        RMS and largest |relative residual| over the fitted cells (verified).
    sampled_rms : float
        RMS of the fit objective on the fixed sample grid (what IPOPT minimised).
    status : str
        IPOPT's return status of the last solve.
    outer_iterations : int
        IPOPT solves, each with the argmax of the previous one, until the argmax selection repeats.
    seed : tuple
        Starting point (s, k).
    success : bool
        IPOPT converged in its last solve and the argmax selection settled.
    on_bound : list of str
        Parameters that ended on a bound of the box (``"s"``, ``"k"``): the estimate is then the
        box's edge, not an interior least-squares point.
    """

    spec: FitSpec
    cells: list
    s: float
    k: float
    verified: dict
    residuals: dict
    rms: float
    max_abs: float
    sampled_rms: float
    status: str
    outer_iterations: int
    seed: tuple
    success: bool
    on_bound: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {
            "spec": self.spec.to_dict(), "cells": list(self.cells), "s": self.s, "k": self.k,
            "verified": dict(self.verified), "residuals": dict(self.residuals), "rms": self.rms,
            "max_abs": self.max_abs, "sampled_rms": self.sampled_rms, "status": self.status,
            "outer_iterations": self.outer_iterations, "seed": list(self.seed), "success": self.success,
            "on_bound": list(self.on_bound),
        }


_IPOPT = {
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
    "ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-9, "ipopt.acceptable_tol": 1e-6,
}


@functools.lru_cache(maxsize=None)
def _ipopt_solvers(spec: FitSpec, bus: Bus, h: float, n: int, layout: tuple, values: tuple, speeds: tuple,
                   integrator_key: tuple, max_iter: int):
    """The two NLPs of a fit, built once per cell set.

    ``smooth``: every maximum replaced by a log-sum-exp of the samples, sharpness ``beta`` an NLP
    parameter (continuation). ``select``: every maximum replaced by the sample a signed one-hot
    selection ``W`` (an NLP parameter) picks, i.e. the peak at the current argmax.
    Both are lifted least squares (variables ``(ln s, ln k, e)``, constraints ``e = r``): the
    constraint Jacobian then has two dense columns and CasADi takes forward sensitivities through
    CVODES instead of an adjoint sweep over the whole output grid.
    """
    fn = sample_function(spec.model, bus, h, spec.periods, n, spec.clock, integrator_key)
    sym = ca.SX if spec.model == "closed_form" else ca.MX  # the closed forms are explicit
    ncell = len(layout)
    z = sym.sym("z", 2)  # (ln s, ln k)
    theta = ca.exp(z)
    W = sym.sym("W", n, ncell)
    beta = sym.sym("beta")
    Qs = [fn(theta, v) for v in speeds]
    r_select, r_smooth = [], []
    for c, (iv, row, j) in enumerate(layout):
        block = Qs[iv][row, j * n : (j + 1) * n]
        r_select.append((ca.dot(W[:, c], block.T) - values[c]) / values[c])
        # |q| / printed, smoothed at zero; log-sum-exp shifted by its own maximum (the shift's
        # derivative cancels exactly, so the expression is smooth and never overflows).
        a = ca.sqrt(block**2 + 1e-12 * values[c] ** 2) / values[c]
        top = ca.mmax(a)
        r_smooth.append(top + ca.log(ca.sum2(ca.exp(beta * (a - top)))) / beta - 1.0)
    e = sym.sym("e", ncell)
    opts = {**_IPOPT, "ipopt.max_iter": max_iter}
    name = spec.key.replace("-", "_")
    select = ca.nlpsol(f"select_{name}", "ipopt",
                       {"x": ca.vertcat(z, e), "p": ca.vec(W), "f": 0.5 * ca.sumsqr(e), "g": e - ca.vertcat(*r_select)}, opts)
    smooth = ca.nlpsol(f"smooth_{name}", "ipopt",
                       {"x": ca.vertcat(z, e), "p": beta, "f": 0.5 * ca.sumsqr(e), "g": e - ca.vertcat(*r_smooth)}, opts)
    return (select, ca.Function("r_select", [z, ca.vec(W)], [ca.vertcat(*r_select)]),
            smooth, ca.Function("r_smooth", [z, beta], [ca.vertcat(*r_smooth)]))


def verify(spec: FitSpec, bus: Bus, h: float, s: float, k: float, entries) -> dict:
    """Dense, refined model value of every cell at (s, k) (``{cell key: value}``)."""
    road = RoadParameters(h, s, k, spec.periods)
    b = bus.replace(k_front=k, k_rear=k, c_front=0.0, c_rear=0.0)
    peaks = {v: model_peaks(spec.model, b, road, v, clock=spec.clock) for v in sorted({e.v for e in entries})}
    return {e.key: peaks[e.v][e.condition][column_quantity(spec.reading, e.quantity)] for e in entries}


def fit(spec: FitSpec, bus: Bus, h: float, entries, seed: tuple, bounds: dict, *, n: int,
        integrator_key=(1e-9, 1e-11, "adams"), max_outer: int = 8, max_iter: int = 200,
        betas=(100.0, 1000.0, 10000.0)) -> FitResult:
    """Least squares of the relative residuals of ``entries`` over (s, k), from ``seed``.

    ``bounds = {"s": (lo, hi), "k": (lo, hi)}`` [m, N/m]; the lower bound on ``s`` must keep
    ``P s > L``. ``betas``: sharpness of the smooth maximum in the continuation stage (in units of
    the printed value: the smooth maximum overestimates by at most ``ln(n)/beta`` of it).
    """
    entries = list(entries)
    speeds = tuple(sorted({e.v for e in entries}))
    layout = tuple(_cell_layout(entries, spec.reading, list(speeds)))
    values = tuple(e.value for e in entries)
    select, r_select, smooth, r_smooth = _ipopt_solvers(
        spec, bus, h, n, layout, values, speeds, tuple(integrator_key), max_iter)
    fn = sample_function(spec.model, bus, h, spec.periods, n, spec.clock, tuple(integrator_key))
    lbz = [math.log(bounds["s"][0]), math.log(bounds["k"][0])]
    ubz = [math.log(bounds["s"][1]), math.log(bounds["k"][1])]
    ncell = len(layout)
    lbx, ubx = lbz + [-np.inf] * ncell, ubz + [np.inf] * ncell

    def selection(z):
        theta = np.exp(z)
        Qs = [np.asarray(fn(theta, v)) for v in speeds]
        peaks, idx, sign = _sampled_peaks(Qs, layout, n)
        W = np.zeros((n, ncell))
        W[idx, np.arange(ncell)] = sign
        r = (peaks - np.array(values)) / np.array(values)
        return W, r, tuple(idx)

    z = np.log(np.asarray(seed, float))
    W, r, idx = selection(z)
    best = (float(np.sum(r**2)), z.copy())
    status = "not run"
    # Stage 1, continuation on a smooth maximum: it moves across the kinks where the argmax jumps
    # between peaks of nearly equal height, which trap a fixed selection.
    for beta in betas:
        e0 = np.asarray(r_smooth(z, beta)).ravel()
        sol = smooth(x0=np.r_[z, e0], p=beta, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        interrupt.check()  # IPOPT reports a Ctrl-C inside CVODES as a failed solve: stop here
        status = smooth.stats()["return_status"]
        z = np.asarray(sol["x"]).ravel()[:2]
        W, r, idx = selection(z)
        obj = float(np.sum(r**2))
        if obj < best[0]:
            best = (obj, z.copy())
    # Stage 2, the exact sampled maximum: the peak at the argmax, updated until it repeats.
    z = best[1].copy()
    W, r, idx = selection(z)
    seen = {idx}
    it, argmax_settled = 0, False
    for it in range(1, max_outer + 1):
        e0 = np.asarray(r_select(z, W.ravel(order="F"))).ravel()
        sol = select(x0=np.r_[z, e0], p=W.ravel(order="F"), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        interrupt.check()
        status = select.stats()["return_status"]
        z = np.asarray(sol["x"]).ravel()[:2]
        W, r, idx = selection(z)
        obj = float(np.sum(r**2))
        if obj < best[0]:
            best = (obj, z.copy())
        if idx in seen:
            # Back to a selection already solved for: it no longer moves (converged) or cycles
            # between peaks of nearly equal height (a kink of the max). The best point is kept.
            argmax_settled = True
            break
        seen.add(idx)
    s, k = (float(x) for x in np.exp(best[1]))
    on_bound = [name for name, value in (("s", s), ("k", k))
                if min(abs(math.log(value / bounds[name][0])), abs(math.log(value / bounds[name][1]))) < 1e-4]
    verified = verify(spec, bus, h, s, k, entries)
    residuals = {e.key: (verified[e.key] - e.value) / e.value for e in entries}
    res = np.array(list(residuals.values()))
    return FitResult(
        spec=spec, cells=[e.key for e in entries], s=s, k=k, verified=verified, residuals=residuals,
        rms=float(np.sqrt(np.mean(res**2))), max_abs=float(np.max(np.abs(res))),
        sampled_rms=float(np.sqrt(best[0] / ncell)), status=status, outer_iterations=it, seed=tuple(seed),
        success=status in ("Solve_Succeeded", "Solved_To_Acceptable_Level") and argmax_settled, on_bound=on_bound,
    )
