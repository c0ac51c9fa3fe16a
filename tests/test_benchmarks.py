"""The benchmarks run and report sane errors (never their timings: the machine is shared and noisy)."""

import math

import pytest
from conftest import ROOT, run_benchmark_quick


@pytest.fixture(scope="module")
def bench_simulate():
    return run_benchmark_quick("bench_simulate.py")


def test_bench_simulate_covers_every_method_and_case(bench_simulate):
    cases = bench_simulate["cases"]
    assert [c["case"] for c in cases] == ["city-bus-12m (damped)", "yutong-zk6105 (undamped)"]
    for case in cases:
        assert set(case["methods"]) == {"busopt", "LSODA", "RK45", "exact"}
        assert list(case["samples_per_phase"]) == ["I", "II", "III", "tail"]
        for method, r in case["methods"].items():
            assert r["repeats"] >= 1, method
            assert math.isfinite(r["median_ms"]) and r["median_ms"] > 0, method
            # 2 points x 2 quantities x (all + 4 phases)
            assert len(r["errors"]) == 20, method
        assert isinstance(case["pass"], bool)
    assert bench_simulate["goal"] == "busopt at least 10x faster than LSODA at <= 1e-6 relative peak error"


def test_bench_simulate_peak_errors_are_finite_and_busopt_within_1e_6(bench_simulate):
    for case in bench_simulate["cases"]:
        for method, r in case["methods"].items():
            errors = list(r["errors"].values())
            assert all(math.isfinite(e) and e >= 0 for e in errors), (case["case"], method)
            assert r["worst_rel_peak_error"] == max(errors)
        assert case["methods"]["busopt"]["worst_rel_peak_error"] <= 1e-6, case["case"]
        # the exact solution on a coarser grid against itself on the reference grid
        assert case["methods"]["exact"]["worst_rel_peak_error"] <= 1e-10, case["case"]


# -- work-precision diagram (bench_work_precision.py) ---------------------------------------------

WORK_PRECISION_METHODS = ["busopt Adams", "busopt BDF", "LSODA", "DOP853", "RK45"]
ERROR_MEASURES = ("worst_rel_peak_error", "worst_rel_integration_error")


@pytest.fixture(scope="module")
def bench_work_precision():
    return run_benchmark_quick("bench_work_precision.py")


def test_bench_work_precision_sweeps_every_method_on_both_cases(bench_work_precision):
    cases = bench_work_precision["cases"]
    assert [c["case"] for c in cases] == ["city-bus-12m (damped)", "yutong-zk6105 (undamped)"]
    assert bench_work_precision["goal"] == "busopt at least 10x faster than LSODA at equal peak error (1e-6 and 1e-8)"
    for case in cases:
        assert list(case["methods"]) == WORK_PRECISION_METHODS
        assert list(case["samples_per_phase"]) == ["I", "II", "III", "tail"]
        for method, points in case["methods"].items():
            assert len(points) >= 3, method
            tols = [p["reltol"] for p in points]
            assert tols == sorted(tols, reverse=True) and len(set(tols)) == len(tols), method  # loosest first
            for p in points:
                assert p["abstol"] == pytest.approx(p["reltol"] * 1e-2), method
                assert p["repeats"] >= 1 and math.isfinite(p["median_ms"]) and p["median_ms"] > 0, method
                assert p["min_ms"] <= p["median_ms"], method
        assert isinstance(case["pass"], bool)


def test_bench_work_precision_errors_fall_as_the_tolerance_tightens(bench_work_precision):
    for case in bench_work_precision["cases"]:
        floor = case["hermite_floor"]["worst_rel_peak_error"]
        # the Hermite pass on the 0.05 m grid, against the continuous peaks: small but not zero
        assert 1e-11 < floor < 1e-7, case["case"]
        for method, points in case["methods"].items():
            for measure in ERROR_MEASURES:
                errors = [p[measure] for p in points]
                assert all(math.isfinite(e) and e > 0 for e in errors), (case["case"], method, measure)
            # against the exact solution on the same grid the error is the integrator's alone: it
            # must fall at every 100x tighter tolerance
            integration = [p["worst_rel_integration_error"] for p in points]
            assert all(b < a for a, b in zip(integration, integration[1:])), (case["case"], method, integration)
            # against the continuous peaks it must fall too, until it meets the grid's own floor
            peak = [p["worst_rel_peak_error"] for p in points if p["worst_rel_peak_error"] > 2 * floor]
            assert len(peak) >= 2, (case["case"], method)
            assert all(b < a for a, b in zip(peak, peak[1:])), (case["case"], method, peak)
            # loose tolerances are really loose, and the tightest reach well below 1e-6
            assert points[0]["worst_rel_peak_error"] > 1e-6 and points[-1]["worst_rel_peak_error"] < 1e-6


def _bracket(points, measure, target):
    """The two points either side of ``target`` error, loosest first (the first to reach it last)."""
    k = next(k for k, p in enumerate(points) if p[measure] <= target)
    return points[k - 1], points[k]


