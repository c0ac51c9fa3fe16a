"""Issue 11's tidy-up: the typed result parts (``DesignDetails``, ``SpeedRun``) keep the JSON
shape they had as plain dicts, and the cubic Hermite is written once (:mod:`busopt.peaks`) with
exactly the arithmetic its former copies used."""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from busopt.bus import Bus
from busopt.optimize import OptimizeSettings, optimize
from busopt.optimize.design import DesignDetails
from busopt.peaks import hermite_basis, hermite_coefficients, hermite_cubic, hermite_interpolate, hermite_peak
from busopt.road import CosineSection, Route
from busopt.seats import SpeedRun, comfort_report, rank_overall
from busopt.simulate import SolverOptions

CITY = Bus.city_bus_12m()
SECTION = Route.single(CosineSection(0.03, 10.6, 2), "paper section")
OPTIONS = SolverOptions(sample_spacing=0.1, min_samples=21)
BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"

#: ``result.json``'s keys in the order ``DesignResult.to_dict`` wrote them from the plain
#: ``details`` dict (objectives other than max-speed-limit).
RESULT_KEYS = ["success", "status", "message", "objective_name", "objective_text", "objective", "objective_unit",
               "k_front", "k_rear", "ratio", "c_front", "c_rear", "constraints", "iterations",
               "iterations_all_starts", "seconds", "start_won", "starts", "scan", "comparisons", "scenarios",
               "model", "bus", "seats", "criterion", "units", "settings", "landscape", "histories"]
#: The keys of the former ``details`` dict, in its order.
DETAIL_KEYS = ["objective_text", "objective_unit", "iterations", "iterations_all_starts", "start_won", "starts",
               "scan", "comparisons", "scenarios", "objective_kmh", "speed_limits", "landscape", "histories",
               "tyres", "ride"]  # tyres: a model with tyres only (None here; result.json then has no "tyres");
# ride: objective = "ride" only (None here, and no "ride" in result.json)


def _has_tuple(value) -> bool:
    """Whether a tuple hides anywhere in plain data (JSON would turn it into a list)."""
    if isinstance(value, tuple):
        return True
    if isinstance(value, dict):
        return any(_has_tuple(v) for v in value.values())
    if isinstance(value, list):
        return any(_has_tuple(v) for v in value)
    return False


# -- typed results ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def design():
    return optimize(CITY, (SECTION,), (6.0,), OptimizeSettings(scan_points=3, starts=1), tail=5.0, options=OPTIONS,
                    seats=(-2.7, 9.3))


def test_design_details_are_a_frozen_typed_dataclass(design):
    details = design.details
    assert isinstance(details, DesignDetails)
    assert [f.name for f in dataclasses.fields(details)] == DETAIL_KEYS
    with pytest.raises(dataclasses.FrozenInstanceError):
        details.iterations = 0
    data = details.to_dict()
    assert list(data) == DETAIL_KEYS
    assert data["objective_unit"] == "m/s^2" and data["start_won"] == design.details.start_won
    assert data["objective_kmh"] is None and data["speed_limits"] is None  # peak objective
    assert data["tyres"] is None  # no tyres on this model
    assert data["ride"] is None and "ride" not in design.to_dict()
    # A deep copy: changing it leaves the result as it was.
    data["starts"].clear()
    assert details.starts and details.to_dict()["starts"]


def test_design_result_json_keeps_the_shape_of_the_plain_dict(design):
    data = design.to_dict()
    assert list(data) == RESULT_KEYS
    details = design.details.to_dict()
    for key in ("objective_text", "objective_unit", "iterations", "iterations_all_starts", "start_won", "starts",
                "scan", "comparisons", "scenarios", "landscape", "histories"):
        assert data[key] == details[key], key
    assert data["iterations_all_starts"] == sum(start["iterations"] for start in data["starts"])
    assert [start["label"] for start in data["starts"]][0] == data["start_won"]
    assert json.loads(json.dumps(data)) == data and not _has_tuple(data)


@pytest.fixture(scope="module")
def report():
    return comfort_report(CITY, SECTION, [6.0, 9.0], seats=[-2.7, 4.5, 9.3], tail=5.0, options=OPTIONS)


