"""The crossing engine: CasADi functions of a planned crossing, built once, and their evaluation.

Each phase (:mod:`busopt.phases`) is integrated in the normalised coordinate ``tau in [0, 1]``,
``x = x0 + tau (x1 - x0)``, ``dX/dtau = (x1 - x0)/v f(X, y(x), ...)``, so the output grid is fixed
in distance and the speed ``v`` is an ordinary parameter (CVODES differentiates with respect to it).
One CasADi function per model and phase structure chains the phase integrators; it is built once,
cached, and fed numbers through its parameters: ``(bus, v, road) -> Y`` with ``bus`` the model's
parameter vector (:func:`busopt.models.common.pack`, by name), ``road`` from
:func:`busopt.phases.crossing_inputs`. Everything model-specific comes from the model module.

Ride comfort integrates a *weighted* crossing instead: the same bus ODE, plus the ISO 2631-1
weightings Wk and Wf (:mod:`busopt.weighting`, exact ISO 8041-1 transfer functions, 8 states each)
driven by the acceleration of each axle point, plus the running integrals of the acceleration
products that every comfort metric needs. A seat's acceleration is the linear interpolation of the
two axle points (rigid body), and the filters are linear, so the weighted acceleration of *any* seat
is the same interpolation of the two weighted axle accelerations, and its integrals ``int a_w^2``,
``int a_w^4`` are fixed combinations of 3 and 5 axle integrals: 32 filter states and 14 integrals
serve every seat, however many are asked for. See :func:`weighted_crossing_function`. It runs on BDF
(the Wk 100 Hz poles make it mildly stiff) and costs about 3-4x the plain crossing.

Batches of crossings (many buses and speeds on one road, thread-mapped, in chunks) are
:class:`busopt.batch.Crossing`.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from . import interrupt
from .models import get_model
from .models.common import RoadInput, deflection, model_equations, output_rows, rate_name, unpack, wheelbase
from .weighting import weighting_state_space

__all__ = [
    "OUTPUT_ROW",
    "WEIGHTED_OUTPUT_ROW",
    "INTEGRAL_NAMES",
    "N_FILTER_STATES",
    "model_output_row",
    "suspension_deflection_rows",
    "tyre_load_rows",
    "crossing_function",
    "phase_equations",
    "phase_model",
    "weighted_crossing_function",
    "crossing_comfort_function",
    "seat_comfort",
    "seat_integrals",
    "evaluate",
]

_ROWS = (
    "z_front", "z_rear", "dz_front", "dz_rear", "ddz_front", "ddz_rear",
    "jerk_front", "jerk_rear", "y_front", "y_rear", "dy_front", "dy_rear",
)
#: Row of each output quantity in the matrix a crossing function returns.
OUTPUT_ROW = {name: i for i, name in enumerate(_ROWS)}

# Extra rows of the weighted crossing: Wk-weighted acceleration and its rate, Wf-weighted acceleration.
_WEIGHTED_ROWS = _ROWS + ("aw_front", "aw_rear", "daw_front", "daw_rear", "awf_front", "awf_rear")
#: Row of each output quantity in the matrix a weighted crossing function returns.
WEIGHTED_OUTPUT_ROW = {name: i for i, name in enumerate(_WEIGHTED_ROWS)}



@functools.lru_cache(maxsize=None)
def model_output_row(model_name: str, weighted: bool = False) -> dict:
    """Row of each model-supplied output (and its ``_rate``) in a crossing's matrix.

    A model's :func:`~busopt.models.common.output_rows` follow the engine's own rows
    (:data:`OUTPUT_ROW`, or :data:`WEIGHTED_OUTPUT_ROW` for the weighted crossing): first the
    rows, then their time derivatives in the same order. Empty for a model without rows.
    """
    names = output_rows(get_model(model_name))
    first = len(_WEIGHTED_ROWS if weighted else _ROWS)
    every = names + tuple(rate_name(name) for name in names)
    return {name: first + i for i, name in enumerate(every)}


def suspension_deflection_rows(model_name: str, row) -> tuple:
    """The suspension deflection [m] at an axle and its rate [m/s] from a plain crossing's rows.

    ``row(name)`` returns the row called ``name`` (a numpy array or CasADi expression; the names of
    :data:`OUTPUT_ROW` and :func:`model_output_row`); ``axle`` is bound by the caller through the
    names: this returns a function ``axle -> (deflection, rate)``. A model's own
    ``deflection_AXLE`` rows (body over wheel, ``halfcar4``) win over ``z - y`` (body over road).
    """
    rows = model_output_row(model_name)

    def at(axle: str) -> tuple:
        if f"deflection_{axle}" in rows:
            return row(f"deflection_{axle}"), row(rate_name(f"deflection_{axle}"))
        return deflection(row(f"z_{axle}"), row(f"y_{axle}")), deflection(row(f"dz_{axle}"), row(f"dy_{axle}"))

    return at


def tyre_load_rows(row) -> tuple:
    """The dynamic tyre load as a fraction of the static load, ``(demand - F0) / F0``, at an axle
    and its rate [1/s], from a crossing's rows (a model with tyres, :func:`model_output_row`).

    ``row(name)`` returns the row called ``name`` (numpy or CasADi, as for
    :func:`suspension_deflection_rows`); returns a function ``axle -> (fraction, rate)``. It reads
    the unclipped contact demand ``F0 + k_t (y - z_u) + c_t (y' - z_u')``: the contact force
    whenever the wheel touches the road, and smooth where the clipped force has a kink.
    """

    def at(axle: str) -> tuple:
        static = row(f"static_tyre_load_{axle}")  # constant in time: its rate is zero
        return (row(f"contact_demand_{axle}") - static) / static, row(rate_name(f"contact_demand_{axle}")) / static

    return at


#: The running integrals of the weighted crossing, from the start of the crossing [SI units of the
#: integrand times s]. ``f``/``r`` are the front/rear axle points; ``a`` unweighted, ``aw`` Wk-weighted,
#: ``awf`` Wf-weighted acceleration. ``aw4_31`` is ``int aw_f^3 aw_r dt``, and so on.
INTEGRAL_NAMES = (
    "a2_ff", "a2_fr", "a2_rr",
    "aw2_ff", "aw2_fr", "aw2_rr",
    "aw4_40", "aw4_31", "aw4_22", "aw4_13", "aw4_04",
    "awf2_ff", "awf2_fr", "awf2_rr",
)

# CVODES carries the filter states as w / _FILTER_SCALE and the integrals as I / _INTEGRAL_SCALE.
# With a scalar absolute tolerance this gives them their own: abstol * scale in their units (1e-8
# m/s^2 and 1e-8 at the default abstol), while the relative tolerance stays the same. Without the
# scaling the small states of the 100 Hz and 12.5 Hz stages (z2 = z1'/omega, ~1e-3 of the
# acceleration) are held to 1e-12 m/s^2 and the crossing takes twice the steps (measured).
_FILTER_SCALE = 1e4
_INTEGRAL_SCALE = 1e4


def _road_input(shape, start, theta, xw, behind, speed) -> tuple:
    """Height and time derivatives [m, m/s, m/s^2] of a segment under a wheel ``behind`` [m]
    behind the front-wheel position ``xw`` (a symbol)."""
    y = shape.height(xw - behind - start, theta)
    dydx = ca.jacobian(y, xw)
    d2ydx2 = ca.jacobian(dydx, xw)
    return y, speed * dydx, speed**2 * d2ydx2


class _PhaseModel:
    """The symbolic equations of one phase structure, shared by the plain and weighted phases.

    ``p = [bus (the model's parameters), v, x0, x1, front start, front theta, rear start, rear
    theta]``; ``tau`` is the normalised coordinate, ``length / speed`` the phase duration that turns
    ``d/dt`` into ``d/dtau``.
    """

    def __init__(self, model_name: str, front_shape, rear_shape):
        model = get_model(model_name)
        self.nx = len(model.states)
        n_bus = len(model.parameters)
        self.npar = n_bus + 5 + front_shape.n_params + rear_shape.n_params
        # A spline profile only evaluates on MX; closed-form shapes are faster on SX.
        sym = ca.MX if "profile" in front_shape.key + rear_shape.key else ca.SX
        self.sym = sym

        X, tau, P = sym.sym("X", self.nx), sym.sym("tau"), sym.sym("p", self.npar)
        bus = unpack(model, P[:n_bus])
        speed, x0, x1 = P[n_bus], P[n_bus + 1], P[n_bus + 2]
        i = n_bus + 3
        front_start, front_theta = P[i], P[i + 1 : i + 1 + front_shape.n_params]
        i += 1 + front_shape.n_params
        rear_start, rear_theta = P[i], P[i + 1 : i + 1 + rear_shape.n_params]

        # Road inputs are written as functions of the front-wheel position ``xw`` so that their
        # derivatives (and the jerk of the outputs) come out of CasADi's differentiation.
        xw = sym.sym("xw")
        y_f, dy_f, ddy_f = _road_input(front_shape, front_start, front_theta, xw, 0, speed)
        y_r, dy_r, ddy_r = _road_input(rear_shape, rear_start, rear_theta, xw, wheelbase(bus), speed)
        road = RoadInput(y_f, dy_f, ddy_f, y_r, dy_r, ddy_r)
        dXdt, motion, rows = model_equations(model, X, road, bus)
        body = motion.vertcat()
        accelerations = ca.vertcat(motion.ddz_front, motion.ddz_rear)
        jerk = ca.jtimes(accelerations, X, dXdt) + speed * ca.jacobian(accelerations, xw)
        # The model's own rows and their time derivatives (for continuous peaks between samples).
        extra = ca.vertcat(*(rows[name] for name in output_rows(model)))
        if extra.numel():
            extra = ca.vertcat(extra, ca.jtimes(extra, X, dXdt) + speed * ca.jacobian(extra, xw))
        self.model_outputs = extra
        self.nonsmooth = bool(getattr(model, "nonsmooth", False))

        self.X, self.tau, self.P, self.xw, self.speed = X, tau, P, xw, speed
        self.dXdt = dXdt
        self.accelerations = (motion.ddz_front, motion.ddz_rear)
        self.outputs = ca.vertcat(body, jerk, y_f, y_r, dy_f, dy_r)
        self.length = x1 - x0
        self._at = x0 + tau * self.length

    def at_tau(self, expr):
        """``expr`` with the front-wheel position written in terms of ``tau``."""
        return ca.substitute(expr, self.xw, self._at)

    def options(self, integrator_key: tuple, n_samples: int) -> dict:
        """CVODES options; a non-smooth model's steps are bounded by one output interval."""
        reltol, abstol, method = integrator_key
        opts = {"reltol": reltol, "abstol": abstol, "linear_multistep_method": method, "max_num_steps": 200_000}
        if self.nonsmooth:
            opts["max_step_size"] = 1.0 / (n_samples - 1)
        return opts


def phase_model(model_name: str, front_shape, rear_shape):
    """The symbolic equations of one phase structure, for integrators derived from them (the
    forward-sensitivity crossing of :mod:`busopt.sensitivity.augmented`): ``X``, ``tau``, ``P``,
    ``dXdt``, ``outputs`` (the rows of :data:`OUTPUT_ROW`), ``at_tau(expr)``, ``length``, ``speed``,
    ``options(integrator_key)``, ``sym``, ``nx``, ``npar``; ``p`` as for the phase function."""
    return _PhaseModel(model_name, front_shape, rear_shape)


@functools.lru_cache(maxsize=None)
def _phase_function(model_name: str, front_shape, rear_shape, n_samples: int, integrator_key: tuple):
    """CVODES over one phase, mapped outputs on ``n_samples`` points: (X0, p) -> (X_end, Y).

    ``p = [bus (the model's parameters), v, x0, x1, front start, front theta, rear start, rear theta]``.
    """
    m = _PhaseModel(model_name, front_shape, rear_shape)
    dae = {"x": m.X, "t": m.tau, "p": m.P, "ode": m.at_tau(m.dXdt) * m.length / m.speed}
    grid = np.linspace(0.0, 1.0, n_samples)
    integrator = ca.integrator(f"{model_name}_phase", "cvodes", dae, 0.0, grid, m.options(integrator_key, n_samples))
    output_fn = ca.Function("outputs", [m.X, m.tau, m.P], [m.at_tau(ca.vertcat(m.outputs, m.model_outputs))])

    X0, Pm = ca.MX.sym("X0", m.nx), ca.MX.sym("p", m.npar)
    Xg = integrator(x0=X0, p=Pm)["xf"]
    Y = output_fn.map(n_samples)(Xg, ca.DM(grid).T, ca.repmat(Pm, 1, n_samples))
    return ca.Function("phase", [X0, Pm], [Xg[:, -1], Y], ["x0", "p"], ["xf", "y"])


def _weighting_blocks():
    """Wk and Wf state-space matrices (numpy), from :mod:`busopt.weighting`."""
    return {name: weighting_state_space(name) for name in ("Wk", "Wf")}


#: Number of filter states of the weighted crossing: Wk and Wf (8 each) at both axle points.
N_FILTER_STATES = 32


def _weighted_equations(m: _PhaseModel) -> tuple:
    """The weighted state ``S``, its time derivative and the weighted outputs of phase model ``m``."""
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
    outputs = ca.vertcat(m.outputs, p, q, drates["Wk", "front"], drates["Wk", "rear"], s_f, s_r, m.model_outputs)
    return S, rhs, outputs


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
    S, rhs, outputs = _weighted_equations(m)
    dae = {"x": S, "t": m.tau, "p": m.P, "ode": m.at_tau(rhs) * m.length / m.speed}
    grid = np.linspace(0.0, 1.0, n_samples)
    integrator = ca.integrator(f"{model_name}_weighted_phase", "cvodes", dae, 0.0, grid,
                               m.options(integrator_key, n_samples))
    output_fn = ca.Function("outputs", [S, m.tau, m.P], [m.at_tau(outputs)])

    ns = S.numel()
    S0, Pm = ca.MX.sym("S0", ns), ca.MX.sym("p", m.npar)
    Sg = integrator(x0=S0, p=Pm)["xf"]
    Y = output_fn.map(n_samples)(Sg, ca.DM(grid).T, ca.repmat(Pm, 1, n_samples))
    integrals = _INTEGRAL_SCALE * Sg[ns - len(INTEGRAL_NAMES) :, :]
    return ca.Function("weighted_phase", [S0, Pm], [Sg[:, -1], Y, integrals], ["x0", "p"], ["xf", "y", "integrals"])


@functools.lru_cache(maxsize=None)
def phase_equations(model_name: str, front_shape, rear_shape, weighted: bool = False) -> tuple:
    """One crossing's phase as plain CasADi functions, for engines that integrate it themselves.

    Returns ``(ode, outputs)``: ``ode(x, tau, p) -> dx/dtau`` and ``outputs(x, tau, p) -> y`` with
    the state, parameter vector and output rows of the (weighted, if ``weighted``) phase integrated
    by :func:`crossing_function` (:func:`weighted_crossing_function`): the same expressions, so
    another integrator of them solves the same ODE. Both are SX functions, MX for a measured
    profile (its spline only evaluates on MX).
    """
    m = _PhaseModel(model_name, front_shape, rear_shape)
    if weighted:
        S, rhs, outputs = _weighted_equations(m)
    else:
        S, rhs, outputs = m.X, m.dXdt, ca.vertcat(m.outputs, m.model_outputs)
    ode = ca.Function("ode", [S, m.tau, m.P], [m.at_tau(rhs) * m.length / m.speed], ["x", "tau", "p"], ["ode"])
    out = ca.Function("outputs", [S, m.tau, m.P], [m.at_tau(outputs)], ["x", "tau", "p"], ["y"])
    return ode, out


@functools.lru_cache(maxsize=None)
def crossing_function(model_name: str, structure: tuple, integrator_key: tuple) -> ca.Function:
    """All phases chained: ``(bus, v, road vector) -> Y`` (12 x total samples, plus the model's
    rows, :func:`model_output_row`).

    ``structure`` is a tuple of ``(front shape, rear shape, n_samples)`` per phase. Built once and
    cached; differentiable with respect to every input through the CVODES sensitivities.
    """
    model = get_model(model_name)
    nx = len(model.states)
    bus = ca.MX.sym("bus", len(model.parameters))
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
    # Dense output, so that :func:`evaluate` can let CasADi write straight into a numpy array.
    return ca.Function("crossing", [bus, speed, road], [ca.densify(ca.horzcat(*blocks))], ["bus", "v", "road"], ["y"])


@functools.lru_cache(maxsize=None)
def weighted_crossing_function(model_name: str, structure: tuple, integrator_key: tuple) -> ca.Function:
    """All weighted phases chained: ``(bus, v, road vector) -> (Y, I)``.

    ``Y`` (18 x total samples) has the rows of the plain crossing followed by the Wk-weighted
    acceleration of the front and rear axle points, its rate, and the Wf-weighted acceleration of
    both, then the model's rows (:func:`model_output_row`); ``I`` (14 x total samples) the running integrals :data:`INTEGRAL_NAMES` from the start
    of the crossing. Filter states start at rest and are carried across phases with the bus
    state. Built once per structure and cached; differentiable with respect to every input.
    Use :func:`seat_integrals` to turn the columns of ``I`` into a seat's integrals.
    """
    model = get_model(model_name)
    n_states = len(model.states) + N_FILTER_STATES + len(INTEGRAL_NAMES)
    bus = ca.MX.sym("bus", len(model.parameters))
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


def seat_comfort(I, road, speed, L, seats, structure: tuple, exposure_phases: int) -> dict:  # noqa: E741
    """The comfort metrics of seats from a weighted crossing's integrals (CasADi expressions).

    ``I`` and ``road`` are those of :func:`weighted_crossing_function`, ``L`` the wheelbase [m],
    ``seats`` positions [m behind the front axle]. The r.m.s. values are over the *exposure*, the
    first ``exposure_phases`` phases (:func:`busopt.phases.exposure_phases`: from the start of the
    road until the rear wheel leaves its last feature, ``T = (road length + L) / v``), so that they
    do not depend on ``run.tail``: a_w = sqrt(int_0^T a_w^2 / T). The doses count the whole
    crossing, the decay on the tail included: VDV = (int a_w^4)^(1/4), MSDV = (int a_wf^2)^(1/2).

    Returns
    -------
    dict
        ``weighted_rms``, ``vdv``, ``rms``, ``msdv``: a list of one expression per seat.
    """
    # Each phase's samples include both its ends, so the exposure ends at its last phase's last sample.
    exposed = sum(n for _, _, n in structure[:exposure_phases]) - 1
    end = {name: I[k, -1] for k, name in enumerate(INTEGRAL_NAMES)}
    exposure = {name: I[k, exposed] for k, name in enumerate(INTEGRAL_NAMES)}
    x1 = sum(4 + f.n_params + r.n_params for f, r, _ in structure[: exposure_phases - 1]) + 1
    duration = (road[x1] - road[0]) / speed
    out = {"weighted_rms": [], "vdv": [], "rms": [], "msdv": []}
    for x_seat in seats:
        g, g_exposure = seat_integrals(end, x_seat / L), seat_integrals(exposure, x_seat / L)
        out["weighted_rms"].append(ca.sqrt(g_exposure["aw2"] / duration))
        out["vdv"].append(g["aw4"] ** 0.25)
        out["rms"].append(ca.sqrt(g_exposure["a2"] / duration))
        out["msdv"].append(ca.sqrt(g["awf2"]))
    return out


@functools.lru_cache(maxsize=None)
def crossing_comfort_function(model_name: str, structure: tuple, integrator_key: tuple, seats: tuple,
                              exposure_phases: int) -> ca.Function:
    """Comfort metrics of given seats over a crossing as a differentiable CasADi function.

    ``(bus, v, road) -> (weighted_rms, vdv, rms, msdv)``, each ``len(seats) x 1`` (definitions in
    :func:`seat_comfort`), with the inputs of :func:`weighted_crossing_function` (``structure``
    and ``road`` from :func:`busopt.phases.crossing_inputs`; ``integrator_key`` from
    ``SolverOptions.weighted_integrator_key``). Derivatives with respect to the bus, the speed and
    the road come from CVODES forward sensitivities (checked against central differences in
    ``tests/test_comfort_derivatives.py``).
    """
    crossing = weighted_crossing_function(model_name, structure, integrator_key)
    model = get_model(model_name)
    bus = ca.MX.sym("bus", len(model.parameters))
    speed = ca.MX.sym("v")
    road = ca.MX.sym("road", crossing.size1_in(2))
    _, I = crossing(bus, speed, road)  # noqa: E741
    names = ("weighted_rms", "vdv", "rms", "msdv")
    metrics = seat_comfort(I, road, speed, wheelbase(unpack(model, bus)), seats, structure, exposure_phases)
    return ca.Function("crossing_comfort", [bus, speed, road], [ca.vertcat(*metrics[k]) for k in names],
                       ["bus", "v", "road"], list(names))


def evaluate(fn: ca.Function, *args) -> list[np.ndarray]:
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
