"""The tyre footprint (``bus.tyre_contact_length``, issue 12): the road averaged over the contact patch.

Oracles, none of them busopt's own formulas:

* the averaged height against adaptive quadrature (scipy ``quad``) of the raw profile, its slope
  against ``(y(x + l/2) - y(x - l/2)) / l`` and its curvature against the same of the raw slope
  (central differences), for every closed-form feature;
* the crossing against the 4-DOF matrix-exponential oracle of ``tests/exact.py`` driven by the
  averaged road: the system is linear and time-invariant, so its response to the averaged road is
  the average of its responses to the raw road shifted across the patch,
  ``q_l(x) = (1/l) * integral of q_0(x + s) ds over [-l/2, l/2]``; the integral of each phase's
  ``expm(A t) X0`` is exact (the augmented exponential of ``[[A, X0], [0, 0]]``);
* ``l = 0`` is the raw road bit for bit, and ``l -> 0`` converges at second order;
* physics: a dip shorter than the footprint reaches the tyre as ``-h s / l`` with its area kept.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm
from scipy.optimize import brentq

from busopt.batch import Crossing
from busopt.bus import Bus, ParameterError
from busopt.footprint import footprint_route
from busopt.models import parameter_vector
from busopt.road import Bump, CosineSection, Hump, ParabolicHump, Profile, Route, Table
from busopt.roughness import Iso8608Road
from busopt.simulate import SolverOptions, simulate
from busopt_exe import run_busopt
from exact import exact_halfcar4

CITY = Bus.city_bus_12m()
L_BUS = 0.26  # a 295/80R22.5 footprint [m]

FEATURES = {
    "hump": Hump(0.075, 3.7),
    "table": Table(0.075, 1.2, 3.0),
    "short-ramps": Table(0.1, 0.2, 0.13),  # ramps and plateau shorter than the footprint
    "bump": Bump(0.05, 0.15),  # shorter than the footprint
    "cosine": CosineSection(0.02, 2.0, 2),
    "parabolic": ParabolicHump(0.08, 3.66),
    # a sum of cosines (up to 2.83 cycles/m, shorter waves than the footprint): sinc(n l) per line,
    # tapered over the road's ends
    "iso8608": Iso8608Road(length=12.0, road_class="C", seed=3),
}


def _raw_breaks(route):
    return sorted({b for seg in route.segments() for b in (seg.start, seg.end)})


def _quadrature(route, x, length):
    """(1/l) * integral of the raw road over [x - l/2, x + l/2], split at the raw breakpoints."""
    a, b = x - length / 2, x + length / 2
    points = [p for p in _raw_breaks(route) if a < p < b]
    value, _ = quad(lambda s: route.height(s)[0], a, b, points=points or None, epsabs=1e-15, epsrel=1e-13, limit=200)
    return value / length


def _shape_derivatives(segment):
    """Height and its first two derivatives of an averaged segment, by CasADi on its own formula."""
    x = ca.SX.sym("x")
    y = segment.shape.height(x - segment.start, segment.theta)
    d1 = ca.jacobian(y, x)
    return ca.Function("d", [x], [y, d1, ca.jacobian(d1, x)])


@pytest.mark.parametrize("name", sorted(FEATURES))
def test_the_averaged_road_and_its_derivatives_match_quadrature_of_the_raw_one(name):
    raw = Route.single(FEATURES[name], name)
    seen = footprint_route(raw, L_BUS)
    assert seen.start == pytest.approx(raw.start - L_BUS / 2) and seen.end == pytest.approx(raw.end + L_BUS / 2)
    breaks = _raw_breaks(raw)
    # Every raw breakpoint b is two averaged ones, b -+ l/2 (coincident ones merged).
    edges = sorted({round(e, 9) for seg in seen.segments() for e in (seg.start, seg.end)})
    assert edges == sorted({round(b + s, 9) for b in breaks for s in (-L_BUS / 2, L_BUS / 2)})
    scale = max(abs(raw.height(np.linspace(raw.start, raw.end, 2001))))
    slope = lambda s, h=1e-6: (raw.height(s + h)[0] - raw.height(s - h)[0]) / (2 * h)  # noqa: E731
    worst = np.zeros(3)
    for seg in seen.segments():
        fn = _shape_derivatives(seg)
        for x in np.linspace(seg.start, seg.end, 9)[1:-1]:
            y, d1, d2 = (float(v) for v in fn(x))
            worst[0] = max(worst[0], abs(y - _quadrature(raw, x, L_BUS)) / scale)
            up, lo = x + L_BUS / 2, x - L_BUS / 2
            worst[1] = max(worst[1], abs(d1 - (raw.height(up)[0] - raw.height(lo)[0]) / L_BUS) / scale)
            if min(abs(p - e) for p in breaks for e in (up, lo)) > 1e-4:  # central differences off the kinks
                worst[2] = max(worst[2], abs(d2 - (slope(up) - slope(lo)) / L_BUS) / scale)
    # measured: height 1e-13 (the arc's asin), slope 1e-15, curvature 1e-8 (the differences' noise)
    assert worst[0] < 1e-11 and worst[1] < 1e-12 and worst[2] < 1e-6, worst


@pytest.mark.parametrize("name", ["hump", "short-ramps"])
def test_the_averaged_road_is_smoother_where_the_raw_one_has_slope_steps(name):
    # A slope step of the raw road (the hump's ends, the ramps' corners) is a continuous slope of
    # the averaged one: no phase boundary of the averaged road has a slope jump.
    seen = footprint_route(Route.single(FEATURES[name]), L_BUS)
    segs = seen.segments()
    for left, right in zip(segs, segs[1:]):
        _, s_left, _ = (float(v) for v in _shape_derivatives(left)(left.end))
        _, s_right, _ = (float(v) for v in _shape_derivatives(right)(right.start))
        assert s_left == pytest.approx(s_right, abs=1e-12)


def test_zero_contact_length_is_the_raw_road_exactly():
    route = Route.single(FEATURES["hump"])
    assert footprint_route(route, 0.0) is route
    a = simulate(CITY, route, 8.0, model="halfcar4", tail=2.0)
    b = simulate(CITY.replace(tyre_contact_length=0.0), route, 8.0, model="halfcar4", tail=2.0)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.t, b.t)
    assert np.array_equal(a.points["front_axle"].acceleration, b.points["front_axle"].acceleration)


# -- the crossing against the expm oracle ---------------------------------------------------------

SECTION = (0.015, 4.0, 1)  # h, s, periods: shorter than the wheelbase (I, between, III, tail)
ORACLE_ROWS = {"front_axle_acceleration": lambda r: r.points["front_axle"].acceleration,
               "rear_axle_acceleration": lambda r: r.points["rear_axle"].acceleration,
               "front_axle_deflection": lambda r: r.points["front_axle"].deflection,
               "rear_wheel_acceleration": lambda r: r.points["rear_wheel"].acceleration,
               "road_front": lambda r: r.road_front}


def _phase_integrals(seg, v):
    """``G(x) = integral over [x0, x] of X`` on one oracle phase, as a function of x (exact)."""
    A, X0, x0 = seg["A"], seg["X0"], seg["x0"]
    n = len(X0)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, X0

    def G(x):
        tau = (np.atleast_1d(x) - x0) / v
        return v * expm(M[None] * tau[:, None, None])[:, :n, n]  # dx = v dt

    return G


def _averaged_oracle(bus, v, length, tail):
    """``q_l(x) = (G(x + l/2) - G(x - l/2)) / l`` of every oracle quantity, and ``q_0(x)``."""
    h, s, periods = SECTION
    exact = exact_halfcar4(bus.mass, bus.pitch_inertia, bus.cg_to_front_axle, bus.cg_to_rear_axle,
                           bus.k_front, bus.k_rear, bus.c_front, bus.c_rear, bus.unsprung_mass_front,
                           bus.unsprung_mass_rear, bus.tyre_stiffness_front, bus.tyre_stiffness_rear,
                           bus.tyre_damping_front, bus.tyre_damping_rear, h=h, s=s, section_length=periods * s,
                           v=v, tail=tail + 2 * length, n_per_phase=3)
    segs = exact["_segments"]
    integrals = [_phase_integrals(seg, v) for seg in segs]
    whole = [float(seg["x1"] - seg["x0"]) for seg in segs]
    totals = {k: np.cumsum([0.0] + [float(integrals[i](seg["x1"])[0] @ seg["rows"][k]) for i, seg in enumerate(segs)])
              for k in ORACLE_ROWS}
    assert all(w > 0 for w in whole)

    def cumulative(name, x):
        if x <= 0:
            return 0.0  # at rest before the section
        i = next(i for i, seg in enumerate(segs) if x <= seg["x1"])
        return totals[name][i] + float(integrals[i](x)[0] @ segs[i]["rows"][name])

    def raw(name, x):
        if x <= 0:
            return 0.0
        seg = next(seg for seg in segs if x <= seg["x1"])
        return float(expm(seg["A"] * (x - seg["x0"]) / v) @ seg["X0"] @ seg["rows"][name])

    def averaged(name, x):
        return (cumulative(name, x + length / 2) - cumulative(name, x - length / 2)) / length

    return averaged, raw


@pytest.mark.parametrize("speed", [5.0, 12.0])
def test_the_crossing_matches_the_expm_oracle_driven_by_the_averaged_road(speed):
    bus = CITY.replace(tyre_contact_length=0.3)
    h, s, periods = SECTION
    tail = 3.0
    res = simulate(bus, Route.single(CosineSection(h, s, periods)), speed, model="halfcar4", tail=tail,
                   options=SolverOptions(sample_spacing=0.01))
    assert res.summary()["front_axle"]["all"]["airborne"] == []  # linear: the oracle holds
    averaged, raw = _averaged_oracle(bus, speed, 0.3, tail)
    picks = np.linspace(0, res.x.size - 1, 160).astype(int)
    for name, get in ORACLE_ROWS.items():
        series = get(res)
        want = np.array([averaged(name, x) for x in res.x[picks]])
        scale = np.max(np.abs(want))
        assert np.max(np.abs(series[picks] - want)) < 1e-6 * scale, name
        # The continuous peak: q_l' = (q_0(x + l/2) - q_0(x - l/2)) / l vanishes there.
        k = int(np.argmax(np.abs(series)))
        x_k = res.x[k]
        dq = lambda x: raw(name, x + 0.15) - raw(name, x - 0.15)  # noqa: E731, B023
        lo, hi = res.x[max(k - 1, 0)], res.x[min(k + 1, res.x.size - 1)]
        x_peak = brentq(dq, lo, hi, xtol=1e-13) if dq(lo) * dq(hi) < 0 else x_k
        point = {"front_axle_acceleration": ("front_axle", "acceleration"),
                 "rear_axle_acceleration": ("rear_axle", "acceleration"),
                 "front_axle_deflection": ("front_axle", "deflection"),
                 "rear_wheel_acceleration": ("rear_wheel", "acceleration")}.get(name)
        if point:
            assert res.peak(*point) == pytest.approx(abs(averaged(name, x_peak)), rel=1e-6), name


def test_the_stacked_batch_runs_the_averaged_road_as_the_plain_one():
    route = Route.single(FEATURES["hump"])
    crossing = Crossing(route, CITY.wheelbase, 2.0, "halfcar4", SolverOptions(), "hump", L_BUS)
    buses = np.tile(np.array(parameter_vector(CITY, "halfcar4"))[:, None], (1, 8))
    speeds = np.linspace(5.0, 12.0, 8)
    stacked = crossing.evaluate(buses, speeds, stacked=True)
    plain = crossing.evaluate(buses, speeds, stacked=False)
    one = simulate(CITY.replace(tyre_contact_length=L_BUS), route, 12.0, model="halfcar4", tail=2.0)
    scale = np.nanmax(np.abs(plain), axis=(1, 2), keepdims=True)
    assert np.nanmax(np.abs(stacked - plain) / np.where(scale > 0, scale, 1)) < 1e-6
    assert np.allclose(plain[crossing.rows["y_front"], -1], one.road_front, rtol=0, atol=1e-15)


LIMIT_OPTIONS = SolverOptions(reltol=1e-12, abstol=1e-14, sample_spacing=0.01)


def _tyre_load_errors(route, lengths, axle="front_axle"):
    """|peak dynamic tyre load at l - at 0| [N] per contact length, and the point-contact run."""
    point = simulate(CITY, route, 8.0, model="halfcar4", tail=2.0, options=LIMIT_OPTIONS)
    want = point.summary()[axle]["all"]["peak_dynamic_tyre_load"]
    errors = [abs(simulate(CITY.replace(tyre_contact_length=length), route, 8.0, model="halfcar4", tail=2.0,
                           options=LIMIT_OPTIONS).summary()[axle]["all"]["peak_dynamic_tyre_load"] - want)
              for length in lengths]
    return np.array(errors), point


def test_a_short_footprint_converges_to_point_contact_at_second_order_on_a_smooth_road():
    # A cosine section has a continuous slope: the average differs from the road by l^2 y''/24.
    errors, _ = _tyre_load_errors(Route.single(CosineSection(*SECTION)), (0.2, 0.1, 0.05))
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(rates - 2) < 0.02), (errors, rates)  # measured 1.9990, 1.9997


def test_a_peak_at_a_slope_step_converges_at_first_order_with_the_corners_constant():
    # The hump's tyre unloading peaks at its exit, where the road slope steps: a corner of the
    # tyre load with one-sided slopes s1, s2 [N/m]. Averaging a corner over a window of width l
    # lowers its extreme by l K, K = (s2 (u + 1/2)^2 - s1 (u - 1/2)^2) / 2 with the window's
    # centre at b + u l, u = -(s1 + s2) / (2 (s2 - s1)) (where the averaged slope vanishes).
    lengths = np.array([0.2, 0.1, 0.05])
    errors, point = _tyre_load_errors(Route.single(FEATURES["hump"]), lengths)
    tyre = point.tyres["front_axle"]
    k = int(np.argmax(np.abs(tyre.demand - tyre.static_load)))
    assert point.x[k] == pytest.approx(3.7) and point.x[k + 1] == point.x[k]  # the exit, a phase boundary
    s1, s2 = tyre.demand_rate[k] / 8.0, tyre.demand_rate[k + 1] / 8.0  # d/dx = (d/dt) / v
    if tyre.demand[k] > tyre.static_load:  # a maximum: the same with the signs turned
        s1, s2 = -s1, -s2
    u = -(s1 + s2) / (2 * (s2 - s1))
    constant = (s2 * (u + 0.5) ** 2 - s1 * (u - 0.5) ** 2) / 2
    ratios = errors / (lengths * constant)
    # measured 1.031, 1.014, 1.006: the corner's constant, the rest O(l) (the road's curvature)
    assert np.all(np.abs(ratios - 1) < 0.05) and np.all(np.diff(np.abs(ratios - 1)) < 0), ratios
    assert np.abs(ratios[-1] - 1) < 0.6 * np.abs(ratios[-2] - 1)


def test_a_dip_shorter_than_the_footprint_is_attenuated_with_its_area_kept():
    h, s = 0.01, 0.15  # a 20 mm deep, 0.15 m long dip: a small pothole
    route = Route.single(CosineSection(h, s, 1))
    options = SolverOptions(sample_spacing=0.002)
    sharp = simulate(CITY, route, 10.0, model="halfcar4", tail=1.0, options=options)
    soft = simulate(CITY.replace(tyre_contact_length=L_BUS), route, 10.0, model="halfcar4", tail=1.0, options=options)
    # The whole dip is under the patch for l - s: the tyre sees its mean, -h s / l (not -2 h).
    assert soft.road_front.min() == pytest.approx(-h * s / L_BUS, rel=1e-12)
    assert np.trapezoid(soft.road_front, soft.x) == pytest.approx(-h * s, rel=1e-6)  # the area is kept
    tyre = [r.summary()["front_axle"]["all"]["peak_tyre_deflection"] for r in (sharp, soft)]
    load = [r.summary()["front_axle"]["all"]["peak_dynamic_tyre_load"] for r in (sharp, soft)]
    # The dip lasts 15 ms (41 ms seen through the patch) against the ~100 ms wheel hop: the wheel
    # hardly follows, so the tyre deflects by about the depth it sees (measured 19.6 of 20 mm and
    # 5.41 of 5.77 mm) and the load peak falls with it (35.2 to 9.7 kN).
    assert tyre[0] == pytest.approx(2 * h, rel=0.05) and tyre[1] == pytest.approx(h * s / L_BUS, rel=0.1), tyre
    assert load[1] < 0.3 * load[0], load


def test_bad_footprints_are_one_line_errors(tmp_path):
    with pytest.raises(ParameterError, match=r"bus.tyre_contact_length = -0.1 m is outside"):
        CITY.replace(tyre_contact_length=-0.1)
    close = Route(((0.0, Bump(0.05, 1.0)), (1.1, Bump(0.05, 1.0))))
    with pytest.raises(ParameterError, match=r"longer than the 0.1 m of flat road between road features 1 and 2"):
        simulate(CITY.replace(tyre_contact_length=0.26), close, 8.0, model="halfcar4")
    profile = Profile(np.linspace(0, 3, 30), 0.01 * np.sin(np.linspace(0, 3, 30)) ** 2)
    with pytest.raises(ParameterError, match=r"needs a closed-form road"):
        simulate(CITY.replace(tyre_contact_length=0.26), Route.single(profile), 8.0, model="halfcar4")
    with pytest.raises(ParameterError, match=r"bus.tyre_contact_length is a tyre field, but model 'halfcar'"):
        simulate(CITY.replace(tyre_contact_length=0.26), Route.single(Bump(0.05, 1.0)), 8.0, model="halfcar")
    result = run_busopt("simulate", "--set", "bus.tyre_contact_length=0.26", "--set", "run.model='halfcar'",
                        "--out", "out", cwd=tmp_path)
    assert result.returncode == 2 and not (tmp_path / "out").exists()
    assert result.stderr.strip().count("\n") == 0 and "tyre_contact_length" in result.stderr


def test_sensitivities_through_the_averaged_road_match_central_differences():
    """d(peaks)/d(bus, speed, road dimensions) with a footprint: the road vector of the averaged
    pieces is written symbolically from the raw feature (``road_vector_function``), so a road
    dimension moves every piece; against Richardson-extrapolated central differences."""
    from busopt.sensitivity import LocalModel, Output, resolve_parameters
    from busopt.sensitivity.parameters import perturbed
    from busopt.sensitivity.tornado import criterion_values

    bus = CITY.replace(tyre_contact_length=L_BUS)
    route = Route.single(Table(0.06, 1.0, 2.0))
    speed = 6.0
    # peak_deflection is the suspension's, body over wheel, as simulate's (it read body over road
    # until session 8: 0.0741 against 0.0645 m)
    outputs = [Output("seat@3.0", 3.0, "peak_acceleration"), Output("rear_axle", CITY.wheelbase, "peak_acceleration"),
               Output("front_axle", 0.0, "peak_deflection"), Output("rear_axle", CITY.wheelbase, "peak_deflection")]
    names = ["k_front", "tyre_stiffness_rear", "speed", "road.height", "road.ramp_length"]
    params = resolve_parameters(names, bus, route, "halfcar4", speed)
    options = SolverOptions()
    local = LocalModel(bus, route, params, outputs, model="halfcar4", tail=5.0, options=options).evaluate(speed)
    nominal = criterion_values(bus, route, speed, outputs, model="halfcar4", tail=5.0, options=options)

    def difference(parameter, rel):
        h = rel * abs(parameter.value)
        at = [criterion_values(*perturbed(bus, route, speed, parameter, parameter.value + sign * h), outputs,
                               model="halfcar4", tail=5.0, options=options) for sign in (1, -1)]
        return {o: (at[0][o] - at[1][o]) / (2 * h) for o in outputs}

    worst = 0.0
    for j, p in enumerate(params):
        coarse, fine = difference(p, 1e-3), difference(p, 5e-4)
        for o in outputs:
            assert local[o].value == pytest.approx(nominal[o], rel=1e-9)
            fd = (4 * fine[o] - coarse[o]) / 3
            worst = max(worst, abs(local[o].gradient[j] - fd) / abs(fd))
    assert worst < 1e-5, worst


def test_halfcar4_peak_deflection_is_body_over_wheel_on_both_local_paths():
    """The suspension deflection of a model with unsprung masses is body over wheel (its own
    ``deflection_AXLE`` rows), on the forward-sensitivity path and on the weighted one alike, as
    simulate's; body over road is larger (it adds the tyre's deflection)."""
    from busopt.sensitivity import LocalModel, Output, resolve_parameters

    route, speed = Route.single(Hump(0.075, 3.7)), 5.0
    deflections = [Output("front_axle", 0.0, "peak_deflection"), Output("rear_axle", CITY.wheelbase, "peak_deflection")]
    result = simulate(CITY, route, speed, model="halfcar4", tail=5.0)
    params = resolve_parameters(["k_front"], CITY, route, "halfcar4", speed)
    for extra in ([], [Output("seat@3.0", 3.0, "weighted_rms")]):
        local = LocalModel(CITY, route, params, deflections + extra, model="halfcar4", tail=5.0).evaluate(speed)
        for o in deflections:
            assert local[o].value == pytest.approx(result.peak(o.point, "deflection"), rel=1e-6)
            road = result.road_front if o.point == "front_axle" else result.road_rear
            body_over_road = np.max(np.abs(result.points[o.point].displacement - road))
            assert local[o].value < body_over_road - 1e-3
