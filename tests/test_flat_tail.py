"""The flat tail of halfcar4's in-contact stacks in closed form (busopt/flat_tail.py), the clipped
re-runs split at the tail, the small batches stacked, the finer-grid groups merged and the batches
cut from remembered ones (busopt/batch.py, busopt/finer_grids.py).

Oracles: scipy's matrix exponential sample by sample (``expm(A tau_i)``, no powers), CVODES on the
same tail (``stack.EXACT_TAIL = False``), the clipped equations over the whole crossing one member
at a time, and the 4-DOF matrix-exponential oracle of ``tests/exact.py`` (through
``tests/test_stack_halfcar4.py``, whose crossings now take the exact tail).
"""

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm as scipy_expm

from busopt import batch, contact_stack, finer_grids, stack
from busopt.batch import Crossing, scan_options
from busopt.bus import Bus
from busopt.flat_tail import expm, flat_tail_start, propagate, tail_matrices
from busopt.humps import standard_hump
from busopt.models import get_model
from busopt.models.common import pack
from busopt.phases import SolverOptions
from busopt.road import Bump, Route
from busopt.stack import affine_matrices

MODEL = get_model("halfcar4")
CITY = Bus.city_bus_12m()
YUTONG = Bus.yutong_zk6105()
#: As tests/test_stacked.py: paths agree to 1e-6 of each row's scale at the default tolerances.
ACCURACY = 1e-6
ROWS = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear", "deflection_front", "tyre_force_front",
        "tyre_force_rear", "contact_demand_front", "contact_demand_rear_rate", "wheel_ddz_rear")


def _vector(bus):
    return np.array(pack(MODEL, bus))


def _tail_system(bus, speeds, ell=20.0):
    """``(J, g, C, d)`` of halfcar4's in-contact tail for ``bus`` at ``speeds`` (tau units)."""
    fn, J_sparsity, C_sparsity = affine_matrices("halfcar4", tuple(range(12)), True)
    speeds = np.asarray(speeds, float)
    B = np.repeat(_vector(bus)[:, None], speeds.size, axis=1)
    return tail_matrices(fn(B, speeds[None, :], np.full((1, speeds.size), ell)), J_sparsity, C_sparsity)


def test_batched_expm_matches_scipy_over_every_scale():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(40, 9, 9)) * np.geomspace(1e-4, 40.0, 40)[:, None, None] / 9
    J, g, _, _ = _tail_system(CITY, [1.0, 5.0, 20.0])
    aug = np.zeros((3, 9, 9))
    aug[:, :8, :8], aug[:, :8, 8] = J / 100, g / 100
    for batch_ in (A, aug):
        want = np.stack([scipy_expm(a) for a in batch_])
        got = expm(batch_)
        scale = np.max(np.abs(want), axis=(1, 2), keepdims=True)
        # both within their rounding: measured 4.2e-13 at a 1-norm of 40 (eps times the norm)
        assert np.max(np.abs(got - want) / scale) < 1e-12


