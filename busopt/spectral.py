"""Stationary response of a linear model to a random road, exactly, in the frequency domain.

The models are linear in their states and road inputs (``halfcar4`` about static contact, its tyres
never lifting off), so the model's own CasADi equations give, by ``ca.jacobian`` at rest,

    X' = A X + B u,    q = C X + D u,    u = [y_A, y_A', y_A'', y_B, y_B', y_B''],

with ``q`` the outputs of :data:`OUTPUTS` (axle-point accelerations, suspension deflections, tyre
loads): no second copy of the physics. At a speed ``v`` a road of spatial frequency ``n``
[cycles/m] is a time frequency ``f = n v`` under the front wheel and the same, delayed by
``L / v``, under the rear one, so the response to a unit road amplitude is

    H(n) = (C (i w I - A)^-1 B + D) u(n),   w = 2 pi n v,
    u(n) = [1, i w, -w^2, e, i w e, -w^2 e],  e = exp(-i 2 pi n L).

Mean squares: with the one-sided road PSD ``Gd(n)`` [m^3] and ``S(f) df = Gd(n) dn``,

    E[q^2] = int |W(n v)|^2 |H_q(n)|^2 Gd(n) dn       (W = 1, Wk or Wf of ISO 2631-1),

evaluated by Simpson's rule in ``s = ln n + n / n_k`` on :class:`FrequencyGrid` (:data:`DEFAULT_FREQUENCIES`
points over the ISO band; measured against adaptive ``quad`` in ``tests/test_ride.py``): uniform in
``ln n`` at the long wavelengths, where the resonances are, and uniform in ``n`` above the knee
``n_k`` (:data:`GRID_KNEE`), where the rear wheel's lag ``exp(-i 2 pi n L)`` oscillates once per
``1 / L`` cycles/m. ``(i w I - A)^-1`` is applied through the eigenvectors of ``A`` (computed
once per bus), so a speed costs a few vector operations on the grid.

A tyre footprint (``bus.tyre_contact_length = l > 0``, ``halfcar4``) averages the road over the
patch: a centred box filter, which multiplies ``H(n)`` by the real ``sinc(n l)`` and the road PSD by
``sinc(n l)^2`` (:func:`busopt.roughness.footprint_filter`), exactly as the time-domain engine's
averaged road (:mod:`busopt.footprint`) does for a closed-form feature.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .bus import Bus, ParameterError
from .models import contact_length, get_model
from .models.common import RoadInput, model_equations, output_rows, pack, unpack
from .roughness import footprint_filter
from .weighting import weighting_gain_squared

__all__ = ["OUTPUTS", "DEFAULT_FREQUENCIES", "GRID_KNEE", "LinearModel", "FrequencyGrid", "linear_function", "linear_model",
           "linear_models", "road_response", "spectral_sums",
           "mean_squares", "sweep", "comfort_function", "second_order"]

#: The rows of ``q``: axle-point accelerations [m/s^2], suspension deflections [m], dynamic tyre
#: loads [N] (zero rows for a model without tyres, see :attr:`LinearModel.has_tyres`).
OUTPUTS = ("acceleration_front", "acceleration_rear", "deflection_front", "deflection_rear",
           "tyre_load_front", "tyre_load_rear")
#: Number of road inputs: height, its rate and acceleration under each wheel.
N_INPUTS = 6
#: Simpson points of the ride quadrature by default: the city bus's r.m.s. accelerations and
#: deflections (12 seats, 1-30 m/s, halfcar and halfcar4) within 1.3e-7 of a 40 001-point
#: grid (measured); the grid uniform in ln n alone needed 2001 points for 1.4e-7.
DEFAULT_FREQUENCIES = 601
#: The knee n_k [cycles/m] of the grid variable s = ln n + n / n_k. The error of the log grid
#: came from the lag's oscillation at short wavelengths (2 pi L dn per point: 0.29 rad at 2.83
#: cycles/m with 2001 points); measured at 501 points (city bus, halfcar / halfcar4): knee 0.05
#: 2.5e-5 / 1.9e-4, 0.1 1.2e-6 / 4.9e-6, 0.2 1.5e-7 / 1.8e-7, 0.3 1.9e-7 / 2.6e-7, 0.5 and up worse
#: at fewer points (401: 0.3 4.7e-7 / 6.5e-7, 1.0 2.6e-6 / 3.6e-6, none 1.3e-4 / 1.8e-4).
GRID_KNEE = 0.3


@functools.lru_cache(maxsize=None)
def linear_function(model_name: str) -> ca.Function:
    """``p -> (A, B, C, D)`` of a model at rest (CasADi, differentiable in the parameters ``p``).

    Built once per model from its ``equations`` by ``ca.jacobian`` at ``X = 0``, ``u = 0``. The
    deflections are the model's ``deflection_SIDE`` rows where it has them (body over wheel), else
    ``z - y`` of the axle point; the tyre loads its ``tyre_force_SIDE`` rows (their static part
    drops out of the Jacobian).
    """
    model = get_model(model_name)
    X = ca.SX.sym("X", len(model.states))
    u = ca.SX.sym("u", N_INPUTS)
    P = ca.SX.sym("p", len(model.parameters))
    dXdt, motion, rows = model_equations(model, X, RoadInput(*(u[i] for i in range(N_INPUTS))), unpack(model, P))
    names = output_rows(model)
    zero = 0 * X[0]
    q = ca.vertcat(
        motion.ddz_front, motion.ddz_rear,
        rows["deflection_front"] if "deflection_front" in names else motion.z_front - u[0],
        rows["deflection_rear"] if "deflection_rear" in names else motion.z_rear - u[3],
        rows.get("tyre_force_front", zero), rows.get("tyre_force_rear", zero),
    )
    jac = [ca.jacobian(dXdt, X), ca.jacobian(dXdt, u), ca.jacobian(q, X), ca.jacobian(q, u)]
    at_rest = ca.substitute(jac, [X, u], [ca.DM.zeros(X.shape), ca.DM.zeros(u.shape)])
    return ca.Function(f"linear_{model_name}", [P], at_rest, ["p"], ["A", "B", "C", "D"])


@dataclass(frozen=True)
class LinearModel:
    """A model's linear system at rest for one bus, with the eigen-decomposition of ``A``; or for a
    batch of buses of one wheelbase (:func:`linear_models`): every array then has a leading axis
    of the buses, which :func:`road_response` and :func:`mean_squares` carry through (not :func:`sweep`).

    Attributes
    ----------
    A, B, C, D : ndarray
        State space of the module docstring [SI].
    eigenvalues : ndarray
        Of ``A`` [1/s], all with negative real parts.
    V : ndarray
        The eigenvectors of ``A`` (columns).
    B_modal : ndarray
        ``V^-1 B``.
    wheelbase : float
        L [m].
    has_tyres : bool
        Whether the tyre-load rows are the model's (``halfcar4``) or zero.
    contact_length : float
        The tyres' footprint l [m] (0: point contact), applied by :func:`road_response`.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    eigenvalues: np.ndarray
    V: np.ndarray
    B_modal: np.ndarray
    wheelbase: float
    has_tyres: bool
    contact_length: float = 0.0


