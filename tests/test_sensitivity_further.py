"""The global and post-optimal analyses inside ``busopt sensitivity`` (busopt/sensitivity/further.py).

Their numbers are verified in test_sensitivity_global.py (Ishigami, DGSM bound, sampler against
simulate) and test_post_optimal.py (against re-optimisation); here: the command runs them when the
config asks, with the settings it names, and writes what the API returns.
"""

from __future__ import annotations

import json

import pytest

from busopt.bus import Bus, ParameterError
from busopt.comfort import ComfortCriterion
from busopt.config import load_config
from busopt.road import Hump, Route
from busopt.sensitivity.further import global_section, post_optimal_section
from busopt.sensitivity.global_analysis import morris_screening, sobol_indices
from busopt.sensitivity.samples import CrossingSampler, default_criteria
from busopt.sensitivity.settings import SensitivitySettings
from busopt.simulate import SolverOptions

from busopt_exe import run_busopt

CITY = Bus.city_bus_12m()
HUMP = Route.single(Hump(0.05, 3.7), "hump")
SEATS = CITY.default_seats()
RUN = dict(model="halfcar", tail=10.0, options=SolverOptions(), seats=SEATS, criterion=ComfortCriterion())


def _without_time(d: dict) -> dict:
    return {k: _without_time(v) if isinstance(v, dict) else v for k, v in d.items() if k != "seconds"}


@pytest.mark.parametrize("method", ["sobol", "morris"])
def test_global_section_is_the_analysis_of_the_sampler(method):
    settings = SensitivitySettings(samples=16, method=method, ranges={"mass": [11000, 17000], "k_rear": ["-10%", "+10%"]})
    got = global_section(CITY, (HUMP,), settings, speeds=(5.0,), **RUN)
    sampler = CrossingSampler(CITY, [HUMP], ("mass", "k_rear"), default_criteria(SEATS, "peak"), speed=5.0,
                              tail=10.0)
    bounds = ((11000.0, 17000.0), (CITY.k_rear * 0.9, CITY.k_rear * 1.1))
    if method == "sobol":
        want = sobol_indices(sampler.evaluate, ("mass", "k_rear"), bounds, 16, outputs=sampler.outputs,
                             distributions=("uniform", "uniform")).to_dict()
        assert set(got["dgsm"]["nu"]) == set(sampler.outputs)  # DGSM alongside, for peak criteria
    else:
        want = morris_screening(sampler.evaluate, ("mass", "k_rear"), bounds, 16, outputs=sampler.outputs).to_dict()
    assert _without_time({k: got[k] for k in want}) == _without_time(want)
    assert got["speed"] == 5.0 and [r["name"] for r in got["ranges"]] == ["mass", "k_rear"]


def test_a_road_range_is_refused_by_the_global_analysis():
    settings = SensitivitySettings(samples=16, ranges={"road.height": [0.04, 0.06]})
    with pytest.raises(ParameterError, match="sensitivity.ranges.road.height: the global analysis varies bus fields"):
        global_section(CITY, (HUMP,), settings, speeds=(5.0,), **RUN)


CONFIG = """\
[run]
speeds = [6.0]
tail = 10.0
[sensitivity]
parameters = ["mass", "k_rear"]
sweep = 2
[optimize]
scan_points = 5
starts = 1
"""


def test_the_command_writes_the_post_optimal_section_of_its_optimize_problem(tmp_path):
    (tmp_path / "run.toml").write_text(CONFIG)
    proc = run_busopt("sensitivity", "run.toml", "--out", "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    cfg = load_config(tmp_path / "run.toml")
    want = post_optimal_section(cfg.bus, cfg.routes, cfg.speeds, cfg.optimize, model=cfg.model, tail=cfg.tail,
                                options=cfg.options, seats=cfg.seat_positions, criterion=cfg.criterion)
    got = data["post_optimal"]
    assert [p["name"] for p in got["parameters"]] == [p["name"] for p in want["parameters"]]
    for output, row in want["derivatives"].items():
        for name, value in row.items():
            assert got["derivatives"][output][name] == pytest.approx(value, rel=1e-6, abs=1e-12)
    md = (tmp_path / "out" / "sensitivity.md").read_text()
    assert "## Post-optimal sensitivity of the design" in md and "global" not in data


def test_tornado_note_measures_departures_against_the_widest_bar_of_the_chart():
    """A parameter with almost no effect departs from its linear prediction by many times its own
    tiny span; the note measures every departure against the widest bar of the same criterion."""
    from busopt.sensitivity.report import _tornado_note

    def bar(parameter, lo, hi, lin_lo, lin_hi, output="rear_axle"):
        return {"road": "hump", "speed": 5.0, "output": output, "quantity": "peak_deflection", "parameter": parameter,
                "value_low": lo, "value_high": hi, "linear_low": lin_lo, "linear_high": lin_hi}

    data = {"settings": {"swing": 0.1}, "tornado": [
        bar("mass", 0.9, 1.1, 0.9, 1.1),                 # span 0.2, exactly linear
        bar("cg", 1.0, 1.001, 1.0, 1.011),               # span 0.001, departs by 0.01 = 5 % of 0.2
        bar("mass", 2.0, 2.0, 2.0, 2.0, "front_axle"),   # another chart: flat and linear
    ]}
    assert "5.0% of the widest swing" in _tornado_note(data)