def test_comfort_report_runs_are_frozen_typed_speed_runs(report):
    assert len(report.runs) == 2 and all(isinstance(run, SpeedRun) for run in report.runs)
    assert [run.speed for run in report.runs] == [6.0, 9.0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.runs[0].speed = 1.0
    run = report.runs[0]
    assert run.windows[0] == "all" and list(run.seats) == ["seat@-2.7", "seat@4.5", "seat@9.3"]
    assert [entry["rank"] for entry in run.ranking] == [1, 2, 3]


def test_comfort_json_runs_keep_the_shape_of_the_plain_dicts(report):
    data = report.to_dict()
    assert data["runs"] == [run.to_dict() for run in report.runs]
    for entry, run in zip(data["runs"], report.runs):
        assert list(entry) == ["speed", "windows", "seats", "ranking", "warnings"]
        assert isinstance(entry["windows"], list) and isinstance(entry["ranking"], list)
        assert isinstance(entry["warnings"], list) and entry["windows"] == list(run.windows)
    assert json.loads(json.dumps(data)) == data and not _has_tuple(data)
    # The overall ranking is the one of the runs' plain data.
    assert list(report.ranking) == rank_overall(data["runs"], data["seat_rows"]["names"], report.criterion)
    # A deep copy: changing it leaves the report as it was.
    entry = report.runs[0].to_dict()
    entry["seats"].clear()
    assert report.runs[0].seats


# -- one cubic Hermite -----------------------------------------------------------------------------


def _former_basis(u):
    """The basis exactly as busopt.optimize.nlp and busopt.comfort wrote it before."""
    return (2 * u - 3) * u * u + 1, ((u - 2) * u + 1) * u, (3 - 2 * u) * u * u, (u - 1) * u * u


def _former_interpolate(t, f, df, s):
    """busopt.comfort._hermite as it was."""
    n = t.size
    k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, n - 2)
    h = t[k + 1] - t[k]
    h00, h10, h01, h11 = _former_basis((s - t[k]) / h)
    value = h00 * f[..., k] + h10 * h * df[..., k] + h01 * f[..., k + 1] + h11 * h * df[..., k + 1]
    return np.where(s <= t[0], 0.0, value)


def test_the_basis_is_bit_for_bit_the_former_one():
    # The NLP's rows between samples (u = 1/3, 2/3) and the running r.m.s. (any u) must not change
    # by one bit, or every optimum and every MTVV would move in its last digits.
    rng = np.random.default_rng(11)
    for u in (1 / 3, 2 / 3, 0.0, 1.0):
        assert hermite_basis(u) == _former_basis(u)
    u = np.concatenate([rng.uniform(0.0, 1.0, 10_000), rng.uniform(-1.0, 2.0, 1000)])
    for new, old in zip(hermite_basis(u), _former_basis(u)):
        assert np.array_equal(new, old)


def test_the_interpolant_is_bit_for_bit_the_former_one_and_exact_on_cubics():
    rng = np.random.default_rng(3)
    t = np.sort(np.concatenate([rng.uniform(0.0, 2.0, 60), [0.5, 0.5, 1.2, 1.2]]))  # repeated phase boundaries
    f, df = rng.normal(size=(3, t.size)), rng.normal(size=(3, t.size))
    s = rng.uniform(-0.2, 2.1, (5, 7))
    assert np.array_equal(hermite_interpolate(t, f, df, s[0]), _former_interpolate(t, f, df, s[0]))
    assert np.array_equal(hermite_interpolate(t, f[0], df[0], s), _former_interpolate(t, f[0], df[0], s))
    # An independent oracle: the Hermite cubic reproduces any cubic from its values and slopes.
    poly = np.polynomial.Polynomial([0.3, -1.2, 0.7, 0.45])
    grid = np.linspace(0.0, 2.0, 9)
    inside = np.linspace(0.01, 1.99, 101)
    assert hermite_interpolate(grid, poly(grid), poly.deriv()(grid), inside) == pytest.approx(poly(inside), abs=1e-13)


def test_the_peak_uses_the_same_cubic_as_the_basis():
    # hermite_peak maximises the power form; at any s it is the basis form of the same cubic.
    rng = np.random.default_rng(5)
    f0, f1, m0, m1 = rng.normal(size=(4, 50))
    s = rng.uniform(0.0, 1.0, 50)
    h00, h10, h01, h11 = hermite_basis(s)
    assert hermite_cubic(*hermite_coefficients(f0, f1, m0, m1), f0, s) == pytest.approx(
        h00 * f0 + h10 * m0 + h01 * f1 + h11 * m1, abs=1e-12)
    # A cubic whose maximum lies between two samples: the peak is the cubic's maximum.
    t = np.array([0.0, 1.0])
    peak = hermite_peak(t, np.array([0.0, 0.0]), np.array([1.0, -1.0]), [slice(0, 2)])
    assert peak == pytest.approx(0.25, abs=1e-15)  # s (1 - s) at s = 1/2


def test_the_nlp_and_the_peaks_share_one_basis():
    import busopt.comfort
    import busopt.optimize.nlp

    assert busopt.optimize.nlp.hermite_basis is hermite_basis
    assert busopt.comfort.hermite_interpolate is hermite_interpolate
    sources = {name: Path(module.__file__).read_text() for name, module in
               (("nlp", busopt.optimize.nlp), ("comfort", busopt.comfort))}
    for name, text in sources.items():
        assert "(2 * u - 3)" not in text and "2 * (f0 - f1)" not in text, name


def test_benchmarks_import_no_private_busopt_name():
    found = []
    for path in sorted(BENCHMARKS.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("busopt"):
                found += [f"{path.name}: {node.module}.{a.name}" for a in node.names
                          if a.name.startswith("_") and not a.name.startswith("__")]
    assert found == []
