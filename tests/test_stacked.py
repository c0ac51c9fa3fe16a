"""Stacked crossings (busopt/stack.py) against one crossing per CVODES call and the exact oracle.

A batch of K crossings integrated as one ODE must give every member what it would get on its own:
the stack runs at tighter tolerances (STACK_TIGHTENING) because CVODES controls the error of the
stack as a whole. Checked member by member on refined peaks of the axle accelerations and
deflections, against one-at-a-time evaluation (``Crossing.evaluate(..., stacked=False)``) and the
exact matrix-exponential solution of tests/exact.py, which shares no code with busopt.
"""

import functools

import numpy as np
import pytest

from busopt.batch import Crossing
from busopt.bus import Bus
from busopt.crossing import OUTPUT_ROW
from busopt.models import get_model
from busopt.models.common import pack
from busopt.peaks import hermite_peak
from busopt.phases import SolverOptions
from busopt.road import CosineSection, Route
from busopt.stack import STACK_SIZE, member_order, plan, stack_key

from exact import exact_halfcar, exact_peaks

H, S, PERIODS, TAIL = 0.03, 10.6, 2, 15.0
ROUTE = Route.single(CosineSection(H, S, PERIODS))
UNDAMPED = Bus.yutong_zk6105()
DAMPED = UNDAMPED.replace(c_front=12_000.0, c_rear=9_000.0, k_rear=100_000.0)
SPEEDS = np.arange(2.0, 20.5, 1.0)  # every speed of a 2-20 m/s batch
HALFCAR = get_model("halfcar")
# Relative peak accuracy asked of a crossing at the default tolerances (reltol 1e-10), the one
# tests/test_against_exact.py asks of one-at-a-time crossings (at 4-13 m/s). A stack must agree
# with one-at-a-time evaluation to it, member by member.
ACCURACY = 1e-6
# Against the exact solution over 2-20 m/s: one-at-a-time crossings are up to 1.3e-6 off at 2 m/s
# (front-axle peak 0.098 m/s^2, undamped; 3e-9..5e-7 from 3 m/s up), and so is the stack, within
# 1.2e-7 of them (measured).
EXACT_ACCURACY = 2e-6


def _vector(bus):
    return np.array(pack(HALFCAR, bus))


def _peaks(crossing, Y, speeds):
    """Refined peaks ``(quantity, crossing)``: |acceleration| and |deflection| at both axles."""
    t = crossing.times(speeds)
    out = []
    for axle in ("front", "rear"):
        out.append(hermite_peak(t, Y[OUTPUT_ROW[f"ddz_{axle}"]], Y[OUTPUT_ROW[f"jerk_{axle}"]], crossing.runs))
        f, df = crossing.deflection(Y, axle)
        out.append(hermite_peak(t, f, df, crossing.runs))
    return np.array(out)


EXACT_QUANTITIES = tuple(f"{axle}_axle_{q}" for axle in ("front", "rear") for q in ("acceleration", "deflection"))


@functools.lru_cache(maxsize=None)
def _exact(bus, v):
    """The exact refined peaks of :data:`EXACT_QUANTITIES` (401 samples per phase: the peaks are
    refined between them, equal to 1e-14 to those of the oracle's default 2001)."""
    result = exact_halfcar(bus.mass, bus.pitch_inertia, bus.cg_to_front_axle, bus.cg_to_rear_axle,
                           bus.k_front, bus.k_rear, bus.c_front, bus.c_rear,
                           h=H, s=S, section_length=PERIODS * S, v=v, tail=TAIL, n_per_phase=401)
    peaks = exact_peaks(result, quantities=EXACT_QUANTITIES)
    return [peaks[name] for name in EXACT_QUANTITIES]


def _crossing(bus, options=SolverOptions()):
    return Crossing(ROUTE, bus.wheelbase, TAIL, "halfcar", options)


@pytest.mark.parametrize("bus", [UNDAMPED, DAMPED], ids=["undamped", "damped"])
def test_every_member_of_a_stack_matches_one_at_a_time_and_the_exact_solution(bus):
    crossing = _crossing(bus)
    stacked = _peaks(crossing, crossing.evaluate(_vector(bus), SPEEDS), SPEEDS)
    single = _peaks(crossing, crossing.evaluate(_vector(bus), SPEEDS, stacked=False), SPEEDS)
    exact = np.array([_exact(bus, v) for v in SPEEDS]).T
    np.testing.assert_allclose(stacked, single, rtol=ACCURACY, atol=0)
    np.testing.assert_allclose(stacked, exact, rtol=EXACT_ACCURACY, atol=0)
    np.testing.assert_allclose(single, exact, rtol=EXACT_ACCURACY, atol=0)


