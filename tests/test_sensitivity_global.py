"""Global sensitivity (busopt.sensitivity.global_analysis, busopt.sensitivity.samples).

Oracles: the analytic Sobol indices and DGSM measures of the Ishigami function, exact elementary
effects of a linear function, central differences of the crossing criteria, and a bus field the
dynamics do not read (its total index must vanish).
"""

import math

import numpy as np
import pytest

from busopt.bus import Bus, ParameterError
from busopt.road import Hump, Route
from busopt.sensitivity.global_analysis import (
    dgsm_indices,
    morris_screening,
    sobol_indices,
    split_ranges,
)
from busopt.sensitivity.samples import Criterion, CrossingSampler, default_criteria
from busopt.simulate import simulate

A, B = 7.0, 0.1
PI_BOX = [(-math.pi, math.pi)] * 3


def ishigami(X):
    return np.sin(X[:, 0]) + A * np.sin(X[:, 1]) ** 2 + B * X[:, 2] ** 4 * np.sin(X[:, 0])


def ishigami_gradient(X):
    x1, x2, x3 = X.T
    g = np.stack([np.cos(x1) * (1 + B * x3**4), 2 * A * np.sin(x2) * np.cos(x2), 4 * B * x3**3 * np.sin(x1)], axis=1)
    return ishigami(X)[:, None], g[:, None, :]


def ishigami_exact():
    """Analytic variance, S1 and ST of the Ishigami function on [-pi, pi]^3."""
    V1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
    V2 = A**2 / 8
    V13 = 8 * B**2 * math.pi**8 / 225
    V = V1 + V2 + V13
    return V, np.array([V1, V2, 0.0]) / V, np.array([V1 + V13, V2, V13]) / V


@pytest.fixture(scope="module")
def ishigami_sobol():
    return sobol_indices(ishigami, ["x1", "x2", "x3"], PI_BOX, 1024, seed=1)


def test_ishigami_indices_within_their_confidence_intervals(ishigami_sobol):
    _, S1, ST = ishigami_exact()
    r = ishigami_sobol
    assert r.evaluations == 1024 * (3 + 2)
    assert np.all(np.abs(r.S1[0] - S1) <= r.S1_conf[0]), (r.S1, S1, r.S1_conf)
    assert np.all(np.abs(r.ST[0] - ST) <= r.ST_conf[0]), (r.ST, ST, r.ST_conf)
    # the intervals are informative, not just wide enough to hold anything
    assert np.all(r.S1_conf[0] < 0.1) and np.all(r.ST_conf[0] < 0.1)


def test_total_at_least_first_order_and_first_orders_sum_below_one(ishigami_sobol):
    r = ishigami_sobol
    assert np.all(r.ST[0] + r.ST_conf[0] >= r.S1[0] - r.S1_conf[0])
    assert np.sum(r.S1[0]) <= 1 + math.sqrt(np.sum(r.S1_conf[0] ** 2))


def test_to_dict_lists_every_index_by_output_and_parameter(ishigami_sobol):
    d = ishigami_sobol.to_dict()
    assert set(d["ST"]["y0"]) == {"x1", "x2", "x3"}
    assert d["S1_conf"]["y0"]["x2"] == pytest.approx(float(ishigami_sobol.S1_conf[0, 1]))
    assert d["evaluations"] == 5120 and d["seconds"] > 0


def test_wide_intervals_are_warned_about():
    r = sobol_indices(ishigami, ["x1", "x2", "x3"], PI_BOX, 16, seed=0)
    assert any("confidence half-width" in w for w in r.warnings)


def test_dgsm_matches_its_analytic_value_and_bounds_the_total_index():
    V, _, ST = ishigami_exact()
    r = dgsm_indices(ishigami_gradient, ["x1", "x2", "x3"], PI_BOX, 4096, seed=2)
    nu = np.array([0.5 * (1 + 2 * B * math.pi**4 / 5 + B**2 * math.pi**8 / 9), A**2 / 2,
                   8 * B**2 * math.pi**6 / 7])
    assert np.all(np.abs(r.nu[0] - nu) <= 3 * r.nu_conf[0]), (r.nu, nu)
    assert r.variance[0] == pytest.approx(V, rel=0.03)
    assert np.all(ST <= r.st_bound[0]), (ST, r.st_bound)
    # the bound is ST_i <= (b - a)^2 nu_i / (pi^2 V) for uniform inputs
    assert r.st_bound[0] == pytest.approx((2 * math.pi) ** 2 * r.nu[0] / (math.pi**2 * r.variance[0]))


