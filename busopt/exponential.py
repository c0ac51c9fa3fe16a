"""Crossings of an affine model by exact discretisation: matrix exponentials, no integrator steps.

In every phase an affine model (the half car, the paper's model: :func:`busopt.stack.affine_matrices`)
obeys ``dX/dtau = J X + G u(tau)`` with ``J`` and ``G`` constant per member and the road input ``u``
(heights and derivatives under both wheels, and a 1) the same for every member. On a phase's
uniform output grid of step ``d`` the variation-of-constants formula is exact:

    X_{k+1} = e^{J d} X_k + int_0^1 e^{J d (1 - s)} G u(tau_k + s d) d ds,

and its integrand is smooth inside a phase (the phases split the road where it is not), so a
Gauss-Legendre rule of :data:`GAUSS_NODES` nodes evaluates it to rounding error (measured in
``tests/test_exponential.py``). The outputs are ``Y = C X + D u`` at the samples, as the stacked
crossing's. The recurrence runs in blocks of :data:`BLOCK` samples (powers of ``e^{J d}``), so the
Python loop has a few dozen iterations per phase whatever the batch.

Why: a crossing of CVODES costs ~5-10 µs per step and the slowest member of a speed scan
(1 m/s: ~1000-1800 Adams steps over a 50 m crossing) sets the scan's time; here a member costs
some 4x4 matrix products per sample. Only affine models on roads without measured profiles (a
profile's spline has a kink in its second derivative at every knot, inside a phase) take this
path (:func:`exact_path`); everything else integrates with CVODES.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .models import get_model
from .models.common import unpack, wheelbase
from .stack import N_INPUT, _road_function, affine_matrices

__all__ = ["GAUSS_NODES", "BLOCK", "BLOCK_EFOLDS", "MAX_CONDITION", "exact_path", "evaluate"]

#: Gauss-Legendre nodes per sample interval for the road-input integral (exact for polynomials of
#: degree 2 GAUSS_NODES - 1 in s).
GAUSS_NODES = 8
#: Most samples per block of the modal recurrence, and the largest decay (or growth) of a mode
#: across a block, e-folds: inside a block the sums are scaled by ``mu^-i`` (at most e^10 = 2e4).
BLOCK, BLOCK_EFOLDS = 64, 10.0
#: Largest condition number of the eigenvectors of ``J`` (a nearly defective ``J``, e.g. a
#: critically damped mode, is integrated by CVODES instead).
MAX_CONDITION = 1e8


def exact_path(crossing) -> bool:
    """True when ``crossing`` (:class:`busopt.batch.Crossing`) can be evaluated here: an affine
    model and no measured profile in its phases."""
    if getattr(get_model(crossing.model), "nonsmooth", False):
        return False
    if any("profile" in shape.key for front, rear, _ in crossing.structure for shape in (front, rear)):
        return False
    return affine_matrices(crossing.model, tuple(range(len(crossing.rows))), False) is not None


@functools.lru_cache(maxsize=1)
def _gauss() -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    s, w = np.polynomial.legendre.leggauss(GAUSS_NODES)
    return 0.5 * (s + 1.0), 0.5 * w


@functools.lru_cache(maxsize=256)
def _road_at(front, rear, n: int) -> ca.Function:
    """The phase's road input mapped over ``n`` values of tau: ``(tau (1 x n), r) -> u (N_INPUT x n)``."""
    road = _road_function(front, rear)
    tau, r = ca.MX.sym("tau", 1, n), ca.MX.sym("r", road.size1_in(1))
    return ca.Function("road_at", [tau, r], [ca.densify(road.map(n)(tau, ca.repmat(r, 1, n)))])


def _dense(nonzeros: np.ndarray, sparsity: ca.Sparsity, members: int) -> np.ndarray:
    """``(members, rows, cols)`` from the structural non-zeros of each member (one column each)."""
    rows, cols = sparsity.get_triplet()
    out = np.zeros((members, sparsity.size1(), sparsity.size2()))
    out[:, rows, cols] = nonzeros.reshape(-1, members).T
    return out