@pytest.mark.parametrize("bus", [UNDAMPED, DAMPED], ids=["undamped", "damped"])
def test_a_stack_is_at_least_as_accurate_as_one_at_a_time_in_its_worst_member(bus):
    # At reltol 1e-8 the integrator's error stands above the sampling floor of the exact peaks. On
    # these 19 speeds the worst member is 1.8e-6 stacked against 3.2e-6 one at a time (undamped;
    # damped 6.6e-7 against 2.2e-6); a stack at the caller's tolerance, or 10x tighter, loses.
    crossing = _crossing(bus, SolverOptions(reltol=1e-8, abstol=1e-10))
    exact = np.array([_exact(bus, v) for v in SPEEDS]).T
    worst = {}
    for stacked in (True, False):
        peaks = _peaks(crossing, crossing.evaluate(_vector(bus), SPEEDS, stacked=stacked), SPEEDS)
        worst[stacked] = np.max(np.abs(peaks - exact) / exact)
    assert worst[True] <= worst[False], worst


def test_a_stack_of_very_different_members_meets_the_same_accuracy():
    soft = UNDAMPED.replace(k_front=60_000.0, k_rear=60_000.0)
    stiff = DAMPED.replace(k_front=900_000.0, k_rear=1_200_000.0)
    members = [(soft, 2.0), (stiff, 20.0), (soft, 20.0), (stiff, 2.0), (UNDAMPED, 11.0), (soft, 7.0), (stiff, 13.0),
               (DAMPED, 2.0)]  # MIN_STACKED members: a batch that is stacked
    # 5 mm samples: on the default 5 cm grid the stiff bus at 2 m/s has its acceleration peak
    # 3.5e-5 off the exact one, in one-at-a-time crossings too (the grid's, not the integrator's).
    crossing = _crossing(UNDAMPED, SolverOptions(sample_spacing=0.005))
    buses = np.stack([_vector(b) for b, _ in members], axis=1)
    speeds = np.array([v for _, v in members])
    stacked = _peaks(crossing, crossing.evaluate(buses, speeds), speeds)
    single = _peaks(crossing, crossing.evaluate(buses, speeds, stacked=False), speeds)
    exact = np.array([_exact(b, v) for b, v in members]).T
    np.testing.assert_allclose(stacked, single, rtol=ACCURACY, atol=0)
    np.testing.assert_allclose(stacked, exact, rtol=EXACT_ACCURACY, atol=0)


def test_stacked_batches_return_every_row_asked_in_the_one_at_a_time_layout():
    crossing = _crossing(DAMPED, SolverOptions(sample_spacing=0.5))
    speeds = np.array([3.0, 17.0, 8.0, 2.0, 20.0, 5.5, 11.0, 14.0, 9.5])
    rows = ("z_front", "dy_rear", "jerk_rear")
    stacked = crossing.evaluate(_vector(DAMPED), speeds, rows)
    single = crossing.evaluate(_vector(DAMPED), speeds, rows, stacked=False)
    assert stacked.shape == single.shape == (len(OUTPUT_ROW), speeds.size, crossing.n_samples)
    asked = [OUTPUT_ROW[r] for r in rows]
    others = [i for i in range(len(OUTPUT_ROW)) if i not in asked]
    assert np.isnan(stacked[others]).all() and not np.isnan(stacked[asked]).any()
    scale = np.max(np.abs(single[asked]), axis=2, keepdims=True)
    # the road rows are inputs (the same to rounding); the others integrated, to the run's accuracy
    np.testing.assert_allclose(stacked[asked] / scale, single[asked] / scale, rtol=0, atol=1e-6)
    np.testing.assert_allclose(stacked[OUTPUT_ROW["dy_rear"]], single[OUTPUT_ROW["dy_rear"]], rtol=1e-12, atol=1e-15)


