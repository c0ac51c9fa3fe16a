"""Simulate a bus crossing a route: phases, CVODES integrators, and the result as numpy arrays.

A crossing runs from the moment the front wheel meets the first road feature (``x = route.start``,
bus at rest in static equilibrium) until the rear wheel has left the last one, plus a flat *tail*.
It is split into *phases* at every ``x`` where a wheel enters or leaves a road segment, so that
the road input is smooth inside each phase and CVODES never steps across a kink; the state is
carried across phase boundaries. For the paper's section these are its road conditions I (front
wheel on the section), II (both), III (rear only), then ``tail``; a section shorter than the
wheelbase gives ``between`` (neither wheel on it) instead of II. With several features the
conditions carry the feature's number and the flat road between features ``k`` and ``k + 1`` is
``gap k-k+1``; every label is one contiguous stretch of road (:func:`plan_phases`).

Each phase is integrated in the normalised coordinate ``tau in [0, 1]``,
``x = x0 + tau (x1 - x0)``, ``dX/dtau = (x1 - x0)/v f(X, y(x), ...)``, so the output grid is fixed
in distance and the speed ``v`` is an ordinary parameter (CVODES differentiates with respect to it).
One CasADi function per model and phase structure chains the phase integrators; it is built once,
cached, and fed numbers through its parameters.

Ride comfort (``simulate(..., comfort=True)``; off by default) integrates a *weighted* crossing instead:
the same bus ODE, plus the ISO 2631-1 weightings Wk and Wf (:mod:`busopt.weighting`, exact ISO 8041-1
transfer functions, 8 states each) driven by the acceleration of each axle point, plus the running
integrals of the acceleration products that every comfort metric needs. A seat's acceleration is the
linear interpolation of the two axle points (rigid body), and the filters are linear, so the weighted
acceleration of *any* seat is the same interpolation of the two weighted axle accelerations, and its
integrals ``int a_w^2``, ``int a_w^4`` are fixed combinations of 3 and 5 axle integrals: 32 filter states
and 14 integrals serve every seat, however many are asked for. See :func:`weighted_crossing_function`.
It runs on BDF (the Wk 100 Hz poles make it mildly stiff) and costs about 3-4x the plain crossing;
its motion agrees with the plain (Adams) one to ~1e-6 of the peak at the same tolerances
(``tests/test_comfort.py``); its a_w agrees with the exact expm solution to 1e-7..1e-6 of the
peak (``benchmarks/bench_comfort.py``).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import interrupt
from .bus import Bus, ParameterError
from .models import MODELS
from .models.common import PARAMETER_FIELDS, ModelParameters, RoadInput, parameter_vector
from .road import FLAT, Route, Segment, as_route
from .validation import check_on_body
from .validity import check_speed, response_warnings, road_warnings
from .weighting import weighting_state_space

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
    "seat_name",
]

# Rows of the per-sample output matrix of a crossing function.
_ROWS = (
    "z_front", "z_rear", "dz_front", "dz_rear", "ddz_front", "ddz_rear",
    "jerk_front", "jerk_rear", "y_front", "y_rear", "dy_front", "dy_rear",
)
#: Row of each output quantity in the matrix a crossing function returns.
OUTPUT_ROW = {name: i for i, name in enumerate(_ROWS)}

# Extra rows of the weighted crossing: Wk-weighted acceleration and its rate, Wf-weighted acceleration.
_WEIGHTED_ROWS = _ROWS + ("aw_front", "aw_rear", "daw_front", "daw_rear", "awf_front", "awf_rear")
_WROW = {name: i for i, name in enumerate(_WEIGHTED_ROWS)}

#: The running integrals of the weighted crossing, from the start of the crossing [SI units of the
#: integrand times s]. ``f``/``r`` are the front/rear axle points; ``a`` unweighted, ``aw`` Wk-weighted,
#: ``awf`` Wf-weighted acceleration. ``aw4_31`` is ``int aw_f^3 aw_r dt``, and so on.
INTEGRAL_NAMES = (
    "a2_ff", "a2_fr", "a2_rr",
    "aw2_ff", "aw2_fr", "aw2_rr",
    "aw4_40", "aw4_31", "aw4_22", "aw4_13", "aw4_04",
    "awf2_ff", "awf2_fr", "awf2_rr",
)

#: Most output samples one crossing may have. A sample of the weighted crossing holds 82 numbers
#: in CasADi (its 50 states, 18 outputs, 14 integrals) and the result, the summary, the CSV and the
#: figures hold about as many again: ``busopt simulate`` peaked at 2.8 GB and took 105 s for one
#: speed at 1,000,000 samples (200,000: 0.7 GB, 45 s), measured. Beyond it CVODES' output grid
#: does not fit in memory (``tail = 1e7`` m: 2e8 samples, ``std::bad_alloc`` after 41 s).
MAX_SAMPLES_PER_CROSSING = 1_000_000

# CVODES carries the filter states as w / _FILTER_SCALE and the integrals as I / _INTEGRAL_SCALE.
# With a scalar absolute tolerance this gives them their own: abstol * scale in their units (1e-8
# m/s^2 and 1e-8 at the default abstol), while the relative tolerance stays the same. Without the
# scaling the small states of the 100 Hz and 12.5 Hz stages (z2 = z1'/omega, ~1e-3 of the
# acceleration) are held to 1e-12 m/s^2 and the crossing takes twice the steps (measured).
_FILTER_SCALE = 1e4
_INTEGRAL_SCALE = 1e4


#: Allowed range (low, high, unit) of every numeric :class:`SolverOptions` field.
SOLVER_RANGES = {
    "reltol": (1e-14, 1e-3, ""),
    "abstol": (1e-16, 1e-5, ""),  # in the states' units, m and m/s
    "sample_spacing": (1e-3, math.inf, "m"),  # a long spacing leaves min_samples per phase
    "min_samples": (3, 100_000, ""),
}


@dataclass(frozen=True)
class SolverOptions:
    """Integrator and output-grid settings, each checked against :data:`SOLVER_RANGES`.

    Parameters
    ----------
    reltol, abstol : float
        CVODES relative and absolute tolerances (absolute in the state's units, m and m/s).
        reltol in [1e-14, 1e-3], abstol in [1e-16, 1e-5]: outside them the results are wrong
        without any warning (paper bus, 8 m/s, front-axle peak 2.425 m/s^2 at the defaults:
        reltol 1e-3 gives 2.445 (+0.8 %), 1e-2 gives 2.546; abstol 1e-5 gives 2.438 (+0.5 %),
        1e-3 gives 2.140), or below the floor of double precision.
    sample_spacing : float
        Largest distance between output samples [m] of front-wheel travel, at least 0.001 m
        (1 mm already takes 7x the time of the default). No upper limit: the peaks are refined
        between samples (1 m moved them by 2e-5 relative) and ``min_samples`` still holds.
    min_samples : int
        Fewest output samples per phase (end points included), in [3, 100 000].
    method : {"adams", "bdf"}
        CVODES multistep method of the unweighted crossing: Adams (default) suits the smooth,
        lightly damped bus dynamics and takes about half the time of BDF at the same tolerance.
        The weighted (comfort) crossing always uses BDF: the 100 Hz pole pair of Wk
        (time constant 2.25 ms) limits Adams to steps of a few ms by stability, and Adams took
        1.3-2.1x the time of BDF on the weighted crossing (paper section, 4 and 8 m/s, measured).
    """

    reltol: float = 1e-10
    abstol: float = 1e-12
    sample_spacing: float = 0.05
    min_samples: int = 41
    method: str = "adams"

    def __post_init__(self):
        for name, (low, high, unit) in SOLVER_RANGES.items():
            value = getattr(self, name)
            whole = name == "min_samples"
            kind = (int,) if whole else (int, float)
            if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value):
                what = "a whole number" if whole else f"a number{' in ' + unit if unit else ''}"
                raise ParameterError(f"run.{name} must be {what}, got {value!r}")
            if not low <= value <= high:
                raise ParameterError(
                    f"run.{name} = {value!r}{' ' + unit if unit else ''} is outside the allowed range [{low:g}, {high:g}]"
                )
        if self.method not in ("adams", "bdf"):
            raise ParameterError(f"run.method = {self.method!r}; allowed values are adams, bdf")

    def loosened(self, reltol: float) -> "SolverOptions":
        """These options with ``reltol`` and ``abstol = reltol / 100`` at least as loose as given
        (a run whose own tolerances are looser keeps them); the output grid is unchanged."""
        return dataclasses.replace(self, reltol=max(self.reltol, reltol), abstol=max(self.abstol, reltol * 1e-2))

    @property
    def integrator_key(self) -> tuple:
        """What the compiled integrators depend on (the output grid aside)."""
        return (self.reltol, self.abstol, self.method)

    @property
    def weighted_integrator_key(self) -> tuple:
        """The same for the weighted crossing (always BDF, see ``method``)."""
        return (self.reltol, self.abstol, "bdf")


@dataclass(frozen=True)
class Phase:
    """A stretch of the crossing ``[x_start, x_end]`` [m] with smooth road under both wheels."""

    label: str
    x_start: float
    x_end: float
    front: Segment | None
    rear: Segment | None
    n_samples: int


def _feature_condition(x_mid: float, extent: tuple[float, float], wheelbase: float) -> str | None:
    """The paper's road condition of one feature at a phase midpoint, or None if not involved."""
    start, end = extent
    front_on = start < x_mid < end
    rear_on = start < x_mid - wheelbase < end
    if front_on and rear_on:
        return "II"
    if front_on:
        return "I"
    if rear_on:
        return "III"
    if end <= x_mid and x_mid - wheelbase <= start:
        return "between"
    return None


def plan_phases(route: Route, wheelbase: float, tail: float, options: SolverOptions = SolverOptions()) -> list[Phase]:
    """Split a crossing into phases at every segment boundary under either wheel.

    Labels are the paper's road conditions (``I``, ``II``, ``III``, ``between``) of the feature
    involved, and ``tail`` after the rear wheel has left the last feature. With several features
    each condition is prefixed by the feature's number (``1:III+2:I``), and flat road with no
    feature under or between the wheels, after feature ``k`` and before ``k + 1``, is ``gap k-k+1``
    (``gap 1-2``). Every label denotes one contiguous stretch ``[x_a, x_b]`` of the crossing (one
    or more consecutive phases): feature ``k`` is involved on ``[start_k, end_k + L]`` and each of
    its conditions on one interval of it, so the set where a label holds is an intersection of
    intervals; only "no feature involved" has several pieces, and those are told apart by number.
    """
    if not (math.isfinite(tail) and tail >= 0):
        raise ParameterError(f"run.tail = {tail!r} m must be >= 0")
    route = as_route(route)
    segments = route.segments()
    end = route.end + wheelbase + tail
    cuts = {route.start, end}
    for seg in segments:
        for edge in (seg.start, seg.end):
            cuts.update((edge, edge + wheelbase))
    cuts = sorted(c for c in cuts if route.start <= c <= end)
    # Merge cuts closer than a micrometre (coincident edges up to rounding).
    merged = [cuts[0]]
    for c in cuts[1:]:
        if c - merged[-1] > 1e-9:
            merged.append(c)
    extents = route.feature_extents()
    several = len(extents) > 1
    phases = []
    for x0, x1 in zip(merged, merged[1:]):
        mid = 0.5 * (x0 + x1)
        conditions = []
        for number, extent in enumerate(extents, start=1):
            cond = _feature_condition(mid, extent, wheelbase)
            if cond is not None:
                conditions.append(f"{number}:{cond}" if several else cond)
        if conditions:
            label = "+".join(conditions)
        elif x0 >= route.end + wheelbase - 1e-9:
            label = "tail"
        else:
            # Every feature that starts before this gap has been left by both wheels.
            behind = sum(1 for start, _ in extents if start < mid)
            label = f"gap {behind}-{behind + 1}"
        n = max(options.min_samples, math.ceil((x1 - x0) / options.sample_spacing) + 1)
        phases.append(Phase(label, x0, x1, route.segment_at(mid), route.segment_at(mid - wheelbase), n))
    check_crossing_size(phases, route, tail, options)
    return phases


def check_crossing_size(phases: list[Phase], route: Route, tail: float, options: SolverOptions) -> None:
    """Refuse, before anything is built, a crossing of more than :data:`MAX_SAMPLES_PER_CROSSING`
    output samples (one line naming the keys that set the number)."""
    n = sum(p.n_samples for p in phases)
    if n <= MAX_SAMPLES_PER_CROSSING:
        return
    length = phases[-1].x_end - phases[0].x_start
    raise ParameterError(
        f"a crossing of {length:.4g} m (road {route.end - route.start:.4g} m + wheelbase + run.tail = {tail:g} m) "
        f"at run.sample_spacing = {options.sample_spacing:g} m (run.min_samples = {options.min_samples} per phase) "
        f"has {n:.3g} output samples; at most {MAX_SAMPLES_PER_CROSSING:,} fit (about 3 GB): "
        "shorten run.tail or raise run.sample_spacing"
    )


# -- building the CasADi functions (once per structure) ----------------------------------------------


def _road_input(shape, start, theta, xw, behind, speed) -> tuple:
    """Height and time derivatives [m, m/s, m/s^2] of a segment under a wheel ``behind`` [m]
    behind the front-wheel position ``xw`` (a symbol)."""
    y = shape.height(xw - behind - start, theta)
    dydx = ca.jacobian(y, xw)
    d2ydx2 = ca.jacobian(dydx, xw)
    return y, speed * dydx, speed**2 * d2ydx2


class _PhaseModel:
    """The symbolic equations of one phase structure, shared by the plain and weighted phases.

    ``p = [bus (8), v, x0, x1, front start, front theta, rear start, rear theta]``; ``tau`` is the
    normalised coordinate, ``length / speed`` the phase duration that turns ``d/dt`` into ``d/dtau``.
    """

    def __init__(self, model_name: str, front_shape, rear_shape):
        model = MODELS[model_name]
        self.nx = len(model.state_names)
        n_bus = len(PARAMETER_FIELDS)
        self.npar = n_bus + 5 + front_shape.n_params + rear_shape.n_params
        # A spline profile only evaluates on MX; closed-form shapes are faster on SX.
        sym = ca.MX if "profile" in front_shape.key + rear_shape.key else ca.SX
        self.sym = sym

        X, tau, P = sym.sym("X", self.nx), sym.sym("tau"), sym.sym("p", self.npar)
        bus = ModelParameters.from_vector(P[:n_bus])
        speed, x0, x1 = P[n_bus], P[n_bus + 1], P[n_bus + 2]
        i = n_bus + 3
        front_start, front_theta = P[i], P[i + 1 : i + 1 + front_shape.n_params]
        i += 1 + front_shape.n_params
        rear_start, rear_theta = P[i], P[i + 1 : i + 1 + rear_shape.n_params]

        # Road inputs are written as functions of the front-wheel position ``xw`` so that their
        # derivatives (and the jerk of the outputs) come out of CasADi's differentiation.
        xw = sym.sym("xw")
        y_f, dy_f, ddy_f = _road_input(front_shape, front_start, front_theta, xw, 0, speed)
        y_r, dy_r, ddy_r = _road_input(rear_shape, rear_start, rear_theta, xw, bus.b + bus.c, speed)
        road = RoadInput(y_f, dy_f, ddy_f, y_r, dy_r, ddy_r)
        dXdt, motion = model.equations(X, road, bus)
        body = motion.vertcat()
        jerk = ca.jtimes(body[4:6], X, dXdt) + speed * ca.jacobian(body[4:6], xw)

        self.X, self.tau, self.P, self.xw, self.speed = X, tau, P, xw, speed
        self.dXdt = dXdt
        self.accelerations = (motion.ddz_front, motion.ddz_rear)
        self.outputs = ca.vertcat(body, jerk, y_f, y_r, dy_f, dy_r)
        self.length = x1 - x0
        self._at = x0 + tau * self.length

    def at_tau(self, expr):
        """``expr`` with the front-wheel position written in terms of ``tau``."""
        return ca.substitute(expr, self.xw, self._at)

    @staticmethod
    def options(integrator_key: tuple) -> dict:
        reltol, abstol, method = integrator_key
        return {"reltol": reltol, "abstol": abstol, "linear_multistep_method": method, "max_num_steps": 200_000}


@functools.lru_cache(maxsize=None)
def _phase_function(model_name: str, front_shape, rear_shape, n_samples: int, integrator_key: tuple):
    """CVODES over one phase, mapped outputs on ``n_samples`` points: (X0, p) -> (X_end, Y).

    ``p = [bus (8), v, x0, x1, front start, front theta, rear start, rear theta]``.
    """
    m = _PhaseModel(model_name, front_shape, rear_shape)
    dae = {"x": m.X, "t": m.tau, "p": m.P, "ode": m.at_tau(m.dXdt) * m.length / m.speed}
    grid = np.linspace(0.0, 1.0, n_samples)
    integrator = ca.integrator(f"{model_name}_phase", "cvodes", dae, 0.0, grid, m.options(integrator_key))
    output_fn = ca.Function("outputs", [m.X, m.tau, m.P], [m.at_tau(m.outputs)])

    X0, Pm = ca.MX.sym("X0", m.nx), ca.MX.sym("p", m.npar)
    Xg = integrator(x0=X0, p=Pm)["xf"]
    Y = output_fn.map(n_samples)(Xg, ca.DM(grid).T, ca.repmat(Pm, 1, n_samples))
    return ca.Function("phase", [X0, Pm], [Xg[:, -1], Y], ["x0", "p"], ["xf", "y"])


def _weighting_blocks():
    """Wk and Wf state-space matrices (numpy), from :mod:`busopt.weighting`."""
    return {name: weighting_state_space(name) for name in ("Wk", "Wf")}


#: Number of filter states of the weighted crossing: Wk and Wf (8 each) at both axle points.
N_FILTER_STATES = 32


@functools.lru_cache(maxsize=None)
def _weighted_phase_function(model_name: str, front_shape, rear_shape, n_samples: int, integrator_key: tuple):
    """The weighted phase: bus, 32 filter states and 14 running integrals, (S0, p) -> (S_end, Y, I).

    State ``S = [bus state; Wk front; Wk rear; Wf front; Wf rear; integrals]``, the filter states
    divided by ``_FILTER_SCALE`` and the integrals by ``_INTEGRAL_SCALE``. The integrals are ODE states
    rather than CVODES quadratures: one right-hand side per step instead of two, measured ~15 %
    faster, with the same derivatives against central differences (``tests/test_comfort*.py``).
    ``Y`` has the rows of ``_WEIGHTED_ROWS``, ``I`` the running integrals (``INTEGRAL_NAMES``) from
    the start of the crossing, both on the ``n_samples`` points of the phase.
    """
    m = _PhaseModel(model_name, front_shape, rear_shape)
    sym = m.sym
    blocks = _weighting_blocks()
    W = sym.sym("w", N_FILTER_STATES)
    I = sym.sym("I", len(INTEGRAL_NAMES))  # noqa: E741
    a_front, a_rear = m.accelerations

    # Filter states in physical units [m/s^2], their time derivatives and outputs.
    dW, outs, drates = [], {}, {}
    k = 0
    for name in ("Wk", "Wf"):
        A, B, C, _ = (ca.DM(M) for M in blocks[name])
        for side, a in (("front", a_front), ("rear", a_rear)):
            w = _FILTER_SCALE * W[k : k + 8]
            dwdt = ca.mtimes(A, w) + B * a
            dW.append(dwdt / _FILTER_SCALE)
            outs[name, side] = ca.mtimes(C, w)
            drates[name, side] = ca.mtimes(C, dwdt)
            k += 8
    p, q = outs["Wk", "front"], outs["Wk", "rear"]
    s_f, s_r = outs["Wf", "front"], outs["Wf", "rear"]
    integrands = ca.vertcat(
        a_front * a_front, a_front * a_rear, a_rear * a_rear,
        p * p, p * q, q * q,
        p**4, p**3 * q, p**2 * q**2, p * q**3, q**4,
        s_f * s_f, s_f * s_r, s_r * s_r,
    )
    S = ca.vertcat(m.X, W, I)
    rhs = ca.vertcat(m.dXdt, *dW, integrands / _INTEGRAL_SCALE)
    dae = {"x": S, "t": m.tau, "p": m.P, "ode": m.at_tau(rhs) * m.length / m.speed}
    grid = np.linspace(0.0, 1.0, n_samples)
    integrator = ca.integrator(f"{model_name}_weighted_phase", "cvodes", dae, 0.0, grid, m.options(integrator_key))
    outputs = ca.vertcat(m.outputs, p, q, drates["Wk", "front"], drates["Wk", "rear"], s_f, s_r)
    output_fn = ca.Function("outputs", [S, m.tau, m.P], [m.at_tau(outputs)])

    ns = S.numel()
    S0, Pm = ca.MX.sym("S0", ns), ca.MX.sym("p", m.npar)
    Sg = integrator(x0=S0, p=Pm)["xf"]
    Y = output_fn.map(n_samples)(Sg, ca.DM(grid).T, ca.repmat(Pm, 1, n_samples))
    integrals = _INTEGRAL_SCALE * Sg[ns - len(INTEGRAL_NAMES) :, :]
    return ca.Function("weighted_phase", [S0, Pm], [Sg[:, -1], Y, integrals], ["x0", "p"], ["xf", "y", "integrals"])


def _phase_tail_vector(phase: Phase) -> list[float]:
    """The road part of a phase's parameter vector: x0, x1, then start and theta per wheel."""
    vec = [phase.x_start, phase.x_end]
    for seg in (phase.front, phase.rear):
        vec += [0.0] if seg is None else [seg.start, *seg.theta]
    return vec


def _shape(seg: Segment | None):
    return FLAT if seg is None else seg.shape


@functools.lru_cache(maxsize=None)
def crossing_function(model_name: str, structure: tuple, integrator_key: tuple) -> ca.Function:
    """All phases chained: ``(bus[8], v, road vector) -> Y`` (12 x total samples).

    ``structure`` is a tuple of ``(front shape, rear shape, n_samples)`` per phase. Built once and
    cached; differentiable with respect to every input through the CVODES sensitivities.
    """
    nx = len(MODELS[model_name].state_names)
    bus = ca.MX.sym("bus", len(PARAMETER_FIELDS))
    speed = ca.MX.sym("v")
    n_road = sum(4 + front.n_params + rear.n_params for front, rear, _ in structure)
    road = ca.MX.sym("road", n_road)
    state = ca.MX.zeros(nx)
    blocks, i = [], 0
    for front, rear, n in structure:
        fn = _phase_function(model_name, front, rear, n, integrator_key)
        k = 4 + front.n_params + rear.n_params
        state, Y = fn(state, ca.vertcat(bus, speed, road[i : i + k]))
        blocks.append(Y)
        i += k
    # Dense output, so that :func:`_evaluate` can let CasADi write straight into a numpy array.
    return ca.Function("crossing", [bus, speed, road], [ca.densify(ca.horzcat(*blocks))], ["bus", "v", "road"], ["y"])


@functools.lru_cache(maxsize=None)
def weighted_crossing_function(model_name: str, structure: tuple, integrator_key: tuple) -> ca.Function:
    """All weighted phases chained: ``(bus[8], v, road vector) -> (Y, I)``.

    ``Y`` (18 x total samples) has the rows of the plain crossing followed by the Wk-weighted
    acceleration of the front and rear axle points, its rate, and the Wf-weighted acceleration of
    both; ``I`` (14 x total samples) the running integrals :data:`INTEGRAL_NAMES` from the start
    of the crossing. Filter states start at rest and are carried across phases with the bus
    state. Built once per structure and cached; differentiable with respect to every input.
    Use :func:`seat_integrals` to turn the columns of ``I`` into a seat's integrals.
    """
    n_states = len(MODELS[model_name].state_names) + N_FILTER_STATES + len(INTEGRAL_NAMES)
    bus = ca.MX.sym("bus", len(PARAMETER_FIELDS))
    speed = ca.MX.sym("v")
    n_road = sum(4 + front.n_params + rear.n_params for front, rear, _ in structure)
    road = ca.MX.sym("road", n_road)
    state = ca.MX.zeros(n_states)
    blocks, integrals, i = [], [], 0
    for front, rear, n in structure:
        fn = _weighted_phase_function(model_name, front, rear, n, integrator_key)
        k = 4 + front.n_params + rear.n_params
        state, Y, I = fn(state, ca.vertcat(bus, speed, road[i : i + k]))  # noqa: E741
        blocks.append(Y)
        integrals.append(I)
        i += k
    return ca.Function(
        "weighted_crossing",
        [bus, speed, road],
        [ca.densify(ca.horzcat(*blocks)), ca.densify(ca.horzcat(*integrals))],
        ["bus", "v", "road"],
        ["y", "integrals"],
    )


def seat_integrals(integrals, w) -> dict:
    """The running integrals of one body point from the axle integrals.

    Parameters
    ----------
    integrals : mapping of str to array (or CasADi expression)
        The axle integrals by :data:`INTEGRAL_NAMES`.
    w : float (or CasADi expression)
        ``x_seat / L``: 0 at the front axle, 1 at the rear axle (a rigid body's point moves as
        ``(1 - w) front + w rear``).

    Returns
    -------
    dict
        ``a2``, ``aw2``, ``aw4``, ``awf2``: the running ``int a^2``, ``int a_w^2``, ``int a_w^4``
        and ``int a_wf^2`` of the point (binomial expansion of the interpolation; exact).
    """
    u = 1 - w
    g = integrals
    return {
        "a2": u * u * g["a2_ff"] + 2 * u * w * g["a2_fr"] + w * w * g["a2_rr"],
        "aw2": u * u * g["aw2_ff"] + 2 * u * w * g["aw2_fr"] + w * w * g["aw2_rr"],
        "aw4": u**4 * g["aw4_40"] + 4 * u**3 * w * g["aw4_31"] + 6 * u**2 * w**2 * g["aw4_22"]
        + 4 * u * w**3 * g["aw4_13"] + w**4 * g["aw4_04"],
        "awf2": u * u * g["awf2_ff"] + 2 * u * w * g["awf2_fr"] + w * w * g["awf2_rr"],
    }


def crossing_inputs(phases: list[Phase]) -> tuple[tuple, np.ndarray]:
    """The cache key and road vector of a planned crossing."""
    structure = tuple((_shape(p.front), _shape(p.rear), p.n_samples) for p in phases)
    road = np.concatenate([_phase_tail_vector(p) for p in phases])
    return structure, road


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


def hermite_peak(t: np.ndarray, f: np.ndarray, df: np.ndarray, runs: list[slice]):
    """Max |f| of the cubic Hermite interpolant of (f, f') between samples, phase by phase.

    The cubic through the values and slopes at both ends of each interval has an interpolation
    error of O(dt^4 f''''/384), so its maximum approaches the continuous peak far faster than
    the sampled maximum does (which converges only as O(dt^2)).

    Parameters
    ----------
    t : ndarray, (..., N)
        Sample times [s], broadcast against ``f`` (one grid, or one per row).
    f, df : ndarray, (..., N)
        Values and their time derivatives; leading axes are independent series.
    runs : list of slice
        The samples to consider, as runs that each lie inside one integration phase.

    Returns
    -------
    float, or ndarray of shape ``f.shape[:-1]``
    """
    f, df = np.asarray(f, dtype=float), np.asarray(df, dtype=float)
    t = np.broadcast_to(np.asarray(t, dtype=float), f.shape)
    best = np.zeros(f.shape[:-1])
    for run in runs:
        tt, ff, dd = t[..., run], f[..., run], df[..., run]
        best = np.maximum(best, np.max(np.abs(ff), axis=-1))
        if tt.shape[-1] < 2:
            continue
        h = np.diff(tt, axis=-1)
        f0, f1, m0, m1 = ff[..., :-1], ff[..., 1:], dd[..., :-1] * h, dd[..., 1:] * h
        a = 2 * (f0 - f1) + m0 + m1
        b = 3 * (f1 - f0) - 2 * m0 - m1
        c = m0
        # Stationary points of a s^3 + b s^2 + c s + f0 on (0, 1): 3a s^2 + 2b s + c = 0.
        root = np.sqrt(np.maximum(b * b - 3 * a * c, 0.0))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            quad = np.abs(a) > 1e-14 * (np.abs(b) + np.abs(c) + 1e-300)
            for s in ((-b + root) / (3 * a), (-b - root) / (3 * a)):
                s = np.where(quad, s, -c / (2 * b))
                ok = np.isfinite(s) & (s > 0) & (s < 1)
                if ok.any():
                    val = np.where(ok, ((a * s + b) * s + c) * s + f0, 0.0)
                    best = np.maximum(best, np.max(np.abs(val), axis=-1))
    return float(best) if best.ndim == 0 else best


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

    def point_at(self, x_seat: float) -> PointSeries:
        """The motion of any body point ``x_seat`` [m behind the front axle], from the axle points.

        A rigid body's point moves as ``(1 - w) front + w rear`` with ``w = x_seat / L``; its
        weighted accelerations are the same interpolation (the filters are linear) and its
        integrals the binomial combinations of the axle integrals (:func:`seat_integrals`).
        """
        front, rear = self.points["front_axle"], self.points["rear_axle"]
        w = float(x_seat) / self.wheelbase
        mix = lambda a, b: None if a is None else (1 - w) * a + w * b  # noqa: E731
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
            comfort = comfort_metrics_by_window(self, name, self.windows, criterion) if self.has_comfort else {}
            for window in self.windows:
                peaks = {
                    "peak_acceleration": self.peak(name, "acceleration", window),
                    "peak_displacement": self.peak(name, "displacement", window),
                }
                if series.deflection is not None:
                    peaks["peak_deflection"] = self.peak(name, "deflection", window)
                if comfort:
                    peaks.update({k: comfort[window][k] for k in METRIC_KEYS})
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


@functools.lru_cache(maxsize=64)
def _sample_grid(phases: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read-only ``x``, phase label and phase index of every sample, shared by all speeds."""
    x = np.concatenate([np.linspace(x0, x1, n) for _, x0, x1, n in phases])
    label = np.concatenate([np.full(n, name) for name, _, _, n in phases])
    index = np.concatenate([np.full(n, k) for k, (_, _, _, n) in enumerate(phases)])
    for array in (x, label, index):
        array.setflags(write=False)
    return x, label, index


def _evaluate(fn: ca.Function, *args) -> list[np.ndarray]:
    """Call ``fn`` on numbers, its dense outputs written in place into numpy arrays.

    Avoids building CasADi DMs and converting them element by element (~0.5 ms per crossing).
    """
    buffer, run = fn.buffer()
    keep = [np.ascontiguousarray(a, dtype=float).ravel(order="F") for a in args]
    for i, arg in enumerate(keep):
        buffer.set_arg(i, memoryview(arg))
    # CasADi stores column-major: an (n_rows, n_cols) output is a C-ordered (n_cols, n_rows) array.
    outs = [np.empty(fn.size_out(i)[::-1]) for i in range(fn.n_out())]
    for i, out in enumerate(outs):
        buffer.set_res(i, memoryview(out))
    run()
    interrupt.check()  # CasADi turns a Ctrl-C inside CVODES into a failed evaluation
    return [out.T for out in outs]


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
    if model not in MODELS:
        raise ParameterError(f"unknown model {model!r}; allowed values are {', '.join(sorted(MODELS))}")
    speed = check_speed(speed, "speed")
    route = as_route(route)
    if model == "paper" and (bus.c_front or bus.c_rear):
        raise ParameterError(
            "model 'paper' has no dampers: set bus.c_front = bus.c_rear = 0 or use model 'halfcar'"
        )
    check_on_body(seats, bus.body_range)
    L = bus.wheelbase
    phases = plan_phases(route, L, tail, options)
    structure, road_vec = crossing_inputs(phases)
    integrals = {}
    try:
        if comfort:
            fn = weighted_crossing_function(model, structure, options.weighted_integrator_key)
            Y, I = _evaluate(fn, parameter_vector(bus), speed, road_vec)  # noqa: E741
            integrals = {name: I[k] for k, name in enumerate(INTEGRAL_NAMES)}
        else:
            fn = crossing_function(model, structure, options.integrator_key)
            (Y,) = _evaluate(fn, parameter_vector(bus), speed, road_vec)
    except RuntimeError as err:
        raise RuntimeError(f"CVODES failed on the crossing at {speed:g} m/s: {str(err).splitlines()[-1]}") from None
    row = lambda name: Y[_WROW[name]]  # noqa: E731
    weighted = lambda name: Y[_WROW[name]] if comfort else None  # noqa: E731

    x, phase, phase_index = _sample_grid(tuple((p.label, p.x_start, p.x_end, p.n_samples) for p in phases))

    def axle(which: str, x_seat: float, pair: str) -> PointSeries:
        z, dz = row(f"z_{which}"), row(f"dz_{which}")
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
            deflection=z - row(f"y_{which}"),
            deflection_rate=dz - row(f"dy_{which}"),
            weighted_acceleration=weighted(f"aw_{which}"),
            weighted_jerk=weighted(f"daw_{which}"),
            sickness_acceleration=weighted(f"awf_{which}"),
            **extra,
        )

    front, rear = axle("front", 0.0, "ff"), axle("rear", L, "rr")
    result = SimulationResult(
        model=model,
        speed=float(speed),
        wheelbase=L,
        x=x,
        t=(x - route.start) / speed,
        phase=phase,
        phase_index=phase_index,
        road_front=row("y_front"),
        road_rear=row("y_rear"),
        pitch=(front.displacement - rear.displacement) / L,
        pitch_rate=(front.velocity - rear.velocity) / L,
        points={"front_axle": front, "rear_axle": rear},
        integrals=integrals,
    )
    for pos in seats:
        result.points[seat_name(pos)] = result.point_at(pos)
    return dataclasses.replace(result, warnings=road_warnings(route) + response_warnings(result))
