"""The speed limits through busopt.exponential (exact discretisation) against the same search through
CVODES (``speed_limit.EXACT = False``): the scan's classification, the bands and the limits.
Against brute force on independent ``simulate`` crossings: tests/test_speed_limit.py (which runs the
exact path) and benchmarks/bench_speed_limit.py."""

from __future__ import annotations

import numpy as np
import pytest

from busopt import speed_limit
from busopt.bus import Bus
from busopt.comfort import ComfortCriterion
from busopt.road import CosineSection, Hump, Route
from busopt.speed_limit import SpeedLimitSettings, speed_limits

CASES = {  # the benchmark's two roads, and the paper's section at 1/8 amplitude (two bands)
    "paper": (Bus.yutong_zk6105(), Route.single(CosineSection(0.03, 10.6, 2)), 0.5, SpeedLimitSettings()),
    "city-hump": (Bus.city_bus_12m(), Route.single(Hump(0.075, 3.7)), 0.5 * 9.81, SpeedLimitSettings()),
    "two-bands": (Bus.yutong_zk6105(), Route.single(CosineSection(0.03 / 8, 10.6, 2)), 0.5,
                  SpeedLimitSettings(v_min=1.0, v_max=12.0, tolerance=0.001)),
}


def _road(name, exact, monkeypatch):
    bus, route, limit, settings = CASES[name]
    monkeypatch.setattr(speed_limit, "EXACT", exact)
    return speed_limits(bus, (route,), settings, tail=20.0, criterion=ComfortCriterion("peak", limit)).roads[0]


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_exact_path_finds_the_limits_cvodes_finds(name, monkeypatch):
    exact, cvodes = _road(name, True, monkeypatch), _road(name, False, monkeypatch)
    tolerance, limit = CASES[name][3].tolerance, CASES[name][2]
    # The scan: the same side of the threshold at every speed, the criterion within the CVODES
    # scan's own error (reltol 1e-5, abstol 1e-7, the stack 100x tighter): measured worst 1.6e-4 of
    # the threshold, at 1 m/s on the paper's bus, where the criterion is 0.5 % of the threshold
    # and CVODES is 3 % off it (the exact path is within 1e-11 of the oracle: test_exponential.py).
    np.testing.assert_array_equal(exact.scan_criterion <= limit, cvodes.scan_criterion <= limit)
    np.testing.assert_allclose(exact.scan_criterion, cvodes.scan_criterion, rtol=1e-3, atol=1e-3 * limit)
    assert len(exact.bands) == len(cvodes.bands) >= 1
    # Each edge is the admissible end of a bracket at most `tolerance` wide around the same crossing.
    np.testing.assert_allclose(np.ravel(exact.bands), np.ravel(cvodes.bands), rtol=0, atol=tolerance)
    assert exact.recommended_limit is not None and exact.limited_by == cvodes.limited_by
