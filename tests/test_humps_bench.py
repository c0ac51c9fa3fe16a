"""benchmarks/bench_humps.py runs and reports sane numbers (never its timings: the machine is shared).

Its --quick run takes one to three minutes on the loaded 2 cores (three hump tables, eight limits
each, and four single limits twice), so it is marked slow."""

import math

import pytest
from conftest import run_benchmark_quick


@pytest.mark.slow
def test_bench_humps_quick_reports_every_case_and_equal_limits_both_ways():
    result = run_benchmark_quick("bench_humps.py")
    assert result["goal"].startswith("the catalogue table")
    table = result["table"]
    assert (table["humps"], table["buses"], table["criteria"], table["limits"]) == (1, 2, 4, 8)
    assert math.isfinite(table["wall_s"]) and table["cpu_s"] > 0
    ratio = result["ratio"]
    assert ratio["limits"] == 8 and ratio["same_missing"]
    assert ratio["worst_limit_difference"] < 1e-3  # the clipped and the contact stacks: the same limits
    assert [row["criterion"].split()[0] for row in result["one_limit"]] == ["peak", "MTVV", "peak", "VDV"]
    for row in result["one_limit"]:
        assert row["old"]["limit"] == pytest.approx(row["current"]["limit"], abs=1e-3)
