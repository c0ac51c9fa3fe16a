"""``busopt sensitivity`` through the installed executable: its files, the JSON contract, the report
in a real headless browser, and one-line errors (exit 2, nothing written) for each bad input."""

from __future__ import annotations

import json
import re

import pytest

from tests.busopt_exe import run_busopt
from tests.report_files import png_info, rendered_image_sizes

CONFIG = """\
[bus]
preset = "city-bus-12m"
[run]
speeds = [6.0, 8.0]
[comfort]
metric = "weighted_rms"
limit = 0.6
[speed_limit]
v_min = 2.0
v_max = 15.0
[sensitivity]
sweep = 4
samples = 16
ranges = { mass = [11000, 17000], k_front = ["-10%", "+10%"] }
"""

FILES = {"sensitivity.json", "sensitivity.md", "report.html", "tornado.png", "elasticity_vs_speed.png", "sobol.png"}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sensitivity")
    (folder / "run.toml").write_text(CONFIG)
    proc = run_busopt("sensitivity", "run.toml", "--out", "out", "--json", cwd=folder)
    assert proc.returncode == 0, proc.stderr
    return folder, proc


def test_writes_every_file_and_prints_the_json(run):
    folder, proc = run
    assert {p.name for p in (folder / "out").iterdir()} == FILES
    assert json.loads(proc.stdout) == json.loads((folder / "out" / "sensitivity.json").read_text())
    assert "sensitivity cosine-section: derivatives and tornado" in proc.stderr  # progress lines


def test_local_records_follow_the_contract(run):
    folder, _ = run
    data = json.loads((folder / "out" / "sensitivity.json").read_text())
    params = {p["name"] for p in data["parameters"]}
    assert params == {"mass", "pitch_inertia", "cg_to_front_axle", "cg_to_rear_axle", "k_front", "k_rear",
                      "c_front", "c_rear", "speed", "road.amplitude", "road.wavelength"}
    keys = {(r["speed"], r["output"], r["quantity"]) for r in data["local"]}
    # The [comfort] criterion at every default seat, peak |a| at the rear-most, deflection at the axles.
    assert keys == {(v, o, q) for v in (6.0, 8.0) for o, q in (
        ("seat@-2.2", "weighted_rms"), ("seat@2.95", "weighted_rms"), ("seat@8.8", "weighted_rms"),
        ("seat@8.8", "peak_acceleration"), ("front_axle", "peak_deflection"), ("rear_axle", "peak_deflection"))}
    for r in data["local"]:
        assert r["road"] == "cosine-section"
        assert set(r["derivatives"]) == set(r["elasticities"]) == params
        for p in data["parameters"]:
            e = r["elasticities"][p["name"]]
            assert e == pytest.approx(r["derivatives"][p["name"]] * p["value"] / r["value"] if p["name"] != "speed"
                                      else r["derivatives"]["speed"] * r["speed"] / r["value"], rel=1e-12, abs=1e-300)
    assert {b["parameter"] for b in data["tornado"]} == params  # the city bus is damped: no parameter is 0
    mass = [b for b in data["tornado"] if b["parameter"] == "mass"]
    assert {(b["low"], b["high"]) for b in mass} == {(11000.0, 17000.0)}
    (limit,) = data["speed_limit"]
    assert limit["limited_by"] == "comfort" and set(limit["derivatives"]) == params - {"speed"}
    assert data["ranges"][0] == {"name": "mass", "low": 11000.0, "high": 17000.0, "distribution": "uniform"}


def test_markdown_leads_with_the_answer(run):
    folder, _ = run
    md = (folder / "out" / "sensitivity.md").read_text().splitlines()
    assert md[2] == "## Answer"
    assert md[4].startswith("The parameters that matter most")
    assert "for seat@8.8:weighted_rms:" in md[4] and "speed_limit:recommended_limit" in md[4]


def test_report_html_stands_alone_and_renders_its_figures(run, tmp_path):
    folder, _ = run
    html = (folder / "out" / "report.html").read_text()
    assert not re.findall(r'\bhref="(?!#)([^"]*)"', html)
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "report.html").write_text(html)
    sizes = rendered_image_sizes(alone / "report.html", tmp_path / "profile")
    expected = [png_info(folder / "out" / name) for name in ("tornado.png", "elasticity_vs_speed.png", "sobol.png")]
    assert sizes == [(i["width"], i["height"]) for i in expected]


@pytest.mark.parametrize("section, message", [
    ('[sensitivity]\nranges = { mass = [17000, 11000] }', "sensitivity.ranges.mass = [17000, 11000] kg: low must be below high"),
    ('[sensitivity]\nranges = { k_front = ["+10%", "-10%"] }', "sensitivity.ranges.k_front"),
    ('[sensitivity]\nparameters = ["mass", "stiffness"]', "sensitivity.parameters contains 'stiffness'"),
    ('[sensitivity]\nranges = { wheel = [1, 2] }', "sensitivity.ranges.wheel: not a parameter"),
    ("[sensitivity]\nsamples = 1000", "sensitivity.samples = 1000 must be a power of two"),
    ("[sensitivity]\nswing = 0", "sensitivity.swing = 0 must be in (0, 1)"),
    ("[sensitivity]\nswing = 1.0", "sensitivity.swing = 1.0 must be in (0, 1)"),
    ('[sensitivity]\nmethod = "fast"', "sensitivity.method = 'fast'; allowed values are sobol, morris"),
    ('[sensitivity]\ncriteria = ["speed_limit"]', "has no [speed_limit] section"),
    ('[sensitivity]\ncriteria = ["seat@4:jerk"]', "sensitivity.criteria contains 'seat@4:jerk'"),
    ("[sensitivity]\ntypo = 1", "unknown key sensitivity.typo"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, section, message):
    (tmp_path / "bad.toml").write_text(section + "\n")
    proc = run_busopt("sensitivity", "bad.toml", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("busopt: error:")]
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]