def _modes(A: np.ndarray) -> tuple:
    """``(eigenvalues, V, V^-1, defect)`` of ``A`` (``..., nx, nx``); ``defect`` per matrix: 0 stable,
    1 an undamped mode (real part ``>= 0``), 2 (nearly) repeated modes (``cond(V) > 1e8``, a
    defective ``A``: not met by a damped bus). ``V`` of a defective matrix is replaced by ``I``."""
    lam, V = np.linalg.eig(A)
    undamped = np.max(lam.real, axis=-1) >= -1e-9 * np.maximum(1.0, np.max(np.abs(lam), axis=-1))
    repeated = np.linalg.cond(V) > 1e8
    V = np.where(repeated[..., None, None], np.eye(A.shape[-1]), V)
    return lam, V, np.linalg.inv(V), np.where(undamped, 1, np.where(repeated, 2, 0))


def linear_model(bus: Bus, model: str = "halfcar") -> LinearModel:
    """The linear system of ``model`` for ``bus`` (numbers), ready for :func:`road_response`.

    Raises
    ------
    ParameterError
        When the model is not asymptotically stable (an undamped mode: ``paper``, or zero
        damping): its stationary response to a random road is unbounded; or a tyre footprint
        (``tyre_contact_length``) on a model without tyres (:func:`busopt.models.contact_length`).
    """
    module = get_model(model)
    footprint = contact_length(bus, module)
    A, B, C, D = (np.asarray(m, dtype=float) for m in linear_function(model)(pack(module, bus)))
    lam, V, Vinv, defect = _modes(A)
    if defect == 1:
        raise ParameterError(
            f"run.model = {model!r} with bus.c_front = {bus.c_front:g}, c_rear = {bus.c_rear:g} N s/m has an undamped "
            "mode: its stationary response to a random road is unbounded; use a damped 'halfcar' or 'halfcar4'")
    if defect == 2:
        raise ParameterError(f"run.model = {model!r}: the bus's modes are (nearly) repeated; perturb a parameter")
    L = bus.cg_to_front_axle + bus.cg_to_rear_axle
    tyres = "tyre_force_front" in output_rows(module)
    return LinearModel(A, B, C, D, lam, V, Vinv @ B, float(L), tyres, float(footprint))


