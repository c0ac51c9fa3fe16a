"""Simulation invariants that need no oracle: energy, linearity, equilibrium, continuity, peaks."""

import pickle

import numpy as np
import pytest

from busopt.bus import Bus, ParameterError
from busopt.models import parameter_vector
from busopt.road import Bump, CosineSection, Hump, Profile, Route, Table
from busopt.simulate import SolverOptions, crossing_function, crossing_inputs, plan_phases, simulate

PAPER_BUS = Bus.yutong_zk6105()
CITY_BUS = Bus.city_bus_12m()
SECTION = Route.single(CosineSection(0.03, 10.6, 2))
SHORT = Route.single(CosineSection(0.02, 4.0, 1))  # 4 m < 9 m wheelbase


def test_paper_section_phases_are_the_papers_road_conditions():
    phases = plan_phases(SECTION, 9.0, 20.0)
    assert [p.label for p in phases] == ["I", "II", "III", "tail"]
    edges = [edge for p in phases for edge in (p.x_start, p.x_end)]
    assert edges == pytest.approx([0, 9, 9, 21.2, 21.2, 30.2, 30.2, 50.2])


def test_short_section_has_a_between_phase():
    assert [p.label for p in plan_phases(SHORT, 9.0, 5.0)] == ["I", "between", "III", "tail"]


def test_several_features_are_numbered():
    route = Route(((0.0, Bump(0.05, 2.0)), (5.0, Hump(0.1, 3.7))))
    labels = [p.label for p in plan_phases(route, 5.9, 10.0)]
    assert labels[0] == "1:I" and labels[-1] == "tail" and "2:III" in labels


def _energy(res, bus):
    zf, zr = res.points["front_axle"].displacement, res.points["rear_axle"].displacement
    vf, vr = res.points["front_axle"].velocity, res.points["rear_axle"].velocity
    L, b, c = bus.wheelbase, bus.cg_to_front_axle, bus.cg_to_rear_axle
    dz, dth = (c * vf + b * vr) / L, (vf - vr) / L
    df, dr = res.points["front_axle"].deflection, res.points["rear_axle"].deflection
    return 0.5 * bus.mass * dz**2 + 0.5 * bus.pitch_inertia * dth**2 + 0.5 * bus.k_front * df**2 + 0.5 * bus.k_rear * dr**2


@pytest.mark.parametrize("speed", [4.0, 8.0])
def test_undamped_halfcar_conserves_energy_on_flat_road(speed):
    res = simulate(PAPER_BUS, SECTION, speed, tail=30.0)
    energy = _energy(res, PAPER_BUS)[res.phase == "tail"]
    assert energy.max() > 1.0  # the bus is really moving
    assert np.ptp(energy) / energy.mean() < 1e-7


def test_damped_halfcar_loses_energy_on_flat_road():
    res = simulate(CITY_BUS, SECTION, 6.0, tail=30.0)
    energy = _energy(res, CITY_BUS)[res.phase == "tail"]
    assert np.all(np.diff(energy) <= 1e-12 * energy.max())
    assert energy[-1] < 0.05 * energy[0]


@pytest.mark.parametrize("model", ["halfcar", "paper"])
def test_response_is_linear_in_road_amplitude(model):
    small = simulate(PAPER_BUS, Route.single(CosineSection(0.01, 10.6, 2)), 7.0, model=model, seats=[4.5])
    large = simulate(PAPER_BUS, Route.single(CosineSection(0.03, 10.6, 2)), 7.0, model=model, seats=[4.5])
    for name in small.points:
        a_small, a_large = small.points[name].acceleration, large.points[name].acceleration
        # CVODES picks its steps from an absolute tolerance, so the two runs differ by solver error
        # (~1e-8 of the peak), not by a nonlinearity: compare on the scale of the peak.
        np.testing.assert_allclose(a_large, 3 * a_small, rtol=0, atol=1e-7 * np.abs(a_large).max())


@pytest.mark.parametrize("model", ["halfcar", "paper"])
def test_static_equilibrium_stays_put(model):
    phases = plan_phases(SECTION, PAPER_BUS.wheelbase, 10.0)
    structure, road = crossing_inputs(phases)
    road = road.copy()
    # zero every amplitude h (the first theta entry of each cosine segment)
    fn = crossing_function(model, structure, SolverOptions().integrator_key)
    flat = road.copy()
    i = 0
    for front, rear, _ in structure:
        i += 2  # x0, x1
        for shape in (front, rear):
            if shape.key == "cosine":
                flat[i + 1] = 0.0
            i += 1 + shape.n_params
    Y = np.asarray(fn(parameter_vector(PAPER_BUS, model), 8.0, flat))
    assert np.all(Y == 0.0)


