"""``benchmarks/bench_speed_limit.py --quick``: the search through the exact path, through CVODES and
with the previous root finding on both roads, the breakdown of a call, and the limits against brute
force (bisection on independent simulations)."""

import math

from conftest import run_benchmark_quick


def test_bench_speed_limit_quick_mode():
    result = run_benchmark_quick("bench_speed_limit.py")
    assert result["goal"] == "one speed limit <= 20 ms" and isinstance(result["pass"], bool)
    assert set(result["cases"]) == {"paper", "city-hump"}
    for name, case in result["cases"].items():
        tolerance = case["tolerance"]
        for method in ("current", "cvodes", "regula falsi"):
            m = case[method]
            assert math.isfinite(m["median_ms"]) and math.isfinite(m["cpu_ms"]) and m["repeats"] == 3
            # The limit is comfortable and lies within the tolerance below the brute-force edge
            # (located to 1e-4 m/s).
            assert m["criterion_at_limit"] <= case["threshold"] * (1 + 1e-9), (name, method, m)
            assert -1e-4 <= m["below_brute_force_by"] <= tolerance + 1e-4, (name, method, m)
        # The breakdown: the 77-speed scan first, then the root-finding pairs (fewer with the estimates).
        for steps in (case["steps"], case["cvodes_steps"]):
            assert steps[0]["crossings"] == 77 and all(s["crossings"] <= 4 for s in steps[1:])
        assert case["current"]["crossings"] <= case["regula falsi"]["crossings"]
        assert abs(case["current"]["limit"] - case["cvodes"]["limit"]) <= tolerance