def linear_models(model: str, vectors, wheelbase: float, contact_length: float = 0.0) -> tuple:
    """The linear systems of many parameter vectors of one model at once (a design scan).

    Parameters
    ----------
    model : str
    vectors : array_like
        ``(buses, parameters)``: :func:`busopt.models.common.pack` of each bus.
    wheelbase : float
        L [m], the same for every bus.
    contact_length : float
        The tyres' footprint [m], the same for every bus (checked by the caller's :func:`linear_model`).

    Returns
    -------
    (LinearModel, ndarray of bool)
        The batch (leading axis: the buses) and which buses are usable (asymptotically stable,
        distinct modes: the conditions :func:`linear_model` raises on); the others hold ``V = I``
        and must not be read.
    """
    vectors = np.atleast_2d(np.asarray(vectors, dtype=float))
    count = vectors.shape[0]
    # one mapped CasADi call: its outputs are the buses' matrices side by side (rows x count*cols)
    mats = [np.asarray(m, dtype=float) for m in linear_function(model).map(count)(vectors.T)]
    A, B, C, D = (m.reshape(m.shape[0], count, -1).transpose(1, 0, 2) for m in mats)
    lam, V, Vinv, defect = _modes(A)
    tyres = "tyre_force_front" in output_rows(get_model(model))
    return LinearModel(A, B, C, D, lam, V, Vinv @ B, float(wheelbase), tyres, float(contact_length)), defect == 0


@dataclass(frozen=True, eq=False)
class FrequencyGrid:
    """Spatial frequencies ``n`` [cycles/m] over a band, uniform in ``s = ln n + n / GRID_KNEE``,
    with Simpson weights in ``s`` (module docstring).

    ``sum(weights * g(n)) ~ int_lo^hi g(n) dn`` (``points`` odd, at least 3).
    """

    n: np.ndarray
    weights: np.ndarray
    _delays: dict = field(default_factory=dict, repr=False)

    def delay(self, wheelbase: float) -> np.ndarray:
        """``exp(-i 2 pi n L)`` on the grid, the rear wheel's lag [-], computed once per wheelbase [m]."""
        if wheelbase not in self._delays:
            self._delays[wheelbase] = np.exp(-2j * math.pi * self.n * wheelbase)
        return self._delays[wheelbase]

    @classmethod
    def over(cls, band: tuple, points: int = DEFAULT_FREQUENCIES) -> "FrequencyGrid":
        if isinstance(points, bool) or not isinstance(points, int) or points < 3 or points % 2 == 0:
            raise ParameterError(f"ride.frequencies = {points!r} must be an odd whole number >= 3")
        from scipy.special import lambertw  # here: its import costs ~0.15 s, every command paid it

        lo, hi = band
        k = GRID_KNEE
        s = np.linspace(math.log(lo) + lo / k, math.log(hi) + hi / k, points)
        n = k * np.real(lambertw(np.exp(s) / k))  # the inverse of s = ln n + n / k
        n = n - (np.log(n) + n / k - s) / (1 / n + 1 / k)  # one Newton step: n(s) to rounding
        n[[0, -1]] = lo, hi
        simpson = np.ones(points)
        simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
        return cls(n, simpson * (s[1] - s[0]) / 3.0 / (1 / n + 1 / k))


#: Columns per BLAS call of :func:`_product`.
BLAS_COLUMNS = 1024