@pytest.mark.parametrize("bus", [PAPER_BUS, CITY_BUS], ids=["undamped", "damped"])
@pytest.mark.parametrize("route", [SECTION, Route.single(Hump(0.1, 3.7)), Route.single(Table(0.075, 1.0, 3.0))],
                         ids=["section", "hump", "table"])
def test_state_is_continuous_across_phase_boundaries(bus, route):
    res = simulate(bus, route, 6.0, tail=5.0)
    boundary = np.flatnonzero(res.phase_index[1:] != res.phase_index[:-1])
    assert boundary.size >= 3
    for name in ("front_axle", "rear_axle"):
        s = res.points[name]
        np.testing.assert_array_equal(res.x[boundary], res.x[boundary + 1])
        np.testing.assert_allclose(s.displacement[boundary], s.displacement[boundary + 1], rtol=0, atol=1e-15)
        np.testing.assert_allclose(s.velocity[boundary], s.velocity[boundary + 1], rtol=0, atol=1e-15)


def test_refined_peak_matches_a_much_finer_grid():
    fine = simulate(CITY_BUS, SECTION, 8.0, options=SolverOptions(sample_spacing=0.002))
    coarse = simulate(CITY_BUS, SECTION, 8.0)
    for name in ("front_axle", "rear_axle"):
        for window in coarse.windows:
            true = fine.peak(name, "acceleration", window)
            assert coarse.peak(name, "acceleration", window) == pytest.approx(true, rel=1e-6)
            # and the raw sampled maximum of the coarse grid is worse than the refined one
            mask = slice(None) if window == "all" else coarse.phase == window
            raw = np.abs(coarse.points[name].acceleration[mask]).max()
            assert raw <= coarse.peak(name, "acceleration", window) + 1e-15


def test_seats_interpolate_the_axles():
    res = simulate(CITY_BUS, SECTION, 6.0, seats=[-2.0, 2.95, 8.0])
    L = CITY_BUS.wheelbase
    f, r = res.points["front_axle"].acceleration, res.points["rear_axle"].acceleration
    np.testing.assert_allclose(res.points["seat@2.95"].acceleration, 0.5 * (f + r), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.points["seat@8.0"].acceleration, f + 8.0 / L * (r - f), rtol=1e-12, atol=1e-14)


def test_result_is_plain_picklable_data(tmp_path):
    res = simulate(PAPER_BUS, SECTION, 6.0, seats=[4.5])
    again = pickle.loads(pickle.dumps(res))
    np.testing.assert_array_equal(again.points["seat@4.5"].acceleration, res.points["seat@4.5"].acceleration)
    d = res.to_dict()
    assert set(d["points"]) == {"front_axle", "rear_axle", "seat@4.5"}
    res.to_csv(tmp_path / "series.csv")
    header = (tmp_path / "series.csv").read_text().splitlines()[0]
    assert "rear_axle acceleration [m/s^2]" in header


def test_measured_profile_runs(tmp_path):
    x = np.linspace(0.0, 20.0, 201)
    profile = Profile(x, 0.01 * np.sin(2 * np.pi * x / 4.0) * np.sin(np.pi * x / 20.0))
    res = simulate(CITY_BUS, Route.single(profile), 8.0, tail=5.0)
    assert res.peak("rear_axle", "acceleration") > 0.01


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"speed": 0.0}, "speed = 0.0 m/s must be a positive number"),
        ({"speed": -3.0}, "speed = -3.0 m/s must be a positive number"),
        ({"speed": 5.0, "seats": [12.0]}, "seat position 12.0 m is off the body"),
        ({"speed": 5.0, "model": "quarter"}, "unknown model 'quarter'"),
    ],
)
def test_bad_simulation_input_is_named(kwargs, fragment):
    with pytest.raises(ParameterError, match=fragment):
        simulate(PAPER_BUS, SECTION, **kwargs)


def test_paper_model_refuses_dampers():
    with pytest.raises(ParameterError, match="no dampers"):
        simulate(CITY_BUS, SECTION, 5.0, model="paper")