def test_morris_elementary_effects_of_a_linear_function_are_its_slopes_times_the_ranges():
    def f(X):
        return 3 * X[:, 0] + X[:, 1] + 0 * X[:, 2]

    r = morris_screening(f, ["a", "b", "c"], [(0, 2), (0, 1), (5, 6)], 20, seed=0)
    assert r.evaluations == 20 * 4
    assert r.mu_star[0] == pytest.approx([6.0, 1.0, 0.0], abs=1e-9)
    assert r.sigma[0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    assert r.ranking() == ("a", "b", "c")


def test_morris_sigma_shows_the_interaction_of_ishigami():
    r = morris_screening(ishigami, ["x1", "x2", "x3"], PI_BOX, 40, seed=0)
    # x3 acts only through its interaction with x1: a spread of effects at least as large as their mean
    assert r.sigma[0, 2] >= r.mu_star[0, 2] * 0.9
    assert r.mu_star[0, 2] > 0


@pytest.mark.parametrize("call, words", [
    (lambda: sobol_indices(ishigami, ["x1", "x2", "x3"], [(0, 1), (1, 1), (0, 1)], 64), "x2 = [1, 1]"),
    (lambda: sobol_indices(ishigami, ["x1", "x2", "x3"], [(0, 1), (2, 1), (0, 1)], 64), "lo < hi"),
    (lambda: sobol_indices(ishigami, ["x1", "x2", "x3"], PI_BOX, 100), "power of two"),
    (lambda: sobol_indices(ishigami, ["x1", "x2", "x3"], PI_BOX, 64, distributions=["uniform", "beta", "uniform"]),
     "distribution 'beta'"),
    (lambda: dgsm_indices(ishigami_gradient, ["x1", "x2", "x3"], PI_BOX, 48), "power of two"),
    (lambda: morris_screening(ishigami, ["x1", "x2", "x3"], PI_BOX, 1), "trajectories"),
    (lambda: split_ranges({"mass": [1, 2, 3, 4]}), "sensitivity.ranges.mass"),
])
def test_bad_input_is_one_line_naming_it(call, words):
    with pytest.raises(ParameterError) as err:
        call()
    assert words in str(err.value) and "\n" not in str(err.value)


def test_normal_inputs_sample_around_the_centre():
    seen = []

    def record(X):
        seen.append(X.copy())
        return X[:, 0] + 2 * X[:, 1]

    r = sobol_indices(record, ["a", "b"], [(0, 4), (10, 14)], 256, distributions=["normal", "uniform"])
    X = np.concatenate(seen)
    assert X[:, 0].mean() == pytest.approx(2.0, abs=0.05)
    assert X[:, 0].std() == pytest.approx(1.0, rel=0.05)  # sigma = (hi - lo) / 4
    # a linear model: Var = 1 + 4 * 16/12; S1 of a = 1 / Var
    assert r.S1[0, 0] == pytest.approx(1 / (1 + 64 / 12), abs=r.S1_conf[0, 0])


# -- the bus -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def city():
    bus = Bus.city_bus_12m()
    return bus, Route.single(Hump(0.075, 3.7))


def _sampler(city, parameters, criteria, **kw):
    bus, route = city
    return CrossingSampler(bus, route, parameters, criteria, **kw)


def test_sampler_matches_simulate_row_by_row(city):
    from busopt.simulate import simulate

    bus, route = city
    s = _sampler(city, ("mass", "cg_to_front_axle", "speed"),
                 (Criterion("peak_acceleration", 8.8), Criterion("peak_deflection", "rear_axle")))
    X = np.array([[13000.0, 3.5, 4.0], [15000.0, 3.9, 7.0]])
    F = s.evaluate(X)
    for row, f in zip(X, F):
        b = bus.replace(mass=row[0], cg_to_front_axle=row[1], cg_to_rear_axle=bus.wheelbase - row[1])
        summary = simulate(b, route, row[2], seats=(8.8,)).summary()
        assert f[0] == pytest.approx(summary["seat@8.8"]["all"]["peak_acceleration"], rel=1e-9)
        assert f[1] == pytest.approx(summary["rear_axle"]["all"]["peak_deflection"], rel=1e-9)
    assert s.outputs == ("seat@8.8.peak_acceleration", "rear_axle.peak_deflection")
    assert s.crossings == 2


def test_sampler_gradients_match_central_differences(city):
    s = _sampler(city, ("mass", "k_rear", "cg_to_front_axle", "speed", "cg_height"),
                 (Criterion("peak_acceleration", 8.8), Criterion("weighted_rms", 8.8),
                  Criterion("peak_deflection", "front_axle")))
    bus = city[0]
    x = np.array([bus.mass, bus.k_rear, bus.cg_to_front_axle, 5.0, bus.cg_height])
    F, G = s.gradient(x[None, :])
    assert F[0] == pytest.approx(s.evaluate(x[None, :])[0], rel=1e-9)
    for j in range(x.size):
        h = 1e-4 * x[j]
        step = np.zeros_like(x)
        step[j] = h
        fd = (s.evaluate((x + step)[None, :])[0] - s.evaluate((x - step)[None, :])[0]) / (2 * h)
        assert G[0, :, j] == pytest.approx(fd, rel=2e-5, abs=1e-12), s.parameters[j]
    assert np.all(G[0, :, 4] == 0.0)  # cg_height: not read by the dynamics


@pytest.fixture(scope="module")
def bus_sobol(city):
    bus = city[0]
    s = _sampler(city, ("mass", "k_rear", "speed", "cg_height"), (Criterion("peak_acceleration", 8.8),))
    bounds = [(12000.0, 16000.0), (0.9 * bus.k_rear, 1.1 * bus.k_rear), (4.0, 6.0), (0.8, 1.6)]
    return s, bounds, sobol_indices(s.evaluate, s.parameters, bounds, 64, seed=3, outputs=s.outputs)


def test_a_parameter_the_dynamics_do_not_read_has_no_effect(bus_sobol):
    s, _, r = bus_sobol
    assert s.inert == ("cg_height",)
    i = s.parameters.index("cg_height")
    assert abs(r.ST[0, i]) <= r.ST_conf[0, i] + 1e-12
    assert abs(r.S1[0, i]) <= r.S1_conf[0, i] + 1e-12
    # the others do act: speed through the hump's timing, mass and k_rear through the frequencies
    assert r.ST[0, s.parameters.index("speed")] > r.ST_conf[0, s.parameters.index("speed")]
    assert r.evaluations == 64 * 6 and s.crossings == 64 * 6


def test_bus_indices_obey_st_at_least_s1_and_the_dgsm_bound(bus_sobol):
    s, bounds, r = bus_sobol
    assert np.all(r.ST[0] + r.ST_conf[0] >= r.S1[0] - r.S1_conf[0])
    assert np.sum(r.S1[0]) <= 1 + math.sqrt(np.sum(r.S1_conf[0] ** 2))
    d = dgsm_indices(s.gradient, s.parameters, bounds, 64, seed=4, outputs=s.outputs)
    assert np.all(r.ST[0] - r.ST_conf[0] <= d.st_bound[0]), (r.ST, d.st_bound)
    assert d.nu[0, s.parameters.index("cg_height")] == 0.0


@pytest.mark.parametrize("parameters, words", [
    (("mass", "wheel_count"), "'wheel_count' is unknown"),
    (("cg_to_front_axle", "cg_to_rear_axle"), "not both"),
    (("mass", "mass"), "twice"),
    (("mass",), "needs a speed"),
])
def test_sampler_refuses_bad_parameters_in_one_line(city, parameters, words):
    with pytest.raises(ParameterError) as err:
        _sampler(city, parameters, (Criterion("peak_acceleration", 8.8),))
    assert words in str(err.value) and "\n" not in str(err.value)


def test_sampler_checks_ranges_against_the_bus_fields(city):
    s = _sampler(city, ("mass", "speed"), (Criterion("peak_acceleration", 8.8),))
    with pytest.raises(ParameterError, match="mass"):
        s.check_bounds([(-1.0, 2.0), (3.0, 4.0)])
    s.check_bounds([(12000.0, 16000.0), (3.0, 4.0)])


def test_default_criteria_follow_the_issue():
    crit = default_criteria((0.0, 4.5, 9.0), "weighted_rms")
    labels = [c.label for c in crit]
    assert labels == ["seat@0.0.weighted_rms", "seat@4.5.weighted_rms", "seat@9.0.weighted_rms",
                      "seat@9.0.peak_acceleration", "front_axle.peak_deflection", "rear_axle.peak_deflection"]


def test_halfcar4_deflection_is_body_over_wheel_and_its_gradient_sees_past_a_phase_boundary():
    """halfcar4's suspension deflection is its own body-over-wheel row (simulate's), not z - y
    (it crashed the gradient path and gave NaN values until session 8). Over the round-top's
    leading edge the front deflection's largest sample is the phase boundary, whose refined peak lies
    in the next phase: the gradient must come from there (it was the boundary sample's, 2 % off)."""
    bus, route = Bus.city_bus_12m(), Route.single(Hump(0.075, 3.7))
    criteria = (Criterion("peak_deflection", "front_axle"), Criterion("peak_deflection", "rear_axle"))
    s = CrossingSampler(bus, route, ("k_front", "speed"), criteria, model="halfcar4", tail=5.0)
    x = np.array([bus.k_front, 5.0])
    F, G = s.gradient(x[None, :])
    result = simulate(bus, route, 5.0, model="halfcar4", tail=5.0)
    assert F[0] == pytest.approx([result.peak(a, "deflection") for a in ("front_axle", "rear_axle")], rel=1e-6)
    assert s.evaluate(x[None, :])[0] == pytest.approx(F[0], rel=1e-6)
    for j in range(x.size):
        h = 1e-4 * x[j]
        step = np.zeros_like(x)
        step[j] = h
        fd = (s.evaluate((x + step)[None, :])[0] - s.evaluate((x - step)[None, :])[0]) / (2 * h)
        assert G[0, :, j] == pytest.approx(fd, rel=1e-4), s.parameters[j]
