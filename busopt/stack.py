"""Stacked crossings: K crossings of one model on one road integrated as ONE ODE of K x n states.

Every phase of a crossing is integrated in the normalised coordinate ``tau in [0, 1]``
(:mod:`busopt.crossing`), so the phases of crossings at different speeds, or of different buses,
on the same road begin and end together: K of them are one ODE of ``K n`` states, one CVODES call
per phase for all K, instead of K calls. The members never interact (the Jacobian is
block-diagonal); what the stack saves is CVODES's fixed cost per step and per call, shared by K
members. :meth:`busopt.batch.Crossing.evaluate` stacks every batch of :data:`MIN_STACKED` or more.

How the right-hand side is written matters most. An affine model (the half car: ``dX/dt`` and
every output affine in the state and the road input) is integrated as ``J X + G u(tau)``, two
matrix products over the stack, with the members' matrices computed once per call and the road
input ``u`` (height and its derivatives along the road) evaluated once per step for all members
(:func:`affine_matrices`); its outputs are two more products. Any other model maps its own
equations over the stack. Measured on phase I of the paper's crossing, K = 50 (CasADi 3.8.2, 2
shared cores): Adams with functional iteration 4.4 ms per call with the matrix products, 7.7 ms
with the mapped SX equations (7.3 ms with Newton iteration, 10.5 ms mapped in MX); BDF 1.5x
Adams. Per crossing of a 1000-speed batch (2-20 m/s, reltol 1e-8, two threads), K = 10, 25, 50,
100: 1.5, 1.1, 0.89, 0.72 ms (under load; one crossing per CVODES call: 6.1 ms).

Two things follow from integrating the members together:

* The slowest member sets the step count of its stack: members are sorted by their expected
  number of steps (:func:`step_key`) before they are cut into stacks, so each stack holds
  members of about the same cost.
* CVODES controls the error of the stack's state as a whole (a weighted RMS norm over all
  ``K n`` components), so one member's error may be up to ``sqrt(K)`` times what it would be on
  its own. A stack runs at :data:`STACK_TIGHTENING` times tighter tolerances than its caller
  asked (:func:`stack_key`), which makes its worst member at least as accurate as the worst of
  the same batch one crossing at a time.

The weighted (comfort) crossing is not stacked: mapped over a stack of 50 (50 states each, BDF,
stiff through the Wk 100 Hz poles) it took 9.7 ms per crossing against 9.6 ms one at a time
(Adams: 81 ms), reltol 1e-6, 200 speeds; its integrands are not affine in the state. The batches'
``peak_weighted``, ``mtvv`` and ``vdv`` instead filter the stacked plain crossings' accelerations
(:mod:`busopt.filtering`, :meth:`busopt.batch.Crossing.comfort`): a speed limit under MTVV 8.5x
faster than through the weighted crossing for ``halfcar`` (``benchmarks/bench_filtered.py``).
"""

from __future__ import annotations

import functools
import math
import threading

import casadi as ca
import numpy as np

from . import interrupt
from .crossing import model_output_row, phase_equations
from .models import get_model
from .models.common import RoadInput, output_rows, rate_name, unpack, wheelbase
from .threads import map_threads

__all__ = ["STACK_SIZE", "STACK_TIGHTENING", "MIN_STACKED", "stack_key", "step_key", "road_function",
           "stacked_crossing_function", "SIZES", "plan", "member_order", "StackedBatch", "CONTACT_PATH",
           "LIFT_OFF_MARGIN", "ContactStackedBatch", "stacked_batch"]

