"""Exact derivatives of the spectral mean squares with respect to the bus's parameters, and the
ride NLP's rows as a CasADi function with that Jacobian.

The mean squares of :func:`busopt.spectral.mean_squares` are sums over the grid of ``|H(n)|^2``
(and the axle points' cross term ``Re(H_A conj H_B)``) times the weighted road PSD, so their
derivative along a parameter ``p`` is the same sum of ``2 Re(conj(H) dH/dp)`` (and
``Re(dH_A conj H_B + H_A conj dH_B)``). With ``x = (i w I - A)^-1 B u`` the resolvent identity
``d(i w I - A)^-1 = (i w I - A)^-1 dA (i w I - A)^-1`` gives

    dH/dp = dD u + dC x + C (i w I - A)^-1 (dA x + dB u),

the resolvent applied through the eigenvectors of ``A`` as for ``H`` itself: per parameter a
few products on the grid, all parameters at once on a leading axis. ``dA .. dD`` are the
symbolic Jacobians of the model's state space (:func:`linear_jacobian`).

For the ride NLP (:class:`SpectralRows`) this replaces CasADi's automatic differentiation of the
mapped per-frequency solve (about 6 evaluations a Jacobian, measured): the rows are numpy's
values and their Jacobian the sum above.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .roughness import footprint_filter
from .spectral import FrequencyGrid, linear_function, linear_models, mean_squares, spectral_sums

__all__ = ["linear_jacobian", "mean_square_derivatives", "SpectralRows"]


@functools.lru_cache(maxsize=None)
def linear_jacobian(model_name: str) -> ca.Function:
    """``p -> (dA, dB, dC, dD)``: the Jacobians of :func:`busopt.spectral.linear_function`'s
    outputs with respect to ``p``, each ``(entries, parameters)`` with the entries column-major."""
    lf = linear_function(model_name)
    p = ca.SX.sym("p", lf.size1_in(0))
    return ca.Function(f"linear_jacobian_{model_name}", [p], [ca.densify(ca.jacobian(ca.vec(m), p)) for m in lf(p)])


def _state_space_derivatives(model_name: str, vector, columns) -> list:
    """``dA .. dD`` along the parameters ``columns`` of the model's vector: ``(directions, rows, cols)``."""
    shapes = [linear_function(model_name).size_out(i) for i in range(4)]
    out = []
    for J, (rows, cols) in zip(linear_jacobian(model_name)(vector), shapes):
        J = np.asarray(J, dtype=float)[:, list(columns)]
        out.append(J.T.reshape(len(columns), cols, rows).transpose(0, 2, 1))  # column-major entries
    return out


def mean_square_derivatives(model_name: str, vector, columns, grid: FrequencyGrid, psd, speed: float,
                            seat_fractions, wheelbase: float, contact_length: float = 0.0) -> tuple:
    """The mean squares of :func:`busopt.spectral.mean_squares` (with the axles) of one bus and their
    derivatives along the parameters ``columns`` of its vector.

    Parameters
    ----------
    model_name : str
    vector : array_like
        The bus's parameter vector (:func:`busopt.models.common.pack`).
    columns : sequence of int
        Indices in ``vector`` of the parameters to differentiate by (not the wheelbase's: the rear
        wheel's lag is held).
    grid, psd, speed, seat_fractions
        As :func:`busopt.spectral.mean_squares`.
    wheelbase : float
        L [m].
    contact_length : float
        The tyres' footprint [m].

    Returns
    -------
    (dict, dict, bool)
        The mean squares (leading axis of one bus), their derivatives (leading axis: the
        ``columns``) [unit^2 per parameter unit], and whether the bus is usable (damped, distinct
        modes); if not, the values must not be read.
    """
    lin, usable = linear_models(model_name, np.asarray(vector, dtype=float)[None, :], wheelbase, contact_length)
    dA, dB, dC, dD = _state_space_derivatives(model_name, vector, columns)
    w = 2 * np.pi * grid.n * speed
    iw, s2, e = 1j * w, -w * w, grid.delay(wheelbase)
    u = np.stack([np.ones_like(w), iw, s2, e, iw * e, s2 * e])
    pole = iw - lin.eigenvalues[..., None]  # (1, nx, F)
    x = lin.V @ ((lin.B_modal @ u) / pole)  # (1, nx, F): (i w I - A)^-1 B u
    H = lin.D @ u + lin.C @ x
    dx = lin.V @ ((np.linalg.inv(lin.V) @ (dA @ x + dB @ u)) / pole)
    dH = dD @ u + dC @ x + lin.C @ dx  # (directions, rows, F)
    if contact_length:
        gain = footprint_filter(grid.n, contact_length)
        H, dH = H * gain, dH * gain
    a, b, da, db = H[:, 0], H[:, 1], dH[:, 0], dH[:, 1]
    cross = np.stack([abs(a) ** 2, (a * b.conj()).real, abs(b) ** 2], axis=-2)
    dcross = np.stack([2 * (a.conj() * da).real, (da * b.conj() + a * db.conj()).real, 2 * (b.conj() * db).real],
                      axis=-2)
    power, dpower = abs(H[:, 2:]) ** 2, 2 * (H[:, 2:].conj() * dH[:, 2:]).real
    return (spectral_sums(cross, power, grid, psd, speed, seat_fractions),
            spectral_sums(dcross, dpower, grid, psd, speed, seat_fractions), bool(usable[0]))


