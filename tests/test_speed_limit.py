"""Speed limits against brute force: bands, the recommended limit, tolerances, failure, outputs."""

import dataclasses
import json
import math

import numpy as np
import pytest

from busopt.band_edges import refine_crossings
from busopt.batch import chunk_size
from busopt.bus import Bus, ParameterError
from busopt.comfort import ComfortCriterion
from busopt.config import RunConfig
from busopt.models import parameter_vector
from busopt.road import CosineSection, Hump, Route
from busopt.simulate import SolverOptions, hermite_peak, simulate
from busopt.speed_limit import (
    CHUNK,
    Crossing,
    SpeedLimitSettings,
    _criterion,
    comfort_bands,
    speed_limits,
)
from busopt.commands.speed_limit import speed_limit_table, write_speed_limit_outputs

PAPER = Bus.yutong_zk6105()
SEATS = (0.0, 4.5, 9.0)
TAIL = 5.0
OPTIONS = SolverOptions(sample_spacing=0.1, min_samples=21)
# The paper's section scaled down 8x: responses are linear in the amplitude, so this is the paper's
# curve at an 8x higher threshold, which dips below the threshold again above the 8 m/s resonance.
LOW_SECTION = Route.single(CosineSection(0.03 / 8, 10.6, 2), "low section")
SECTION = Route.single(CosineSection(0.03, 10.6, 2), "paper section")


def _cfg(route=SECTION, bus=PAPER, limit=0.5, routes=None):
    return RunConfig(bus=bus, seats=SEATS, route=route, routes=routes or (route,), tail=TAIL, options=OPTIONS,
                     criterion=ComfortCriterion("peak", limit))


def _limits(cfg, settings):
    """The ``speed_limits.json`` content of the config's run."""
    return speed_limits(cfg.bus, cfg.routes, settings, model=cfg.model, tail=cfg.tail, options=cfg.options,
                        criterion=cfg.criterion, seats=cfg.seat_positions).to_dict()


def _brute(route, speeds, bus=PAPER):
    """The criterion by independent simulations: max refined peak |a| over the seats."""
    out = []
    for v in speeds:
        res = simulate(bus, route, float(v), seats=SEATS, tail=TAIL, options=OPTIONS)
        out.append(max(res.peak(f"seat@{s}", "acceleration") for s in SEATS))
    return np.array(out)


@pytest.mark.parametrize("speed", [1.5, 7.3])
def test_batch_crossing_peaks_match_simulation_result_peak(speed):
    crossing = Crossing(SECTION, PAPER.wheelbase, TAIL, "halfcar", OPTIONS, "s")
    Y = crossing.evaluate(parameter_vector(PAPER), [speed, speed + 1.0])
    t = crossing.times([speed, speed + 1.0])
    for x_seat in SEATS:
        acc, jerk = crossing.seat_motion(Y, x_seat)
        peaks = hermite_peak(t, acc, jerk, crossing.runs)
        for i, v in enumerate((speed, speed + 1.0)):
            res = simulate(PAPER, SECTION, v, seats=SEATS, tail=TAIL, options=OPTIONS)
            assert peaks[i] == pytest.approx(res.peak(f"seat@{x_seat}", "acceleration"), rel=1e-12, abs=1e-14)
    defl, rate = crossing.deflection(Y, "rear")
    res = simulate(PAPER, SECTION, speed, seats=SEATS, tail=TAIL, options=OPTIONS)
    assert hermite_peak(t, defl, rate, crossing.runs)[0] == pytest.approx(res.peak("rear_axle", "deflection"), rel=1e-12)


