"""benchmarks/bench_sweep.py --quick runs (its own file: it starts two LocalClusters in a fresh
process, ~14 s on a loaded machine, kept out of tests/test_sweep.py)."""

import pytest

from conftest import run_benchmark_quick


def test_bench_sweep_quick_runs_and_reports_its_ratios():
    """benchmarks/bench_sweep.py --quick: every case's rows equal the in-process rows (it asserts
    that itself), and the ratios come out of the measured times (no goal is asserted here)."""
    report = run_benchmark_quick("bench_sweep.py")
    cases = report["cases"]
    assert report["crossings"] == 128 and set(cases) == {"in-process", "in-process-1", "cluster-1", "cluster-2"}
    assert all(c["seconds"] > 0 and c["cpu_s"] > 0 and c["crossings_per_s"] == 128 / c["seconds"] for c in cases.values())
    ratios = report["ratios"]
    assert ratios["speedup_2_over_1"] == pytest.approx(cases["cluster-2"]["crossings_per_s"] / cases["cluster-1"]["crossings_per_s"])
    assert ratios["overhead_1_vs_in_process"] == pytest.approx(cases["cluster-1"]["seconds"] / cases["in-process-1"]["seconds"] - 1)
    assert ratios["overhead_2_vs_in_process"] == pytest.approx(cases["cluster-2"]["seconds"] / cases["in-process"]["seconds"] - 1)
