"""Crossings of an affine model by exact discretisation: matrix exponentials, no integrator steps.

In every phase an affine model (the half car, the paper's model: :func:`busopt.stack.affine_matrices`)
obeys ``dX/dtau = J X + G u(tau)`` with ``J`` and ``G`` constant per member and the road input ``u``
(heights and derivatives under both wheels, and a 1) the same for every member. On a phase's
uniform output grid of step ``d`` the variation-of-constants formula is exact:

    X_{k+1} = e^{J d} X_k + int_0^1 e^{J d (1 - s)} G u(tau_k + s d) d ds,

and its integrand is smooth inside a phase (the phases split the road where it is not), so a
Gauss-Legendre rule of :data:`GAUSS_NODES` nodes per quadrature interval (a sample interval split
past :data:`MAX_ANGLE`) evaluates it to rounding error (within 1e-11 of the exact oracle:
``tests/test_exponential.py``). In the modes of ``J`` (one eigen-decomposition per bus, ``J = V
diag(lam) V^-1``, a conjugate pair once) the recurrence is scalar, ``z_{k+1} = e^{lam d} z_k +
c_k``, run in blocks of up to :data:`BLOCK` samples, so the Python loop has a few iterations per
phase whatever the batch. The outputs are ``Y = C X + D u`` at the samples, as the stacked
crossing's. The road input is the phase's road function (:func:`busopt.stack.road_function`), its
SX algorithm run on numpy arrays.

Why: a crossing of CVODES costs ~5-10 µs per step and the slowest member of a speed scan
(1 m/s: ~1000-1800 Adams steps over a 50 m crossing) sets the scan's time; here a member costs a
few complex operations per mode and sample. Only affine models on roads of closed-form shapes
(:data:`SMOOTH_SHAPES`) take this path (:func:`exact_path`); measured profiles (a kink in the
spline's second derivative at every knot, inside a phase), ISO 8608 roads, footprint averages and
nonsmooth models integrate with CVODES.
"""

from __future__ import annotations

import functools
import threading

import casadi as ca
import numpy as np

from .batch import BUILD_LOCK, as_batch
from .models import get_model
from .models.common import unpack, wheelbase
from .stack import N_INPUT, affine_matrices, road_function

__all__ = ["GAUSS_NODES", "MAX_ANGLE", "SMOOTH_SHAPES", "BLOCK", "BLOCK_EFOLDS", "MAX_CONDITION", "exact_path",
           "road_inputs", "evaluate"]

#: Gauss-Legendre nodes per quadrature interval for the road-input integral (exact for polynomials
#: of degree 2 GAUSS_NODES - 1 in s).
GAUSS_NODES = 8
#: Largest phase angle [rad] the integrand turns through across one quadrature interval: the
#: fastest mode's ``|lambda| dt`` plus the road's ``2 pi dx / length`` (:func:`_substeps`). A
#: sample interval beyond it is split into equal quadrature intervals. Measured against the exact
#: cosine oracle: at 1.6 rad (the scans' 0.2 m grid at 1 m/s) within 4e-13 with 8 nodes (6 nodes:
#: 6e-12, 4 nodes: 3e-6).
MAX_ANGLE = 2.0
#: The shapes whose height is analytic inside a segment, and the parameter that is their length
#: scale (a cosine's wavelength, a hump's chord; None: a polynomial of degree <= 2, which the rule
#: integrates exactly). Other shapes (measured profiles, ISO 8608 roads, footprint averages) go
#: through CVODES.
SMOOTH_SHAPES = {"flat": None, "linear": None, "cosine": 1, "raised-cosine": 1, "arc": 1, "parabola": None}
#: Most samples per block of the modal recurrence, and the largest decay (or growth) of a mode
#: across a block, e-folds: inside a block the sums are scaled by ``mu^-i`` (at most e^10 = 2e4).
BLOCK, BLOCK_EFOLDS = 64, 10.0
#: Largest condition number of the eigenvectors of ``J`` (a nearly defective ``J``, e.g. a
#: critically damped mode, is integrated by CVODES instead).
MAX_CONDITION = 1e8


