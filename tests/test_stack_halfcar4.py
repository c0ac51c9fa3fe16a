"""halfcar4's stacks integrated in contact (busopt/stack.py), against its clipped equations and the
4-DOF matrix-exponential oracle.

While both tyres touch the road ``halfcar4`` is linear: a stack integrates it as matrix products
(``affine_matrices(..., in_contact=True)``) and re-runs through the model's own clipped equations
only the members whose contact demand does not stay above ``LIFT_OFF_MARGIN`` of the static tyre
load. Checked member by member: every row against the clipped stack and one crossing at a time,
on a batch where some members lift off and some do not, and the peaks of a batch without lift-off
against ``tests/exact.py``'s ``exact_halfcar4``, which shares no code with busopt.
"""

import numpy as np
import pytest

from busopt import batch, stack
from busopt.batch import Crossing
from busopt.bus import Bus
from busopt.models import get_model
from busopt.models.common import pack
from busopt.peaks import hermite_peak
from busopt.phases import SolverOptions
from busopt.road import Bump, CosineSection, Route
from busopt.contact_stack import ContactStackedBatch
from busopt.stack import affine_matrices, contact_rows

from exact import exact_halfcar4, exact_peaks

CITY = Bus.city_bus_12m()
MODEL = get_model("halfcar4")
# As tests/test_stacked.py: a stack agrees with one crossing at a time to 1e-6 of each row's scale.
ACCURACY = 1e-6
ROWS = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear", "deflection_front", "deflection_rear",
        "tyre_force_front", "tyre_force_rear", "contact_demand_front", "wheel_ddz_rear")


def _vector(bus=CITY):
    return np.array(pack(MODEL, bus))


def _evaluate(crossing, speeds, contact: bool, stacked: bool = True):
    """The rows :data:`ROWS` of a batch, in contact (``contact``) or through the clipped equations."""
    saved = stack.CONTACT_PATH
    stack.CONTACT_PATH = contact
    batch.forget_batches()
    try:
        return crossing.evaluate(_vector(), speeds, ROWS, stacked=stacked)
    finally:
        stack.CONTACT_PATH = saved
        batch.forget_batches()


def _assert_rows_agree(crossing, got, want):
    for name in ROWS:
        row = crossing.rows[name]
        np.testing.assert_allclose(got[row], want[row], rtol=0, atol=ACCURACY * np.max(np.abs(want[row])), err_msg=name)


def test_halfcar4_is_affine_in_contact_only():
    rows = tuple(range(12))
    assert affine_matrices("halfcar4", rows) is None  # the clipped contact is not affine
    assert affine_matrices("halfcar4", rows, True) is not None
    assert affine_matrices("halfcar", rows, True) is None and contact_rows("halfcar") == ()
    names = {v: k for k, v in Crossing(Route.single(Bump(0.1, 0.9)), CITY.wheelbase, 1.0, "halfcar4",
                                       SolverOptions()).rows.items()}
    assert [names[r] for r in contact_rows("halfcar4")] == [
        "contact_demand_front", "contact_demand_rear", "contact_demand_front_rate", "contact_demand_rear_rate"]


def test_a_batch_where_some_members_lift_off_matches_the_clipped_equations_member_by_member():
    """0.1 m x 0.9 m bump, 3-14 m/s: the wheels leave the road at the faster speeds only. The
    members that lift off are re-run through the clipped equations, the others stay in contact."""
    crossing = Crossing(Route.single(Bump(0.1, 0.9)), CITY.wheelbase, 3.0, "halfcar4", SolverOptions())
    speeds = np.linspace(3.0, 14.0, 8)
    clipped = _evaluate(crossing, speeds, contact=False)
    single = _evaluate(crossing, speeds, contact=False, stacked=False)
    lifted = np.min(clipped[crossing.rows["contact_demand_front"]], axis=1) < 0
    lifted |= np.min(clipped[crossing.rows["tyre_force_rear"]], axis=1) <= 0
    assert 0 < lifted.sum() < speeds.size
    contact = _evaluate(crossing, speeds, contact=True)
    size, n_stacks = stack.plan(speeds.size, batch.THREADS)
    index = tuple(sorted(crossing.rows[r] for r in ROWS))
    evaluator = batch._stacked_batch("halfcar4", crossing.structure, stack.stack_key(crossing.options.integrator_key),
                                     size, index, n_stacks)
    assert isinstance(evaluator, ContactStackedBatch)
    assert lifted.sum() <= evaluator.lifted < speeds.size  # re-run: the lifted members (and any within the margin)
    _assert_rows_agree(crossing, contact, clipped)
    _assert_rows_agree(crossing, contact, single)