def test_more_members_than_one_call_holds_are_all_evaluated():
    # 3 calls' worth of stacks of STACK_SIZE (MAX_STACKS per call): every column written once.
    import busopt.batch as batch

    crossing = _crossing(UNDAMPED, SolverOptions(reltol=1e-9, abstol=1e-11, sample_spacing=2.0, min_samples=3))
    n = 2 * batch.MAX_STACKS * STACK_SIZE + 7
    speeds = np.linspace(2.0, 20.0, n)
    Y = crossing.evaluate(_vector(UNDAMPED), speeds, ("ddz_front",))
    row = Y[OUTPUT_ROW["ddz_front"]]
    assert not np.isnan(row).any()
    pick = [0, n // 2, n - 1]
    single = crossing.evaluate(_vector(UNDAMPED), speeds[pick], ("ddz_front",), stacked=False)[OUTPUT_ROW["ddz_front"]]
    scale = np.max(np.abs(single), axis=1, keepdims=True)
    np.testing.assert_allclose(row[pick] / scale, single / scale, rtol=0, atol=1e-5)


def test_stacks_hold_members_of_similar_cost_and_every_member_once():
    keys = np.array([5.0, 1.0, 3.0, 9.0, 7.0, 2.0, 8.0])
    size, n_stacks = plan(keys.size, threads=2)
    assert size * n_stacks >= keys.size and n_stacks >= 2
    slots = member_order(keys, size, n_stacks, threads=2).reshape(n_stacks, size)
    assert set(slots.ravel()) == set(range(keys.size))
    # within a stack the members are neighbours in cost: no stack spans the whole range
    spans = [np.ptp(keys[s]) for s in slots]
    assert max(spans) < np.ptp(keys)
    assert plan(1000, threads=2) == (STACK_SIZE, 20)


def test_a_stack_runs_tighter_than_its_caller():
    reltol, abstol, method = stack_key((1e-8, 1e-10, "adams"))
    assert reltol < 1e-8 and abstol < 1e-10 and method == "adams"


def _progressive_halfcar():
    """The half car with progressive springs (force k (d + d^3 / (0.05 m)^2)): not affine, so its
    stacks map the model's own right-hand side instead of the affine matrix products."""
    import types

    import casadi as ca

    from busopt.models import halfcar
    from busopt.models.common import BodyMotion

    def equations(X, road, p):
        b, c = p.cg_to_front_axle, p.cg_to_rear_axle
        z, theta, dz, dtheta = X[0], X[1], X[2], X[3]
        z_f, z_r, dz_f, dz_r = z + b * theta, z - c * theta, dz + b * dtheta, dz - c * dtheta
        d_f, d_r = z_f - road.y_front, z_r - road.y_rear
        f_f = -p.k_front * (d_f + d_f**3 / 0.05**2) - p.c_front * (dz_f - road.dy_front)
        f_r = -p.k_rear * (d_r + d_r**3 / 0.05**2) - p.c_rear * (dz_r - road.dy_rear)
        ddz, ddtheta = (f_f + f_r) / p.mass, (b * f_f - c * f_r) / p.pitch_inertia
        motion = BodyMotion(z_f, z_r, dz_f, dz_r, ddz + b * ddtheta, ddz - c * ddtheta)
        return ca.vertcat(dz, dtheta, ddz, ddtheta), motion

    module = types.ModuleType("halfcar_progressive")
    module.name, module.parameters, module.states = "halfcar_progressive", halfcar.parameters, halfcar.states
    module.accepts_dampers, module.equations = True, equations
    module.natural_frequencies, module.static_sags = halfcar.natural_frequencies, halfcar.static_sags
    return module


@pytest.fixture
def progressive():
    from busopt.models import MODELS, register

    module = _progressive_halfcar()
    register(module)
    yield module.name
    del MODELS[module.name]


def test_a_model_that_is_not_affine_is_stacked_through_its_own_equations(progressive):
    from busopt.stack import affine_matrices

    assert affine_matrices(progressive, (4, 5)) is None and affine_matrices("halfcar", (4, 5)) is not None
    crossing = Crossing(ROUTE, DAMPED.wheelbase, TAIL, progressive, SolverOptions(reltol=1e-10, abstol=1e-12))
    linear = Crossing(ROUTE, DAMPED.wheelbase, TAIL, "halfcar", SolverOptions(reltol=1e-10, abstol=1e-12))
    speeds = np.linspace(2.0, 20.0, 8)
    stacked = _peaks(crossing, crossing.evaluate(_vector(DAMPED), speeds), speeds)
    single = _peaks(crossing, crossing.evaluate(_vector(DAMPED), speeds, stacked=False), speeds)
    np.testing.assert_allclose(stacked, single, rtol=ACCURACY, atol=0)
    # the cubic term is felt: not the linear half car's peaks
    plain = _peaks(linear, linear.evaluate(_vector(DAMPED), speeds), speeds)
    assert np.max(np.abs(stacked - plain) / plain) > 1e-3


def test_forward_derivatives_through_a_stack_match_central_differences():
    from busopt.crossing import OUTPUT_ROW as ROW
    from busopt.stack import stacked_crossing_function

    crossing = _crossing(DAMPED, SolverOptions(reltol=1e-10, abstol=1e-12, sample_spacing=1.0, min_samples=5))
    rows = (ROW["ddz_rear"], ROW["z_front"])
    size = 8
    fn = stacked_crossing_function("halfcar", crossing.structure, stack_key(crossing.options.integrator_key), size, rows)
    forward = fn.forward(1)
    buses = np.repeat(_vector(DAMPED)[:, None], size, axis=1)
    speeds = np.linspace(3.0, 17.0, size)[None, :]
    y = fn(buses, speeds, crossing.road)
    k_front = list(HALFCAR.parameters).index(("k_front", "N/m"))
    for seed_bus, seed_v, step in ((0 * buses, np.ones_like(speeds), 1e-4), (None, 0 * speeds, 10.0)):
        if seed_bus is None:  # every member's own k_front at once: the members are independent
            seed_bus = np.zeros_like(buses)
            seed_bus[k_front, :] = 1.0
        d = np.asarray(forward(buses, speeds, crossing.road, y, seed_bus, seed_v, 0 * crossing.road))
        up = np.asarray(fn(buses + step * seed_bus, speeds + step * seed_v, crossing.road))
        down = np.asarray(fn(buses - step * seed_bus, speeds - step * seed_v, crossing.road))
        central = (up - down) / (2 * step)
        np.testing.assert_allclose(d, central, rtol=0, atol=1e-4 * np.max(np.abs(central)))


def test_a_nonsmooth_model_with_its_own_rows_is_stacked_through_its_own_equations():
    """halfcar4 (push-only tyres, its own output rows): not affine, so stacked through its own
    equations with the bounded step of one crossing; every member as one at a time, wheels airborne
    at the fast speeds included. (This crashed `busopt speed-limit` and `busopt humps` with
    `run.model = "halfcar4"` before: the affine probe unpacked the model's three results into two.)
    Its in-contact affine path: tests/test_stack_halfcar4.py."""
    from busopt.road import Bump
    from busopt.stack import affine_matrices

    assert affine_matrices("halfcar4", (4, 5)) is None
    city = Bus.city_bus_12m()
    crossing = Crossing(Route.single(Bump(0.1, 0.9)), city.wheelbase, 3.0, "halfcar4", SolverOptions())
    vector = np.array(pack(get_model("halfcar4"), city))
    speeds = np.linspace(3.0, 14.0, 8)
    rows = (*crossing.deflection_rows(), "ddz_front", "ddz_rear", "tyre_force_front", "tyre_force_rear")
    stacked, single = (crossing.evaluate(vector, speeds, rows, stacked=flag) for flag in (True, False))
    assert np.min(single[crossing.rows["tyre_force_front"]]) == 0.0  # a wheel leaves the road
    for name in rows:
        row = crossing.rows[name]
        scale = np.max(np.abs(single[row]))
        np.testing.assert_allclose(stacked[row], single[row], rtol=0, atol=ACCURACY * scale, err_msg=name)


def test_blocks_evaluated_together_equal_each_block_alone_bit_for_bit():
    """``blocks``: consecutive blocks of columns stacked as if alone, their stacks in shared calls
    (the in-process sweep's chunks): blocks of one stack size, of another, and one too small to
    stack (evaluated alone), of different buses, equal their own evaluations exactly."""
    crossing = Crossing(ROUTE, UNDAMPED.wheelbase, 20.0, "halfcar", SolverOptions())
    rng = np.random.default_rng(3)
    sizes = (40, 37, 20, 5)
    speeds = rng.uniform(2.0, 20.0, sum(sizes))
    buses = np.column_stack([_vector(UNDAMPED if i % 3 else DAMPED) for i in range(speeds.size)])
    rows = ("ddz_front", "ddz_rear", "jerk_front", "jerk_rear")
    together = crossing.evaluate(buses, speeds, rows, blocks=sizes)
    edges = np.cumsum((0, *sizes))
    for a, b in zip(edges[:-1], edges[1:]):
        alone = crossing.evaluate(buses[:, a:b], speeds[a:b], rows)
        assert np.array_equal(together[:, a:b], alone, equal_nan=True), (a, b)
    # Stacked differently (the batch as one), the same crossings differ in their last digits:
    # the comparison above can tell.
    assert not np.array_equal(crossing.evaluate(buses, speeds, rows), together, equal_nan=True)