def exact_path(crossing) -> bool:
    """True when ``crossing`` (:class:`busopt.batch.Crossing`) can be evaluated here: an affine
    model (not a nonsmooth one) on roads of :data:`SMOOTH_SHAPES` only."""
    if getattr(get_model(crossing.model), "nonsmooth", False):
        return False
    if any(shape.key not in SMOOTH_SHAPES for front, rear, _ in crossing.structure for shape in (front, rear)):
        return False
    return affine_matrices(crossing.model, tuple(range(len(crossing.rows))), False) is not None


@functools.lru_cache(maxsize=1)
def _gauss() -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    s, w = np.polynomial.legendre.leggauss(GAUSS_NODES)
    return 0.5 * (s + 1.0), 0.5 * w


#: One CasADi function is not to be called from two threads at once (the optimiser's workers run
#: speed limits side by side): every call here holds this lock (they are short).
_CALL_LOCK = threading.Lock()


def _road_at(front, rear, n: int) -> ca.Function:
    with BUILD_LOCK:
        return _new_road_at(front, rear, n)


@functools.lru_cache(maxsize=256)
def _new_road_at(front, rear, n: int) -> ca.Function:
    """The phase's road input mapped over ``n`` values of tau: ``(tau (1 x n), r) -> u (N_INPUT x n)``."""
    road = road_function(front, rear)
    tau, r = ca.MX.sym("tau", 1, n), ca.MX.sym("r", road.size1_in(1))
    return ca.Function("road_at", [tau, r], [ca.densify(road.map(n)(tau, ca.repmat(r, 1, n)))])


_UNARY = {"NEG": np.negative, "SQ": np.square, "SQRT": np.sqrt, "COS": np.cos, "SIN": np.sin, "TAN": np.tan,
          "EXP": np.exp, "LOG": np.log, "FABS": np.abs, "ACOS": np.arccos, "ASIN": np.arcsin, "ATAN": np.arctan,
          "TANH": np.tanh, "SINH": np.sinh, "COSH": np.cosh, "SIGN": np.sign, "FLOOR": np.floor, "CEIL": np.ceil,
          "TWICE": lambda x: 2.0 * x, "INV": np.reciprocal, "ASSIGN": lambda x: x, "NOT": np.logical_not}
_BINARY = {"ADD": np.add, "SUB": np.subtract, "MUL": np.multiply, "DIV": np.divide, "POW": np.power,
           "CONSTPOW": np.power, "ATAN2": np.arctan2, "FMIN": np.fmin, "FMAX": np.fmax, "HYPOT": np.hypot,
           "COPYSIGN": np.copysign, "LT": np.less, "LE": np.less_equal, "EQ": np.equal, "NE": np.not_equal,
           "AND": np.logical_and, "OR": np.logical_or, "IF_ELSE_ZERO": lambda c, x: np.where(c != 0, x, 0.0)}
_OPS = {getattr(ca, f"OP_{name}"): (1, f) for name, f in _UNARY.items() if hasattr(ca, f"OP_{name}")}
_OPS.update({getattr(ca, f"OP_{name}"): (2, f) for name, f in _BINARY.items() if hasattr(ca, f"OP_{name}")})


@functools.lru_cache(maxsize=64)
def _program(front, rear):
    """The road function's SX algorithm as ``(kind, ...)`` steps for :func:`_numpy_road`, or None
    when it holds an operation not in :data:`_OPS`."""
    fn, steps = road_function(front, rear), []
    if not fn.is_a("SXFunction"):
        return None
    for k in range(fn.n_instructions()):
        op, inputs, outputs = fn.instruction_id(k), fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_INPUT:
            steps.append(("input", outputs[0], inputs[0], inputs[1]))
        elif op == ca.OP_OUTPUT:  # non-zero outputs[1] of the (sparse) column
            steps.append(("output", inputs[0], fn.sparsity_out(0).row()[outputs[1]]))
        elif op == ca.OP_CONST:
            steps.append(("const", outputs[0], fn.instruction_constant(k)))
        elif op in _OPS:
            steps.append(("op", outputs[0], _OPS[op][1], inputs[: _OPS[op][0]]))
        else:
            return None
    return steps, fn.size1_out(0)