class SpectralRows(ca.Callback):
    """One scenario's spectral rows as a CasADi function of the design parameters, in numpy, with
    the exact Jacobian of :func:`mean_square_derivatives`.

    ``design -> (weighted_rms, deflection_rms, tyre_load_rms)``: a_w [m/s^2] at the seats, the
    r.m.s. suspension deflection [m] and dynamic tyre load [N] (zeros without tyres) per axle, as
    :func:`busopt.spectral.comfort_function`, for the bus ``vector`` with ``vector[columns] =
    design``. An unusable design (undamped) gives NaN (IPOPT then shortens its step).
    """

    def __init__(self, name: str, model_name: str, vector, columns, grid: FrequencyGrid, psd, speed: float,
                 seat_fractions, wheelbase: float, contact_length: float, has_tyres: bool):
        ca.Callback.__init__(self)
        self.args = (model_name, np.asarray(vector, dtype=float), list(columns), grid, psd, float(speed),
                     np.asarray(seat_fractions, dtype=float), float(wheelbase), float(contact_length))
        self.has_tyres = has_tyres
        self.sizes = (len(seat_fractions), 2, 2)
        self._jacobian = None
        self.construct(name, {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 3

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(len(self.args[2]), 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.sizes[i], 1)

    def values(self, design, derivatives: bool):
        """``(rows, Jacobians)``: the three outputs and (``derivatives``) their ``(size, design)``
        Jacobians (else None: the rows alone by :func:`busopt.spectral.mean_squares`)."""
        model_name, vector, columns, grid, psd, speed, fractions, wheelbase, footprint = self.args
        vector = vector.copy()
        vector[columns] = np.asarray(design, dtype=float).ravel()
        if derivatives:
            ms, dms, usable = mean_square_derivatives(model_name, vector, columns, *self.args[3:])
        else:
            lin, usable = linear_models(model_name, vector[None, :], wheelbase, footprint)
            ms, dms, usable = mean_squares(lin, grid, psd, speed, fractions), None, bool(usable[0])
        if not usable:
            return [np.full(n, np.nan) for n in self.sizes], [np.full((n, len(columns)), np.nan) for n in self.sizes]
        keys = ("aw2", "deflection2") + (("tyre_load2",) if self.has_tyres else ())
        rows, jacobians = [], []
        for key in keys:
            r = np.sqrt(ms[key][0])
            rows.append(r)
            if derivatives:
                jacobians.append((dms[key] / (2 * r)).T)  # d sqrt(m) = dm / (2 sqrt(m))
        if not self.has_tyres:
            rows.append(np.zeros(2))
            jacobians.append(np.zeros((2, len(columns))))
        return rows, jacobians

    def eval(self, arg):
        return self.values(arg[0], False)[0]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _RowsJacobian(name, self, opts)  # kept: CasADi holds a reference only
        return self._jacobian


class _RowsJacobian(ca.Callback):
    """The Jacobian function of a :class:`SpectralRows`: ``(design, rows...) -> (d rows / d design)``."""

    def __init__(self, name: str, rows: SpectralRows, opts):
        ca.Callback.__init__(self)
        self.rows = rows
        self.construct(name, opts)

    def get_n_in(self):
        return 4

    def get_n_out(self):
        return 3

    def get_sparsity_in(self, i):
        return self.rows.get_sparsity_in(0) if i == 0 else self.rows.get_sparsity_out(i - 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.rows.sizes[i], len(self.rows.args[2]))

    def eval(self, arg):
        return self.rows.values(arg[0], True)[1]
