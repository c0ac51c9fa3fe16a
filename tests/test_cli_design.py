"""optimize, speed-limit and study from the command line: exit codes, outputs, one-line errors."""

import json

import pytest

from busopt.cli import main

# The city bus on the paper's road at one speed: a small, feasible design problem.
CITY = """
[bus]
preset = "city-bus-12m"
[seats]
positions = [-2.7, 9.3]
[run]
speeds = [6.0]
tail = 5.0
[optimize]
scan_points = 5
starts = 1
"""


def _write(tmp_path, text):
    path = tmp_path / "run.toml"
    path.write_text(text)
    return str(path)


def test_optimize_writes_result_and_exits_0(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["optimize", _write(tmp_path, CITY), "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result == json.loads((out / "result.json").read_text())
    assert result["success"] is True
    for key in ("status", "message", "k_front", "k_rear", "ratio", "c_front", "c_rear", "objective",
                "constraints", "iterations", "seconds", "comparisons"):
        assert key in result
    assert result["ratio"] == pytest.approx(result["k_rear"] / result["k_front"])
    assert {"landscape.png", "histories.png"} <= {p.name for p in out.iterdir()}


def test_infeasible_threshold_fails_loudly_with_the_best_point(tmp_path, capsys):
    config = CITY + "comfort_constraint = true\n[comfort]\nlimit = 0.01\n"
    out = tmp_path / "out"
    assert main(["optimize", _write(tmp_path, config), "--out", str(out)]) == 1
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("busopt: no optimum:")]
    assert len(err) == 1 and "comfort" in err[0] and "cannot be met" in err[0]
    result = json.loads((out / "result.json").read_text())
    assert result["success"] is False and result["k_front"] > 0


@pytest.mark.parametrize(
    "section, message",
    [
        ("[optimize]\nk_front_bounds = [2e5, 1e5]", "optimize.k_front_bounds: lower 200000 > upper 100000"),
        ("[optimize]\nk_rear_bounds = [-1.0, 1e5]", "optimize.k_rear_bounds: lower -1 N/m must be > 0"),
        ("[optimize]\nobjective = 'cheapest'", "optimize.objective"),
        ("[optimize]\nbogus = 1", "optimize.bogus"),
    ],
)
def test_bad_design_settings_are_one_line_exit_2(tmp_path, capsys, section, message):
    out = tmp_path / "out"
    assert main(["optimize", _write(tmp_path, section), "--out", str(out)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and message in err[0]
    assert not out.exists()


def test_speed_limit_reports_bands_and_limit(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["speed-limit", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    road = result["roads"][0]
    for key in ("name", "recommended_limit", "bands", "tolerance", "limit", "metric"):
        assert key in road
    lo, hi = road["bands"][0]
    assert lo == pytest.approx(1.0) and hi == pytest.approx(road["recommended_limit"])
    assert {"speed_limits.json", "speed_limits.md", "speed_limits.png"} <= {p.name for p in out.iterdir()}


def test_speed_limit_rejects_bad_range(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["speed-limit", _write(tmp_path, "[speed_limit]\nv_min = 5.0\nv_max = 2.0"), "--out", str(out)]) == 2
    assert "speed_limit" in capsys.readouterr().err
    assert not out.exists()