def _product(M: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``M @ X`` (``..., r, k`` by ``..., k, F``) in blocks of :data:`BLAS_COLUMNS` columns: numpy's @
    beat sums of broadcast products (CPU, loaded: one bus (8 x 6) @ (6 x 601) 0.016 against 0.075
    ms, 128 buses 0.8 against 9.7 ms), but OpenBLAS threads a larger product and its threads wait on
    the shared machine: (8 x 6) @ (6 x 2001) took 6.4 ms CPU at once, 0.06 ms in blocks (measured)."""
    if X.shape[-1] <= BLAS_COLUMNS:
        return M @ X
    return np.concatenate([M @ X[..., i:i + BLAS_COLUMNS] for i in range(0, X.shape[-1], BLAS_COLUMNS)], axis=-1)


def road_response(lin: LinearModel, n, speed: float, rows=None, delay=None) -> np.ndarray:
    """``H(n)`` to a unit road height, complex, shape (len(rows), len(n)) (a batch: (buses, rows,
    len(n))): the tyres' footprint filter ``sinc(n l)`` included (``lin.contact_length``).

    Parameters
    ----------
    lin : LinearModel
    n : array_like
        Spatial frequencies [cycles/m].
    speed : float or ndarray
        v [m/s] (an array: one speed per entry of ``n``, same shape).
    rows : (C, D), optional
        Output rows to evaluate, as real matrices over the states and the inputs (with the
        batch's leading axis); default every row of :data:`OUTPUTS` (``C = lin.C``, ``D = lin.D``).
    delay : ndarray, optional
        ``exp(-i 2 pi n L)`` if already known (:meth:`FrequencyGrid.delay`).
    """
    n = np.asarray(n, dtype=float)
    C, D = (lin.C, lin.D) if rows is None else rows
    w = 2 * math.pi * n * speed
    iw, s2 = 1j * w, -w * w
    e = np.exp(-2j * math.pi * n * lin.wheelbase) if delay is None else delay
    u = np.stack([np.ones_like(w), iw, s2, e, iw * e, s2 * e])  # (6, F)
    modal = _product(lin.B_modal, u) / (iw - lin.eigenvalues[..., None])
    out = _product(D, u) + _product(C @ lin.V, modal)
    if lin.contact_length:
        out *= footprint_filter(n, lin.contact_length)
    return out


def _cross_terms(front: np.ndarray, rear: np.ndarray) -> tuple:
    """``|H_A|^2``, ``Re(H_A conj H_B)``, ``|H_B|^2`` in real arithmetic on the parts (no complex temporaries)."""
    fr, fi, rr, ri = front.real, front.imag, rear.real, rear.imag
    return fr * fr + fi * fi, fr * rr + fi * ri, rr * rr + ri * ri


def mean_squares(lin: LinearModel, grid: FrequencyGrid, psd: np.ndarray, speed: float, seat_fractions,
                 axles: bool = True) -> dict:
    """Stationary mean squares of the seats' (and axles') responses at one speed.

    A body point ``w = x_seat / L`` moves as ``(1 - w) front + w rear``, so its mean square is
    ``(1 - w)^2 P_ff + 2 w (1 - w) P_fr + w^2 P_rr`` with the axle points' (cross-)spectral
    integrals ``P``: three integrals per weighting serve every seat (as the crossing's
    ``seat_integrals`` do in the time domain).

    Parameters
    ----------
    lin : LinearModel
        One bus, or a batch (:func:`linear_models`): every result then has the buses' leading axis.
    grid : FrequencyGrid
    psd : ndarray
        Gd(n) [m^3] on ``grid.n``.
    speed : float
        v [m/s].
    seat_fractions : array_like
        ``x_seat / L`` per seat (0 front axle, 1 rear axle).
    axles : bool
        Also the deflections and tyre loads (else only the seats' accelerations: the fast path).

    Returns
    -------
    dict
        ``a2``, ``aw2`` (Wk), ``awf2`` (Wf): arrays over the seats [m^2/s^4]; with ``axles``
        ``deflection2`` [m^2] and ``tyre_load2`` [N^2]: arrays (front, rear).
    """
    rows = slice(0, len(OUTPUTS) if axles else 2)
    H = road_response(lin, grid.n, speed, (lin.C[..., rows, :], lin.D[..., rows, :]), grid.delay(lin.wheelbase))
    cross = np.stack(_cross_terms(H[..., 0, :], H[..., 1, :]), axis=-2)
    power = H[..., 2:, :].real ** 2 + H[..., 2:, :].imag ** 2 if axles else None
    return spectral_sums(cross, power, grid, psd, speed, seat_fractions)


def spectral_sums(cross: np.ndarray, power, grid: FrequencyGrid, psd: np.ndarray, speed: float, seat_fractions) -> dict:
    """The mean squares of :func:`mean_squares` from the integrands on the grid: ``cross`` (``..., 3,
    F``) the axle points' ``|H_A|^2``, ``Re(H_A conj H_B)``, ``|H_B|^2``; ``power`` (``..., 4, F``)
    ``|H_q|^2`` of the deflections and tyre loads, or None. Linear in both, so it maps their
    derivatives too (:mod:`busopt.spectral_derivatives`)."""
    weighted = grid.weights * psd
    f = grid.n * speed
    kinds = np.stack([weighted, weighted * weighting_gain_squared("Wk", f), weighted * weighting_gain_squared("Wf", f)])
    w = np.asarray(seat_fractions, dtype=float)
    seats = np.einsum("...ck,cs->...sk", cross @ kinds.T, np.stack([(1 - w) ** 2, 2 * w * (1 - w), w * w]))
    out = {"a2": seats[..., 0], "aw2": seats[..., 1], "awf2": seats[..., 2]}
    if power is not None:
        axles = power @ weighted
        out.update(deflection2=axles[..., :2], tyre_load2=axles[..., 2:])
    return out


#: Speeds per block of :func:`sweep` (a block holds ~ 8 x 8 x 601 complex numbers).
SWEEP_BLOCK = 8


def sweep(lin: LinearModel, grid: FrequencyGrid, psd: np.ndarray, speeds, seat_fractions) -> dict:
    """The seats' mean squares of :func:`mean_squares` (``axles=False``) at many speeds at once.

    The speeds and frequencies are flattened into one axis, a block of :data:`SWEEP_BLOCK` speeds
    at a time, so that numpy's per-call overhead is paid once per block (measured: 40 speeds in
    ~1/3 of 40 single calls).

    Returns
    -------
    dict
        ``a2``, ``aw2``, ``awf2``: arrays (speeds, seats) [m^2/s^4].
    """
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    w = np.asarray(seat_fractions, dtype=float)
    mix = np.stack([(1 - w) ** 2, 2 * w * (1 - w), w * w])  # (3, seats)
    weighted = grid.weights * psd
    blocks = []
    for i in range(0, speeds.size, SWEEP_BLOCK):
        v = speeds[i:i + SWEEP_BLOCK]
        n = np.tile(grid.n, v.size)
        H = road_response(lin, n, np.repeat(v, grid.n.size), (lin.C[:2], lin.D[:2]),
                          np.tile(grid.delay(lin.wheelbase), v.size))
        cross = np.stack(_cross_terms(H[0].reshape(v.size, -1), H[1].reshape(v.size, -1)))
        f = n * np.repeat(v, grid.n.size)
        gains = np.stack([np.ones_like(f), weighting_gain_squared("Wk", f), weighting_gain_squared("Wf", f)])
        P = np.einsum("cvf,kvf->vck", cross * weighted, gains.reshape(3, v.size, -1))  # (speeds, 3 cross, 3 kinds)
        blocks.append(np.einsum("vck,cs->vsk", P, mix))
    out = np.concatenate(blocks)
    return {"a2": out[..., 0], "aw2": out[..., 1], "awf2": out[..., 2]}


def second_order(model_name: str) -> bool:
    """Whether the model's ``A`` is ``[[0, I], [A_k, A_c]]`` at every parameter value (positions, then
    their rates: ``halfcar``, ``halfcar4``), checked on its symbolic Jacobian."""
    A = linear_function(model_name)(ca.SX.sym("p", len(get_model(model_name).parameters)))[0]
    nx, m = A.shape[0], A.shape[0] // 2
    if nx % 2 or not A[:m, :].is_constant():
        return False
    return bool(np.array_equal(np.array(ca.evalf(A[:m, :])), np.hstack([np.zeros((m, m)), np.eye(m)])))


def _complex_solve(Gr, Gi, cr, ci) -> tuple:
    """``z = G^-1 c`` for a complex ``m x m`` matrix ``G = Gr + i Gi`` (SX, real and imaginary parts)
    by Gaussian elimination without pivoting, in scalars.

    Without pivoting because every pivot of the models' ``-A_k - w^2 I - i w A_c`` is nonzero: its
    diagonal is ``k_jj / m_jj - w^2 + i w c_jj / m_jj`` of a mass with positive spring and damper
    (real part ``> 0`` at ``w = 0``, imaginary part ``> 0`` beyond), and the elimination keeps the
    system's physical couplings small against the diagonal (checked against numpy's pivoted
    complex solve through the eigenvectors to 1e-10, ``tests/test_ride.py``, and against
    ``numpy.linalg.solve`` of the full state space on every preset and its stiff, soft, lightly and
    heavily damped, stiff- and soft-tyred extremes at 1-30 m/s: 2.4e-12 of each term's largest value,
    ``tests/test_spectral_elimination.py``). A quarter of the
    instructions of ``ca.solve`` on the real 2m system (halfcar 86 instead of 206, halfcar4 508
    instead of 1324).
    """
    m = Gr.shape[0]
    ar = [[Gr[i, j] for j in range(m)] for i in range(m)]
    ai = [[Gi[i, j] for j in range(m)] for i in range(m)]
    br, bi = [cr[i] for i in range(m)], [ci[i] for i in range(m)]

    def divide(xr, xi, yr, yi):
        d = yr * yr + yi * yi
        return (xr * yr + xi * yi) / d, (xi * yr - xr * yi) / d

    for k in range(m):
        for i in range(k + 1, m):
            fr, fi = divide(ar[i][k], ai[i][k], ar[k][k], ai[k][k])
            for j in range(k + 1, m):
                ar[i][j], ai[i][j] = (ar[i][j] - (fr * ar[k][j] - fi * ai[k][j]),
                                      ai[i][j] - (fr * ai[k][j] + fi * ar[k][j]))
            br[i], bi[i] = br[i] - (fr * br[k] - fi * bi[k]), bi[i] - (fr * bi[k] + fi * br[k])
    zr, zi = [0] * m, [0] * m
    for i in reversed(range(m)):
        sr, si = br[i], bi[i]
        for j in range(i + 1, m):
            sr, si = sr - (ar[i][j] * zr[j] - ai[i][j] * zi[j]), si - (ar[i][j] * zi[j] + ai[i][j] * zr[j])
        zr[i], zi[i] = divide(sr, si, ar[i][i], ai[i][i])
    return ca.vertcat(*zr), ca.vertcat(*zi)


def _resolvent(A, b_re, b_im, w, reduced: bool) -> tuple:
    """Real and imaginary parts of ``x = (i w I - A)^-1 b`` (SX).

    ``reduced`` (:func:`second_order`): with ``x = [x1; x2]``, ``x2 = i w x1 - b1`` and
    ``(-A_k - w^2 I - i w A_c) x1 = b2 + (i w I - A_c) b1``, an m x m complex system for the m
    positions (:func:`_complex_solve`) instead of ``ca.solve`` on the real 2 nx = 4m system
    (instructions per frequency with the output rows: halfcar 1221 before, halfcar4 7617).
    """
    nx = A.shape[0]
    if not reduced:
        eye = ca.SX.eye(nx)
        x = ca.solve(ca.blockcat([[-A, -w * eye], [w * eye, -A]]), ca.vertcat(b_re, b_im))
        return x[:nx], x[nx:]
    m = nx // 2
    Ak, Ac = A[m:, :m], A[m:, m:]
    b1r, b1i, b2r, b2i = b_re[:m], b_im[:m], b_re[m:], b_im[m:]
    x1r, x1i = _complex_solve(-Ak - w * w * ca.SX.eye(m), -w * Ac,
                              b2r - w * b1i - Ac @ b1r, b2i + w * b1r - Ac @ b1i)
    return ca.vertcat(x1r, -w * x1i - b1r), ca.vertcat(x1i, w * x1r - b1i)


@functools.lru_cache(maxsize=None)
def _frequency_terms(model_name: str) -> ca.Function:
    """One frequency in real arithmetic: ``(A, B, C, D, n, v, L) -> terms`` (7 x 1): ``|H_A|^2``,
    ``Re(H_A conj H_B)``, ``|H_B|^2`` of the two axle-point accelerations, then ``|H_q|^2`` of the
    deflections and tyre loads (rows 2-5 of :data:`OUTPUTS`); ``A, B, C, D`` with the sparsity of
    :func:`linear_function`'s outputs (the structural zeros cost nothing)."""
    lf = linear_function(model_name)
    A, B, C, D = (ca.SX.sym(name, lf.sparsity_out(i)) for i, name in enumerate("ABCD"))
    n, v, L = ca.SX.sym("n"), ca.SX.sym("v"), ca.SX.sym("L")
    w, c, s = 2 * ca.pi * n * v, ca.cos(2 * ca.pi * n * L), ca.sin(2 * ca.pi * n * L)
    u_re = ca.vertcat(1, 0, -w * w, c, w * s, -w * w * c)  # u = [1, i w, -w^2] (1, e), e = c - i s
    u_im = ca.vertcat(0, w, 0, -s, w * c, w * w * s)
    x_re, x_im = _resolvent(A, B @ u_re, B @ u_im, w, second_order(model_name))
    re, im = C @ x_re + D @ u_re, C @ x_im + D @ u_im
    terms = ca.vertcat(re[0] ** 2 + im[0] ** 2, re[0] * re[1] + im[0] * im[1], re[1] ** 2 + im[1] ** 2,
                       re[2:] ** 2 + im[2:] ** 2)
    return ca.Function("frequency_terms", [A, B, C, D, n, v, L], [terms])


