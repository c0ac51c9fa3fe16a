"""The ISO 2631-1 weightings applied to sampled accelerations by exact discretisation.

A crossing's acceleration is known at its output samples with its exact rate (the jerk), and
between samples busopt represents it by the cubic Hermite of :mod:`busopt.peaks`. The weighting
filters (:func:`busopt.weighting.weighting_state_space`, ``w' = A w + B a``, ``a_w = C w``) are
linear, so their response to a cubic input over one sample interval is closed form: in the modes
of ``A`` (``A = V diag(lambda) V^-1``, condition of ``V`` 9.7 for Wk, 26 for Wf) each mode obeys
``q' = lambda q + beta a(t)``, and with ``a`` a cubic in ``s = (t - t_k) / h``,

    q(s) = e^(z s) q_k + beta h sum_m p_m s^(m+1) phi_(m+1)(z s),   z = lambda h,

``p_m`` the ``m``-th derivative of the cubic in ``s`` at ``s = 0`` and ``phi_j(x) = sum_k x^k /
(k + j)!`` (Taylor below ``|x| = 1``, the recurrence ``phi_(j+1) = (phi_j - 1/j!) / x`` above).
A phase's samples are uniform in time, so ``z`` and the ``phi`` are computed once per crossing and
phase; what is left per sample is one complex multiply-add per mode, and no stiff ODE is
integrated (the in-model weighted crossing of :mod:`busopt.crossing` is, with BDF, because of the
100 Hz Wk poles). Integrals of functions of ``a_w`` (``int a_w^2``, ``int a_w^4``) are taken by
Gauss-Legendre on every sample interval, ``a_w`` at the nodes exact for the cubic input.

The only approximation is the cubic input between samples (error ``O(h^4 a'''')``); a jump of the
acceleration at a phase boundary (a ramp's slope step) is kept exactly, the filters' transient
after it too. The in-model weighted crossing stays where derivatives are needed (the optimiser's
NLP, the sensitivities); the batches of :class:`busopt.batch.Crossing` use this one.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .peaks import hermite_coefficients
from .weighting import weighting_state_space

__all__ = ["GAUSS_NODES", "FilteredSamples", "phi_functions", "filter_samples"]

#: Gauss-Legendre nodes per sample interval for the integrals of functions of ``a_w``.
GAUSS_NODES = 8
#: Below this ``|x|`` the ``phi`` functions are summed as their Taylor series (the recurrence
#: loses ``1 / |x|`` per step there).
_SERIES_BELOW = 1.0
_SERIES_TERMS = 20
_INVERSE_FACTORIALS = tuple(1.0 / math.factorial(k) for k in range(_SERIES_TERMS + 10))


def phi_functions(x: np.ndarray, order: int) -> np.ndarray:
    """``phi_0 ... phi_order`` at complex ``x`` (any shape): ``phi_j(x) = sum_k x^k / (k + j)!``,
    ``phi_0 = exp``; stacked on a new last axis. Relative error about 1e-15: below ``|x| = 1``
    ``phi_order`` is summed as its Taylor series (20 terms) and the lower ones follow from
    ``phi_j = x phi_(j+1) + 1/j!`` (stable there); above, ``phi_(j+1) = (phi_j - 1/j!) / x``."""
    x = np.asarray(x, dtype=complex)
    out = np.empty(x.shape + (order + 1,), dtype=complex)
    out[..., 0] = np.exp(x)
    small = np.abs(x) < _SERIES_BELOW
    safe = np.where(small, 1.0, x)
    for j in range(1, order + 1):
        out[..., j] = (out[..., j - 1] - _INVERSE_FACTORIALS[j - 1]) / safe
    if small.any():
        xs = x[small]
        series = np.zeros_like(xs)
        for k in range(_SERIES_TERMS, -1, -1):  # Horner
            series = series * xs + _INVERSE_FACTORIALS[k + order]
        low = [series]
        for j in range(order - 1, 0, -1):
            low.append(xs * low[-1] + _INVERSE_FACTORIALS[j])
        out[small, 1:] = np.stack(low[::-1], axis=-1)
    return out


@functools.lru_cache(maxsize=None)
def _modes(name: str) -> tuple:
    """``(lambda, C V, V^-1 B, C B)`` of the weighting ``name``, one mode of each complex pair
    (``Im lambda > 0``: the other's response is the conjugate, so ``a_w = 2 Re(C V q)``)."""
    A, B, C, _ = weighting_state_space(name)
    lam, V = np.linalg.eig(A)
    upper = lam.imag > 0
    if 2 * upper.sum() != lam.size:  # Wk and Wf: four pairs each
        raise ValueError(f"weighting {name!r} has a real pole: its modes are not pairs")
    out = (lam[upper], 2.0 * (C @ V)[0, upper], np.linalg.solve(V, B)[upper, 0], float((C @ B)[0, 0]))
    for array in out[:3]:
        array.setflags(write=False)
    return out


def _interleaved(M: np.ndarray, axis: int) -> np.ndarray:
    """Real ``[Re, -Im]`` rows of complex ``M`` interleaved along ``axis``: a complex array viewed
    as floats times it is ``Re(q M)`` (one real matrix product)."""
    out = np.stack([M.real, -M.imag], axis=axis + 1)
    shape = list(M.shape)
    shape[axis] *= 2
    return out.reshape(shape)


@functools.lru_cache(maxsize=None)
def _gauss(nodes: int) -> tuple:
    """Gauss-Legendre nodes and weights on [0, 1]."""
    s, w = np.polynomial.legendre.leggauss(nodes)
    return 0.5 * (s + 1.0), 0.5 * w


def _input_map(s: np.ndarray, z: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """``G[..., node, m, mode]``: the response of each mode at ``s`` (nodes) to the ``m``-th
    ``s``-derivative of the input at 0, ``beta h s^(m+1) phi_(m+1)(z s)`` with ``z = lambda h``
    (``beta`` already times ``h``)."""
    zs = z[..., None, :] * s[:, None]
    phi = phi_functions(zs, 4)[..., 1:]
    powers = s[:, None, None] ** np.arange(1, 5)
    return np.swapaxes(beta[..., None, :, None] * powers * phi, -1, -2)


@dataclass(frozen=True)
class FilteredSamples:
    """A weighting's output for sampled inputs (leading axes ``(series, crossing)``).

    Attributes
    ----------
    aw, daw : ndarray (S, C, N)
        Weighted acceleration [m/s^2] and its exact rate [m/s^3] at the samples.
    nodes : ndarray (S, C, N - 1, q)
        ``a_w`` [m/s^2] at the Gauss-Legendre nodes of every sample interval.
    weights : ndarray (C, N - 1, q)
        The nodes' quadrature weights [s]: ``int f(a_w) dt`` over interval ``k`` is
        ``sum weights[c, k] f(nodes[..., c, k, :])``; 0 across a phase boundary.
    """

    aw: np.ndarray
    daw: np.ndarray
    nodes: np.ndarray
    weights: np.ndarray

    def running_integral(self, values: np.ndarray) -> np.ndarray:
        """``int_0^t f dt`` at every sample [f's unit times s] from ``values`` = ``f`` at the nodes
        (..., C, N - 1, q): 0 at the first sample."""
        steps = np.sum(values * self.weights, axis=-1)
        out = np.zeros(steps.shape[:-1] + (steps.shape[-1] + 1,))
        np.cumsum(steps, axis=-1, out=out[..., 1:])
        return out


def filter_samples(name: str, t: np.ndarray, a: np.ndarray, da: np.ndarray, runs, nodes: int = GAUSS_NODES
                   ) -> FilteredSamples:
    """Weighting ``name`` applied to inputs known at samples with their rates, filters at rest at
    ``t[:, 0]``.

    Parameters
    ----------
    name : {"Wk", "Wf"}
    t : ndarray (C, N)
        Sample times [s] of each crossing, uniform inside each run (phase), a phase's first
        sample at the previous phase's last time.
    a, da : ndarray (S, C, N)
        Input [m/s^2] and its time derivative [m/s^3], S series per crossing (the axle points).
    runs : list of slice
        The phases: between runs the input may jump (the interval from one run's last sample to
        the next run's first has length 0 and carries the filter state).
    nodes : int
        Gauss-Legendre nodes per interval (0: a_w at the samples only, no integrals).

    Returns
    -------
    FilteredSamples

    Long because the recursion over the samples and the node values are one pass per phase that
    reads top to bottom (the mode algebra is the module docstring's).
    """
    lam, cv, vib, cb = _modes(name)
    s_nodes, w_nodes = _gauss(max(nodes, 1))
    n_series, n_cross, n = a.shape
    q = np.zeros((n_series, n_cross, lam.size), dtype=complex)  # the modes, at rest
    aw, daw = np.empty(a.shape), np.empty(a.shape)
    values = np.zeros((n_series, n_cross, n - 1, nodes))
    weights = np.zeros((n_cross, n - 1, nodes))
    outputs = _interleaved(np.stack([cv, cv * lam], axis=-1), 0)  # (2 modes, 2): a_w, its rate
    for run in runs:
        k0, k1 = run.start, run.stop
        h = (t[:, k0 + 1] - t[:, k0])  # (C,) uniform in the phase
        z, beta = lam * h[:, None], vib * h[:, None]
        mu = np.exp(z)  # (C, modes)
        maps = _input_map(np.concatenate([[1.0], s_nodes[:nodes]]), z, beta)  # (C, 1 + nodes, 4, modes)
        # The cubic in s of every interval, as its derivatives at s = 0: (S, C, k, 4).
        f0, f1 = a[..., k0:k1 - 1], a[..., k0 + 1:k1]
        m0, m1 = da[..., k0:k1 - 1] * h[:, None], da[..., k0 + 1:k1] * h[:, None]
        c3, c2, c1 = hermite_coefficients(f0, f1, m0, m1)
        p = np.stack([f0, c1, 2 * c2, 6 * c3], axis=-1)
        # p times the complex map as one real product: [Re, Im] interleaved, viewed as complex.
        step = np.stack([maps[:, 0].real, maps[:, 0].imag], axis=-1).reshape(n_cross, 4, -1)
        forcing = (p @ step).view(complex)  # (S, C, k, modes)
        Q = np.empty((n_series, n_cross, k1 - k0, lam.size), dtype=complex)
        Q[:, :, 0] = q
        for k in range(k1 - k0 - 1):
            q = mu * q + forcing[:, :, k]
            Q[:, :, k + 1] = q
        both = Q.view(float) @ outputs  # (S, C, k + 1, 2)
        aw[..., k0:k1] = both[..., 0]
        daw[..., k0:k1] = both[..., 1] + cb * a[..., k0:k1]
        if nodes:
            # a_w at the nodes: the modes carried from the interval's start plus the cubic's response.
            carried = _interleaved(np.exp(z[:, None, :] * s_nodes[:, None]) * cv, 2)  # (C, nodes, 2 modes)
            driven = np.real(maps[:, 1:] @ cv)  # (C, nodes, 4)
            values[:, :, k0:k1 - 1] = Q[:, :, :-1].view(float) @ carried.transpose(0, 2, 1) \
                + p @ driven.transpose(0, 2, 1)
            weights[:, k0:k1 - 1] = h[:, None, None] * w_nodes
    return FilteredSamples(aw, daw, values, weights)