def _numpy_road(program, taus: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The road function at every ``taus`` (N,) for one road vector ``r``, (N, N_INPUT): its SX
    algorithm run once on numpy arrays (a numpy operation per instruction, not a CasADi virtual
    machine pass per point: ~10x faster for the ~70 instructions of a cosine phase)."""
    steps, n_out = program
    work, out = {}, np.zeros((n_out, taus.size))  # structural zeros stay 0
    arguments = (taus, r)
    for step in steps:
        if step[0] == "input":
            work[step[1]] = arguments[step[2]] if step[2] == 0 else float(arguments[1][step[3]])
        elif step[0] == "const":
            work[step[1]] = step[2]
        elif step[0] == "op":
            work[step[1]] = step[2](*(work[i] for i in step[3]))
        else:
            out[step[2]] = work[step[1]]
    return out.T


@functools.lru_cache(maxsize=64)
def road_inputs(front, rear, n: int, sub: int, r: tuple) -> tuple[np.ndarray, np.ndarray]:
    """The road input ``u`` of a phase (its road vector ``r``, wheelbase last) at its ``n``
    samples (n, N_INPUT) and at the Gauss nodes of its ``(n - 1) sub`` quadrature intervals
    (intervals, nodes, N_INPUT); a flat phase's, constant, broadcast. Read-only; cached (the road
    is the same for every bus and speed)."""
    s, _ = _gauss()
    steps = (n - 1) * sub
    if front.key == rear.key == "flat":
        with _CALL_LOCK:
            u0 = np.asarray(_road_at(front, rear, 1)(0.0, np.array(r))).ravel()
        return np.broadcast_to(u0, (n, N_INPUT)), np.broadcast_to(u0, (steps, s.size, N_INPUT))
    taus = np.concatenate([np.linspace(0.0, 1.0, n), ((np.arange(steps)[:, None] + s[None, :]) / steps).ravel()])
    with BUILD_LOCK:
        program = _program(front, rear)
    if program is not None:
        with np.errstate(all="ignore"):
            u = _numpy_road(program, taus, np.array(r))
    else:
        with _CALL_LOCK:
            u = np.asarray(_road_at(front, rear, taus.size)(taus[None, :], np.array(r))).T
    u.setflags(write=False)
    return u[:n], u[n:].reshape(steps, s.size, N_INPUT)


def _substeps(front, rear, r: np.ndarray, lam, ell: float, n: int) -> int:
    """Quadrature intervals per sample interval of a phase: enough that none turns through more
    than :data:`MAX_ANGLE` (the fastest mode of ``ell lam`` over the interval, plus the road's
    angle over the shortest length scale of its two shapes)."""
    d = 1.0 / (n - 1)
    angle = float(np.max(np.abs(lam))) * ell * d
    i = 3  # r = [x0, x1, front start, front theta, rear start, rear theta, wheelbase]
    for shape in (front, rear):
        scale = SMOOTH_SHAPES[shape.key]
        if scale is not None:
            angle += 2 * np.pi * ell * d / abs(float(r[i + scale]))
        i += shape.n_params + 1
    return max(1, int(np.ceil(angle / MAX_ANGLE)))


def _dense(nonzeros: np.ndarray, sparsity: ca.Sparsity, members: int) -> np.ndarray:
    """``(members, rows, cols)`` from the structural non-zeros of each member (one column each)."""
    rows, cols = sparsity.get_triplet()
    out = np.zeros((members, sparsity.size1(), sparsity.size2()))
    out[:, rows, cols] = nonzeros.reshape(-1, members).T
    return out


@functools.lru_cache(maxsize=64)
def _mapped(fn: ca.Function, m: int) -> ca.Function:
    return fn.map(m)


def _member_matrices(model: str, rows: tuple, buses: np.ndarray, speeds: np.ndarray, ell: float):
    """``J, G, C, D`` of every member on a phase of length ``ell`` [m]: (members, ., .) each."""
    fn, J_sparsity, C_sparsity = affine_matrices(model, rows, False)
    m = speeds.size
    with BUILD_LOCK:
        mapped = _mapped(fn, m)
    with _CALL_LOCK:
        J, Gt, C, Dt = mapped(buses, speeds[None, :], np.full((1, m), ell))
    nx, nr = J_sparsity.size1(), C_sparsity.size1()
    G = np.asarray(Gt).reshape(N_INPUT, m, nx).transpose(1, 2, 0)
    D = np.asarray(Dt).reshape(N_INPUT, m, nr).transpose(1, 2, 0)
    return _dense(np.asarray(J), J_sparsity, m), G, _dense(np.asarray(C), C_sparsity, m), D


def _modes(J: np.ndarray):
    """The modes of every member's real ``J`` (members, nx, nx): ``(lam, V, Vinv, weight)`` with
    ``J = V diag(lam) V^-1`` over the modes kept, or None when some ``J`` is too close to
    defective (:data:`MAX_CONDITION`).

    A complex mode's conjugate evolves as its conjugate: where every member has the same number
    of real modes, only the real modes and those of positive imaginary part are kept, ``weight``
    2 for the latter (``X = Re sum weight V z``), half the work; else every mode, weight 1.
    """
    lam, V = np.linalg.eig(J)
    with np.errstate(all="ignore"):  # a defective J: V singular, its inverse huge or not finite
        Vinv = np.linalg.inv(V)
        # The product of the Frobenius norms bounds the 2-norm condition number from above.
        condition = np.linalg.norm(V, axis=(-2, -1)) * np.linalg.norm(Vinv, axis=(-2, -1))
    if not np.all(np.isfinite(condition)) or np.max(condition) > MAX_CONDITION:
        return None
    keep = lam.imag >= 0  # LAPACK: a conjugate pair is consecutive, positive imaginary part first
    if np.all(keep == keep[0]) and np.all(lam.imag[:, keep[0]] >= 0):
        k = np.flatnonzero(keep[0])
        weight = np.where(lam.imag[:, k] > 0, 2.0, 1.0)
        return lam[:, k], V[:, :, k], Vinv[:, k, :], weight
    return lam, V, Vinv, np.ones(lam.shape)


def _member_modes(J1: np.ndarray, buses: np.ndarray, speeds: np.ndarray):
    """:func:`_modes` of every member's ``J1`` from one eigen-decomposition per distinct bus: the
    speed enters a model's equations only through the road input's rates
    (:func:`busopt.stack.affine_matrices`), so ``v J1`` is the same at every speed and the modes
    are ``lam_bus / v`` with the bus's eigenvectors (checked; else one decomposition per member)."""
    if np.all(buses == buses[:, :1]):  # one bus at many speeds (a speed scan): no sort
        first, which = np.zeros(1, int), np.zeros(speeds.size, int)
    else:
        _, first, which = np.unique(buses, axis=1, return_index=True, return_inverse=True)
        which = np.ravel(which)
    base = J1[first] * speeds[first, None, None]
    if not np.allclose(J1 * speeds[:, None, None], base[which], rtol=1e-12, atol=0.0):
        return _modes(J1)
    modes = _modes(base)
    if modes is None:
        return None
    lam, V, Vinv, weight = modes
    return lam[which] / speeds[:, None], V[which], Vinv[which], weight[which]


