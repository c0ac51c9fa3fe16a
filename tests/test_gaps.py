"""Tests for the gaps mutation testing found (issue 18): each fails on one small, plausible bug.

The bug each test kills is named in its docstring.  Pitch, MSDV and the Wf weighting are checked
against the independent oracle in ``tests/test_oracle_features.py``; the CLI exit codes in
``tests/test_cli_errors.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from busopt.bus import Bus
from busopt.comfort import ComfortCriterion
from busopt.config import DEFAULT_COMPARISONS
from busopt.optimize import LoadCase, OptimizeSettings, optimize, sags
from busopt.seats import comfort_report
from busopt.road import CosineSection, Route
from busopt.simulate import SolverOptions, simulate
from busopt.speed_limit import SpeedLimitSettings

OPTIONS = SolverOptions(sample_spacing=0.1, min_samples=21)
SECTION = Route.single(CosineSection(0.03, 10.6, 2), "paper section")
CITY = Bus.city_bus_12m()
SEATS = (-2.7, 3.0, 9.3)
G = 9.81  # the project's gravity (README; tests/test_loads.py checks the constant itself)


def run_optimize(settings, limit=0.5, bus=CITY, speeds=(6.0,)) -> dict:
    """The ``result.json`` content of :func:`optimize` on the city bus over the section."""
    return optimize(bus, (SECTION,), speeds, settings, seats=SEATS, tail=5.0, options=OPTIONS,
                    criterion=ComfortCriterion("peak", limit), comparisons=DEFAULT_COMPARISONS).to_dict()


def _fresh_peak(bus, result, speed, seat):
    bus = bus.replace(k_front=result["k_front"], k_rear=result["k_rear"], c_front=result["c_front"],
                      c_rear=result["c_rear"])
    return simulate(bus, SECTION, speed, seats=(seat,), tail=5.0, options=OPTIONS).peak(f"seat@{seat}", "acceleration")


def test_an_optimiser_stopped_by_max_iter_does_not_report_success():
    """Kills: ``success`` reported without convergence (IPOPT Maximum_Iterations_Exceeded)."""
    result = run_optimize(OptimizeSettings(scan_points=5, starts=1, max_iter=2))
    assert result["success"] is False
    assert result["status"] == "Maximum_Iterations_Exceeded"
    assert result["message"].startswith("not converged: IPOPT Maximum_Iterations_Exceeded after 2 iterations")
    assert not any(s["converged"] for s in result["starts"])


def test_max_speed_limit_with_no_comfortable_design_is_infeasible():
    """Kills: the max-speed-limit infeasible branch reporting success or a made-up limit."""
    settings = OptimizeSettings(objective="max-speed-limit", scan_points=3, starts=1,
                                speed_limit=SpeedLimitSettings(v_min=1.0, v_max=6.0, scan_step=0.5))
    result = run_optimize(settings, limit=1e-3)
    assert result["success"] is False
    assert result["objective"] is None
    assert result["message"].startswith("infeasible: no design found comfortable even at v_min = 1 m/s")
    assert "\n" not in result["message"]


def test_every_load_case_is_simulated_in_the_design_scenarios():
    """Kills: load cases ignored in the scenarios (every scenario simulated with the config's bus).

    The objective of a design is its worst scenario: the larger of the fresh peaks of the config's
    bus and of the laden bus at that design.  At the config's own springs the laden bus is worse
    (1.54 against 1.35 m/s^2), so ignoring the load case changes that comparison's objective."""
    laden = LoadCase("laden", (("mass", 17_000.0), ("pitch_inertia", 210_000.0)))
    result = run_optimize(OptimizeSettings(scan_points=5, starts=1, load_cases=(laden,)))
    assert result["success"], result["message"]
    # at the optimum the two scenarios tie (minimax); at the comparison designs they do not
    matters = 0
    for design in [result] + result["comparisons"]:
        config_peak = _fresh_peak(CITY, design, 6.0, 9.3)
        laden_peak = _fresh_peak(CITY.replace(mass=17_000.0, pitch_inertia=210_000.0), design, 6.0, 9.3)
        matters += laden_peak > config_peak * 1.05
        assert design["objective"] == pytest.approx(max(config_peak, laden_peak), rel=1e-9), design.get("name")
    assert matters >= 1  # the load case sets the objective of at least one design
    # and each load case's sag is m_axle g / k with its own mass
    sag = {c["name"]: c["value"] for c in result["constraints"] if c["kind"] == "sag"}
    L = CITY.wheelbase
    for name, mass in (("config", CITY.mass), ("laden", 17_000.0)):
        assert sag[f"sag rear axle ({name})"] == pytest.approx(mass * CITY.cg_to_front_axle / L * G / result["k_rear"],
                                                                rel=1e-12)
        assert sag[f"sag front axle ({name})"] == pytest.approx(mass * CITY.cg_to_rear_axle / L * G / result["k_front"],
                                                                 rel=1e-12)


def test_static_sag_is_m_axle_g_over_k_with_the_projects_gravity():
    """Kills: sag computed with g = 9.80665 (2.6e-4 off) instead of the project's 9.81."""
    vec = [12000.0, 127000.0, 6.0, 3.0, 150e3, 120e3, 0.0, 0.0]
    front, rear = sags(vec)
    assert front == pytest.approx(12000.0 * 3.0 / 9.0 * G / 150e3, rel=1e-14)
    assert rear == pytest.approx(12000.0 * 6.0 / 9.0 * G / 120e3, rel=1e-14)


def test_seat_map_at_the_body_ends_equals_the_seat_rows_there():
    """Kills: the seat map's interpolation weight x/L off by 0.3 % (the map is a vectorised
    re-computation of the seat metrics; at a seat row it must give that row's numbers)."""
    first, last = CITY.body_range
    report = comfort_report(CITY, SECTION, [7.0], seats=(first, last), tail=5.0, options=OPTIONS,
                            criterion=ComfortCriterion("weighted_rms", 0.315)).to_dict()
    xs = report["seat_map"]["x_seat"]
    assert xs[0] == first and xs[-1] == last
    (run,), (curve,) = report["runs"], report["seat_map"]["by_speed"]
    for index, x in ((0, first), (-1, last)):
        row = run["seats"][f"seat@{x}"]["all"]
        for key in ("peak_acceleration", "rms_acceleration", "weighted_rms", "vdv", "mtvv", "msdv"):
            assert curve[key][index] == pytest.approx(row[key], rel=1e-9), (x, key)
    # and the rows themselves are the point's motion: its peak |a| from its own seat series
    res = simulate(CITY, SECTION, 7.0, seats=(first, last), tail=5.0, options=OPTIONS)
    for x in (first, last):
        assert run["seats"][f"seat@{x}"]["all"]["peak_acceleration"] == pytest.approx(
            res.peak(f"seat@{x}", "acceleration"), rel=1e-6)
