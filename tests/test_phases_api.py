"""Phase windows of several features, range warnings of the linear model, and the Python API a new user meets.

Issue 10, items 8 (the gaps between features each get their own label), 9 (warnings when the
linear model leaves its range; speeds above a physical bound rejected) and 19 (``simulate`` takes a
single feature, helpful errors from ``peak``, a package docstring that maps the API).
"""

import csv
import doctest
import itertools
import json

import numpy as np
import pytest

import busopt
from busopt.bus import Bus, ParameterError
from busopt.road import Bump, CosineSection, Hump, Route, Table
from busopt.simulate import SolverOptions, plan_phases, simulate
from busopt_exe import run_busopt

PAPER_BUS = Bus.yutong_zk6105()
CITY_BUS = Bus.city_bus_12m()
HUMP = Hump(0.075, 3.7)
# Three features far enough apart (wheelbase 9 m) that the bus is on flat road between each pair.
THREE = Route(((0.0, HUMP), (30.0, HUMP), (60.0, Bump(0.05, 2.0))))
COARSE = SolverOptions(reltol=1e-6, abstol=1e-8, sample_spacing=0.2, min_samples=5)


def _label_stretches(labels) -> dict:
    """Per label, the number of separate runs of consecutive samples (phases) that carry it."""
    runs = {}
    for label, _ in itertools.groupby(labels):
        runs[label] = runs.get(label, 0) + 1
    return runs


# -- item 8: every window label is one contiguous stretch of road ------------------------------------


def test_each_gap_between_features_has_its_own_label():
    labels = [p.label for p in plan_phases(THREE, PAPER_BUS.wheelbase, 20.0)]
    assert "flat" not in labels
    assert labels.count("gap 1-2") == 1 and labels.count("gap 2-3") == 1
    gap = {p.label: (p.x_start, p.x_end) for p in plan_phases(THREE, PAPER_BUS.wheelbase, 20.0)}
    # Rear wheel off hump 1 (3.7 + 9 m) to front wheel on hump 2 (30 m); then 30 + 3.7 + 9 to 60 m.
    assert gap["gap 1-2"] == pytest.approx((12.7, 30.0)) and gap["gap 2-3"] == pytest.approx((42.7, 60.0))


ROUTES = {
    "far apart": THREE,
    "overlapping involvement": Route(((0.0, HUMP), (10.0, Bump(0.05, 1.0)), (14.0, HUMP))),
    "long section and table": Route(((0.0, CosineSection(0.03, 10.6, 2)), (25.0, Table(0.08, 1.0, 3.0)),
                                     (50.0, HUMP), (55.0, Bump(0.04, 0.5)))),
    "abutting": Route(((0.0, HUMP), (3.7, HUMP), (40.0, HUMP))),
    "one gap only": Route(((0.0, HUMP), (30.0, HUMP))),
}


@pytest.mark.parametrize("name", list(ROUTES))
@pytest.mark.parametrize("wheelbase", [5.9, 9.0, 20.0])
def test_every_phase_label_is_one_contiguous_interval(name, wheelbase):
    phases = plan_phases(ROUTES[name], wheelbase, 10.0)
    stretches = _label_stretches(p.label for p in phases)
    assert all(n == 1 for n in stretches.values()), stretches
    assert phases[-1].label == "tail"


def test_windows_of_a_two_feature_crossing_are_contiguous_in_x():
    route = Route(((0.0, HUMP), (30.0, HUMP)))
    res = simulate(PAPER_BUS, route, 6.0, options=COARSE)
    assert res.windows == ["all", "1:I", "1:between", "1:III", "gap 1-2", "2:I", "2:between", "2:III", "tail"]
    for window in res.windows[1:]:
        idx = np.flatnonzero(res.phase == window)
        assert np.all(np.diff(idx) == 1), window
        # The samples of a window lie in one x-interval and nothing else is inside it.
        inside = (res.x >= res.x[idx[0]]) & (res.x <= res.x[idx[-1]])
        assert set(res.phase[inside]) <= {window, *res.phase[[max(idx[0] - 1, 0), min(idx[-1] + 1, res.x.size - 1)]]}
    # The gap window is the flat road between the two humps: the bus swings freely there.
    assert np.all(res.road_front[res.phase == "gap 1-2"] == 0) and np.all(res.road_rear[res.phase == "gap 1-2"] == 0)


