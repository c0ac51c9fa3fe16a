"""The plain API and the layers around it (issue 11 item 3).

The API takes domain arguments and returns frozen, picklable results with ``success``, ``status``,
``message`` and ``to_dict()`` (the JSON the command writes); the computation modules neither write
files, draw nor print, and never import the plotting modules, the commands or the config's
``RunConfig``.
"""

import ast
import dataclasses
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import busopt
from busopt.bus import Bus
from busopt.comfort import ComfortCriterion
from busopt.optimize import DesignResult, OptimizeSettings, optimize
from busopt.road import CosineSection, Route
from busopt.seats import ComfortReport, comfort_report
from busopt.simulate import SolverOptions
from busopt.speed_limit import RoadLimit, SpeedLimitResult, SpeedLimitSettings, speed_limits

PAPER = Bus.yutong_zk6105()
CITY = Bus.city_bus_12m()
SECTION = Route.single(CosineSection(0.03, 10.6, 2), "paper section")
OPTIONS = SolverOptions(sample_spacing=0.1, min_samples=21)
SEATS = (0.0, 4.5, 9.0)
SMALL_SCAN = SpeedLimitSettings(v_min=1.0, v_max=6.0, scan_step=0.5)


def _check_frozen_and_picklable(result):
    field = dataclasses.fields(result)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(result, field, None)
    again = pickle.loads(pickle.dumps(result))
    assert json.dumps(again.to_dict(), sort_keys=True) == json.dumps(result.to_dict(), sort_keys=True)
    assert isinstance(result.success, bool) and isinstance(result.status, str) and isinstance(result.message, str)
    assert "\n" not in result.message


# -- results ---------------------------------------------------------------------------------------


def test_speed_limits_returns_a_typed_frozen_result():
    result = speed_limits(PAPER, (SECTION,), SMALL_SCAN, tail=5.0, options=OPTIONS, seats=SEATS)
    assert isinstance(result, SpeedLimitResult)
    _check_frozen_and_picklable(result)
    assert result.success and result.status == "ok"
    (road,) = result.roads
    assert isinstance(road, RoadLimit) and road.name == "paper section"
    assert isinstance(road.scan_speeds, np.ndarray) and road.scan_speeds.shape == road.scan_criterion.shape
    assert road.recommended_limit == road.bands[0][1] and road.limited_by == "comfort"
    data = result.to_dict()
    assert data["roads"][0]["recommended_limit_kmh"] == pytest.approx(road.recommended_limit * 3.6)
    assert data["seats"] == ["seat@0.0", "seat@4.5", "seat@9.0"] and data["success"] is True
    # to_dict() is a fresh dict each time: changing one leaves the result as it was.
    data["roads"][0]["bands"].clear()
    assert result.to_dict()["roads"][0]["bands"]


def test_speed_limits_without_a_comfortable_speed_is_a_result_not_an_error():
    result = speed_limits(PAPER, (SECTION,), SMALL_SCAN, tail=5.0, options=OPTIONS, seats=SEATS,
                          criterion=ComfortCriterion("peak", 0.01))
    assert not result.success and result.status == "uncomfortable_at_v_min"
    assert result.roads[0].recommended_limit is None and "already at v_min = 1 m/s" in result.message


def test_speed_limits_default_seats_are_the_bus_defaults():
    result = speed_limits(PAPER, (SECTION,), SMALL_SCAN, tail=5.0, options=OPTIONS)
    assert result.seats == PAPER.default_seats()


def test_comfort_report_returns_a_typed_frozen_result():
    lines = []
    report = comfort_report(CITY, SECTION, [6.0], seats=[-2.7, 9.3], tail=5.0, progress=lines.append)
    assert isinstance(report, ComfortReport)
    _check_frozen_and_picklable(report)
    assert report.success and report.status == "ok" and report.message.startswith("best seat seat@")
    assert len(lines) == 1 and lines[0].startswith("comfort v = 6 m/s (1/1)")
    data = report.to_dict()
    assert data["command"] == "comfort" and data["seat_rows"]["positions"] == [-2.7, 9.3]
    assert data["ranking"][0]["seat"] == report.ranking[0]["seat"]
    data["runs"][0]["seats"].clear()
    assert report.to_dict()["runs"][0]["seats"]


def test_optimize_returns_a_typed_frozen_result():
    settings = OptimizeSettings(scan_points=3, starts=1)
    result = optimize(CITY, (SECTION,), (6.0,), settings, tail=5.0, options=OPTIONS, seats=(-2.7, 9.3))
    assert isinstance(result, DesignResult)
    _check_frozen_and_picklable(result)
    assert result.success, result.message
    assert result.ratio == pytest.approx(result.k_rear / result.k_front)
    data = result.to_dict()
    assert list(data)[:3] == ["success", "status", "message"]
    assert data["k_front"] == result.k_front and data["seats"]["objective"] == ["seat@9.3"]
    assert data["settings"]["scan_points"] == 3 and "landscape" in data and "histories" in data


# -- no I/O in the computation ---------------------------------------------------------------------


def test_the_api_prints_nothing_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    lines = []
    speed_limits(PAPER, (SECTION,), SMALL_SCAN, tail=5.0, options=OPTIONS, seats=SEATS, progress=lines.append)
    comfort_report(PAPER, SECTION, [6.0], seats=[0.0, 9.0], tail=5.0)
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    assert list(tmp_path.iterdir()) == []
    assert len(lines) == 1 and lines[0].startswith("speed-limit paper section: ")


PACKAGE = Path(busopt.__file__).parent
#: The figure modules: presentation, like the command line.
PLOTTING = sorted(p.name for p in PACKAGE.glob("plotting*.py"))
assert {"plotting.py", "plotting_design.py"} <= set(PLOTTING), PLOTTING  # the glob found the package
#: The layers above the computation: they may read configs, write files, draw and print.
OUTER = {"cli.py", "__main__.py", "config.py", "outputs.py", "interrupt.py", *PLOTTING}
#: Outer modules inside packages: the sweep's results store is its outputs.py (it writes the chunks
#: as the engine returns them, so that a killed sweep keeps what it finished).
OUTER_IN_PACKAGES = {Path("sweep/store.py")}
FORBIDDEN_IMPORTS = (*(f"busopt.{name[:-3]}" for name in PLOTTING), "busopt.commands",
                     "busopt.cli", "busopt.config", "busopt.outputs", "matplotlib")


def _computation_modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "commands" or (len(rel.parts) == 1 and rel.name in OUTER) or rel in OUTER_IN_PACKAGES:
            continue
        yield rel, ast.parse(path.read_text())


def _imports(rel: Path, tree) -> set:
    """Absolute names of every import of a module, function-level ones included."""
    package = ["busopt", *rel.parts[:-1]]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            names.add(module)
            names |= {f"{module}.{alias.name}" for alias in node.names}
    return names


def test_computation_modules_import_no_plotting_commands_or_config():
    offenders = []
    for rel, tree in _computation_modules():
        for name in _imports(rel, tree):
            if any(name == bad or name.startswith(bad + ".") for bad in FORBIDDEN_IMPORTS):
                offenders.append(f"{rel}: {name}")
    assert offenders == []


def test_computation_modules_neither_print_nor_take_a_run_config():
    offenders = []
    for rel, tree in _computation_modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                offenders.append(f"{rel}:{node.lineno}: print")
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in (
                    "write_text", "savefig", "write_bytes"):
                offenders.append(f"{rel}:{node.lineno}: {node.func.attr}")
            if isinstance(node, ast.Name) and node.id == "RunConfig":
                offenders.append(f"{rel}:{node.lineno}: RunConfig")
    assert offenders == []
