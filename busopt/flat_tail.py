"""The flat trailing phases of in-contact stacked crossings, in closed form.

After the rear wheel has left the last feature both wheels run on flat road: the road input of
the affine in-contact equations (:func:`busopt.stack.affine_matrices`) is the constant
``u = (0, ..., 0, 1)``, so each member's ``dX/dtau = J X + G u`` is linear and time-invariant,
``dX/dtau = J X + g`` (``g`` the last column of ``G``, the offsets), and its outputs are
``Y = C X + d``. Its solution on the phase's uniform grid ``tau_i = i h`` is exact:
``[X; 1](tau_i) = E^i [X0; 1]`` with ``E = expm(h [[J, g], [0, 0]])``. The powers are taken in two
levels, ``i = q B + r`` with ``B = ceil(sqrt(n))``: ``E^r`` and ``(E^B)^q`` by repeated products,
so every sample is at most ``2 sqrt(n)`` products from the one matrix exponential (rounding
~1e-14 relative at n = 6400; checked against the independent oracle of ``tests/exact.py``).

This replaces CVODES on the tail, which takes about half of a hump crossing's steps (a 20 m tail
after a 10 m hump crossing: at 1 m/s, 20 s of free vibration, all the members of a stack at the
slowest member's step count). It is exact only while both tyres stay on the road: the stacks
check every member's contact demand over the whole crossing, tail included, as before
(:class:`busopt.stack.ContactStackedBatch`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["flat_tail_start", "tail_matrices", "expm", "propagate"]

#: Higham's (2005) degree-13 Pade coefficients and the norm up to which it is accurate to double
#: precision without scaling (``theta_13``).
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0, 129060195264000.0,
           10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def flat_tail_start(structure: tuple) -> int:
    """Index of the first of the trailing phases of a crossing ``structure`` (``(front shape,
    rear shape, n_samples)`` per phase) with both wheels on flat road; ``len(structure)`` when the
    last phase is not flat. The first phase is never counted (a crossing keeps one CVODES phase)."""
    m = len(structure)
    while m > 1 and structure[m - 1][0].key == "flat" and structure[m - 1][1].key == "flat":
        m -= 1
    return m


def tail_matrices(values, J_sparsity, C_sparsity) -> tuple:
    """``(J, g, C, d)`` per member from the mapped affine function's values ``(J nz, G^T, C nz,
    D^T)`` over ``K`` members (:func:`busopt.stack.affine_matrices`): ``J`` (K, nx, nx), ``g`` (K, nx),
    ``C`` (K, n_rows, nx), ``d`` (K, n_rows), dense."""
    Jnz, Gt, Cnz, Dt = (np.asarray(v, dtype=float) for v in values)
    K = Jnz.shape[1]
    nx, n_rows = J_sparsity.size1(), C_sparsity.size1()
    J, C = np.zeros((K, nx, nx)), np.zeros((K, n_rows, nx))
    rows, cols = J_sparsity.get_triplet()
    J[:, rows, cols] = Jnz.T
    rows, cols = C_sparsity.get_triplet()
    C[:, rows, cols] = Cnz.T
    g = Gt[-1].reshape(K, nx)
    d = Dt[-1].reshape(K, n_rows)
    return J, g, C, d


def expm(A: np.ndarray) -> np.ndarray:
    """The matrix exponential of every matrix of a batch ``A`` (K, m, m): scaling and squaring of
    the degree-13 Pade approximant, each member scaled by its own power of two (Higham 2005, the
    method of ``scipy.linalg.expm``, which took ~2 ms per 9 x 9 member batched; this ~20 us)."""
    b = _PADE13
    norm = np.abs(A).sum(axis=1).max(axis=1)  # the 1-norm per member
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / _THETA13))).astype(int)
    A = A / (2.0 ** s)[:, None, None]
    eye = np.eye(A.shape[1])
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A2 @ A4
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * eye)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for k in range(int(s.max(initial=0))):
        squared = R @ R
        R = np.where((k < s)[:, None, None], squared, R)
    return R


def _powers(E: np.ndarray, count: int) -> np.ndarray:
    """``E^0 ... E^(count - 1)`` of a batch ``E`` (K, m, m): (K, count, m, m)."""
    out = np.empty((E.shape[0], count) + E.shape[1:])
    out[:, 0] = np.eye(E.shape[1])
    for r in range(1, count):
        out[:, r] = E @ out[:, r - 1]
    return out


def propagate(J: np.ndarray, g: np.ndarray, X0: np.ndarray, n: int) -> np.ndarray:
    """``X`` (K, nx, n): the exact solution of ``dX/dtau = J X + g`` from ``X0`` (K, nx) at
    ``tau = 0, 1/(n-1), ..., 1`` (``n >= 2``), member by member."""
    K, nx = g.shape
    A = np.zeros((K, nx + 1, nx + 1))
    A[:, :nx, :nx], A[:, :nx, nx] = J, g
    E = expm(A / (n - 1))
    B = math.ceil(math.sqrt(n))
    inner = _powers(E, B)  # E^r
    outer = _powers(E @ inner[:, B - 1], math.ceil(n / B))  # (E^B)^q
    Z0 = np.concatenate([X0, np.ones((K, 1))], axis=1)
    starts = outer @ Z0[:, None, :, None]  # (K, Q, nx + 1, 1): the state at each i = q B
    # (K, B (nx + 1), nx + 1) @ (K, nx + 1, Q) -> every sample i = q B + r in one product per member
    Z = inner.reshape(K, B * (nx + 1), nx + 1) @ starts[..., 0].transpose(0, 2, 1)
    Z = Z.reshape(K, B, nx + 1, -1).transpose(0, 2, 3, 1).reshape(K, nx + 1, -1)  # i = q B + r
    return Z[:, :nx, :n]
