"""Spectral ride comfort against an oracle written again here (no busopt model code), against the
time-domain engine (a steady sinusoid, a periodic ISO 8608 realisation), and its bad input."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from busopt.bus import Bus, ParameterError
from busopt.crossing import seat_integrals
from busopt.road import CosineSection, Route
from busopt.roughness import DEFAULT_BAND, Iso8608Road
from busopt.ride import class_speed_limits, criterion_curve, ensemble_records
from busopt.simulate import simulate
from busopt.models import get_model
from busopt.models.common import pack
from busopt.spectral import FrequencyGrid, linear_model, linear_models, mean_squares, road_response
from busopt.speed_limit_settings import SpeedLimitSettings

from busopt_exe import run_busopt
from exact import iso_weighting_response

BUS = Bus.city_bus_12m()


# -- the oracle: the 2-DOF and 4-DOF half cars in second-order form, written again ---------------
def oracle_response(bus: Bus, n, v: float, four: bool = False):
    """Complex responses per unit road height at spatial frequencies n: axle accelerations,
    suspension deflections, dynamic tyre loads (front, rear each; zero tyre loads without tyres).

    (-w^2 M + i w C + K) q = (K_r + i w C_r) [y_A, y_B], y_B = y_A exp(-i w L / v);
    q = [z, theta] (half car) or [z, theta, z_uf, z_ur] (tyres: the road acts on the wheels).
    """
    m, I, b, c = bus.mass, bus.pitch_inertia, bus.cg_to_front_axle, bus.cg_to_rear_axle
    kf, kr, cf, cr = bus.k_front, bus.k_rear, bus.c_front, bus.c_rear
    w = 2 * np.pi * np.asarray(n) * v
    e = np.exp(-1j * w * (b + c) / v)
    out = []
    for wk, ek in zip(w, e):
        s = 1j * wk
        if not four:
            Z = np.array([[m * s * s + (cf + cr) * s + kf + kr, (cf * b - cr * c) * s + kf * b - kr * c],
                          [(cf * b - cr * c) * s + kf * b - kr * c, I * s * s + (cf * b * b + cr * c * c) * s
                           + kf * b * b + kr * c * c]])
            rhs = np.array([(kf + cf * s) + (kr + cr * s) * ek, b * (kf + cf * s) - c * (kr + cr * s) * ek])
        else:
            mf, mr = bus.unsprung_mass_front, bus.unsprung_mass_rear
            ktf, ktr, ctf, ctr = (bus.tyre_stiffness_front, bus.tyre_stiffness_rear, bus.tyre_damping_front,
                                  bus.tyre_damping_rear)
            sf, sr = kf + cf * s, kr + cr * s  # suspension impedances
            tf, tr = ktf + ctf * s, ktr + ctr * s  # tyre impedances
            Z = np.array([[m * s * s + sf + sr, sf * b - sr * c, -sf, -sr],
                          [sf * b - sr * c, I * s * s + sf * b * b + sr * c * c, -sf * b, sr * c],
                          [-sf, -sf * b, mf * s * s + sf + tf, 0], [-sr, sr * c, 0, mr * s * s + sr + tr]])
            rhs = np.array([0, 0, tf, tr * ek])
        q = np.linalg.solve(Z, rhs)
        za, zb = q[0] + b * q[1], q[0] - c * q[1]
        if not four:  # deflection over the road; no tyres
            rows = (za - 1.0, zb - ek, 0.0, 0.0)
        else:  # deflection over the wheel; dynamic tyre load k_t (y - z_u) + c_t (y' - z_u')
            rows = (za - q[2], zb - q[3], tf * (1.0 - q[2]), tr * (ek - q[3]))
        out.append((s * s * za, s * s * zb) + rows)
    return np.array(out).T


def oracle_mean_square(bus, v, x_seat, gd, weighting=None, four=False, band=DEFAULT_BAND):
    """int |W H_seat|^2 Gd dn by adaptive quadrature (in ln n, with many sub-intervals)."""
    w = x_seat / (bus.cg_to_front_axle + bus.cg_to_rear_axle)

    def integrand(u):
        n = math.exp(u)
        hf, hr = oracle_response(bus, [n], v, four)[:2, 0]
        h = (1 - w) * hf + w * hr
        wt = 1.0 if weighting is None else abs(iso_weighting_response(weighting, n * v))
        return abs(wt * h) ** 2 * gd * (n / 0.1) ** -2.0 * n

    edges = np.linspace(math.log(band[0]), math.log(band[1]), 65)
    return sum(quad(integrand, a, b_, epsabs=0, epsrel=1e-12, limit=200)[0] for a, b_ in zip(edges, edges[1:]))


@pytest.mark.parametrize("four", [False, True])
def test_transfer_functions_from_the_models_equations_match_the_oracle(four):
    lin = linear_model(BUS, "halfcar4" if four else "halfcar")
    n = np.geomspace(0.011, 2.83, 57)
    for v in (3.0, 11.0, 25.0):
        H = road_response(lin, n, v)
        expected = oracle_response(BUS, n, v, four)
        np.testing.assert_allclose(H[:2], expected[:2], rtol=1e-10, atol=1e-12)  # m/s^2
        np.testing.assert_allclose(H[2:4], expected[2:4], rtol=1e-10, atol=1e-13)  # m
        np.testing.assert_allclose(H[4:], expected[4:], rtol=1e-10, atol=1e-6)  # N


@pytest.mark.parametrize("four", [False, True])
def test_spectral_aw_and_rms_match_adaptive_quadrature_of_the_oracle_to_1e_6(four):
    gd = 256e-6
    grid = FrequencyGrid.over(DEFAULT_BAND)
    lin = linear_model(BUS, "halfcar4" if four else "halfcar")
    for v in (6.0, 17.0):
        seats = (-2.2, 2.95, 8.8)
        ms = mean_squares(lin, grid, gd * (grid.n / 0.1) ** -2.0, v, [s / lin.wheelbase for s in seats])
        for i, seat in enumerate(seats):
            for key, weighting in (("aw2", "Wk"), ("a2", None), ("awf2", "Wf")):
                expected = oracle_mean_square(BUS, v, seat, gd, weighting, four)
                assert ms[key][i] == pytest.approx(expected, rel=1e-6), (v, seat, key)


def test_a_steady_sinusoid_has_aw_equal_to_the_weighting_times_the_response_over_root_two():
    # 60 waves of 5 m at 10 m/s (2 Hz): after 25 s the start-up transient has decayed (rate
    # 1.2 /s: e^-30); the last 10 whole periods are the steady state.
    h, s, v = 0.01, 5.0, 10.0
    result = simulate(BUS, CosineSection(h, s, 60), v, comfort=True, tail=0.0)
    lin = linear_model(BUS, "halfcar")
    H = road_response(lin, [1 / s], v)[:2, 0]
    wk = iso_weighting_response("Wk", v / s)
    x1 = 60 * s
    i0, i1 = np.searchsorted(result.x, [x1 - 10 * s, x1])
    assert result.x[i0] == pytest.approx(x1 - 10 * s) and result.x[i1] == pytest.approx(x1)
    for x_seat in (0.0, 2.95, 5.9, 8.8):
        w = x_seat / lin.wheelbase
        g = seat_integrals(result.integrals, w)
        T = 10 * s / v
        aw = math.sqrt((g["aw2"][i1] - g["aw2"][i0]) / T)
        a = math.sqrt((g["a2"][i1] - g["a2"][i0]) / T)
        Hs = abs((1 - w) * H[0] + w * H[1])
        assert aw == pytest.approx(abs(wk) * Hs * h / math.sqrt(2), rel=1e-7)
        assert a == pytest.approx(Hs * h / math.sqrt(2), rel=1e-7)


def test_a_periodic_realisation_in_the_time_domain_has_the_line_sum_and_the_spectral_value():
    # Two copies of one 60 m realisation: over the second (a whole period, the start-up transient
    # decayed by e^-6) the mean square of a linear response is the sum over the lines of
    # |W H(n_i)|^2 A_i^2 / 2 whatever the phases; the line sum is a Riemann sum of the spectral
    # integral on the grid 1/length.
    ell, v = 60.0, 12.0
    road = Iso8608Road(length=ell, road_class="C", seed=2)
    result = simulate(BUS, Route(((0.0, road), (ell, road))), v, comfort=True, tail=0.0)
    i0, i1 = np.searchsorted(result.x, [ell, 2 * ell])
    i1 = min(i1, result.x.size - 1)
    assert result.x[i1] == pytest.approx(2 * ell)
    H = oracle_response(BUS, road.lines, v)[:2]
    wk = np.abs(iso_weighting_response("Wk", road.lines * v))
    records = {r["point"]: r for r in ensemble_records(BUS, road, [v], [0.0, 2.95, 5.9])}
    for x_seat in (0.0, 2.95, 5.9):
        w = x_seat / BUS.wheelbase
        g = seat_integrals(result.integrals, w)
        aw_time = math.sqrt((g["aw2"][i1] - g["aw2"][i0]) / (ell / v))
        Hs = (1 - w) * H[0] + w * H[1]
        aw_lines = math.sqrt(np.sum((wk * np.abs(Hs) * road.amplitudes) ** 2 / 2))
        # measured: 6e-5, 4e-6, 1.2e-5 (the transient's residue)
        assert aw_time == pytest.approx(aw_lines, rel=2e-4)
        spectral = records[f"seat@{x_seat}"]["weighted_rms"]
        # The line sum is the rectangle rule of the spectral integral on the grid 1/60 cycles/m
        # (the same for every seed: the amplitudes are deterministic). Measured: line sum /
        # spectral - 1 = -7.5e-4, -1.7e-4, -2.6e-4 here (7e-5 at 200 m, 1.4e-5 at 1000 m), far
        # inside the 1/(2 sqrt(B T)) ~ 0.3 of a random-amplitude realisation (B ~ 0.5 Hz, T = 5 s).
        assert abs(aw_time / spectral - 1) < 1e-3


def test_every_class_scales_aw_by_the_root_of_its_roughness():
    c = {r["point"]: r for r in ensemble_records(BUS, Iso8608Road(length=100.0, road_class="C"), [10.0], [3.0])}
    d = {r["point"]: r for r in ensemble_records(BUS, Iso8608Road(length=100.0, road_class="D"), [10.0], [3.0])}
    for key in ("weighted_rms", "rms_acceleration", "vdv", "msdv"):
        assert d["seat@3.0"][key] == pytest.approx(2 * c["seat@3.0"][key], rel=1e-13)
    assert d["front_axle"]["deflection_rms"] == pytest.approx(2 * c["front_axle"]["deflection_rms"], rel=1e-13)
    assert c["seat@3.0"]["vdv"] == pytest.approx(1.4 * c["seat@3.0"]["weighted_rms"] * 10.0**0.25, rel=1e-13)


def test_class_speed_limit_is_where_the_worst_seat_reaches_the_limit():
    road = Iso8608Road(length=100.0, road_class="C")
    seats = (0.0, 8.8)
    curve = criterion_curve(BUS, road, seats)
    limits = class_speed_limits(curve, SpeedLimitSettings(), 0.315, road.roughness)
    v = limits["C"]["recommended_limit"]
    assert limits["C"]["limited_by"] == "comfort"
    worst = max(math.sqrt(oracle_mean_square(BUS, v, s, road.roughness, "Wk")) for s in seats)
    assert worst == pytest.approx(0.315, rel=1e-6)
    assert limits["A"]["recommended_limit"] == 20.0 and limits["A"]["limited_by"] == "v_max"
    assert limits["H"]["recommended_limit"] is None and limits["H"]["limited_by"] == "v_min"


def test_an_undamped_model_is_refused():
    for bus, model in ((Bus.yutong_zk6105(), "paper"), (BUS.replace(c_front=0.0, c_rear=0.0), "halfcar")):
        with pytest.raises(ParameterError, match="undamped mode"):
            linear_model(bus, model)


def test_busopt_ride_writes_its_records_and_figures(tmp_path):
    (tmp_path / "r.toml").write_text('[bus]\npreset = "city-bus-12m"\n[road]\ntype = "iso8608"\nclass = "B"\n'
                                     'length = 100.0\n[run]\nspeeds = [12.0]\nmodel = "halfcar4"\n')
    proc = run_busopt("ride", "r.toml", "--out", tmp_path / "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["aw_speed.png", "ride.csv", "ride.json", "ride.md",
                                                      "road_psd.png", "seat_map.png", "seat_psd.png"]
    result = json.loads((out / "ride.json").read_text())
    rec = result["records"][0]
    assert {"road", "class", "speed", "point", "method", "weighted_rms", "rms_acceleration", "vdv", "msdv",
            "comfort_label"} <= set(rec)
    assert rec["method"] == "spectral" and rec["class"] == "B"
    axle = next(r for r in result["records"] if r["point"] == "rear_axle")
    assert axle["tyre_load_rms"] > 0 and axle["deflection_rms"] > 0
    assert json.loads(proc.stdout)["records"] == result["records"]


def test_busopt_ride_without_a_config_rides_a_damped_bus_on_a_class_c_road(tmp_path):
    """The global defaults (the paper's undamped bus on a cosine road) have no stationary ride:
    a section the config lacks is busopt ride's own (README, Ride on random roads), and --set
    edits it; the run says so on stderr, in ride.json and in ride.md."""
    proc = run_busopt("ride", "--set", "road.class=D", "--set", "run.speeds=[12.0]", "--out", tmp_path / "out",
                      cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "no [road] in the config: an ISO 8608 class D road, 200 m, seed 0" in proc.stderr
    assert "no [bus] in the config: the city-bus-12m preset (damped: 18400 / 32700 N s/m)" in proc.stderr
    result = json.loads((tmp_path / "out" / "ride.json").read_text())
    assert result["class"] == "D" and result["length"] == 200.0 and result["bus"] == dataclasses.asdict(BUS)
    assert set(result["defaults"]) == {"road", "bus"}
    assert "busopt ride's default: [bus] the city-bus-12m preset" in (tmp_path / "out" / "ride.md").read_text()


def test_a_commands_defaults_fill_only_the_sections_a_config_lacks(tmp_path):
    from busopt.commands.ride import RIDE_DEFAULTS
    from busopt.config import load_config
    cfg = load_config(None, defaults=RIDE_DEFAULTS)
    assert cfg.defaulted == ("road", "bus") and cfg.bus == BUS
    road = cfg.route.features[0][1]
    assert (road.label, road.roughness, road.length, road.seed) == ("C", 256e-6, 200.0, 0)
    (tmp_path / "c.toml").write_text('[[roads]]\ntype = "iso8608"\nclass = "B"\nlength = 100.0\n'
                                     '[bus]\npreset = "yutong-zk6105"\n')
    cfg = load_config(tmp_path / "c.toml", defaults=RIDE_DEFAULTS)
    assert cfg.defaulted == () and cfg.bus == Bus.yutong_zk6105() and cfg.route.features[0][1].label == "B"
    assert load_config(None).defaulted == () and load_config(None).bus == Bus.yutong_zk6105()


@pytest.mark.parametrize("text, fragment", [
    ('[bus]\npreset = "city-bus-12m"\n[road]\ntype = "cosine-section"\namplitude = 0.03\nwavelength = 10.6\n',
     "needs a road of one feature of type 'iso8608'"),
    ('[bus]\npreset = "yutong-zk6105"\n[road]\ntype = "iso8608"\nclass = "C"\nlength = 100.0\n', "undamped mode"),
    ('[bus]\npreset = "city-bus-12m"\ntyre_contact_length = 0.25\n[run]\nmodel = "halfcar"\n'
     '[road]\ntype = "iso8608"\nclass = "C"\nlength = 100.0\n', "model 'halfcar' has no tyres"),
])
def test_busopt_ride_bad_input_is_one_line_exit_2(tmp_path, text, fragment):
    (tmp_path / "r.toml").write_text(text)
    proc = run_busopt("ride", "r.toml", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and fragment in proc.stderr
    assert not (tmp_path / "out").exists()


def test_the_speed_sweep_equals_single_speeds():
    from busopt.spectral import sweep
    grid = FrequencyGrid.over(DEFAULT_BAND)
    psd = Iso8608Road(length=100.0, road_class="C").psd(grid.n)
    for model in ("halfcar", "halfcar4"):
        lin = linear_model(BUS, model)
        w = np.linspace(*BUS.body_range, 7) / lin.wheelbase
        speeds = np.linspace(1.0, 20.0, 19)  # more than one block of the sweep
        swept = sweep(lin, grid, psd, speeds, w)
        for key in ("a2", "aw2", "awf2"):
            single = np.array([mean_squares(lin, grid, psd, v, w, axles=False)[key] for v in speeds])
            np.testing.assert_allclose(swept[key], single, rtol=1e-13)


def test_weighting_gain_squared_is_the_squared_magnitude_of_the_oracles_weighting():
    from busopt.weighting import weighting_gain_squared
    f = np.geomspace(0.01, 400.0, 301)
    for name in ("Wk", "Wf"):
        np.testing.assert_allclose(weighting_gain_squared(name, f), np.abs(iso_weighting_response(name, f)) ** 2,
                                   rtol=1e-12)


def test_busopt_speed_limit_on_an_iso8608_road_is_the_spectral_limit(tmp_path):
    (tmp_path / "r.toml").write_text('[bus]\npreset = "city-bus-12m"\n[comfort]\nmetric = "weighted_rms"\n'
                                     'limit = 0.5\n[road]\ntype = "iso8608"\nclass = "C"\nlength = 100.0\n')
    proc = run_busopt("speed-limit", "r.toml", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    road = json.loads((tmp_path / "out" / "speed_limits.json").read_text())["roads"][0]
    assert road["method"] == "spectral" and road["limited_by"] == "comfort"
    v = road["recommended_limit"]
    worst = max(math.sqrt(oracle_mean_square(BUS, v, s, 256e-6, "Wk")) for s in BUS.default_seats())
    assert worst == pytest.approx(0.5, rel=1e-6)
    assert road["by_class"]["C"] == v and road["by_class"]["B"] > v


def test_busopt_speed_limit_refuses_the_peak_on_a_random_road(tmp_path):
    (tmp_path / "r.toml").write_text('[bus]\npreset = "city-bus-12m"\n[road]\ntype = "iso8608"\nclass = "C"\n'
                                     'length = 100.0\n')
    proc = run_busopt("speed-limit", "r.toml", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 2 and "speed_limit.metric = 'peak' has no ensemble value" in proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()] and not (tmp_path / "out").exists()



def test_a_daily_vdv_dose_on_a_random_road_scales_one_pass():
    """``passes = 16`` doubles the criterion, (16 eVDV^4)^(1/4) = 2 eVDV: the limit of a daily dose
    of 2 is that of one pass at 1; a shock metric (MTVV) has no ensemble value and is refused."""
    from busopt.comfort import ComfortCriterion
    from busopt.ride import spectral_road_limit

    route = Route.single(Iso8608Road(length=100.0, road_class="C"))
    settings = SpeedLimitSettings()
    one, day = (spectral_road_limit(BUS, route, "r", settings, ComfortCriterion("vdv", limit, passes), BUS.default_seats())
                for limit, passes in ((1.0, 1), (2.0, 16)))
    assert day["recommended_limit"] == pytest.approx(one["recommended_limit"], rel=1e-9)
    np.testing.assert_allclose(day["scan"]["criterion"], 2 * np.asarray(one["scan"]["criterion"]), rtol=1e-12)
    with pytest.raises(ParameterError, match="'mtvv' has no ensemble value"):
        spectral_road_limit(BUS, route, "r", settings, ComfortCriterion("mtvv", 0.63), BUS.default_seats())

@pytest.mark.parametrize("model", ["halfcar", "halfcar4"])
def test_the_casadi_comfort_function_matches_numpy_and_its_derivatives_central_differences(model):
    import casadi as ca
    from busopt.models import get_model
    from busopt.models.common import pack, parameter_index
    from busopt.spectral import comfort_function
    module = get_model(model)
    w = np.array(BUS.default_seats()) / BUS.wheelbase
    fn = comfort_function(model, 3, DEFAULT_BAND)
    p, v = ca.MX.sym("p", len(module.parameters)), ca.MX.sym("v")
    aw = fn(p, v, w, 256e-6, 2.0)[0]
    jac = ca.Function("aw_and_jacobians", [p, v], [aw, ca.jacobian(aw, p), ca.jacobian(aw, v)])
    p0 = np.array(pack(module, BUS))
    value, dp, dv = (np.asarray(x) for x in jac(p0, 12.0))
    grid = FrequencyGrid.over(DEFAULT_BAND)
    psd = 256e-6 * (grid.n / 0.1) ** -2.0

    def numpy_aw(bus, speed):
        return np.sqrt(mean_squares(linear_model(bus, model), grid, psd, speed, w, axles=False)["aw2"])

    np.testing.assert_allclose(value.ravel(), numpy_aw(BUS, 12.0), rtol=1e-10)
    h = 1e-4
    np.testing.assert_allclose(dv.ravel(), (numpy_aw(BUS, 12.0 + h) - numpy_aw(BUS, 12.0 - h)) / (2 * h), rtol=1e-6)
    for name in ("k_front", "c_rear", "mass", "cg_to_front_axle"):
        step = 1e-5 * getattr(BUS, name)
        up, down = BUS.replace(**{name: getattr(BUS, name) + step}), BUS.replace(**{name: getattr(BUS, name) - step})
        # the seats stay at the same fractions w of the wheelbase in both
        central = (numpy_aw(up, 12.0) - numpy_aw(down, 12.0)) / (2 * step)
        np.testing.assert_allclose(dp[:, parameter_index(module, name)], central, rtol=1e-5, atol=1e-12)


def test_monte_carlo_realisations_scatter_around_the_spectral_value():
    from busopt.ride_monte_carlo import monte_carlo
    road = Iso8608Road(length=30.0, road_class="C")
    seats = (0.0, 2.95, 5.9)
    records = monte_carlo(BUS, road, 15.0, seats, [0, 1, 2])
    spectral = {r["point"]: r["weighted_rms"] for r in ensemble_records(BUS, road, [15.0], seats)}
    for rec in records:
        values = rec["distribution"]["weighted_rms"]["values"]
        assert rec["realisations"] == 3 and rec["method"] == "monte_carlo" and len(values) == 3
        assert rec["mean"] == pytest.approx(np.mean(values)) and rec["p05"] <= rec["mean"] <= rec["p95"]
        # window II lasts (30 - 5.9) / 15 = 1.6 s: a record of a Gaussian process that short
        # scatters by ~1/(2 sqrt(B T)) ~ 0.5 (B ~ 0.5 Hz); the deterministic ISO amplitudes scatter
        # far less (measured: within 5 % of the spectral a_w, std 0.8-4.6 % of the mean)
        for v in values:
            assert v == pytest.approx(spectral[rec["point"]], rel=0.15)
        assert rec["lift_off_probability"] == 0.0
        assert rec["mtvv"] >= rec["weighted_rms"] * 0.9 and rec["peak_acceleration"] > rec["weighted_rms"]


@pytest.mark.parametrize("text, fragment", [("realisations = 1", "ride.realisations = 1"),
                                            ("frequencies = 2000", "ride.frequencies = 2000"),
                                            ("points = 3", "unknown key ride.points")])
def test_bad_ride_section_is_refused(text, fragment):
    from busopt.config import load_config as load
    with pytest.raises(ParameterError) as err:
        load(overrides=[f"ride.{text.replace(' ', '')}"])
    assert fragment in str(err.value)


def test_monte_carlo_lift_off_probability_goes_from_never_on_a_smooth_road_to_always_on_a_rough_one():
    from busopt.ride_monte_carlo import monte_carlo
    probability = {cls: monte_carlo(BUS, Iso8608Road(length=20.0, road_class=cls), 15.0, (2.95,), [0, 1],
                                    model="halfcar4")[0]["lift_off_probability"] for cls in ("A", "E")}
    # class E at 15 m/s: a_w ~ 2 m/s^2 at mid-wheelbase, peak |a| > 6 m/s^2 (measured): the tyres unload
    assert probability == {"A": 0.0, "E": 1.0}


def test_the_tyre_unloaded_fraction_is_the_gaussian_tail_of_the_dynamic_load():
    from scipy.stats import norm
    for cls, low, high in (("A", 0.0, 1e-6), ("E", 0.01, 0.5)):
        road = Iso8608Road(length=20.0, road_class=cls)
        records = ensemble_records(BUS, road, [15.0], [2.95], model="halfcar4")
        rear = next(r for r in records if r["point"] == "rear_axle")
        static = 9.81 * (BUS.mass * BUS.cg_to_front_axle / BUS.wheelbase + BUS.unsprung_mass_rear)  # g of busopt
        assert rear["tyre_unloaded_fraction"] == pytest.approx(norm.cdf(-static / rear["tyre_load_rms"]), rel=1e-9)
        # class A never lifts a wheel in the time domain, class E always does (the lift-off test above)
        assert low <= rear["tyre_unloaded_fraction"] <= high
    assert all(r.get("tyre_unloaded_fraction") is None for r in ensemble_records(BUS, road, [15.0], [2.95]))


@pytest.mark.parametrize("model", ["halfcar", "halfcar4"])
def test_a_batch_of_designs_has_each_designs_own_mean_squares_and_flags_the_undamped(model):
    grid = FrequencyGrid.over(DEFAULT_BAND, 301)
    psd = 256e-6 * (grid.n / 0.1) ** -2.0
    buses = [BUS.replace(k_front=kf, c_front=c, c_rear=c) for kf in (1.5e5, 4e5) for c in (0.0, 9e3, 4e4)]
    lin, usable = linear_models(model, [pack(get_model(model), b) for b in buses], BUS.wheelbase)
    assert usable.tolist() == [b.c_rear > 0 for b in buses]
    batch = mean_squares(lin, grid, psd, 13.0, [-0.2, 0.5, 1.3])
    for i, bus in enumerate(buses):
        if not usable[i]:
            with pytest.raises(ParameterError, match="undamped"):
                linear_model(bus, model)
            continue
        one = mean_squares(linear_model(bus, model), grid, psd, 13.0, [-0.2, 0.5, 1.3])
        for key, value in one.items():
            np.testing.assert_allclose(batch[key][i], value, rtol=1e-12, atol=0)