#: Most crossings per stack. Beyond 50 little is gained (module docstring: 0.89 against 0.72 ms
#: per crossing at 100, under load), and the speed scan's 77 speeds ran fastest in stacks of 50
#: (of 8, 16, 25, 50: 113, 105, 91, 77 ms).
STACK_SIZE = 50
#: Fewest crossings worth stacking: a stack shares CVODES's fixed cost per step among its members,
#: and pays for its tighter tolerances. Measured (paper bus, reltol 1e-10 and 1e-5, per crossing
#: against one per CVODES call, 2 threads): 2 members 1.5x / 1.1x slower, 4 about equal, 8 1.5x /
#: 1.7x faster, 32 4.3x / 3.8x faster.
MIN_STACKED = 8
#: A stack runs at ``reltol / STACK_TIGHTENING`` and ``abstol / STACK_TIGHTENING``. Measured on the
#: paper bus (undamped; damped in brackets), 300 speeds 2-20 m/s, worst relative error of the
#: refined axle-acceleration peaks against reltol 1e-13, stacked here / one at a time:
#: reltol 1e-5: 1.6e-4 / 5.8e-3 (1.9e-5 / 6.1e-5); 1e-6: 8.2e-6 / 4.4e-4 (3.7e-6 / 2.5e-5);
#: 1e-8: 2.5e-6 / 2.2e-5 (8.4e-9 / 1.4e-6); 1e-10: 3.9e-8 / 1.4e-7 (1.2e-10 / 1.9e-8). So stacked
#: and one-at-a-time peaks differ by at most the one-at-a-time error itself (worst 1.8e-7 at
#: 1e-10). At 10x the stack's worst member was worse than one at a time's at 1e-10 (2.8e-7 / 1.4e-7).
STACK_TIGHTENING = 100.0


def stack_key(integrator_key: tuple) -> tuple:
    """The integrator key of a stack for a caller's ``(reltol, abstol, method)``."""
    reltol, abstol, method = integrator_key
    return (reltol / STACK_TIGHTENING, abstol / STACK_TIGHTENING, method)