@pytest.mark.parametrize("bus", [PAPER, Bus.city_bus_12m()], ids=["paper-undamped", "city-damped"])
@pytest.mark.parametrize("metric", ["peak", "weighted_rms"])
def test_the_speed_scan_is_well_inside_the_recheck_band(bus, metric):
    # The scan (reltol 1e-5, samples every 0.2 m) only tells the sides of the threshold apart, and
    # speeds within 1 % of it are evaluated again at the run's tolerances: its criterion must stay
    # well inside that band (here within a third of it) at the default grid, at every speed where
    # the criterion is at least 0.05 m/s^2 (no comfort threshold is lower: ISO 2631-1's lowest
    # band ends at 0.315 m/s^2). The peak's worst is at 1-1.25 m/s on the undamped bus, 2.7e-3
    # (the former scan, reltol 1e-6 on the run's grid, was 4.2e-3 off there).
    crossing = Crossing(SECTION, bus.wheelbase, 20.0, "halfcar", SolverOptions(), "section")
    scan = crossing.scan_version(metric)
    assert scan.n_samples < crossing.n_samples / 3
    speeds = np.linspace(1.0, 20.0, 77 if metric == "peak" else 20)
    vec = [np.asarray(parameter_vector(bus), float)]
    exact = _criterion(crossing, vec, SEATS, speeds, metric)
    approx = _criterion(scan, vec, SEATS, speeds, metric)
    assert np.max(np.abs(approx - exact)[exact >= 0.05] / exact[exact >= 0.05]) < 0.01 / 3


def test_batches_dealt_out_to_threads_keep_every_column_in_place():
    # Seven speeds: the columns go to the threads out of order (0, 2, 4, 6, 1, 3, 5 on two).
    crossing = Crossing(SECTION, PAPER.wheelbase, TAIL, "halfcar", OPTIONS, "s")
    speeds = np.array([1.0, 2.5, 4.0, 5.5, 7.0, 8.5, 10.0])
    bus = np.asarray(parameter_vector(PAPER))
    Y = crossing.evaluate(bus, speeds)
    for i, v in enumerate(speeds):
        np.testing.assert_array_equal(Y[:, i, :], crossing.evaluate(bus, [v])[:, 0, :])
    metric = crossing.comfort(bus, speeds[:5], (0.0, 9.0), "weighted_rms")
    for i, v in enumerate(speeds[:5]):
        np.testing.assert_allclose(metric[:, i], crossing.comfort(bus, [v], (0.0, 9.0), "weighted_rms")[:, 0], rtol=1e-12)