@functools.lru_cache(maxsize=None)
def comfort_function(model_name: str, seats: int, band: tuple, frequencies: int = DEFAULT_FREQUENCIES,
                     contact_length: float = 0.0) -> ca.Function:
    """Spectral comfort as a differentiable CasADi function, for an optimiser.

    ``(p, v, w, gd, waviness) -> (weighted_rms, rms, sickness_rms, deflection_rms, tyre_load_rms)``:
    the stationary a_w (Wk), unweighted r.m.s. and Wf-weighted r.m.s. at body points ``w = x_seat
    / L`` (``seats x 1``) [m/s^2], and the r.m.s. suspension deflection [m] and dynamic tyre load
    [N] of the front and the rear axle (``2 x 1``; zeros for a model without tyres) for the model's
    parameter vector ``p`` (:func:`busopt.models.common.pack`) at speed ``v`` [m/s] on an ISO 8608
    road of roughness ``gd`` [m^3] and ``waviness`` over ``band`` [cycles/m]. The same equations
    and quadrature as :func:`mean_squares`, in real arithmetic: the resolvent by ``ca.solve`` of a
    real system per frequency (:func:`_resolvent`), mapped over the grid; a tyre footprint of
    ``contact_length`` [m] weights the grid by ``sinc(n l)^2`` (module docstring). Built once per
    (model, seats, band, frequencies, contact_length).
    """
    model = get_model(model_name)
    grid = FrequencyGrid.over(tuple(band), frequencies)
    p = ca.MX.sym("p", len(model.parameters))
    v, gd, wav = ca.MX.sym("v"), ca.MX.sym("gd"), ca.MX.sym("waviness")
    w = ca.MX.sym("w", seats)
    A, B, C, D = linear_function(model_name)(p)
    L = unpack(model, p).cg_to_front_axle + unpack(model, p).cg_to_rear_axle
    n = ca.DM(grid.n).T
    terms = _frequency_terms(model_name).map(frequencies)(A, B, C, D, n, v, L)  # 7 x F
    weighted = ca.DM(grid.weights * footprint_filter(grid.n, contact_length) ** 2).T * gd * (n / 0.1) ** (-wav)
    f = n * v
    kinds = ca.vertcat(weighted, weighted * weighting_gain_squared("Wk", f), weighted * weighting_gain_squared("Wf", f))
    P = terms[:3, :] @ kinds.T  # 3 cross terms x 3 kinds
    mix = ca.horzcat((1 - w) ** 2, 2 * w * (1 - w), w * w)  # seats x 3
    axles = terms[3:, :] @ weighted.T  # deflections, tyre loads (mean squares)
    # sqrt(0) has no derivative: a model without tyres reports exact zeros instead
    tyres = ca.sqrt(axles[2:]) if "tyre_force_front" in output_rows(model) else ca.MX.zeros(2, 1)
    out = [ca.sqrt(mix @ P[:, k]) for k in (1, 0, 2)] + [ca.sqrt(axles[:2]), tyres]
    return ca.Function(f"spectral_comfort_{model_name}", [p, v, w, gd, wav], out,
                       ["p", "v", "w", "gd", "waviness"],
                       ["weighted_rms", "rms", "sickness_rms", "deflection_rms", "tyre_load_rms"])