def _forcing(modes, G: np.ndarray, u_nodes: np.ndarray, d: float) -> np.ndarray:
    """The road's contribution to every step in modal coordinates, ``c_k = V^-1 int_0^1
    e^{J d (1-s)} G u(tau_k + s d) d ds`` (members, modes, steps), from ``u`` at the Gauss nodes
    of every interval (steps, nodes, N_INPUT); ``modes`` of ``J`` as :func:`_modes` gives them."""
    lam, V, Vinv, weight = modes
    s, w = _gauss()
    e = (w * d)[None, :, None] * np.exp(lam[:, None, :] * (d * (1.0 - s))[None, :, None])  # (m, q, modes)
    # The weighted e^{J d (1 - s_q)} G (real; a sum over the few modes, not a product per node),
    # then one real product with every interval's nodes.
    VW = (V * weight[:, None, :])[:, :, :, None] * (Vinv @ G)[:, None, :, :]  # (m, nx, modes, N_INPUT)
    Psi = np.einsum("mikj,mqk->mqij", VW, e).real  # (m, q, nx, N_INPUT)
    m, q, nx, ni = Psi.shape
    # One product per member, (nx, q N_INPUT) x (q N_INPUT, steps): small enough that OpenBLAS
    # does not start its threads (one product for the whole batch did, and spent 3x the CPU).
    if u_nodes.strides[0] == 0:  # a flat phase (road_inputs broadcasts its constant input): one step's
        b = Psi.sum(axis=1) @ u_nodes[0, 0]  # (m, nx), the same for every step
        return np.broadcast_to((Vinv @ b[..., None]), (m, Vinv.shape[1], u_nodes.shape[0]))
    b = Psi.transpose(0, 2, 1, 3).reshape(m, nx, q * ni) @ u_nodes.reshape(-1, q * ni).T  # (m, nx, steps)
    return Vinv @ b