@pytest.mark.parametrize("n, size", [(1, 1), (77, 77), (CHUNK, CHUNK), (CHUNK + 1, CHUNK // 2 + 1), (169, 85), (3 * CHUNK, CHUNK)])
def test_batches_are_split_into_equal_calls(n, size):
    assert chunk_size(n) == size
    assert math.ceil(n / size) * size - n < math.ceil(n / size)  # at most one padded column per call


def test_bracket_refinement_closes_each_bracket_to_the_tolerance():
    # Three crossings of cos(v) = 0.3, brackets in either orientation; count the batched steps.
    roots = np.arccos(0.3) + np.array([0.0, 2 * np.pi]), 2 * np.pi - np.arccos(0.3)
    true = np.sort(np.r_[roots[0], roots[1]])
    fun = lambda v: 0.3 - np.cos(v)  # noqa: E731  (<= 0 where cos(v) >= 0.3: admissible)
    lo = np.array([1.0, 5.3, 7.0])  # admissible ends
    hi = np.array([1.5, 4.9, 7.6])  # inadmissible ends
    edges, outside, steps = refine_crossings(fun, lo, hi, fun(lo), fun(hi), 1e-3, 60)
    assert np.all(fun(edges) <= 0) and np.all(fun(outside) > 0)
    assert np.all(np.abs(outside - edges) <= 1e-3)
    assert np.all(np.abs(np.sort(edges) - true) <= 1e-3)
    assert steps <= 4  # the pair straddles the crossing once the secant is within 0.45 tol


def test_refinement_interpolates_the_components_of_the_maximum():
    # C = max(c1, c2): c2 is the largest at the admissible end, c1 (linear, root 1.37) takes over
    # at 1.2457 inside the bracket, a kink that misleads regula falsi on C (estimate 1.195).
    # Interpolated component by component, the first estimate is the crossing: closed in one step.
    comps = lambda v: np.array([0.6 * (np.asarray(v) - 1.37), 0.05 - 0.1 * np.asarray(v)])  # noqa: E731
    lo, hi = np.array([1.0]), np.array([1.5])
    edges, outside, steps = refine_crossings(comps, lo, hi, comps(lo), comps(hi), 1e-3, 60)
    assert steps == 1 and edges[0] <= 1.37 < outside[0] and outside[0] - edges[0] <= 1e-3
    largest = lambda v: comps(v).max(axis=0)  # noqa: E731  (the maximum alone: more steps, same edge)
    edges_max, outside_max, steps_max = refine_crossings(largest, lo, hi, largest(lo), largest(hi), 1e-3, 60)
    assert steps_max > 1 and edges_max[0] <= 1.37 < outside_max[0] and outside_max[0] - edges_max[0] <= 1e-3
    # A cubic through the scan's neighbours (extra) too: the same edge whatever they are.
    extra = [[(0.75, comps([0.75])[:, 0]), (1.75, comps([1.75])[:, 0] + 0.3)]]  # a wrong neighbour
    edges_x, outside_x, _ = refine_crossings(comps, lo, hi, comps(lo), comps(hi), 1e-3, 60, extra)
    assert edges_x[0] <= 1.37 < outside_x[0] and outside_x[0] - edges_x[0] <= 1e-3


def test_recommended_limit_against_a_dense_brute_force_scan():
    settings = SpeedLimitSettings(v_min=1.0, v_max=8.0, scan_step=0.5, tolerance=0.01)
    result = _limits(_cfg(), settings)
    road = result["roads"][0]
    limit = road["recommended_limit"]
    assert result["success"] and road["limited_by"] == "comfort"
    assert road["bands"][0][0] == 1.0 and road["bands"][0][1] == limit
    # Every slower speed is comfortable (dense independent scan), the limit itself too, and the
    # criterion exceeds the threshold within one tolerance above it.
    dense = np.linspace(1.0, limit, 60)
    assert np.all(_brute(SECTION, dense) <= 0.5 * (1 + 1e-9))
    assert _brute(SECTION, [limit + 0.01])[0] > 0.5
    # The brute-force crossing (bisection on independent simulations) agrees to the tolerance.
    lo, hi = limit - 0.5, limit + 0.5
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _brute(SECTION, [mid])[0] <= 0.5 else (lo, mid)
    assert abs(lo - limit) <= 0.01
    assert road["recommended_limit_kmh"] == pytest.approx(limit * 3.6)


def test_a_resonance_band_above_the_first_band():
    settings = SpeedLimitSettings(v_min=1.0, v_max=12.0, scan_step=0.25, tolerance=0.01)
    road = _limits(_cfg(LOW_SECTION), settings)["roads"][0]
    bands = road["bands"]
    assert len(bands) == 2, bands
    (a0, a1), (b0, b1) = bands
    assert a0 == 1.0 and a1 < b0 < b1 < 12.0
    assert road["recommended_limit"] == a1  # the top of the band that starts at v_min
    # Each edge: inside comfortable, one tolerance outside not (independent simulations).
    inside = _brute(LOW_SECTION, [a1, b0, b1])
    outside = _brute(LOW_SECTION, [a1 + 0.01, b0 - 0.01, b1 + 0.01])
    assert np.all(inside <= 0.5) and np.all(outside > 0.5)
    # The resonance between the bands really is uncomfortable, the second band comfortable.
    assert np.all(_brute(LOW_SECTION, np.linspace(a1 + 0.05, b0 - 0.05, 5)) > 0.5)
    assert np.all(_brute(LOW_SECTION, np.linspace(b0, b1, 5)) <= 0.5)


def test_no_comfortable_speed_at_v_min_fails_loudly():
    result = _limits(_cfg(limit=0.01), SpeedLimitSettings(v_min=2.0, v_max=4.0, scan_step=0.5))
    assert result["success"] is False
    road = result["roads"][0]
    assert road["recommended_limit"] is None and road["limited_by"] == "v_min" and road["bands"] == []
    assert "already at v_min = 2 m/s" in result["message"] and "\n" not in result["message"]


def test_whole_range_comfortable_is_limited_by_v_max():
    road = _limits(_cfg(limit=50.0), SpeedLimitSettings(v_min=1.0, v_max=3.0, scan_step=1.0))["roads"][0]
    assert road["bands"] == [[1.0, 3.0]] and road["recommended_limit"] == 3.0 and road["limited_by"] == "v_max"


def test_several_roads_and_the_config_criterion():
    hump = Route.single(Hump(0.05, 3.7), "hump")
    cfg = _cfg(routes=(SECTION, hump), limit=2.0)
    result = _limits(cfg, SpeedLimitSettings(v_min=1.0, v_max=6.0, scan_step=0.5))
    assert [r["name"] for r in result["roads"]] == ["paper section", "hump"]
    assert all(r["limit"] == 2.0 and r["metric"] == "peak" for r in result["roads"])
    # A [speed_limit] limit overrides the [comfort] one.
    over = _limits(cfg, SpeedLimitSettings(limit=0.5, v_min=1.0, v_max=6.0, scan_step=0.5))
    assert over["roads"][0]["recommended_limit"] < result["roads"][0]["recommended_limit"]


def test_comfort_bands_reports_evaluations_and_brackets_shrink_to_tolerance():
    crossing = Crossing(SECTION, PAPER.wheelbase, TAIL, "halfcar", OPTIONS, "s")
    settings = SpeedLimitSettings(v_min=1.0, v_max=8.0, scan_step=1.0, tolerance=0.001)
    found = comfort_bands(crossing, [np.asarray(parameter_vector(PAPER))], SEATS, settings, 0.5)
    assert found["root_finding_steps"] >= 1 and found["evaluations"] > 8
    limit = found["recommended_limit"]
    above = _brute(SECTION, [limit, limit + 0.001])
    assert above[0] <= 0.5 < above[1]


def test_iso_weighted_rms_limit_against_the_weighted_simulation():
    from busopt.comfort import comfort_metrics

    cfg = dataclasses.replace(_cfg(), criterion=ComfortCriterion("weighted_rms", 0.2))
    settings = SpeedLimitSettings(v_min=1.0, v_max=8.0, scan_step=1.0, tolerance=0.01)
    result = _limits(cfg, settings)
    road = result["roads"][0]
    assert road["metric"] == "weighted_rms" and result["units"]["limit"] == "m/s^2"
    limit = road["recommended_limit"]

    def aw(v):
        res = simulate(PAPER, SECTION, v, seats=SEATS, tail=TAIL, options=OPTIONS, comfort=True)
        return max(comfort_metrics(res, f"seat@{x}")["weighted_rms"] for x in SEATS)

    assert aw(limit) <= 0.2 * (1 + 1e-6) < aw(limit + 0.01)
    assert "ISO 2631-1 a_w <= 0.2 m/s^2" in speed_limit_table(result)


@pytest.mark.parametrize(
    "table, message",
    [
        ({"vmax": 3}, "unknown key speed_limit.vmax; allowed keys are"),
        ({"v_min": 5.0, "v_max": 4.0}, "speed_limit.v_min = 5 m/s must be below v_max = 4 m/s"),
        ({"tolerance": 1.0, "scan_step": 0.5}, "speed_limit.tolerance = 1 m/s must not exceed scan_step = 0.5 m/s"),
        ({"limit": -1}, "speed_limit.limit = -1 m/s^2 must be > 0"),
        ({"metric": "rms"}, "speed_limit.metric = 'rms'; allowed values are peak, peak_weighted, mtvv, vdv, weighted_rms"),
        ({"scan_step": "fine"}, "speed_limit.scan_step must be a number in m/s, got 'fine'"),
    ],
)
def test_bad_speed_limit_settings_are_one_line_errors(table, message):
    with pytest.raises(ParameterError) as err:
        SpeedLimitSettings.from_table(table)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_outputs_json_markdown_and_figure(tmp_path):
    result = _limits(_cfg(LOW_SECTION), SpeedLimitSettings(v_min=1.0, v_max=12.0, scan_step=0.5))
    write_speed_limit_outputs(result, tmp_path)
    data = json.loads((tmp_path / "speed_limits.json").read_text())
    road = data["roads"][0]
    assert {"name", "recommended_limit", "bands", "tolerance", "limit", "metric"} <= set(road)
    assert (tmp_path / "speed_limits.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (tmp_path / "speed_limits.md").read_text()
    assert "| low section |" in table and f"{road['recommended_limit'] * 3.6:.1f}" in table
    assert table == speed_limit_table(data)
    assert dataclasses.asdict(SpeedLimitSettings.from_table({}))["tolerance"] == 0.01