@pytest.mark.parametrize("n", [2, 3, 101, 2001])
def test_propagate_is_the_matrix_exponential_at_every_sample(n):
    """Against ``expm(A tau_i) [X0; 1]`` sample by sample (scipy, no powers): the city bus's and
    the undamped Yutong's in-contact tails, 20 m at 1 and 15 m/s. The Yutong's 20 s undamped at
    1 m/s are ~1200 rad of wheel hop: the solution itself is conditioned to ~1e-11 relative there
    (the two exponentials of A differ by 3.8e-11 at n = 2, measured), the damped bus's to 1e-12."""
    for bus, accuracy in ((CITY, 1e-12), (YUTONG, 1e-10)):
        J, g, _, _ = _tail_system(bus, [1.0, 15.0])
        rng = np.random.default_rng(0)
        X0 = rng.normal(size=(2, 8)) * 1e-2
        got = propagate(J, g, X0, n)
        for k in range(2):
            A = np.zeros((9, 9))
            A[:8, :8], A[:8, 8] = J[k], g[k]
            taus = np.linspace(0.0, 1.0, n)
            picks = sorted({0, 1, n // 3, n // 2, n - 2, n - 1})
            want = np.stack([(scipy_expm(A * taus[i]) @ np.append(X0[k], 1.0))[:8] for i in picks], axis=1)
            scale = np.max(np.abs(want), axis=1, keepdims=True)
            np.testing.assert_allclose(got[k][:, picks], want, rtol=0, atol=accuracy * scale.max())


def _evaluate(crossing, buses, speeds, exact_tail: bool, stacked: bool = True):
    saved = stack.EXACT_TAIL
    stack.EXACT_TAIL = exact_tail
    batch.forget_batches()
    try:
        return crossing.evaluate(buses, speeds, ROWS, stacked=stacked)
    finally:
        stack.EXACT_TAIL = saved
        batch.forget_batches()


def _assert_rows_agree(crossing, got, want, accuracy=ACCURACY):
    for name in ROWS:
        row = crossing.rows[name]
        np.testing.assert_allclose(got[row], want[row], rtol=0, atol=accuracy * np.max(np.abs(want[row])), err_msg=name)


def test_the_exact_tail_matches_cvodes_on_it_in_contact():
    """City bus over the 75 mm round-top, 20 m tail, 1-20 m/s: no wheel leaves the road; every row
    with the tail in closed form as with CVODES on it (the stacks at 1e-12)."""
    route = Route.single(standard_hump("uk-round-top-75").feature)
    crossing = Crossing(route, CITY.wheelbase, 20.0, "halfcar4", SolverOptions())
    assert crossing.phases[-1].label == "tail" and flat_tail_start(crossing.structure) == len(crossing.phases) - 1
    speeds = np.linspace(1.0, 20.0, 12)
    exact, cvodes = (_evaluate(crossing, _vector(CITY), speeds, flag) for flag in (True, False))
    assert np.min(exact[crossing.rows["tyre_force_front"]]) > 0
    _assert_rows_agree(crossing, exact, cvodes)
    # the tail carries motion worth checking: at 1 m/s the body still moves 20 s after the hump
    tail = crossing.runs[-1]
    assert np.max(np.abs(exact[crossing.rows["ddz_front"], 0, tail])) > 1e-3


def _lifted_rows(bus, speeds, monkeypatch):
    """The rows of a 0.1 m x 0.9 m bump's batch (15 m tail; every wheel airborne over it at these
    speeds), the parts of the crossing re-run clipped with their member counts, the whole crossing
    clipped one member at a time at the default tolerances and at reltol 1e-13 (the reference)."""
    crossing = Crossing(Route.single(Bump(0.1, 0.9)), bus.wheelbase, 15.0, "halfcar4", SolverOptions())
    parts = []
    run = contact_stack.ContactStackedBatch._clipped_run

    def spy(self, buses, v, road, structure, rows, initial=None):
        parts.append(("whole" if structure == self.structure else "head" if initial is None else "tail", v.size))
        return run(self, buses, v, road, structure, rows, initial)

    monkeypatch.setattr(contact_stack.ContactStackedBatch, "_clipped_run", spy)
    got = _evaluate(crossing, _vector(bus), speeds, True)
    monkeypatch.setattr(stack, "CONTACT_PATH", False)
    single = _evaluate(crossing, _vector(bus), speeds, False, stacked=False)
    tight = Crossing(Route.single(Bump(0.1, 0.9)), bus.wheelbase, 15.0, "halfcar4", SolverOptions(reltol=1e-13, abstol=1e-15))
    truth = _evaluate(tight, _vector(bus), speeds, False, stacked=False)
    assert np.min(truth[crossing.rows["tyre_force_front"]]) == 0.0
    return crossing, got, single, truth, dict(parts)


@pytest.mark.parametrize("bus", [CITY, YUTONG], ids=["city", "yutong"])
def test_lifted_members_match_the_clipped_equations_with_the_tail_split(bus, monkeypatch):
    """8 speeds 3-14 m/s: the lifted members re-run clipped (stacked) through the head; the tail in
    closed form where both wheels stay on the road along it (the damped city bus: 1 of 6 lifted
    members), else clipped from the head's states (the undamped Yutong bounces on: all 8). Every
    row within 1e-6 of the reference (measured worst: city 3.3e-9, Yutong 3.2e-7; one crossing at
    a time 9.2e-8 and 7.7e-6)."""
    crossing, got, single, truth, parts = _lifted_rows(bus, np.linspace(3.0, 14.0, 8), monkeypatch)
    assert "whole" not in parts and 0 < parts.get("tail", 0) <= parts["head"]
    assert (parts["tail"] == parts["head"]) == (bus is YUTONG)
    _assert_rows_agree(crossing, got, truth)


def test_a_small_batch_is_at_least_as_accurate_as_one_at_a_time(monkeypatch):
    """4 speeds (stacked since halfcar4's small batches are, :func:`busopt.contact_stack.stack_small`), all
    lifted, the undamped Yutong: each row's worst error against the reference at most one crossing
    at a time's (the stacks at 100x tighter tolerances; measured worst 1.3e-7 against 7.1e-6)."""
    crossing, got, single, truth, parts = _lifted_rows(YUTONG, np.linspace(6.0, 14.0, 4), monkeypatch)
    assert parts["head"] == 4
    for name in ROWS:
        row = crossing.rows[name]
        scale = np.max(np.abs(truth[row]))
        error, alone = (np.max(np.abs(y[row] - truth[row])) / scale for y in (got, single))
        assert error <= alone, (name, error, alone)


def test_small_halfcar4_batches_are_stacked_and_agree_with_one_at_a_time():
    crossing = Crossing(Route.single(standard_hump("uk-round-top-75").feature), CITY.wheelbase, 20.0, "halfcar4",
                        SolverOptions())
    speeds = np.array([2.0, 7.5])
    assert contact_stack.stack_small("halfcar4") and not contact_stack.stack_small("halfcar")
    calls = []
    original = contact_stack.ContactStackedBatch.__call__

    def spy(self, *args):
        calls.append(1)
        return original(self, *args)

    contact_stack.ContactStackedBatch.__call__ = spy
    try:
        got = _evaluate(crossing, _vector(CITY), speeds, True)
    finally:
        contact_stack.ContactStackedBatch.__call__ = original
    assert calls
    _assert_rows_agree(crossing, got, _evaluate(crossing, _vector(CITY), speeds, True, stacked=False))


def test_a_batch_of_remembered_columns_is_cut_not_integrated(monkeypatch):
    crossing = Crossing(Route.single(standard_hump("uk-round-top-75").feature), CITY.wheelbase, 20.0, "halfcar4",
                        scan_options(SolverOptions(), 1e-5))
    speeds = np.arange(1.0, 20.01, 0.25)
    batch.forget_batches()
    whole = crossing.evaluate(_vector(CITY), speeds, batch.ACCELERATION_ROWS)
    computed = []
    evaluate = Crossing._evaluate
    monkeypatch.setattr(Crossing, "_evaluate", lambda self, *a: computed.append(1) or evaluate(self, *a))
    part = crossing.evaluate(_vector(CITY), speeds[speeds >= 10.0], batch.ACCELERATION_ROWS, cut=True)
    assert not computed
    np.testing.assert_array_equal(part, whole[:, speeds >= 10.0])
    # another bus, or rows the remembered batch lacks, are integrated; without ``cut`` (a sweep's
    # rows, which must not depend on what ran before) the part is integrated too
    crossing.evaluate(_vector(CITY.replace(mass=CITY.mass * 1.1)), speeds[:3], batch.ACCELERATION_ROWS, cut=True)
    crossing.evaluate(_vector(CITY), speeds[:3], ("ddz_front", "tyre_force_front"), cut=True)
    crossing.evaluate(_vector(CITY), speeds[speeds >= 10.0], batch.ACCELERATION_ROWS)
    assert len(computed) == 3
    batch.forget_batches()


def test_finer_grid_groups_of_one_crossing_join_a_neighbour():
    crossing = Crossing(Route.single(standard_hump("uk-round-top-75").feature), CITY.wheelbase, 20.0, "halfcar4",
                        scan_options(SolverOptions(), 1e-5))
    speeds = np.arange(1.0, 20.01, 0.25)
    groups = finer_grids.filter_groups(crossing, speeds, batch.BUILD_LOCK)
    sizes = [columns.size for _, columns in groups]
    assert min(sizes) >= finer_grids.MIN_GROUP and sum(sizes) == speeds.size
    # every speed on a grid at least as fine as it needs: interval spacing / v <= FILTER_DT
    for target, columns in groups:
        assert np.all(target.options.sample_spacing / speeds[columns] <= finer_grids.FILTER_DT + 1e-12)
    # the lone 1 m/s (16x finer) took the 1.25-2.25 m/s group onto its grid
    assert groups[-1][1].tolist() == [0, 1, 2, 3, 4, 5]
    assert finer_grids._merged(np.array([0, 0, 1, 2, 2])).tolist() == [0, 0, 2, 2, 2]
    assert finer_grids._merged(np.array([0, 0, 1, 1, 3])).tolist() == [0, 0, 3, 3, 3]
    assert finer_grids._merged(np.array([2])).tolist() == [2]