def test_the_lift_off_check_flags_exactly_the_members_whose_demand_falls_to_the_margin():
    crossing = Crossing(Route.single(Bump(0.1, 0.9)), CITY.wheelbase, 3.0, "halfcar4", SolverOptions())
    speeds = np.linspace(3.0, 14.0, 8)
    key = stack.stack_key(crossing.options.integrator_key)
    index = tuple(sorted(crossing.rows[r] for r in ROWS))
    evaluator = ContactStackedBatch("halfcar4", crossing.structure, key, 8, index, 1, 2, batch.BUILD_LOCK)
    Y = evaluator.affine(np.repeat(_vector()[:, None], 8, axis=1), speeds, crossing.road, np.arange(8))
    flagged = evaluator.lifts_off(Y, np.repeat(_vector()[:, None], 8, axis=1), speeds, crossing.road)
    # The in-contact demand at the samples: the refined minimum lies at or below the sampled one.
    wide = tuple(sorted(set(index) | set(contact_rows("halfcar4"))))
    demand = Y[[wide.index(crossing.rows[f"contact_demand_{a}"]) for a in ("front", "rear")]]
    static = np.array(MODEL.static_tyre_loads(CITY))[:, None]
    sampled = np.min(demand, axis=2)
    assert np.all(flagged[np.any(sampled < stack.LIFT_OFF_MARGIN * static, axis=0)])
    assert not np.any(flagged[np.all(sampled > 2 * stack.LIFT_OFF_MARGIN * static, axis=0)])
    assert 0 < flagged.sum() < speeds.size
    assert evaluator(np.repeat(_vector()[:, None], 8, axis=1), speeds, crossing.road, np.arange(8)).shape[0] == len(index)
    assert evaluator.lifted == flagged.sum() > 0


@pytest.mark.parametrize("bus", [CITY, pytest.param(CITY.replace(tyre_damping_front=3_000.0, tyre_damping_rear=6_000.0),
                                                     marks=pytest.mark.slow)], ids=["city", "tyre-damping"])
def test_a_batch_without_lift_off_matches_the_exact_4dof_solution(bus):
    """Cosine section 20 mm x 10.6 m x 2, 8 speeds 4-16 m/s (a stack): both tyres stay on the road,
    so the whole stack is integrated in contact; refined peaks of the body and wheel accelerations
    and the dynamic tyre loads within 1e-6 of the oracle's at every other speed (0.01 m samples, as
    tests/test_halfcar4.py)."""
    h, s, periods, tail = 0.02, 10.6, 2, 5.0
    crossing = Crossing(Route.single(CosineSection(h, s, periods)), bus.wheelbase, tail, "halfcar4",
                        SolverOptions(sample_spacing=0.01))
    speeds = np.linspace(4.0, 16.0, 8)
    saved = stack.CONTACT_PATH
    try:
        stack.CONTACT_PATH = True
        batch.forget_batches()
        Y = crossing.evaluate(np.array(pack(MODEL, bus)), speeds)
    finally:
        stack.CONTACT_PATH = saved
        batch.forget_batches()
    t = crossing.times(speeds)
    assert np.min(Y[crossing.rows["contact_demand_front"]]) > stack.LIFT_OFF_MARGIN * MODEL.static_tyre_loads(bus)[0]
    for k, v in list(enumerate(speeds))[::2]:
        exact = exact_peaks(exact_halfcar4(bus.mass, bus.pitch_inertia, bus.cg_to_front_axle, bus.cg_to_rear_axle,
                                           bus.k_front, bus.k_rear, bus.c_front, bus.c_rear,
                                           bus.unsprung_mass_front, bus.unsprung_mass_rear,
                                           bus.tyre_stiffness_front, bus.tyre_stiffness_rear,
                                           bus.tyre_damping_front, bus.tyre_damping_rear,
                                           h=h, s=s, section_length=periods * s, v=v, tail=tail, n_per_phase=401),
                            quantities=tuple(f"{a}_{q}" for a in ("front", "rear") for q in
                                             ("axle_acceleration", "wheel_acceleration", "dynamic_tyre_load")))
        for axle in ("front", "rear"):
            static = Y[crossing.rows[f"static_tyre_load_{axle}"], k]
            for name, row, rate in ((f"{axle}_axle_acceleration", f"ddz_{axle}", f"jerk_{axle}"),
                                    (f"{axle}_wheel_acceleration", f"wheel_ddz_{axle}", f"wheel_ddz_{axle}_rate"),
                                    (f"{axle}_dynamic_tyre_load", f"contact_demand_{axle}", f"contact_demand_{axle}_rate")):
                f = Y[crossing.rows[row], k] - (static if "demand" in row else 0.0)
                got = hermite_peak(t[k], f, Y[crossing.rows[rate], k], crossing.runs)
                assert got == pytest.approx(exact[name], rel=1e-6), (name, v)
