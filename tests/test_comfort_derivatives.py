"""Derivatives of the comfort metrics through the weighted crossing against central differences.

CVODES forward sensitivities of the weighted crossing (bus, 32 filter states, 14 running
integrals) give the derivatives the optimiser uses. casadi#4383 returned a wrong
Jacobian when three or more parameter directions were requested and a right-hand-side component
did not depend on the state, which is the case of every running integral here: the Jacobians
below ask for all nine directions (8 bus parameters and the speed) at once.
"""

import casadi as ca
import numpy as np
import pytest

from busopt.bus import Bus
from busopt.comfort import crossing_comfort_function
from busopt.models import MODELS, parameter_vector
from busopt.phases import exposure_phases
from busopt.models.common import parameter_names
from busopt.road import CosineSection, Route
from busopt.simulate import SolverOptions, crossing_inputs, plan_phases, weighted_crossing_function

ROUTE = Route.single(CosineSection(0.03, 10.6, 2))
OPTIONS = SolverOptions()
# Mass, inertia, stiffness, damping and speed; the geometry (b, c) moves the phase plan itself,
# which a fixed road vector does not follow, so it is left out.
CHECKED = ("mass", "pitch_inertia", "k_front", "k_rear", "c_front", "c_rear", "v")


def _central(fun, x0, j, rel=1e-5):
    # 1e-5: the undamped bus near resonance curves enough in v that 1e-4 leaves 2e-5 of truncation
    h = rel * abs(x0[j])
    e = np.zeros_like(x0)
    e[j] = h
    return (np.asarray(fun(x0 + e)).ravel() - np.asarray(fun(x0 - e)).ravel()) / (2 * h)


@pytest.mark.parametrize("bus, speed", [(Bus.city_bus_12m(), 7.0), (Bus.yutong_zk6105(), 6.0)], ids=["city", "paper"])
def test_weighted_rms_and_vdv_derivatives_match_central_differences(bus, speed):
    phases = plan_phases(ROUTE, bus.wheelbase, 10.0, OPTIONS)
    structure, road = crossing_inputs(phases)
    first, last = bus.body_range
    seats = (first, 0.5 * (first + last), last)
    metrics = crossing_comfort_function("halfcar", structure, OPTIONS.weighted_integrator_key, seats,
                                        exposure_phases(phases))
    theta = ca.MX.sym("theta", len(parameter_names(MODELS["halfcar"])) + 1)
    out = ca.vertcat(*metrics(theta[:-1], theta[-1], road))  # a_w, VDV, rms, MSDV per seat
    value = ca.Function("value", [theta], [out])
    jac = ca.Function("jacobian_of_value", [theta], [ca.jacobian(out, theta)])
    x0 = np.array([*parameter_vector(bus), speed])
    J = np.asarray(jac(x0))
    scale = np.abs(np.asarray(value(x0)).ravel())
    names = list(parameter_names(MODELS["halfcar"])) + ["v"]
    # (the paper bus has no dampers: a derivative at c = 0 is left to the damped bus, because a
    # central difference there is swamped by solver noise, the damping barely moving the metrics)
    for name in (n for n in CHECKED if x0[names.index(n)] != 0):
        j = names.index(name)
        fd = _central(value, x0, j)
        p = abs(x0[j])
        # 1e-5 of the derivative, or 1e-7 in the elasticity d ln J / d ln p (the mass's is ~2e-3:
        # its VDV derivative agrees to 3e-5, limited by the sensitivities' accuracy, not a wrong Jacobian)
        assert np.all(np.abs(J[:, j] - fd) <= 1e-5 * np.abs(fd) + 1e-7 * scale / p), name
    # the rms and a_w move with the stiffness and the speed (the check is not vacuous)
    assert np.all(np.abs(J[:, names.index("k_rear")]) * bus.k_rear > 1e-3 * scale)
    assert np.all(np.abs(J[:, -1]) * speed > 1e-3 * scale)


def test_sampled_weighted_acceleration_derivatives_match_central_differences():
    bus = Bus.city_bus_12m()
    phases = plan_phases(ROUTE, bus.wheelbase, 5.0, OPTIONS)
    structure, road = crossing_inputs(phases)
    crossing = weighted_crossing_function("halfcar", structure, OPTIONS.weighted_integrator_key)
    theta = ca.MX.sym("theta", 2)  # k_rear, v
    p = ca.vertcat(*[theta[0] if f == "k_rear" else v for f, v in zip(parameter_names(MODELS["halfcar"]), parameter_vector(bus))])
    y, _ = crossing(p, theta[1], road)
    picks = np.arange(50, y.size2(), 97)
    aw = ca.vertcat(y[12, picks].T, y[13, picks].T)  # a_w front, rear at some samples
    value = ca.Function("value", [theta], [aw])
    jac = ca.Function("jacobian_of_value", [theta], [ca.jacobian(aw, theta)])
    x0 = np.array([bus.k_rear, 8.0])
    J = np.asarray(jac(x0))
    ref = np.abs(np.asarray(value(x0))).max()
    for j in range(2):
        fd = _central(value, x0, j)
        assert np.abs(J[:, j] - fd).max() < 1e-5 * np.abs(fd).max() + 1e-9 * ref / x0[j], j