def _member_matrices(model: str, rows: tuple, buses: np.ndarray, speeds: np.ndarray, ell: float):
    """``J, G, C, D`` of every member on a phase of length ``ell`` [m]: (members, ., .) each."""
    fn, J_sparsity, C_sparsity = affine_matrices(model, rows, False)
    m = speeds.size
    J, Gt, C, Dt = fn.map(m)(buses, speeds[None, :], np.full((1, m), ell))
    nx, nr = J_sparsity.size1(), C_sparsity.size1()
    G = np.asarray(Gt).reshape(N_INPUT, m, nx).transpose(1, 2, 0)
    D = np.asarray(Dt).reshape(N_INPUT, m, nr).transpose(1, 2, 0)
    return _dense(np.asarray(J), J_sparsity, m), G, _dense(np.asarray(C), C_sparsity, m), D


def _modes(J: np.ndarray):
    """Eigenvalues, eigenvectors and their inverse of every member's ``J`` (members, nx, nx), or
    None when some ``J`` is too close to defective (:data:`MAX_CONDITION`)."""
    lam, V = np.linalg.eig(J)
    if not np.all(np.isfinite(lam)) or np.max(np.linalg.cond(V)) > MAX_CONDITION:
        return None
    return lam, V, np.linalg.inv(V)


def _forcing(lam, V, Vinv, G: np.ndarray, u_nodes: np.ndarray, d: float) -> np.ndarray:
    """The road's contribution to every step in modal coordinates, ``c_k = V^-1 int_0^1
    e^{J d (1-s)} G u(tau_k + s d) d ds`` (members, nx, steps), from ``u`` at the Gauss nodes of
    every interval (steps, nodes, N_INPUT); ``J = V diag(lam) V^-1``."""
    s, w = _gauss()
    weights = (w * d)[None, :, None] * np.exp(lam[:, None, :] * (d * (1.0 - s))[None, :, None])  # (m, q, nx)
    W = Vinv @ G  # (m, nx, N_INPUT)
    Wu = W @ u_nodes.reshape(-1, N_INPUT).T  # (m, nx, steps q)
    m, nx = lam.shape
    return np.einsum("mqi,mikq->mik", weights, Wu.reshape(m, nx, -1, s.size))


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
    from .batch import as_batch  # the batch module imports this one's users

    buses, speeds = as_batch(buses, speeds)
    index = tuple(sorted(crossing.rows[r] for r in rows))
    L = float(wheelbase(unpack(get_model(crossing.model), buses[:, 0])))
    J1, G1, C, D = _member_matrices(crossing.model, index, buses, speeds, 1.0)  # J and G scale with ell
    modes = _modes(J1)
    if modes is None:
        return None
    lam1, V, Vinv = modes
    CV = C @ V
    s, _ = _gauss()
    out = np.full((len(crossing.rows), speeds.size, crossing.n_samples), np.nan)
    z, i, first = np.zeros(lam1.shape, dtype=complex), 0, 0
    for front, rear, n in crossing.structure:
        k = 4 + front.n_params + rear.n_params
        r, ell = np.append(crossing.road[i : i + k], L), crossing.road[i + 1] - crossing.road[i]
        i += k
        d = 1.0 / (n - 1)
        taus = np.concatenate([np.linspace(0.0, 1.0, n), ((np.arange(n - 1)[:, None] + s[None, :]) * d).ravel()])
        u = np.asarray(_road_at(front, rear, taus.size)(taus[None, :], r)).T  # (points, N_INPUT)
        c = _forcing(ell * lam1, V, Vinv, ell * G1, u[n:].reshape(n - 1, s.size, N_INPUT), d)
        Z = _recurrence(np.exp(ell * lam1 * d), c, z)  # (members, nx, samples)
        z = Z[..., -1]
        out[list(index), :, first : first + n] = ((CV @ Z).real + D @ u[:n].T).transpose(1, 0, 2)
        first += n
    return out
