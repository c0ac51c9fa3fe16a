"""The forward-sensitivity crossing: the bus ODE and its sensitivities in ONE CVODES call per phase.

For seeds ``D`` (directions in the space of the crossing function's inputs ``[bus, v, road]``) the
sensitivities ``S = dX/dp D`` obey ``dS/dtau = f_X S + f_P D_phase`` beside ``dX/dtau = f``; the
outputs' derivatives are ``Y_X S + Y_P D_phase`` at every sample. Writing the augmented ODE out as
one symbolic system lets CVODES integrate state and sensitivities together (one step sequence,
error control over both, the Jacobian of the augmented system from CasADi). CasADi's own forward
derivative of an integrator cost about 10x a crossing already for one direction (one phase of the
default road, measured); this system costs 1.9x for one and 3.6x for eleven. The outputs'
derivatives are formed only at the samples a criterion needs (:func:`output_derivatives`): on
every sample they cost more than the integration. The whole Jacobian of the default criteria
costs ~4-5x one plain crossing (``benchmarks/bench_sensitivity.py``).
The results equal ``casadi.jtimes`` of :func:`busopt.crossing.crossing_function` to the
integration's accuracy (``tests/test_sensitivity_local.py`` checks both against central
differences).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..crossing import model_output_row, phase_model
from ..models import get_model

__all__ = ["sensitivity_crossing_function", "output_derivatives", "phase_seeds"]


def _outputs(m, model_name: str, extra_rows: tuple):
    """The rows of :data:`busopt.crossing.OUTPUT_ROW`, then the model's own rows named in
    ``extra_rows`` (names of :func:`busopt.crossing.model_output_row`), in that order."""
    own = model_output_row(model_name)
    first = min(own.values(), default=0)
    return ca.vertcat(m.outputs, *(m.model_outputs[own[name] - first] for name in extra_rows))


@functools.lru_cache(maxsize=None)
def _sensitivity_phase(model_name: str, front, rear, n_samples: int, integrator_key: tuple, n_dir: int,
                       extra_rows: tuple = ()):
    """One phase with its sensitivities: ``(X0, S0, p, D) -> (X_end, S_end, Y, S)``.

    ``D`` (npar x n_dir) are the phase's seeds; ``S`` holds ``vec`` of the state's sensitivities
    (nx x n_dir) at each sample, one column per sample; ``Y`` the outputs (:func:`_outputs`).
    """
    m = phase_model(model_name, front, rear)
    sym = m.sym
    S, D = sym.sym("S", m.nx, n_dir), sym.sym("D", m.npar, n_dir)
    ode = m.at_tau(m.dXdt) * m.length / m.speed
    # Forward-mode directional derivatives share the nominal subexpressions.
    dS = ca.jtimes(ode, ca.vertcat(m.X, m.P), ca.vertcat(S, D))
    dae = {"x": ca.vertcat(m.X, ca.vec(S)), "t": m.tau, "p": ca.vertcat(m.P, ca.vec(D)), "ode": ca.vertcat(ode, ca.vec(dS))}
    grid = np.linspace(0.0, 1.0, n_samples)
    integrator = ca.integrator(f"{model_name}_sensitivity_phase", "cvodes", dae, 0.0, grid, m.options(integrator_key, n_samples))
    output_fn = ca.Function("outputs", [m.X, m.tau, m.P], [m.at_tau(_outputs(m, model_name, extra_rows))])

    X0, S0 = ca.MX.sym("X0", m.nx), ca.MX.sym("S0", m.nx, n_dir)
    Pm, Dm = ca.MX.sym("p", m.npar), ca.MX.sym("D", m.npar, n_dir)
    Zg = integrator(x0=ca.vertcat(X0, ca.vec(S0)), p=ca.vertcat(Pm, ca.vec(Dm)))["xf"]
    Xg, Sg = Zg[: m.nx, :], Zg[m.nx :, :]
    Y = output_fn.map(n_samples)(Xg, ca.DM(grid).T, ca.repmat(Pm, 1, n_samples))
    S_end = ca.reshape(Sg[:, -1], m.nx, n_dir)
    return ca.Function("sensitivity_phase", [X0, S0, Pm, Dm], [Xg[:, -1], S_end, Y, Xg, Sg])


@functools.lru_cache(maxsize=None)
def output_derivatives(model_name: str, front, rear, n_dir: int, extra_rows: tuple = ()) -> ca.Function:
    """The outputs' derivatives at one sample of a phase: ``(X, S, tau, p, D) -> dY`` (rows x n_dir),
    ``dY = Y_X S + Y_P D``. Evaluated only where a criterion needs it (at a peak), not on the grid:
    on every sample it cost more than the integration itself (measured)."""
    m = phase_model(model_name, front, rear)
    S, D = m.sym.sym("S", m.nx, n_dir), m.sym.sym("D", m.npar, n_dir)
    out = m.at_tau(_outputs(m, model_name, extra_rows))
    d_out = ca.jtimes(out, ca.vertcat(m.X, m.P), ca.vertcat(S, D))
    return ca.Function("output_derivatives", [m.X, S, m.tau, m.P, D], [ca.densify(d_out)])


@functools.lru_cache(maxsize=None)
def sensitivity_crossing_function(model_name: str, structure: tuple, integrator_key: tuple, n_dir: int,
                                  extra_rows: tuple = ()) -> ca.Function:
    """All phases with their sensitivities: ``(bus, v, road, D) -> (Y, X, S)``.

    ``D`` ((n_bus + 1 + n_road) x n_dir) are the seeds in the space of the inputs of
    :func:`busopt.crossing.crossing_function`; ``Y`` its :data:`~busopt.crossing.OUTPUT_ROW` rows and
    then the model's own rows named in ``extra_rows`` (rows x samples),
    ``X`` the state and ``S`` (nx * n_dir x samples) ``vec`` of its sensitivities at every sample
    (:func:`output_derivatives` turns them into the outputs'). The state and its sensitivities start
    at rest (zero) and are carried across phases.
    """
    model = get_model(model_name)
    nx, nb = len(model.states), len(model.parameters)
    n_road = sum(4 + front.n_params + rear.n_params for front, rear, _ in structure)
    bus, speed, road = ca.MX.sym("bus", nb), ca.MX.sym("v"), ca.MX.sym("road", n_road)
    D = ca.MX.sym("D", nb + 1 + n_road, n_dir)
    state, sens = ca.MX.zeros(nx), ca.MX.zeros(nx, n_dir)
    blocks, i = [], 0
    for front, rear, n in structure:
        fn = _sensitivity_phase(model_name, front, rear, n, integrator_key, n_dir, extra_rows)
        k = 4 + front.n_params + rear.n_params
        state, sens, Y, Xg, Sg = fn(state, sens, ca.vertcat(bus, speed, road[i : i + k]), phase_seeds(D, nb, i, k))
        blocks.append((Y, Xg, Sg))
        i += k
    outs = [ca.densify(ca.horzcat(*[b[j] for b in blocks])) for j in range(3)]
    return ca.Function("sensitivity_crossing", [bus, speed, road, D], outs, ["bus", "v", "road", "D"], ["y", "x", "s"])


def phase_seeds(D, n_bus: int, offset: int, size: int):
    """The rows of the crossing's seeds ``D`` that belong to one phase's parameter vector
    ``[bus, v, road[offset : offset + size]]``."""
    return ca.vertcat(D[: n_bus + 1, :], D[n_bus + 1 + offset : n_bus + 1 + offset + size, :])