def _recurrence(mu: np.ndarray, c: np.ndarray, z0: np.ndarray) -> np.ndarray:
    """``z_0 .. z_K`` (..., K + 1) of the scalar recurrences ``z_{k+1} = mu z_k + c_k`` (``c``
    (..., K)), in blocks: inside a block ``z_{j} = mu^j z_0 + mu^{j-1} sum_{i<j} mu^-i c_i``."""
    steps = c.shape[-1]
    efolds = float(np.max(np.abs(np.log(np.abs(mu)))))
    block = int(np.clip(BLOCK_EFOLDS // max(efolds, 1e-300), 1, BLOCK))
    blocks = -(-steps // block)
    padded = np.zeros(c.shape[:-1] + (blocks * block,), dtype=complex)
    padded[..., :steps] = c
    padded = padded.reshape(c.shape[:-1] + (blocks, block))
    powers = mu[..., None] ** np.arange(block + 1)  # (..., block + 1)
    inside = powers[..., None, :block] * np.cumsum(padded / powers[..., None, :block], axis=-1)  # offsets 1 .. block
    starts = np.empty(c.shape[:-1] + (blocks + 1,), dtype=complex)
    starts[..., 0] = z0
    for n in range(blocks):
        starts[..., n + 1] = powers[..., block] * starts[..., n] + inside[..., n, -1]
    z = np.empty(c.shape[:-1] + (blocks, block), dtype=complex)
    z[..., 0] = starts[..., :-1]
    z[..., 1:] = powers[..., None, 1:block] * starts[..., :-1, None] + inside[..., :-1]
    return np.concatenate([z.reshape(c.shape[:-1] + (-1,)), starts[..., -1:]], axis=-1)[..., : steps + 1]


def evaluate(crossing, buses, speeds, rows):
    """``Y[row, crossing, sample]`` of the rows ``rows`` (names; other rows NaN), as
    :meth:`busopt.batch.Crossing.evaluate` returns them, by exact discretisation; None when some
    member's ``J`` is nearly defective (:data:`MAX_CONDITION`).

    Parameters
    ----------
    crossing : busopt.batch.Crossing
        With :func:`exact_path` true.
    buses : ndarray, (n_parameters,) or (n_parameters, n)
        One wheelbase for the whole batch (the road input is shared).
    speeds : ndarray, (n,)
        [m/s]
    rows : sequence of str
    """
    buses, speeds = as_batch(buses, speeds)
    index = tuple(sorted(crossing.rows[r] for r in rows))
    L = float(wheelbase(unpack(get_model(crossing.model), buses[:, 0])))
    J1, G1, C, D = _member_matrices(crossing.model, index, buses, speeds, 1.0)  # J and G scale with ell
    modes = _member_modes(J1, buses, speeds)
    if modes is None:
        return None
    lam1, V, Vinv, weight = modes
    CV = C @ (V * weight[:, None, :])
    out = np.full((len(crossing.rows), speeds.size, crossing.n_samples), np.nan)
    z, i, first = np.zeros(lam1.shape, dtype=complex), 0, 0
    for front, rear, n in crossing.structure:
        k = 4 + front.n_params + rear.n_params
        r, ell = np.append(crossing.road[i : i + k], L), crossing.road[i + 1] - crossing.road[i]
        i += k
        sub = _substeps(front, rear, r, lam1, ell, n)
        u, u_nodes = road_inputs(front, rear, n, sub, tuple(r))
        d = 1.0 / ((n - 1) * sub)
        c = _forcing((ell * lam1, V, Vinv, weight), ell * G1, u_nodes, d)
        Z = _recurrence(np.exp(ell * lam1 * d), c, z)[..., ::sub]  # (members, modes, samples)
        z = Z[..., -1]
        out[list(index), :, first : first + n] = ((CV @ Z).real + D @ u.T).transpose(1, 0, 2)
        first += n
    return out