def test_bench_work_precision_equal_error_times_interpolate_between_bracketing_tolerances(bench_work_precision):
    for case in bench_work_precision["cases"]:
        for key, measure in (("at_error", "worst_rel_peak_error"),
                             ("at_integration_error", "worst_rel_integration_error")):
            at = case[key]["1e-06"]
            for method in ("busopt Adams", "LSODA"):
                loose, tight = _bracket(case["methods"][method], measure, 1e-6)
                assert loose[measure] > 1e-6 >= tight[measure]
                t = at["time_ms"][method]
                lo, hi = sorted([loose["median_ms"], tight["median_ms"]])
                assert lo * (1 - 1e-12) <= t <= hi * (1 + 1e-12), (case["case"], key, method)
            ratio = at["lsoda_over_busopt_adams"]
            assert math.isfinite(ratio) and ratio > 0, (case["case"], key)
            assert ratio == pytest.approx(at["time_ms"]["LSODA"] / at["time_ms"]["busopt Adams"])
            by_min = at["lsoda_over_busopt_adams_by_min"]
            assert math.isfinite(by_min) and by_min > 0, (case["case"], key)
            assert by_min == pytest.approx(at["min_time_ms"]["LSODA"] / at["min_time_ms"]["busopt Adams"])


def test_bench_work_precision_plot_is_written(bench_work_precision, tmp_path):
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_work_precision import plot_work_precision

    path = plot_work_precision(bench_work_precision, tmp_path / "diagram" / "wp.png")
    assert path == tmp_path / "diagram" / "wp.png"
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


# -- stacked crossings (bench_stacked.py) ------------------------------------------------------------


@pytest.fixture(scope="module")
def bench_stacked():
    return run_benchmark_quick("bench_stacked.py")


def test_bench_stacked_times_every_method_and_case(bench_stacked):
    assert bench_stacked["goal"] == ("stacked >= 30x LSODA per crossing at equal peak error (aim 100x); "
                                     "the speed limit: bench_speed_limit.py")
    points = bench_stacked["batch"]["points"]
    assert list(points) == ["stacked", "one at a time", "LSODA"]
    for method, series in points.items():
        assert [p["reltol"] for p in series] == [1e-6, 1e-8, 1e-10], method
        for p in series:
            assert math.isfinite(p["ms_per_crossing"]) and p["ms_per_crossing"] > 0, method
            assert p["repeats"] >= 1, method
    for r in bench_stacked["batch"]["at_equal_error"]:
        assert math.isfinite(r["lsoda_over_stacked"]) and r["lsoda_over_stacked"] > 0
    for case in ("speed_limit", "design_scan"):
        for method in ("stacked", "one at a time"):
            c = bench_stacked[case][method]
            assert 0 < c["min_ms"] <= c["median_ms"] and c["repeats"] >= 1, (case, method)
    assert bench_stacked["design_scan"]["designs"] == 169 and bench_stacked["design_scan"]["crossings"] == 676
    for name in ("plain", "d/dspeed (all members)", "d/dk_front (all members)"):
        assert math.isfinite(bench_stacked["sensitivities"][name]["median_ms"]), name
    assert isinstance(bench_stacked["pass"], bool)


def test_bench_stacked_stack_is_at_least_as_accurate_as_one_at_a_time(bench_stacked):
    points = bench_stacked["batch"]["points"]
    for stacked, single in zip(points["stacked"], points["one at a time"]):
        # the stack's tighter tolerances: its worst member beats the one-at-a-time batch's worst
        assert 0 < stacked["worst_rel_peak_error"] <= single["worst_rel_peak_error"], stacked["reltol"]
    for method, series in points.items():
        errors = [p["worst_rel_peak_error"] for p in series]
        assert all(b < a for a, b in zip(errors, errors[1:])), (method, errors)
    # the paper's limit (4.37 m/s on this section, peak |a| <= 0.5 m/s^2), within its 0.01 m/s
    assert abs(bench_stacked["speed_limit"]["limit"] - 4.37) < 0.01


# -- spectral ride (bench_ride.py) ------------------------------------------------------------------


def test_bench_ride_times_every_call_and_agrees_with_the_time_domain():
    result = run_benchmark_quick("bench_ride.py")
    assert result["goal"] == ("one speed, every seat <= 1 ms after the build; a 40-speed sweep <= 40 ms; "
                              "the ride NLP <= 0.2 s")
    nlp = result["ride_nlp"]
    assert nlp["status"] == "Solve_Succeeded" and nlp["iterations"] > 0 and 0 < nlp["seconds"] < 60
    assert 0 < nlp["cpu_seconds"] < 60 and nlp["jac_g_calls"] > 0
    scan = result["design_scan"]  # --quick: 7 x 7 x 2 x 2 designs
    assert scan["designs"] == 196 and scan["speeds"] == 3 and scan["blocked_cpu_seconds"] > 0 and scan["ratio"] > 0
    assert [c["model"] for c in result["cases"]] == ["halfcar", "halfcar4"]
    for case in result["cases"]:
        assert set(case["median_ms"]) == {"build", "one speed", "one speed, 2001 log", "one speed + axles", "40 speeds",
                                          "40 single calls"}
        assert all(math.isfinite(v) and v > 0 for v in case["median_ms"].values())
        assert isinstance(case["pass"], bool)
    # the second period of a 60 m realisation against the spectral a_w (measured 9.3e-4)
    assert result["time_domain"]["worst_rel_aw_difference"] < 2e-3