def step_key(model_name: str, buses: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """A number that grows with the steps a crossing takes, per column: the body's upper natural
    frequency over the speed [1/m], the free-vibration periods per metre of road."""
    model = get_model(model_name)
    distinct, which = np.unique(buses, axis=1, return_inverse=True)
    upper = np.array([model.natural_frequencies(unpack(model, column))[-1] for column in distinct.T])
    return upper[np.ravel(which)] / speeds


def _options(integrator_key: tuple) -> dict:
    reltol, abstol, method = integrator_key
    options = {"reltol": reltol, "abstol": abstol, "linear_multistep_method": method, "max_num_steps": 200_000}
    if method == "adams":
        # Non-stiff: fixed-point iteration needs no Jacobian and no linear solve.
        options["nonlinear_solver_iteration"] = "functional"
    return options


# Road input of the affine formulation: height and its first three derivatives along the road
# [m, 1, 1/m, 1/m^2] under the front wheel, then under the rear wheel, then a constant 1 that
# carries the offsets (halfcar4's static tyre loads in its force rows). Speed-free, so one
# evaluation per right-hand side serves every member of a stack.
N_ROAD = 8
N_INPUT = N_ROAD + 1


def _road_derivatives(shape, start, theta, xw, behind) -> list:
    h = shape.height(xw - behind - start, theta)
    out = [h]
    for _ in range(3):
        out.append(ca.jacobian(out[-1], xw))
    return out


@functools.lru_cache(maxsize=None)
def road_function(front, rear) -> ca.Function:
    """``(tau, r) -> u`` (N_INPUT): the road input of a phase, ``r = [x0, x1, front start, front
    theta, rear start, rear theta, wheelbase]`` shared by every member."""
    sym = ca.MX if "profile" in front.key + rear.key else ca.SX
    n_r = 5 + front.n_params + rear.n_params
    tau, r = sym.sym("tau"), sym.sym("r", n_r)
    xw = sym.sym("xw")
    i = 3 + front.n_params
    u = _road_derivatives(front, r[2], r[3:i], xw, 0) + _road_derivatives(rear, r[i], r[i + 1 : n_r - 1], xw, r[n_r - 1])
    u = ca.substitute(ca.vertcat(*u), xw, r[0] + tau * (r[1] - r[0]))
    return ca.Function("road", [tau, r], [ca.vertcat(u, 1)])


def _affine_equations(model, in_contact: bool):
    """The equations the affine path differentiates: the model's own, or (``in_contact``) the
    in-contact equations of a nonsmooth model that declares its ``contact_rows``; None if neither."""
    if not in_contact:
        return None if getattr(model, "nonsmooth", False) else model.equations
    return getattr(model, "equations_in_contact", None) if getattr(model, "contact_rows", None) else None


def _phase_outputs(model, equations, X, u, bus, v):
    """``(dX/dt, every output row, rows whose rates were taken)`` of one member on the road input
    ``u``: the rows of :data:`busopt.crossing.OUTPUT_ROW`, then the model's own rows and their
    rates (:func:`busopt.crossing.model_output_row`), the rates differentiated through the state
    and along the road as :func:`busopt.crossing.phase_equations` does."""
    road = RoadInput(u[0], v * u[1], v**2 * u[2], u[4], v * u[5], v**2 * u[6])
    result = equations(X, road, unpack(model, bus))
    dXdt, motion = result[0], result[1]
    along = ca.vertcat(u[1], u[2], u[3], 0, u[5], u[6], u[7], 0, 0)  # du/dx, exact where a row reads u
    rate = lambda e: ca.jtimes(e, X, dXdt) + v * ca.jtimes(e, u, along)  # noqa: E731
    acc = ca.vertcat(motion.ddz_front, motion.ddz_rear)
    outputs = ca.vertcat(motion.vertcat(), rate(acc), road.y_front, road.y_rear, road.dy_front, road.dy_rear)
    own = ca.vertcat(*(result[2][name] for name in output_rows(model))) if output_rows(model) else ca.SX(0, 1)
    if own.numel():
        outputs = ca.vertcat(outputs, own, rate(own))
    return dXdt, outputs, ca.vertcat(acc, own)


@functools.lru_cache(maxsize=None)
def affine_matrices(model_name: str, rows: tuple, in_contact: bool = False):
    """The model as an affine system, or None when it is not one.

    Returns the SX function ``(bus, v, ell) -> (J, G^T, C, D^T)`` of one member on a phase of
    length ``ell`` [m]: ``dX/dtau = J X + G u`` and output ``rows`` ``Y = C X + D u`` (``u`` the
    road input and a 1, :data:`N_INPUT`: the last columns of ``G`` and ``D`` are the offsets),
    ``J`` and ``C`` as their structural non-zeros. Outputs are those of
    :func:`busopt.crossing.phase_equations` (the model's own rows included); rates are
    differentiated the same way, through the state and along the road. ``in_contact``: a
    nonsmooth model's in-contact equations (``halfcar4``: exact while both tyres touch the road).
    """
    model = get_model(model_name)
    equations = _affine_equations(model, in_contact)
    if equations is None:
        return None
    nx = len(model.states)
    X, bus, v, ell = ca.SX.sym("X", nx), ca.SX.sym("bus", len(model.parameters)), ca.SX.sym("v"), ca.SX.sym("ell")
    u = ca.SX.sym("u", N_INPUT)
    dXdt, outputs, differentiated = _phase_outputs(model, equations, X, u, bus, v)
    outputs = outputs[list(rows)]
    free = ca.vertcat(X, u[:N_ROAD])
    at_rest = {"ode": dXdt, "out": outputs}
    at_rest = {k: ca.substitute(e, free, ca.DM.zeros(free.shape)) for k, e in at_rest.items()}
    J, G = (ca.jacobian(dXdt, w) * (ell / v) for w in (X, u[:N_ROAD]))
    C, D = (ca.jacobian(outputs, w) for w in (X, u[:N_ROAD]))
    if any(ca.depends_on(M, free) for M in (J, G, C, D)) or ca.depends_on(differentiated, ca.vertcat(u[3], u[7])):
        return None
    G, D = ca.horzcat(G, at_rest["ode"] * (ell / v)), ca.horzcat(D, at_rest["out"])
    nz = [ca.vertcat(*[M.nz[k] for k in range(M.nnz())]) for M in (J, C)]
    fn = ca.Function("affine", [bus, v, ell], [nz[0], G.T, nz[1], D.T], ["bus", "v", "ell"], ["J", "Gt", "C", "Dt"])
    return fn, J.sparsity(), C.sparsity()


@functools.lru_cache(maxsize=None)
def _affine_phase(model_name: str, front, rear, n_samples: int, key: tuple, size: int, rows: tuple, in_contact: bool):
    """One phase of ``size`` affine crossings as one CVODES call whose right-hand side is two
    matrix products: ``(X0, J, G, C, D, r) -> (X_end, Y)``, ``G`` and ``D`` the members' matrices
    stacked vertically; ``Y`` (size n_rows x n_samples) with row ``k n_rows + i`` for member
    ``k``'s output ``rows[i]``."""
    road = road_function(front, rear)
    fn, J_sparsity, C_sparsity = affine_matrices(model_name, rows, in_contact)
    nx, n_rows = J_sparsity.size1(), C_sparsity.size1()
    Jp = ca.MX.sym("J", J_sparsity.nnz() * size)
    G = ca.MX.sym("G", nx * size, N_INPUT)
    r = ca.MX.sym("r", road.size1_in(1))
    X, tau = ca.MX.sym("X", nx * size), ca.MX.sym("tau")
    J = ca.MX(ca.diagcat(*[J_sparsity] * size), Jp)
    # Measured 1.5 + 0.5 + 1.2 us per evaluation at K = 50; the same products written with the
    # road input as a row and G transposed took 5.9 us, the member's own equations mapped 8 us.
    ode = ca.mtimes(J, X) + ca.mtimes(G, ca.densify(road(tau, r)))
    params = ca.vertcat(Jp, ca.vec(G), r)
    grid = np.linspace(0.0, 1.0, n_samples)
    integrator = ca.integrator(f"{model_name}_affine_stack{size}", "cvodes",
                               {"x": X, "t": tau, "p": params, "ode": ode}, 0.0, grid, _options(key))
    X0, Cp, Dq = ca.MX.sym("X0", nx * size), ca.MX.sym("C", C_sparsity.nnz() * size), ca.MX.sym("D", n_rows * size, N_INPUT)
    Jq, Gq, rq = ca.MX.sym("J", Jp.shape[0]), ca.MX.sym("G", nx * size, N_INPUT), ca.MX.sym("r", r.shape[0])
    Xg = integrator(x0=X0, p=ca.vertcat(Jq, ca.vec(Gq), rq))["xf"]
    U = ca.densify(road.map(n_samples)(ca.DM(grid).T, ca.repmat(rq, 1, n_samples)))
    C = ca.MX(ca.diagcat(*[C_sparsity] * size), Cp)
    Y = ca.mtimes(C, Xg) + ca.mtimes(Dq, U)
    return ca.Function("affine_phase", [X0, Jq, Gq, Cp, Dq, rq], [Xg[:, -1], Y])


def affine_chain(model_name: str, structure: tuple, key: tuple, size: int, rows: tuple, in_contact: bool):
    """The affine phases chained on symbols: ``(bus, v, road, [Y per phase], final state)``."""
    model = get_model(model_name)
    fn, J_sparsity, _ = affine_matrices(model_name, rows, in_contact)
    bus = ca.MX.sym("bus", len(model.parameters), size)
    speed = ca.MX.sym("v", 1, size)
    road = ca.MX.sym("road", sum(4 + f.n_params + r.n_params for f, r, _ in structure))
    L = wheelbase(unpack(model, bus[:, 0]))  # every member of a Crossing has the same wheelbase
    state = ca.MX.zeros(J_sparsity.size1() * size)
    blocks, i = [], 0
    for front, rear, n in structure:
        k = 4 + front.n_params + rear.n_params
        J, Gt, C, Dt = fn.map(size)(bus, speed, ca.repmat(road[i + 1] - road[i], 1, size))
        phase = _affine_phase(model_name, front, rear, n, key, size, rows, in_contact)
        # The mapped G^T and D^T are [G_1^T ... G_K^T]: transposed, the matrices stacked vertically.
        state, Y = phase(state, ca.vec(J), Gt.T, ca.vec(C), Dt.T, ca.vertcat(road[i : i + k], L))
        blocks.append(Y)
        i += k
    return bus, speed, road, blocks, state


@functools.lru_cache(maxsize=None)
def _stacked_phase(model_name: str, front, rear, n_samples: int, key: tuple, size: int):
    """One phase of ``size`` crossings of any model as one CVODES call: ``(X0, P, r) -> (X_end, Y)``.

    The member's own ODE (:func:`busopt.crossing.phase_equations`) mapped over the stack, its
    road part ``r`` shared, so that the road is one common subexpression. ``X0`` (n_states x
    size) and ``P`` (bus and speed) hold one member per column; ``Y`` (n_rows x size n_samples)
    has column ``k + size j`` for member ``k`` at sample ``j``.
    """
    ode, out = phase_equations(model_name, front, rear)
    sym = ca.SX if ode.is_a("SXFunction") else ca.MX
    nx, npar = ode.size1_in(0), ode.size1_in(2)
    n_own = len(get_model(model_name).parameters) + 1
    X, tau = sym.sym("X", nx * size), sym.sym("tau")
    P, r = sym.sym("p", n_own * size), sym.sym("r", npar - n_own)
    full = ca.vertcat(ca.reshape(P, n_own, size), ca.repmat(r, 1, size))
    rhs = ca.vec(ode.map(size)(ca.reshape(X, nx, size), tau, full))
    if sym is ca.SX:
        rhs = ca.cse(rhs)
    dae = {"x": X, "t": tau, "p": ca.vertcat(P, r), "ode": rhs}
    grid = np.linspace(0.0, 1.0, n_samples)
    options = _options(key)
    if getattr(get_model(model_name), "nonsmooth", False):  # as one crossing: one output interval per step
        options["max_step_size"] = 1.0 / (n_samples - 1)
    integrator = ca.integrator(f"{model_name}_stack{size}", "cvodes", dae, 0.0, grid, options)

    X0, Pm, rm = ca.MX.sym("X0", nx, size), ca.MX.sym("p", n_own, size), ca.MX.sym("r", npar - n_own)
    Xg = integrator(x0=ca.vec(X0), p=ca.vertcat(ca.vec(Pm), rm))["xf"]
    taus = ca.DM(np.repeat(grid, size)).T
    full = ca.vertcat(ca.repmat(Pm, 1, n_samples), ca.repmat(rm, 1, size * n_samples))
    Y = out.map(size * n_samples)(ca.reshape(Xg, nx, size * n_samples), taus, full)
    return ca.Function("stacked_phase", [X0, Pm, rm], [ca.reshape(Xg[:, -1], nx, size), Y])


def own_chain(model_name: str, structure: tuple, key: tuple, size: int, rows: tuple, initial=None):
    """The phases of any model chained on symbols: ``(bus, v, road, [Y per phase], final state)``,
    each ``Y`` in the affine layout (row ``k n_rows + i``, one column per sample), from rest or
    from the symbol ``initial`` (n_states x size)."""
    model = get_model(model_name)
    bus = ca.MX.sym("bus", len(model.parameters), size)
    speed = ca.MX.sym("v", 1, size)
    road = ca.MX.sym("road", sum(4 + f.n_params + r.n_params for f, r, _ in structure))
    state = ca.MX.zeros(len(model.states), size) if initial is None else initial
    blocks, i = [], 0
    for front, rear, n in structure:
        fn = _stacked_phase(model_name, front, rear, n, key, size)
        k = 4 + front.n_params + rear.n_params
        state, Y = fn(state, ca.vertcat(bus, speed), road[i : i + k])
        blocks.append(ca.reshape(Y[list(rows), :], len(rows) * size, n))
        i += k
    return bus, speed, road, blocks, ca.vec(state)


@functools.lru_cache(maxsize=None)
def stacked_crossing_function(model_name: str, structure: tuple, key: tuple, size: int, rows: tuple,
                              in_contact: bool = False) -> ca.Function:
    """``size`` crossings stacked: ``(bus (n_params x size), v (1 x size), road) -> Y``.

    ``Y`` (size len(rows) x total samples): row ``k len(rows) + i`` is output ``rows[i]`` (rows of
    :data:`busopt.crossing.OUTPUT_ROW`, then the model's, :func:`busopt.crossing.model_output_row`)
    of member ``k``, one column per sample. ``key`` is the stack's own integrator key
    (:func:`stack_key`). An affine model (the half car) integrates ``dX/dtau = J X + G u`` as two
    matrix products (:func:`affine_matrices`); any other model maps its own right-hand side over
    the stack. ``in_contact``: a nonsmooth model's in-contact equations as matrix products, exact
    only for members whose contact demands stay positive (:class:`ContactStackedBatch` checks).

    Differentiable through CVODES's forward sensitivities, and as the members are independent one
    direction gives every member's derivative with respect to its own speed (or one parameter):
    measured 6.2 ms per crossing for outputs and d/dv at reltol 1e-8 (the stack at 1e-10), against
    30 ms one crossing at a time, checked against central differences in
    ``tests/test_stacked.py``. The rear wheel's offset is member 0's wheelbase: derivatives with
    respect to ``cg_to_front_axle``/``cg_to_rear_axle`` are not per member.
    """
    if affine_matrices(model_name, rows, in_contact) is not None:
        bus, speed, road, blocks, _ = affine_chain(model_name, structure, key, size, rows, in_contact)
    elif in_contact:
        raise ValueError(f"model {model_name!r} has no affine in-contact equations")
    else:
        bus, speed, road, blocks, _ = own_chain(model_name, structure, key, size, rows)
    Y = ca.densify(ca.horzcat(*blocks))
    return ca.Function("stacked_crossing", [bus, speed, road], [Y], ["bus", "v", "road"], ["y"])


#: Stack sizes that get built: a batch is cut into stacks of one of these (the last stacks padded
#: with copies of a member), so that batches of every size share a few compiled stacks.
SIZES = (2, 4, 8, 16, 25, 35, STACK_SIZE)


def plan(n: int, threads: int) -> tuple[int, int]:
    """``(size, n_stacks)`` for a batch of ``n``: stacks of at most :data:`STACK_SIZE`, as many as
    the threads at least (while there are members for them), each of a size in :data:`SIZES`."""
    n_stacks = max(min(threads, n), math.ceil(n / STACK_SIZE))
    size = next(k for k in SIZES if k >= math.ceil(n / n_stacks))
    return size, math.ceil(n / size)


class StackedBatch:
    """A stacked crossing function mapped over ``n_stacks`` stacks on threads, evaluated through a
    :class:`casadi.FunctionBuffer` into numpy arrays it owns (one evaluation at a time)."""

    def __init__(self, function: ca.Function, size: int, n_stacks: int, threads: int):
        self.function = function if n_stacks == 1 else function.map(n_stacks, "thread", map_threads(n_stacks, threads))
        self.size, self.n_stacks = size, n_stacks
        self.n_rows = function.size1_out(0) // size
        self.n_samples = function.size2_out(0)
        self.inputs = [np.zeros(self.function.nnz_in(i)) for i in range(self.function.n_in())]
        self.output = np.zeros(self.function.nnz_out(0))
        self.buffer, self._eval = self.function.buffer()
        for i, array in enumerate(self.inputs):
            self.buffer.set_arg(i, memoryview(array))
        self.buffer.set_res(0, memoryview(self.output))
        self.lock = threading.Lock()
        #: The second output (:func:`stacked_head_function`'s final states), when there is one.
        self.states = np.zeros(self.function.nnz_out(1)) if self.function.n_out() > 1 else None
        if self.states is not None:
            self.buffer.set_res(1, memoryview(self.states))

    def __call__(self, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray, members: np.ndarray) -> np.ndarray:
        """``Y[row, slot, sample]`` of the columns ``members`` (size n_stacks, stack after stack)."""
        return self.evaluate(buses, speeds, road, members)[0]

    def evaluate(self, buses: np.ndarray, speeds: np.ndarray, road: np.ndarray, members: np.ndarray,
                 initial: np.ndarray | None = None) -> tuple:
        """``(Y, X_end)``: :meth:`__call__`'s ``Y`` and the final states ``X_end[slot, state]`` (None
        without a second output); ``initial[column, state]``: the states to start from, for a
        function that takes them (:func:`stacked_tail_function`)."""
        with self.lock:
            if initial is not None:
                self.inputs[3][:] = initial[members].ravel()
            self.inputs[0][:] = buses[:, members].ravel(order="F")
            self.inputs[1][:] = speeds[members]
            self.inputs[2][:] = np.tile(road, self.n_stacks)
            self._eval()
            interrupt.check()  # a Ctrl-C inside CVODES reads as a failed evaluation
            if self.buffer.ret() != 0:
                raise RuntimeError("the integrator failed (CVODES returned an error)")
            # Column-major (size n_rows, n_stacks n_samples): C-ordered (stack, sample, member, row).
            out = self.output.reshape(self.n_stacks, self.n_samples, self.size, self.n_rows)
            Y = out.transpose(3, 0, 2, 1).reshape(self.n_rows, self.n_stacks * self.size, self.n_samples)
            states = None if self.states is None else self.states.reshape(self.n_stacks * self.size, -1).copy()
            return Y, states


#: Integrate the stacks of a nonsmooth model with affine in-contact equations (``halfcar4``) in
#: contact, re-running through the model's own equations only the members that lift off; False:
#: every member through its own equations (the benchmarks' baseline, in the same process).
CONTACT_PATH = True
#: A member of an in-contact stack is re-run through the model's own (clipped) equations when its
#: least contact demand, Hermite-refined between samples, falls below this fraction of its static
#: tyre load. The in-contact solution is the true one until a demand first reaches zero, so a
#: member that lifts off crosses zero there; the margin covers the refinement's error (O(h^4):
#: ~3e-4 of the wheel-hop amplitude at 11 samples per wheel-hop period, the scans' coarsest grid).
LIFT_OFF_MARGIN = 0.01
#: The in-contact stacks solve the crossing's flat tail in closed form (:mod:`busopt.flat_tail`);
#: False: CVODES integrates it like every other phase (the benchmarks' baseline, same process).
EXACT_TAIL = True


def contact_rows(model_name: str) -> tuple:
    """The crossing rows of the model's contact demands, then of their rates (``()``: the model
    has no affine in-contact path)."""
    model = get_model(model_name)
    names = getattr(model, "contact_rows", ()) if _affine_equations(model, True) is not None else ()
    row = model_output_row(model_name)
    found = tuple(row[n] for n in names) + tuple(row[rate_name(n)] for n in names)
    return found if found and affine_matrices(model_name, found, True) is not None else ()


def member_order(keys: np.ndarray, size: int, n_stacks: int, threads: int) -> np.ndarray:
    """The columns of every slot of ``n_stacks`` stacks of ``size``: sorted by ``keys`` (most
    steps first), cut into consecutive stacks, the stacks dealt out to the threads in turn (a
    map hands each thread a contiguous block of stacks), the last stack padded with its last
    member (a copy adds no steps)."""
    order = np.argsort(-keys, kind="stable")
    slots = np.concatenate([order, np.repeat(order[-1:], size * n_stacks - order.size)]).reshape(n_stacks, size)
    dealt = np.concatenate([np.arange(t, n_stacks, threads) for t in range(min(threads, n_stacks))])
    return slots[dealt].ravel()

