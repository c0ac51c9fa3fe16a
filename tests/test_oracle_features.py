"""busopt against the independent oracle (tests/exact.py, `ExactRoute`) on every road feature.

The oracle shares no code with busopt: the vehicle, the road features (the profile's spline built by
scipy), the phases and the ISO 8041-1 weightings are written again; cosine, bump, table and profile
phases are solved exactly by expm, hump phases by DOP853 at rtol 1e-12.  Every time series busopt
returns (displacement, velocity, acceleration, deflection, pitch, pitch rate, seats, road heights;
with ``comfort=True`` the Wk and Wf weighted accelerations and the comfort integrals) is compared
sample by sample with the oracle, as a fraction of the series' own peak.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from busopt.bus import Bus
from busopt.comfort import comfort_metrics
from busopt.road import Bump, CosineSection, Hump, ParabolicHump, Profile, Route, Table
from busopt.simulate import SolverOptions, simulate

from exact import ExactRoute, iso_weighting_response
from test_weighting import ISO8041_TABLE_B5_WF, ISO8041_TABLE_B8_WK

PAPER_BUS = Bus.yutong_zk6105()
CITY = Bus.city_bus_12m()
DAMPED = PAPER_BUS.replace(c_front=12_000.0, c_rear=9_000.0, k_rear=100_000.0)
TAIL = 8.0

# a measured-looking profile: 12 irregular points, a grade the profile detrends away
_rng = np.random.default_rng(18)
PROFILE_X = np.r_[0.0, np.cumsum(_rng.uniform(0.4, 0.9, 11))] + 3.0
PROFILE_Y = _rng.normal(0.0, 0.015, 12) + 0.01 * PROFILE_X

#: name -> (busopt features, oracle features), positions in m of front-wheel travel
ROADS = {
    "bump": ([(0.0, Bump(0.06, 1.5))], [(0.0, "bump", dict(height=0.06, length=1.5))]),
    "hump": ([(0.0, Hump(0.075, 3.7))], [(0.0, "hump", dict(height=0.075, chord=3.7))]),
    "table": ([(0.0, Table(0.075, 1.8, 4.0))],
              [(0.0, "table", dict(height=0.075, ramp_length=1.8, plateau_length=4.0))]),
    "parabolic": ([(0.0, ParabolicHump(0.0889, 3.6576))], [(0.0, "parabolic-hump", dict(height=0.0889, length=3.6576))]),
    "profile": ([(0.0, Profile(PROFILE_X, PROFILE_Y))], [(0.0, "profile", dict(x=PROFILE_X, y=PROFILE_Y))]),
    # several features, flat road between them, the second starting while the rear wheel is on the first
    "route": ([(0.0, Hump(0.05, 3.0)), (6.5, CosineSection(0.02, 4.0, 2)), (20.0, Table(0.06, 1.0, 2.5)),
               (27.0, Bump(0.03, 0.8))],
              [(0.0, "hump", dict(height=0.05, chord=3.0)),
               (6.5, "cosine", dict(amplitude=0.02, wavelength=4.0, periods=2)),
               (20.0, "table", dict(height=0.06, ramp_length=1.0, plateau_length=2.5)),
               (27.0, "bump", dict(height=0.03, length=0.8))]),
}

SEATS = (-0.5, 2.0, 7.5, 9.2)  # on both bodies (paper bus [-0.5, 9.5] m, city bus [-2.7, 9.3] m)


def bus_dict(bus):
    return dict(m=bus.mass, I=bus.pitch_inertia, b=bus.cg_to_front_axle, c=bus.cg_to_rear_axle, k_f=bus.k_front,
                k_r=bus.k_rear, c_f=bus.c_front, c_r=bus.c_rear)


def sides(result):
    """-1 at the last sample of a phase, +1 at the first, 0 inside: which one-sided limit it is."""
    idx = result.phase_index
    s = np.zeros(idx.size, int)
    s[1:][np.diff(idx) != 0] = 1
    s[:-1][np.diff(idx) != 0] = -1
    return s


def busopt_series(res, seats):
    """Every series of a busopt result under the oracle's names."""
    out = {"pitch": res.pitch, "pitch_rate": res.pitch_rate, "road_front": res.road_front, "road_rear": res.road_rear}
    names = {"front_axle": "front_axle", "rear_axle": "rear_axle", **{f"seat{x}": f"seat@{x}" for x in seats}}
    for oracle_name, name in names.items():
        pt = res.points[name]
        for q in ("displacement", "velocity", "acceleration", "deflection"):
            if getattr(pt, q) is not None:
                out[f"{oracle_name}_{q}"] = getattr(pt, q)
        if pt.weighted_acceleration is not None:
            out[f"{oracle_name}_weighted"] = pt.weighted_acceleration
            out[f"{oracle_name}_sickness"] = pt.sickness_acceleration
    return out


def worst_errors(res, oracle, seats):
    """{series: max |busopt - oracle| / max |oracle|} over every sample of the crossing."""
    got = busopt_series(res, seats)
    want = oracle.sample(res.t, list(got), sides(res))
    return {k: float(np.max(np.abs(got[k] - want[k])) / np.max(np.abs(want[k]))) for k in got}


def run_both(road, bus, speed, model="halfcar", options=SolverOptions(), comfort=False, seats=SEATS):
    ours, theirs = ROADS[road]
    res = simulate(bus, Route(tuple(ours)), speed, seats=seats, model=model, tail=TAIL, options=options,
                   comfort=comfort)
    oracle = ExactRoute(model, bus_dict(bus), theirs, speed, TAIL, {f"seat{x}": x for x in seats}, weighted=comfort)
    return res, oracle


