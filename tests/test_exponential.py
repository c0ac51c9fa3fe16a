"""busopt.exponential (crossings of an affine model by exact discretisation) against the
independent oracle (tests/exact.py: cosine, bump, table phases by expm of the exosystem, arcs by
DOP853 at rtol 1e-12) and against CVODES at tight tolerances, sample by sample."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from busopt import exponential
from busopt.batch import Crossing, scan_options
from busopt.bus import Bus
from busopt.models import contact_length, parameter_vector
from busopt.phases import SolverOptions
from busopt.road import CosineSection, Hump, Profile, Route

from exact import ExactRoute
from test_oracle_features import DAMPED, PAPER_BUS, ROADS, bus_dict

ROWS = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear")
TAIL = 20.0
SCAN = scan_options(SolverOptions(), 1e-5)  # the speed scan's grid (0.2 m, >= 11 samples a phase)
# Measured worst (every sample of both axle accelerations, as a fraction of the series' peak):
# 7e-13 on the cosine (CVODES at reltol 1e-13: 3.2e-9 at 1 m/s), 5e-12 on the arc hump, whose
# oracle is DOP853 at rtol 1e-12 (CVODES at 1e-13 agrees with it to the same 5e-12).
EXACT_TOL = 1e-11
DOP853_TOL = 1e-10


def _crossing(route, bus, options, model="halfcar"):
    return Crossing(route, bus.wheelbase, TAIL, model, options, "road", contact_length(bus, model))


def _worst_against_oracle(crossing, bus, features, speed, model="halfcar"):
    """Worst |busopt - oracle| / peak over the samples of both axle accelerations."""
    Y = exponential.evaluate(crossing, np.asarray(parameter_vector(bus, model), float), [speed], ROWS)
    oracle = ExactRoute(model, bus_dict(bus), features, speed, TAIL)
    t = crossing.times([speed])[0]
    side = np.zeros(t.size, int)  # one-sided limits at the phase boundaries (samples repeat there)
    for run in crossing.runs[1:]:
        side[run.start], side[run.start - 1] = 1, -1
    want = oracle.sample(t, ["front_axle_acceleration", "rear_axle_acceleration"], side)
    return max(np.max(np.abs(Y[crossing.rows[f"ddz_{a}"], 0] - want[f"{a}_axle_acceleration"]))
               / np.max(np.abs(want[f"{a}_axle_acceleration"])) for a in ("front", "rear"))


@pytest.mark.parametrize("options", [SCAN, SolverOptions()], ids=["scan-grid", "run-grid"])
@pytest.mark.parametrize("bus", [PAPER_BUS, DAMPED], ids=["undamped", "damped"])
def test_every_sample_matches_the_exact_cosine_oracle(bus, options):
    route = Route.single(CosineSection(0.03, 10.6, 2))
    crossing = _crossing(route, bus, options)
    assert exponential.exact_path(crossing)
    features = [(0.0, "cosine", dict(amplitude=0.03, wavelength=10.6, periods=2))]
    for speed in (1.0, 2.5, 7.0, 20.0):
        assert _worst_against_oracle(crossing, bus, features, speed) <= EXACT_TOL, speed


@pytest.mark.parametrize("road", ["hump", "table", "bump", "parabolic", "route"])
def test_every_closed_form_feature_matches_the_oracle(road):
    ours, theirs = ROADS[road]
    crossing = _crossing(Route(tuple(ours)), DAMPED, SCAN)
    assert exponential.exact_path(crossing)
    for speed in (1.5, 9.0):
        assert _worst_against_oracle(crossing, DAMPED, theirs, speed) <= DOP853_TOL, (road, speed)


def test_the_paper_model_matches_the_oracle():
    ours, theirs = ROADS["route"]
    crossing = _crossing(Route(tuple(ours)), PAPER_BUS, SolverOptions(), model="paper")
    assert exponential.exact_path(crossing)
    assert _worst_against_oracle(crossing, PAPER_BUS, theirs, 5.0, model="paper") <= DOP853_TOL


def test_a_coarse_grid_is_split_into_quadrature_intervals():
    # 3 samples a phase and 2 m between them at 1 m/s: the fastest mode turns ~20 rad per sample
    # interval; split to MAX_ANGLE it still meets the oracle (one interval per sample: 1e-3 off).
    coarse = SolverOptions(sample_spacing=5.0, min_samples=3)
    crossing = _crossing(Route.single(CosineSection(0.03, 10.6, 2)), DAMPED, coarse)
    features = [(0.0, "cosine", dict(amplitude=0.03, wavelength=10.6, periods=2))]
    assert _worst_against_oracle(crossing, DAMPED, features, 1.0) <= EXACT_TOL


def test_a_batch_matches_cvodes_member_by_member():
    # Different buses (soft, stiff, damped) and speeds in one batch, against CVODES one crossing
    # at a time at reltol 1e-12 (which is itself ~1e-9 off at 1 m/s: the oracle tests bound us).
    crossing = _crossing(Route.single(Hump(0.075, 3.7)), PAPER_BUS, SolverOptions())
    soft = PAPER_BUS.replace(k_front=60_000.0, k_rear=60_000.0)
    stiff = DAMPED.replace(k_front=900_000.0, k_rear=1_200_000.0)
    members = [(soft, 2.0), (stiff, 20.0), (DAMPED, 1.0), (PAPER_BUS, 11.0), (stiff, 3.0)]
    buses = np.stack([np.asarray(parameter_vector(b, "halfcar"), float) for b, _ in members], axis=1)
    speeds = np.array([v for _, v in members])
    got = exponential.evaluate(crossing, buses, speeds, ROWS)
    tight = _crossing(crossing.route, PAPER_BUS, dataclasses.replace(SolverOptions(), reltol=1e-12, abstol=1e-14))
    want = tight.evaluate(buses, speeds, ROWS, stacked=False)
    for name in ROWS:
        row = crossing.rows[name]
        error = np.max(np.abs(got[row] - want[row]), axis=1) / np.max(np.abs(want[row]), axis=1)
        assert np.all(error <= 1e-8), (name, error)
    assert np.all(np.isnan(got[crossing.rows["z_front"]]))  # rows not asked for


@pytest.mark.parametrize("road", ["hump", "table", "bump", "parabolic", "route"])
def test_the_road_input_on_numpy_is_casadis(road):
    crossing = _crossing(Route(tuple(ROADS[road][0])), DAMPED, SolverOptions())
    taus, i = np.linspace(0.0, 1.0, 301), 0
    for front, rear, _ in crossing.structure:
        k = 4 + front.n_params + rear.n_params
        r = np.append(crossing.road[i : i + k], DAMPED.wheelbase)
        i += k
        want = np.asarray(exponential._road_at(front, rear, taus.size)(taus[None, :], r)).T
        np.testing.assert_array_equal(exponential._numpy_road(exponential._program(front, rear), taus, r), want)


def test_only_affine_models_on_closed_form_roads_take_the_exact_path():
    profile = Route.single(Profile(np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 0.02, -0.01, 0.0])))
    assert not exponential.exact_path(_crossing(profile, PAPER_BUS, SCAN))
    hump = Route.single(Hump(0.075, 3.7))
    assert not exponential.exact_path(_crossing(hump, Bus.city_bus_12m(), SCAN, model="halfcar4"))
    assert exponential.exact_path(_crossing(hump, Bus.city_bus_12m(), SCAN))


def test_a_nearly_defective_matrix_is_refused():
    jordan = np.array([[[0.0, 1.0], [0.0, 0.0]], [[-1.0, 0.0], [0.0, -2.0]]])
    assert exponential._modes(jordan) is None
    lam, V, Vinv, weight = exponential._modes(np.array([[[0.0, 1.0], [-4.0, -0.1]]]))
    assert lam.shape == (1, 1) and weight[0, 0] == 2.0  # one of the conjugate pair, counted twice