def test_cli_three_features_give_one_window_and_one_figure_per_gap(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text(
        "[run]\nspeeds = [6.0]\ntail = 5.0\nreltol = 1e-6\nabstol = 1e-8\nsample_spacing = 0.2\nmin_samples = 5\n"
        "[[road.features]]\nposition = 0.0\ntype = 'hump'\nheight = 0.075\nchord = 3.7\n"
        "[[road.features]]\nposition = 30.0\ntype = 'hump'\nheight = 0.075\nchord = 3.7\n"
        "[[road.features]]\nposition = 60.0\ntype = 'bump'\nheight = 0.05\nlength = 2.0\n"
    )
    out = tmp_path / "out"
    proc = run_busopt("simulate", config, "--out", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    windows = set(summary["runs"][0]["points"]["rear_axle"]) - {"x_seat"}
    assert {"gap 1-2", "gap 2-3", "tail", "all"} <= windows and "flat" not in windows
    with open(out / "timeseries_v6.csv", newline="") as handle:
        phases = [row["phase"] for row in csv.DictReader(handle)]
    stretches = _label_stretches(phases)
    assert stretches["gap 1-2"] == 1 and stretches["gap 2-3"] == 1
    assert all(n == 1 for n in stretches.values()), stretches
    assert {"phase_gap_1_2.png", "phase_gap_2_3.png"} <= {p.name for p in out.iterdir()}


# -- item 9: the linear model's range ----------------------------------------------------------------


def test_high_hump_fast_warns_travel_exceeded_at_the_front_axle():
    res = simulate(PAPER_BUS, Route.single(HUMP), 12.0, options=COARSE)
    codes = {(w.code, w.where) for w in res.warnings}
    assert codes == {("travel-exceeded", "front_axle")}
    (w,) = res.warnings
    assert w.value == pytest.approx(res.peak("front_axle", "deflection")) and w.value > 0.08
    assert w.limit == 0.08 and w.speed == 12.0 and "\n" not in w.message
    assert res.to_dict()["warnings"][0]["code"] == "travel-exceeded"


def test_axle_acceleration_of_one_g_warns_lift_off():
    res = simulate(CITY_BUS, Hump(0.075, 0.9), 12.0, options=COARSE)
    lift = {w.where: w for w in res.warnings if w.code == "axle-lift-off"}
    assert set(lift) == {"front_axle", "rear_axle"}
    for point, w in lift.items():
        assert w.value == pytest.approx(res.peak(point, "acceleration")) and w.value >= 9.81


def test_implausible_road_warns_height_and_slope():
    res = simulate(CITY_BUS, CosineSection(5.0, 10.6), 4.0, options=COARSE)
    road = {w.code: w for w in res.warnings if w.speed is None}
    assert set(road) == {"road-height", "road-slope"}
    assert road["road-height"].value == pytest.approx(10.0)          # 2 h below the flat road
    assert road["road-slope"].value == pytest.approx(2 * np.pi * 5.0 / 10.6, rel=1e-3)


def test_ordinary_crossings_are_inside_the_range():
    # The air-suspended city bus on the paper's road up to 10 m/s: deflections <= 0.071 m, |a| <= 2.3 m/s^2.
    for speed in (4.0, 10.0):
        assert simulate(CITY_BUS, CosineSection(0.03, 10.6, 2), speed, options=COARSE).warnings == ()
    # The undamped paper bus near its resonance swings 0.21 m at the rear axle: more than any bus's travel.
    (w,) = simulate(PAPER_BUS, CosineSection(0.03, 10.6, 2), 8.0, options=COARSE).warnings
    assert (w.code, w.where) == ("travel-exceeded", "rear_axle") and w.value == pytest.approx(0.207, abs=2e-3)


def test_api_rejects_a_speed_above_the_physical_bound():
    with pytest.raises(ParameterError, match=r"speed = 1e\+06 m/s .*allowed range is \(0, 40\] m/s"):
        simulate(PAPER_BUS, Route.single(HUMP), 1e6)
    simulate(PAPER_BUS, Route.single(HUMP), 40.0, options=COARSE)   # the bound itself is allowed


@pytest.mark.parametrize("section, field", [
    ("[run]\nspeeds = [4.0, 1e6]\n", "run.speeds"),
    ("[optimize]\nspeeds = [1e6]\n", "optimize.speeds"),
    ("[speed_limit]\nv_max = 1e6\n", "speed_limit.v_max"),
])
def test_cli_rejects_speeds_above_the_bound_in_one_line(tmp_path, section, field):
    command = {"run.speeds": "simulate", "optimize.speeds": "optimize", "speed_limit.v_max": "speed-limit"}[field]
    config = tmp_path / "run.toml"
    config.write_text(section)
    out = tmp_path / "out"
    proc = run_busopt(command, config, "--out", out, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"busopt: error: {field} = 1e+06 m/s"), proc.stderr
    assert "(0, 40] m/s" in lines[0] and not out.exists()


def test_cli_simulate_writes_and_prints_the_warnings(tmp_path):
    config = tmp_path / "run.toml"
    # The city bus over a short 75 mm hump: 6.0 / 7.7 m/s^2 at the axles at 4 m/s, 12.1 / 14.7 at 12 m/s.
    config.write_text("[bus]\npreset = 'city-bus-12m'\n[road]\ntype = 'hump'\nheight = 0.075\nchord = 0.9\n"
                      "[run]\nspeeds = [4.0, 12.0]\ntail = 5.0\nreltol = 1e-6\nabstol = 1e-8\n")
    out = tmp_path / "out"
    proc = run_busopt("simulate", config, "--out", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    runs = json.loads((out / "summary.json").read_text())["runs"]
    assert runs[0]["warnings"] == []
    warnings = runs[1]["warnings"]
    assert [(w["code"], w["where"], w["speed"]) for w in warnings] == [
        ("axle-lift-off", "front_axle", 12.0), ("axle-lift-off", "rear_axle", 12.0)]
    for w in warnings:
        assert w["value"] == pytest.approx(runs[1]["points"][w["where"]]["all"]["peak_acceleration"])
        assert w["limit"] == 9.81 and w["value"] >= 9.81
    warned = [line for line in proc.stderr.splitlines() if line.startswith("busopt: warning:")]
    assert warned == [f"busopt: warning: {w['message']}" for w in warnings]


def test_cli_road_warnings_in_comfort_and_speed_limit_outputs(tmp_path):
    config, limit_config = tmp_path / "run.toml", tmp_path / "limit.toml"
    config.write_text("[road]\ntype = 'bump'\nheight = 0.5\nlength = 2.0\n"
                      "[seats]\npositions = [4.5]\n"
                      "[run]\nspeeds = [3.0]\ntail = 2.0\nreltol = 1e-6\nabstol = 1e-8\nsample_spacing = 0.2\n")
    limit_config.write_text(config.read_text() + "[speed_limit]\nv_max = 3.0\nscan_step = 1.0\ntolerance = 0.5\n")
    comfort = run_busopt("comfort", config, "--out", tmp_path / "c", "--json", cwd=tmp_path)
    assert comfort.returncode == 0, comfort.stderr
    codes = {w["code"] for w in json.loads(comfort.stdout)["runs"][0]["warnings"]}
    assert {"road-height", "road-slope"} <= codes
    limit = run_busopt("speed-limit", limit_config, "--out", tmp_path / "s", "--json", cwd=tmp_path)
    assert limit.returncode in (0, 1), limit.stderr
    road = json.loads((tmp_path / "s" / "speed_limits.json").read_text())["roads"][0]
    assert [w["code"] for w in road["warnings"]] == ["road-height", "road-slope"]
    for proc in (comfort, limit):
        warned = [line for line in proc.stderr.splitlines() if line.startswith("busopt: warning:")]
        assert any("0.5 m from the flat road" in line for line in warned), proc.stderr


# -- item 19: the Python API -------------------------------------------------------------------------


def test_simulate_accepts_a_single_feature():
    alone = simulate(CITY_BUS, HUMP, 5.0, seats=[8.5], options=COARSE)
    routed = simulate(CITY_BUS, Route.single(HUMP), 5.0, seats=[8.5], options=COARSE)
    assert alone.windows == routed.windows
    assert alone.peak("seat@8.5", "acceleration") == routed.peak("seat@8.5", "acceleration")
    assert [p.label for p in plan_phases(HUMP, 5.9, 1.0)] == ["I", "between", "III", "tail"]


def test_simulate_names_what_a_road_must_be():
    with pytest.raises(ParameterError, match=r"route = 'hump' is neither a busopt.road.Route nor a road feature"):
        simulate(CITY_BUS, "hump", 5.0)


def test_peak_lists_the_points_quantities_and_what_is_missing():
    res = simulate(CITY_BUS, HUMP, 5.0, seats=[8.5], options=COARSE)
    with pytest.raises(ParameterError, match=r"no point 'seat@8.4'.*front_axle, rear_axle, seat@8.5.*point_at"):
        res.peak("seat@8.4", "acceleration")
    with pytest.raises(ParameterError, match=r"unknown quantity 'accel'; allowed values are displacement, .*acceleration"):
        res.peak("seat@8.5", "accel")
    with pytest.raises(ParameterError, match=r"seat@8.5 has no deflection \(axle points only\)"):
        res.peak("seat@8.5", "deflection")
    with pytest.raises(ParameterError, match=r"comfort=True"):
        res.peak("seat@8.5", "weighted_acceleration")
    with pytest.raises(ParameterError, match=r"unknown window 'II'; this crossing has all, I, between, III, tail"):
        res.peak("seat@8.5", "acceleration", "II")


def test_package_docstring_maps_the_api_and_its_example_runs():
    doc = busopt.__doc__
    assert len(doc.splitlines()) > 30
    for module in ("bus", "road", "simulate", "validity", "comfort", "speed_limit", "optimize", "loads", "config", "cli"):
        assert f":mod:`busopt.{module}`" in doc
    assert "SI" in doc and "m/s^2" in doc
    results = doctest.testmod(busopt, optionflags=doctest.ELLIPSIS)
    assert results.attempted >= 8 and results.failed == 0
