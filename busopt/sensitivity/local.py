"""Exact local derivatives of the criteria of a crossing with respect to its parameters.

For one road and one bus, :class:`LocalModel` builds once a CasADi function of the bus vector, the
speed and the road parameters (:mod:`busopt.sensitivity.parameters`) whose outputs are the
crossing's output rows, the ISO 2631-1 integrals' metrics of the seats asked for and the sample
times, and whose Jacobian with respect to every selected parameter comes from CVODES *forward*
sensitivities (``casadi.jtimes`` with one seed per parameter: forward mode, never the adjoint of
casadi#4383) in one augmented integration per scenario. The road vector enters through its closed
form, so a feature's dimensions and the wheelbase move the phase boundaries by the chain rule.
Seeds are scaled by the parameters' magnitudes, so that every sensitivity has the magnitude of the
output it belongs to under CVODES' error control.

Peaks are continuous peaks (the cubic Hermite interpolant of the samples and their exact time
derivative, as :func:`busopt.peaks.hermite_peak`); their derivative is the envelope theorem's:
the derivative of the interpolant at the arg-max, holding the arg-max fixed. When two distinct
peaks tie within :data:`TIE_TOLERANCE` the peak is not differentiable: the record says so and
gives both one-sided derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..bus import ParameterError
from ..crossing import (OUTPUT_ROW, evaluate, model_output_row, seat_comfort, suspension_deflection_rows,
                        weighted_crossing_function)
from ..models import contact_length, get_model, parameter_vector
from ..models.common import parameter_names
from ..peaks import hermite_coefficients, hermite_cubic, stationary_points
from ..phases import crossing_inputs, exposure_phases, plan_phases
from .augmented import output_derivatives, sensitivity_crossing_function
from .parameters import road_vector_function

__all__ = ["QUANTITIES", "TIE_TOLERANCE", "Output", "LocalValue", "LocalModel", "elasticities"]

#: The quantities a criterion may be (keys of ``summary.json``), whole crossing.
QUANTITIES = ("peak_acceleration", "weighted_rms", "vdv", "peak_deflection")
#: Two peaks within this fraction of each other tie: the peak's derivative is then one-sided.
TIE_TOLERANCE = 1e-6
_WEIGHTED = ("weighted_rms", "vdv")


@dataclass(frozen=True)
class Output:
    """A criterion: a quantity at a body point.

    Attributes
    ----------
    point : str
        ``front_axle``, ``rear_axle`` or ``seat@X`` (as in ``summary.json``).
    x_seat : float
        [m behind the front axle]; the axles' are 0 and the wheelbase.
    quantity : str
        One of :data:`QUANTITIES`; ``peak_deflection`` at the axles only.
    """

    point: str
    x_seat: float
    quantity: str

    @property
    def name(self) -> str:
        return f"{self.point}:{self.quantity}"


@dataclass(frozen=True)
class LocalValue:
    """A criterion's value and its derivatives at one scenario.

    Attributes
    ----------
    value : float
        In the quantity's SI unit.
    gradient : ndarray
        dy/dp per parameter [unit of y per unit of p].
    tie : bool
        Two distinct peaks tie within :data:`TIE_TOLERANCE`: ``gradient`` is the arg-max peak's,
        ``right``/``left`` the one-sided derivatives (p increasing / decreasing).
    right, left : ndarray or None
    """

    value: float
    gradient: np.ndarray
    tie: bool = False
    right: np.ndarray | None = None
    left: np.ndarray | None = None


def elasticities(value: float, gradient, nominal) -> np.ndarray:
    """d ln y / d ln p = (p / y) dy/dp per parameter (NaN where y = 0)."""
    gradient, nominal = np.asarray(gradient, float), np.asarray(nominal, float)
    if value == 0:
        return np.full(gradient.shape, np.nan)
    return gradient * nominal / value


def _hermite_candidates(t, f, df, runs):
    """The intervals that may hold the peak (or a peak within :data:`TIE_TOLERANCE` of it): their
    first sample index, the max of |Hermite interpolant| on each and its position s in [0, 1].

    On an interval the interpolant departs from its end values by at most ``4/27 h (|f0'| + |f1'|)``
    (the largest |h10|, |h11|), so only intervals whose bound reaches the samples' maximum are solved.
    """
    idx = np.concatenate([np.arange(run.start, run.stop - 1) for run in runs])
    h = t[idx + 1] - t[idx]
    ends = np.maximum(np.abs(f[idx]), np.abs(f[idx + 1]))
    bound = ends + (4 / 27 + 1e-9) * h * (np.abs(df[idx]) + np.abs(df[idx + 1]))
    idx, h = idx[bound >= ends.max() * (1 - 2 * TIE_TOLERANCE)], h[bound >= ends.max() * (1 - 2 * TIE_TOLERANCE)]
    f0, f1 = f[idx], f[idx + 1]
    m0, m1 = df[idx] * h, df[idx + 1] * h
    a, b, c = hermite_coefficients(f0, f1, m0, m1)
    best_v, best_s = np.abs(f0), np.zeros(idx.size)
    end = np.abs(f1) > best_v
    best_v, best_s = np.where(end, np.abs(f1), best_v), np.where(end, 1.0, best_s)
    for s, inside in stationary_points(a, b, c):
        val = np.abs(np.where(inside, hermite_cubic(a, b, c, f0, s), 0.0))
        better = inside & (val > best_v)
        best_v, best_s = np.where(better, val, best_v), np.where(better, s, best_s)
    return idx, best_v, best_s


def _hermite_gradient(k, s, t, dt, f, df, gradients):
    """Derivative of the Hermite interpolant on interval ``k`` at fixed ``s``, and its sign."""
    (g0, g1), (d0, d1) = gradients(np.array([k, k + 1]))
    h, dh = t[k + 1] - t[k], dt[k + 1] - dt[k]
    h00, h10 = (2 * s - 3) * s * s + 1, ((s - 2) * s + 1) * s
    h01, h11 = (3 - 2 * s) * s * s, (s - 1) * s * s
    value = h00 * f[k] + h10 * h * df[k] + h01 * f[k + 1] + h11 * h * df[k + 1]
    grad = h00 * g0 + h10 * (d0 * h + df[k] * dh) + h01 * g1 + h11 * (d1 * h + df[k + 1] * dh)
    return np.sign(value) * grad


def peak_with_gradient(t, dt, f, df, gradients, runs) -> LocalValue:
    """The continuous peak of |f| (Hermite, as :func:`busopt.peaks.hermite_peak`) and its exact
    derivative by the envelope theorem.

    Parameters
    ----------
    t, dt : ndarray (N,), (N, n)
        Sample times [s] and their derivatives per parameter.
    f, df : ndarray (N,)
        The signal and its time derivative at the samples.
    gradients : callable
        ``gradients(indices) -> (grad_f, grad_df)``, each (len(indices), n): the derivatives of
        ``f`` and ``df`` per parameter at those samples (only the peak's are asked for).
    runs : list of slice
    """
    positions, values, offsets = _hermite_candidates(t, f, df, runs)
    best = int(np.argmax(values))
    k, s = int(positions[best]), float(offsets[best])
    peak = float(values[best])
    grad = _hermite_gradient(k, s, t, dt, f, df, gradients)
    # Another peak within the tolerance, more than three intervals away, makes the maximum a kink.
    where = t[positions] + offsets * (t[positions + 1] - t[positions])
    spacing = 3 * np.max(np.diff(t[runs[0]]))
    rivals = np.flatnonzero((values >= peak * (1 - TIE_TOLERANCE)) & (np.abs(where - where[best]) > spacing))
    if rivals.size == 0:
        return LocalValue(peak, grad)
    j = int(rivals[np.argmax(values[rivals])])
    other = _hermite_gradient(int(positions[j]), float(offsets[j]), t, dt, f, df, gradients)
    return LocalValue(peak, grad, True, np.maximum(grad, other), np.minimum(grad, other))


class LocalModel:
    """One road and one bus prepared for exact local derivatives at any speed.

    Parameters
    ----------
    bus : Bus
    route : Route
    parameters : sequence of Parameter
        The parameters to differentiate with respect to (:func:`~busopt.sensitivity.parameters.
        resolve_parameters`), in the order of the gradients.
    outputs : sequence of Output
    model : str
    tail : float
        [m]
    options : SolverOptions
        As for :func:`busopt.simulate.simulate`; with an ISO 2631-1 quantity among ``outputs``
        every quantity comes from the weighted crossing (BDF), as ``simulate(comfort=True)``.
    """

    def __init__(self, bus, route, parameters, outputs, *, model: str = "halfcar", tail: float = 20.0, options=None):
        from ..phases import SolverOptions

        options = options or SolverOptions()
        self.bus, self.route, self.model, self.tail, self.options = bus, route, model, tail, options
        self.parameters, self.outputs = tuple(parameters), tuple(outputs)
        for out in self.outputs:
            if out.quantity == "peak_deflection" and out.point not in ("front_axle", "rear_axle"):
                raise ParameterError(f"criterion {out.name}: peak_deflection is at the axles only")
        self.phases = plan_phases(route, bus.wheelbase, tail, options, contact_length(bus, model))
        self.structure, self.road = crossing_inputs(self.phases)
        edges = np.cumsum([0] + [p.n_samples for p in self.phases])
        self.runs = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
        self.n_samples = int(edges[-1])
        self.road_fn, self.road_parameters, self.notes = road_vector_function(bus, route, model, tail, options)
        self.weighted = any(o.quantity in _WEIGHTED for o in self.outputs)
        self.comfort_seats = tuple(dict.fromkeys(o.x_seat for o in self.outputs if o.quantity in _WEIGHTED))
        self.bus_vector = np.asarray(parameter_vector(bus, model), float)
        self.q = np.array([p.value for p in self.road_parameters])
        self._road_seeds = self._road_directions()
        # A model's own suspension deflection rows (body over wheel, halfcar4) ride along with the
        # engine's rows: suspension_deflection_rows prefers them to z - y (body over road).
        own = model_output_row(model)
        self.extra_rows = tuple(name for axle in ("front", "rear") for name in (f"deflection_{axle}", f"deflection_{axle}_rate")
                                if name in own and any(o.quantity == "peak_deflection" for o in self.outputs))
        self.row = {**OUTPUT_ROW, **{name: len(OUTPUT_ROW) + i for i, name in enumerate(self.extra_rows)}}
        self._function = self._build() if self.weighted else None

    def _seeds(self) -> np.ndarray:
        """One forward direction per parameter in the space ``[bus, v, q]``, scaled by |p| (1 at 0)."""
        names = parameter_names(get_model(self.model))
        road_index = {p.name: k for k, p in enumerate(self.road_parameters)}
        n_all = len(names) + 1 + len(self.road_parameters)
        seeds = np.zeros((n_all, len(self.parameters)))
        for j, p in enumerate(self.parameters):
            row = {"bus": lambda: names.index(p.field), "speed": lambda: len(names),
                   "road": lambda: len(names) + 1 + road_index[p.name]}[p.kind]()
            seeds[row, j] = self.scale[j]
        return seeds

    @property
    def scale(self) -> np.ndarray:
        """The seed of each parameter: its magnitude, or 1 where it is 0 [unit of p]."""
        values = np.array([p.value for p in self.parameters])
        return np.where(values != 0, np.abs(values), 1.0)

    def _road_directions(self) -> np.ndarray:
        """The seeds in the space of the crossing function's inputs ``[bus, v, road]``: the road
        vector's directions by the chain rule through its closed form (exact, numbers)."""
        bus, q = ca.SX.sym("b", len(self.bus_vector)), ca.SX.sym("q", len(self.q))
        road = self.road_fn(bus, q)
        jac = ca.Function("road_jacobian", [bus, q], [ca.densify(ca.jacobian(road, ca.vertcat(bus, q)))])
        J = np.asarray(jac(self.bus_vector, self.q)).reshape(road.numel(), -1)
        seeds, nb = self._seeds(), len(self.bus_vector)
        d_road = J @ np.vstack([seeds[:nb], seeds[nb + 1 :]])
        return np.vstack([seeds[: nb + 1], d_road])

    def _plain(self, speed: float):
        """``Y`` (rows, N), a function giving ``dY`` (rows, len(samples), n) at given samples, and the
        sample times with their derivatives, from the forward-sensitivity crossing (one CVODES call
        per phase)."""
        n_dir, nb = len(self.parameters), len(self.bus_vector)
        fn = sensitivity_crossing_function(self.model, self.structure, self.options.integrator_key, n_dir, self.extra_rows)
        Y, X, S = evaluate(fn, self.bus_vector, float(speed), self.road, self._road_seeds)
        D = self._road_seeds / self.scale  # per unit of each parameter
        offsets = self._phase_offsets()
        phase_of = np.repeat(np.arange(len(self.phases)), [p.n_samples for p in self.phases])
        first = np.cumsum([0] + [p.n_samples for p in self.phases])

        def row_gradients(samples):
            out = np.empty((len(self.row), len(samples), n_dir))
            for j, i in enumerate(samples):
                k = phase_of[i]
                front, rear, n = self.structure[k]
                size = 4 + front.n_params + rear.n_params
                P = np.concatenate([self.bus_vector, [speed], self.road[offsets[k] : offsets[k] + size]])
                Dk = np.vstack([D[: nb + 1], D[nb + 1 + offsets[k] : nb + 1 + offsets[k] + size]])
                tau = (i - first[k]) / (n - 1)
                g = output_derivatives(self.model, front, rear, n_dir, self.extra_rows)
                out[:, j, :] = np.asarray(g(X[:, i], S[:, i].reshape(-1, n_dir, order="F") / self.scale, tau, P, Dk))
            return out

        x, dx = [], []
        for offset, phase in zip(offsets, self.phases):
            tau = np.linspace(0.0, 1.0, phase.n_samples)[:, None]
            a, b = self.road[offset], self.road[offset + 1]
            da, db = D[nb + 1 + offset], D[nb + 1 + offset + 1]
            x.append(a + tau[:, 0] * (b - a))
            dx.append(da + tau * (db - da))
        x, dx = np.concatenate(x), np.vstack(dx)
        t = (x - self.phases[0].x_start) / speed
        dt = dx / speed - np.outer(t, D[nb]) / speed
        return Y, row_gradients, t, dt

    def _build(self) -> ca.Function:
        """The weighted crossing's outputs, metrics and sample times, and their forward derivatives."""
        m = get_model(self.model)
        bus = ca.MX.sym("bus", len(m.parameters))
        speed, q = ca.MX.sym("v"), ca.MX.sym("q", max(len(self.road_parameters), 1))
        road = self.road_fn(bus, q[: len(self.road_parameters)])
        fn = weighted_crossing_function(self.model, self.structure, self.options.weighted_integrator_key)
        Y, I = fn(bus, speed, road)  # noqa: E741
        own = model_output_row(self.model, weighted=True)
        rows = list(range(len(OUTPUT_ROW))) + [own[name] for name in self.extra_rows]
        Z = ca.vertcat(ca.vec(Y[rows, :]), self._comfort(bus, speed, road, I), self._times(road, speed))
        J = ca.jtimes(Z, ca.vertcat(bus, speed, q[: len(self.road_parameters)]), ca.DM(self._seeds()))
        return ca.Function("local_sensitivities", [bus, speed, q], [ca.densify(Z), ca.densify(J)])

    def _comfort(self, bus, speed, road, I):  # noqa: E741
        """a_w and VDV of :attr:`comfort_seats` (:func:`busopt.crossing.seat_comfort`)."""
        names = parameter_names(get_model(self.model))
        L = bus[names.index("cg_to_front_axle")] + bus[names.index("cg_to_rear_axle")]
        m = seat_comfort(I, road, speed, L, self.comfort_seats, self.structure, exposure_phases(self.phases))
        return ca.vertcat(*m["weighted_rms"], *m["vdv"])

    def _phase_offsets(self) -> list:
        offsets, i = [], 0
        for front, rear, _ in self.structure:
            offsets.append(i)
            i += 4 + front.n_params + rear.n_params
        return offsets

    def _times(self, road, speed):
        """Sample times [s]: ``x = x0 + tau (x1 - x0)`` per phase, ``t = (x - start) / v``."""
        blocks = []
        for offset, phase in zip(self._phase_offsets(), self.phases):
            tau = ca.DM(np.linspace(0.0, 1.0, phase.n_samples))
            blocks.append(road[offset] + tau * (road[offset + 1] - road[offset]))
        return (ca.vertcat(*blocks) - self.phases[0].x_start) / speed

    def evaluate(self, speed: float) -> dict:
        """Every output's :class:`LocalValue` at ``speed`` [m/s]: one integration of the state with
        its sensitivities (and, for ISO 2631-1 quantities, the weighted crossing's nominal one).

        Gradients are per unit of each parameter, in the order of :attr:`parameters`.
        """
        k = len(self.comfort_seats) if self.weighted else 0
        try:
            if self.weighted:
                Y, dY, t, dt, comfort, dcomfort = self._weighted(speed)
                row_gradients = lambda samples: dY[:, samples, :]  # noqa: E731
            else:
                Y, row_gradients, t, dt = self._plain(speed)
        except RuntimeError as err:
            raise RuntimeError(f"CVODES failed on the sensitivities at {speed:g} m/s: {str(err).splitlines()[-1]}") from None
        dL = np.array([1.0 if p.field in ("cg_to_front_axle", "cg_to_rear_axle") and p.kind == "bus" else 0.0
                       for p in self.parameters])
        out = {}
        for o in self.outputs:
            if o.quantity in _WEIGHTED:
                i = self.comfort_seats.index(o.x_seat) + (k if o.quantity == "vdv" else 0)
                out[o] = LocalValue(float(comfort[i]), dcomfort[i].copy())
                continue
            f, df, gradients = self._signal(o, Y, row_gradients, dL)
            out[o] = peak_with_gradient(t, dt, f, df, gradients, self.runs)
        return out

    def _weighted(self, speed: float):
        """``Y``, ``dY`` (rows, N, n), the sample times with their derivatives, and the ISO 2631-1
        metrics with theirs, from ``casadi.jtimes`` (forward mode) of the weighted crossing."""
        Z, J = evaluate(self._function, self.bus_vector, float(speed), self.q if self.q.size else [0.0])
        Z, J = Z.ravel(), J / self.scale  # per unit of each parameter
        N, rows, k = self.n_samples, len(self.row), len(self.comfort_seats)
        Y, dY = Z[: rows * N].reshape(N, rows).T, J[: rows * N].reshape(N, rows, -1).transpose(1, 0, 2)
        return Y, dY, Z[-N:], J[-N:], Z[rows * N : rows * N + 2 * k], J[rows * N : rows * N + 2 * k]

    def _signal(self, o: Output, Y, row_gradients, dL):
        """The signal of an output's peak (N,), its time derivative (N,), and ``gradients(samples)``:
        both their derivatives per parameter at those samples (len, n)."""
        r = OUTPUT_ROW
        if o.quantity == "peak_deflection":
            axle = o.point.split("_")[0]

            def at(M):
                return suspension_deflection_rows(self.model, lambda name: M[self.row[name]])(axle)

            return (*at(Y), lambda samples: at(row_gradients(samples)))
        L = self.bus.wheelbase
        w = 0.0 if o.point == "front_axle" else 1.0 if o.point == "rear_axle" else o.x_seat / L
        # A seat keeps its distance behind the front axle: its share w of the rear axle's motion
        # moves with the wheelbase.
        dw = np.zeros_like(dL) if o.point in ("front_axle", "rear_axle") else -o.x_seat / L**2 * dL
        pairs = (r["ddz_front"], r["ddz_rear"]), (r["jerk_front"], r["jerk_rear"])

        def seat_gradients(samples):
            G = row_gradients(samples)
            return tuple((1 - w) * G[a] + w * G[b] + np.outer(Y[b][samples] - Y[a][samples], dw) for a, b in pairs)
        (a0, a1), (j0, j1) = pairs
        return (1 - w) * Y[a0] + w * Y[a1], (1 - w) * Y[j0] + w * Y[j1], seat_gradients
