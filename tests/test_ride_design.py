"""The ``ride`` objective of ``busopt optimize`` (issue 15 part 4): the spectral transfer functions'
axle rows against numpy, the NLP's rows and their derivatives against the numpy spectral path and
central differences, the optimum against a brute-force grid, result.json, bad input."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from busopt.bus import Bus
from busopt.criteria import ComfortCriterion
from busopt.models import get_model
from busopt.models.common import pack, parameter_index
from busopt.optimize import OptimizeSettings, optimize
from busopt.optimize.design import OptimizeInputs
from busopt.optimize.ride_design import RideProblem, RideRun
from busopt.road import Route
from busopt.roughness import CLASSES, DEFAULT_BAND, Iso8608Road
from busopt.spectral import FrequencyGrid, comfort_function, linear_model, mean_squares

from busopt_exe import run_busopt

BUS = Bus.city_bus_12m()
ROUTE = Route.single(Iso8608Road(length=200.0, road_class="C"))
DESIGN = ("k_front", "k_rear", "c_front", "c_rear")


def _numpy(bus, model, speed, fractions, points=601, gd=256e-6):
    grid = FrequencyGrid.over(DEFAULT_BAND, points)
    return mean_squares(linear_model(bus, model), grid, gd * (grid.n / 0.1) ** -2.0, speed, fractions)


@pytest.mark.parametrize("model", ["halfcar", "halfcar4"])
def test_the_comfort_functions_axle_rows_match_numpy_and_central_differences(model):
    module = get_model(model)
    fn = comfort_function(model, 2, DEFAULT_BAND)
    p = ca.MX.sym("p", len(module.parameters))
    _, _, _, deflection, tyre = fn(p, 12.0, [0.0, 1.0], 256e-6, 2.0)
    rows = ca.vertcat(deflection, tyre)
    jac = ca.Function("axles", [p], [rows, ca.jacobian(rows, p)])
    value, dp = (np.asarray(x) for x in jac(np.array(pack(module, BUS))))

    def reference(bus):
        ms = _numpy(bus, model, 12.0, [0.0, 1.0])
        tyres = np.sqrt(ms["tyre_load2"]) if model == "halfcar4" else np.zeros(2)
        return np.concatenate([np.sqrt(ms["deflection2"]), tyres])

    np.testing.assert_allclose(value.ravel(), reference(BUS), rtol=1e-10)
    assert (value[2:] > 100).all() if model == "halfcar4" else (value[2:] == 0).all()
    for name in ("k_rear", "c_front"):
        step = 1e-5 * getattr(BUS, name)
        central = (reference(BUS.replace(**{name: getattr(BUS, name) + step}))
                   - reference(BUS.replace(**{name: getattr(BUS, name) - step}))) / (2 * step)
        np.testing.assert_allclose(dp[:, parameter_index(module, name)], central, rtol=1e-5, atol=1e-15)


def test_the_nlp_rows_and_their_gradients_against_numpy_and_central_differences():
    """halfcar4, damping free, travel and tyre rows: every row of the NLP (301 points) equals the
    numpy spectral path (eigenvectors, complex arithmetic) and its Jacobian central differences of it."""
    settings = OptimizeSettings(objective="ride", free_damping=True, dynamic_tyre_load_max=0.5, no_lift_off=True,
                                scan_points=2, scan_points_damping=1, starts=1)
    run = RideRun(OptimizeInputs(BUS, (ROUTE,), (12.0,), model="halfcar4"), settings, lambda m: None)
    p = run.p
    assert p.objective_seats == (-2.2, 8.8)
    x = np.array([BUS.k_front / 1e5, BUS.k_rear / 1e5, BUS.c_front / 1e4, BUS.c_rear / 1e4, 0.0])
    xs = ca.MX.sym("x", 5)
    rows, jac = (np.asarray(a) for a in ca.Function("j", [xs], [run.rows_function(xs),
                                                                 ca.jacobian(run.rows_function(xs), xs)])(x))
    loads = get_model("halfcar4").static_tyre_loads(BUS)

    def numpy_rows(design):
        bus = BUS.replace(**dict(zip(DESIGN, design)))
        ms = _numpy(bus, "halfcar4", 12.0, np.array([-2.2, 8.8]) / BUS.wheelbase, points=301)
        sd, sf = np.sqrt(ms["deflection2"]), np.sqrt(ms["tyre_load2"])
        return np.concatenate([np.sqrt(ms["aw2"]), 3 * sd / 0.08,
                               [3 * sf[0] / loads[0] / 0.5, 3 * sf[0] / loads[0], 3 * sf[1] / loads[1] / 0.5,
                                3 * sf[1] / loads[1]]])

    design = x[:4] * np.array([1e5, 1e5, 1e4, 1e4])
    n = 8  # objective (2 seats), then per axle travel, tyre load, lift-off; then the sag rows
    order = [0, 1, 2, 4, 5, 3, 6, 7]  # numpy_rows: seats, travel (2), then tyre load, lift-off per axle
    np.testing.assert_allclose(rows.ravel()[:n], numpy_rows(design)[order], rtol=1e-10)
    for i, scale in enumerate((1e5, 1e5, 1e4, 1e4)):
        step = 1e-5 * design[i]
        up, down = design.copy(), design.copy()
        up[i] += step
        down[i] -= step
        central = (numpy_rows(up) - numpy_rows(down))[order] / (2 * step) * scale
        np.testing.assert_allclose(jac[:n, i], central, rtol=1e-5, atol=1e-12)
    np.testing.assert_array_equal(jac[:2, 4], [-1.0, -1.0])  # the epigraph's d(row)/d(gamma)


def test_the_ride_optimum_is_the_minimum_of_a_brute_force_grid():
    """Springs fixed, dampers free: a_w at 15 m/s on class C has an interior minimum in
    (c_front, c_rear). A 13 x 13 grid of the worst of the three default seats (601 points,
    numpy) is nowhere below the NLP's optimum, its best point lies next to it, and a fine
    grid of +-2 % around the optimum is nowhere below it either (the NLP ran on 301 points)."""
    settings = OptimizeSettings(objective="ride", free_damping=True, k_front_bounds=(BUS.k_front, BUS.k_front),
                                k_rear_bounds=(BUS.k_rear, BUS.k_rear), c_front_bounds=(1000.0, 60000.0),
                                c_rear_bounds=(1000.0, 60000.0), travel_max=None, scan_points_damping=5, starts=2)
    result = optimize(BUS, [ROUTE], [15.0], settings, model="halfcar")
    assert result.success, result.message
    seats = np.array(BUS.default_seats()) / BUS.wheelbase

    def worst(cf, cr):
        return float(np.max(np.sqrt(_numpy(BUS.replace(c_front=cf, c_rear=cr), "halfcar", 15.0, seats)["aw2"])))

    assert result.objective == pytest.approx(worst(result.c_front, result.c_rear), rel=1e-12)
    cs = np.linspace(1000.0, 40000.0, 13)
    grid = np.array([[worst(a, b) for b in cs] for a in cs])
    i, j = np.unravel_index(np.argmin(grid), grid.shape)
    assert grid.min() >= result.objective
    step = cs[1] - cs[0]
    assert abs(cs[i] - result.c_front) <= step and abs(cs[j] - result.c_rear) <= step
    assert 5000 < result.c_front < 35000 and 5000 < result.c_rear < 35000  # interior
    near = [worst(result.c_front * (1 + a), result.c_rear * (1 + b)) for a in (-0.02, 0.0, 0.02)
            for b in (-0.02, 0.0, 0.02)]
    assert min(near) >= result.objective * (1 - 1e-6)
    assert result.details.ride["by_class"]["optimum"]["C"] == pytest.approx(result.objective * np.sqrt(
        CLASSES["C"] / 256e-6), rel=1e-12)


def test_busopt_optimize_ride_writes_result_json(tmp_path):
    (tmp_path / "r.toml").write_text(
        '[bus]\npreset = "city-bus-12m"\n[road]\ntype = "iso8608"\nclass = "C"\nlength = 200.0\n'
        '[run]\nspeeds = [10.0, 15.0]\n[optimize]\nobjective = "ride"\nscan_points = 3\nstarts = 1\n'
        'ride_classes = ["B", "D"]\n')
    proc = run_busopt("optimize", "r.toml", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "optimum found: ensemble a_w" in proc.stdout
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["landscape.png", "result.json"]
    result = json.loads((out / "result.json").read_text())
    assert result["objective_name"] == "ride" and result["objective_unit"] == "m/s^2"
    ride = result["ride"]
    assert ride["roads"][0]["gd_used"] == CLASSES["D"] and ride["classes"] == ["B", "D"]
    assert result["objective"] == pytest.approx(ride["by_class"]["optimum"]["D"], rel=1e-12)
    assert ride["by_class"]["optimum"]["D"] < ride["by_class"]["start"]["D"]
    names = [c["name"] for c in result["constraints"]]
    assert "travel: 3 sigma of the deflection at the rear axle, every scenario" in names
    # the run's criterion (the defaults' peak) has no ensemble value: a_w is reported, and said not imposed
    assert result["criterion"]["metric"] == "weighted_rms" and "reference only" in ride["criterion_note"]


def test_the_ride_criterion_note_says_whether_the_limit_is_imposed():
    inputs = OptimizeInputs(BUS, (ROUTE,), (10.0,), criterion=ComfortCriterion("weighted_rms", 0.5))
    imposed = RideProblem(inputs, OptimizeSettings(objective="ride", comfort_constraint=True))
    assert imposed.comfort_limit == 0.5 and imposed.criterion_note.startswith("imposed: a_w <= 0.5 m/s^2")
    reported = RideProblem(inputs, OptimizeSettings(objective="ride"))
    assert reported.comfort_limit is None and "reported, not imposed" in reported.criterion_note


@pytest.mark.parametrize("text, fragment", [
    ('[bus]\npreset = "city-bus-12m"\n[optimize]\nobjective = "ride"\n',
     "optimize.objective = 'ride' needs a road of one feature of type 'iso8608'"),
    ('[road]\ntype = "iso8608"\nclass = "C"\nlength = 100.0\n[optimize]\nobjective = "ride"\n',
     "an undamped axle rides unboundedly on a random road; set optimize.free_damping = true"),
    ('[bus]\npreset = "city-bus-12m"\n[road]\ntype = "iso8608"\nclass = "C"\nlength = 100.0\n'
     '[optimize]\nobjective = "ride"\nride_classes = ["Z"]\n', "optimize.ride_classes contains 'Z'"),
    ('[bus]\npreset = "city-bus-12m"\n[road]\ntype = "iso8608"\nclass = "C"\nlength = 100.0\n'
     '[optimize]\nobjective = "ride"\ncomfort_constraint = true\n', "set comfort.metric = 'weighted_rms'"),
    ('[bus]\npreset = "city-bus-12m"\n[road]\ntype = "iso8608"\nclass = "C"\nlength = 100.0\n'
     '[optimize]\nobjective = "ride"\nride_sigmas = 0\n', "optimize.ride_sigmas"),
])
def test_busopt_optimize_ride_bad_input_is_one_line_exit_2(tmp_path, text, fragment):
    (tmp_path / "r.toml").write_text(text)
    proc = run_busopt("optimize", "r.toml", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and fragment in proc.stderr
    assert not (tmp_path / "out").exists()


def test_post_optimal_sensitivity_refuses_the_ride_objective_in_one_line():
    from busopt.bus import ParameterError
    from busopt.optimize.post_optimal import PostOptimal
    with pytest.raises(ParameterError, match="supports optimize.objective = peak or comfort, not ride$"):
        PostOptimal(OptimizeInputs(BUS, (ROUTE,), (12.0,)), OptimizeSettings(objective="ride"), [1, 1, 1, 1])