# Measured worst at the default grid and tolerances (README, "How the numbers are verified"): every sample
# of every series within 1.7e-8 of the series' peak (profile at 9 m/s), the continuous peaks within 1.2e-6
# (a 0.8 m bump at 6 m/s, where the sample spacing limits the Hermite refinement; 2e-8 elsewhere).
SERIES_TOL = 1e-7
PEAK_TOL = 2e-6


@pytest.mark.parametrize("speed", [3.0, 9.0])
@pytest.mark.parametrize("road", sorted(ROADS))
def test_every_series_matches_the_oracle_on_every_feature(road, speed):
    res, oracle = run_both(road, DAMPED, speed)
    assert res.t[-1] == pytest.approx(oracle.duration, rel=1e-12)
    errors = worst_errors(res, oracle, SEATS)
    assert len(errors) == 4 + 2 * 4 + 3 * len(SEATS)
    bad = {k: e for k, e in errors.items() if not e <= SERIES_TOL}
    assert not bad, bad


@pytest.mark.parametrize("road", ["hump", "parabolic", "route"])
def test_continuous_peaks_match_the_oracle(road):
    res, oracle = run_both(road, CITY, 6.0)
    for point, name in (("front_axle", "front_axle"), ("rear_axle", "rear_axle"), ("seat9.2", "seat@9.2")):
        for q in ("acceleration", "displacement", "velocity"):
            assert res.peak(name, q) == pytest.approx(oracle.peak(f"{point}_{q}"), rel=PEAK_TOL), (point, q)
    assert res.peak("rear_axle", "deflection") == pytest.approx(oracle.peak("rear_axle_deflection"), rel=PEAK_TOL)


@pytest.mark.parametrize("road", ["hump", "table", "route"])
def test_paper_model_matches_the_oracle(road):
    res, oracle = run_both(road, PAPER_BUS, 5.0, model="paper")
    bad = {k: e for k, e in worst_errors(res, oracle, SEATS).items() if not e <= SERIES_TOL}
    assert not bad, bad


@pytest.mark.parametrize("road", ["bump", "route"])
def test_bdf_method_matches_the_oracle(road):
    res, oracle = run_both(road, CITY, 7.0, options=SolverOptions(method="bdf"))
    bad = {k: e for k, e in worst_errors(res, oracle, SEATS).items() if not e <= SERIES_TOL}
    assert not bad, bad


def test_pitch_is_nose_up_positive():
    # the front wheel climbs the hump first: the nose goes up, the pitch is positive at first
    res, oracle = run_both("hump", CITY, 4.0)
    first = res.phase == res.phase[0]
    assert res.pitch[first].max() > 1e-4 and res.pitch[first].min() >= -1e-9
    np.testing.assert_allclose(res.pitch, oracle.sample(res.t, ["pitch"], sides(res))["pitch"],
                               atol=SERIES_TOL * np.abs(res.pitch).max(), rtol=0)


# -- the ISO weightings inside the model ---------------------------------------------------------------


@pytest.mark.parametrize("name, table", [("Wk", ISO8041_TABLE_B8_WK), ("Wf", ISO8041_TABLE_B5_WF)])
def test_oracle_weighting_is_the_iso_8041_table(name, table):
    """The oracle's own Wk and Wf (written from the ISO 8041-1 formulas) give Table B.8 / B.5 to 4 digits."""
    for n, _, factor, _ in table:
        got = abs(complex(iso_weighting_response(name, 10 ** (n / 10))))
        assert got == pytest.approx(factor, rel=5.1e-4), (name, n)


# Measured worst: a_w and a_wf within 1.6e-7 of their peak at every sample, rms, a_w, VDV and MSDV within
# 1e-7 relative; the continuous peak |a_w| (crest factor) within 4.8e-5 (hump at 5 m/s: the Hermite
# refinement between samples 10 ms apart does not resolve the Wk filter's fast response to a slope jump).
WEIGHTED_TOL = 1e-6
WEIGHTED_PEAK_TOL = 1e-4


@pytest.mark.parametrize("road, speed", [("hump", 5.0), ("route", 8.0), ("profile", 4.0)])
def test_weighted_crossing_matches_an_independent_iso_weighting(road, speed):
    seats = (7.5,)
    res, oracle = run_both(road, CITY, speed, comfort=True, seats=seats)
    errors = worst_errors(res, oracle, seats)
    assert {"front_axle_weighted", "rear_axle_sickness", "seat7.5_weighted", "seat7.5_sickness"} <= set(errors)
    bad = {k: e for k, e in errors.items() if not e <= WEIGHTED_TOL}
    assert not bad, bad
    T = oracle.exposure  # the r.m.s. values average over the exposure, the doses count the tail
    for point, name in (("front_axle", "front_axle"), ("rear_axle", "rear_axle"), ("seat7.5", "seat@7.5")):
        want, exposed = oracle.integrals(point), oracle.integrals(point, until=T)
        got = comfort_metrics(res, name)
        assert got["rms_acceleration"] == pytest.approx(math.sqrt(exposed["a2"] / T), rel=1e-6), point
        assert got["weighted_rms"] == pytest.approx(math.sqrt(exposed["aw2"] / T), rel=1e-6), point
        assert got["vdv"] == pytest.approx(want["aw4"] ** 0.25, rel=1e-6), point
        assert got["msdv"] == pytest.approx(math.sqrt(want["awf2"]), rel=1e-6), point
        assert got["peak_weighted_acceleration"] == pytest.approx(oracle.peak(f"{point}_weighted"),
                                                                    rel=WEIGHTED_PEAK_TOL)
