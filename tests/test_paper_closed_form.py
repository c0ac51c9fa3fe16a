"""The paper's printed closed forms (Eqs. 16, 20-21, 25-26), evaluated as printed.

Two parameter sets are used.

HAND: numbers chosen so that every trigonometric value is exact and the results can be worked out
on paper.  Paper bus m = 12 000 kg, b = 6 m, c = 3 m (L = 9 m); k = 20000 pi^2/3 N/m (~65.8 kN/m),
so that

    omega = (b+c)/sqrt(b^2+c^2) sqrt(k/m) = (9/sqrt(45)) sqrt(5 pi^2/9) = (3/sqrt5)(pi sqrt5/3) = pi;

road h = 0.03 m, s = 4 m (kappa = 2 pi/s = pi/2 rad/m), v = 3 m/s (kappa v = 3 pi/2 rad/s), section
Lambda = 16 m = 4 waves (the paper's 2ns with n = 2).  Then t = x/3 and omega t = pi x/3.

GENERIC: paper-like numbers with nothing special about them, for the transcription and derivative
checks.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from busopt_studies.paper.closed_form import (
    paper_closed_form,
    paper_closed_form_condition,
    paper_condition_ii_coefficients,
    paper_omega,
    paper_peak_table,
    section_length_from_paper_n,
)

H = 0.03
PI = math.pi
SQ3 = math.sqrt(3.0)
HAND = dict(h=H, s=4.0, k=20000.0 * PI**2 / 3.0, mass=12000.0, b=6.0, c=3.0, v=3.0,
            section_length=16.0)
GENERIC = dict(h=0.031, s=7.3, k=150000.0, mass=12000.0, b=6.0, c=3.0, v=8.0,
               section_length=section_length_from_paper_n(3, 7.3))
L = 9.0


def at(cond, x, params=HAND, **kw):
    return paper_closed_form_condition(cond, np.atleast_1d(np.asarray(x, dtype=float)), **params, **kw)


def test_omega_of_hand_set_is_pi():
    assert paper_omega(HAND["k"], HAND["mass"], HAND["b"], HAND["c"]) == pytest.approx(PI, rel=1e-14)


def test_section_length_relation():
    # The paper's section 0 <= x <= 2ns (n in N*) holds 2n full waves of wavelength s.
    assert section_length_from_paper_n(2, 4.0) == 16.0
    with pytest.raises(ValueError, match="n ="):
        section_length_from_paper_n(0, 4.0)


# ------------------------------------------------------------------------------------------
# Eq. (16) by hand
# ------------------------------------------------------------------------------------------
def test_eq16_hand_values_at_quarter_wave():
    # x = s/4 = 1 m: t = 1/3 s, omega t = pi/3 (cos 1/2, sin sqrt3/2); kappa x = pi/2 (cos 0, sin 1).
    #   u_A1 = h cos(pi/2) + h [1 - cos(pi/2)] cos(pi/3) = 0 + h * 1 * 1/2      = 0.015 m
    #   u_B1 = h + (b h/c) [1 - 0] (1/2)               = h + 2 h/2 = 2 h       = 0.060 m
    #   delta_A = u_A1 - y_A = 0.015 m,  delta_B = u_B1 - h = 0.030 m
    # Velocity: d/dt [h cos kx] = -h kappa v sin(kx) = -3 pi h/2;
    #   d/dt [h(1 - cos kx) cos wt] = h [kappa v sin(kx) cos(wt) - (1 - cos kx) w sin(wt)]
    #                               = h [3pi/2 * 1/2 - pi sqrt3/2] = h pi (3/4 - sqrt3/2)
    #   du_A/dt = h pi (-3/2 + 3/4 - sqrt3/2) = -h pi (3/4 + sqrt3/2) = -0.152316 m/s
    # Acceleration of the net term, with p = 1 - cos kx, q = cos wt:
    #   d2(h p q)/dt2 = h [kv^2 cos(kx) q - 2 kv w sin(kx) sin(wt) - w^2 p q]
    #                 = h [0 - 2 (3pi/2) pi (sqrt3/2) - pi^2 (1/2)] = -h pi^2 (3 sqrt3 + 1)/2
    #                 = -0.917304 m/s^2;  d2y_A/dt2 = -h kv^2 cos(pi/2) = 0 so d2u_A/dt2 is the same;
    #   rear: (b/c) times that = -1.834607 m/s^2 (y_B = h is constant, so d2u_B = d2delta_B).
    r = at("I", 1.0)
    assert r.u_front[0] == pytest.approx(0.015, abs=1e-15)
    assert r.u_rear[0] == pytest.approx(0.060, abs=1e-15)
    assert r.net_front[0] == pytest.approx(0.015, abs=1e-15)
    assert r.net_rear[0] == pytest.approx(0.030, abs=1e-15)
    assert r.vel_front[0] == pytest.approx(-H * PI * (0.75 + SQ3 / 2), rel=1e-13)
    a_net = -H * PI**2 * (3 * SQ3 + 1) / 2
    assert a_net == pytest.approx(-0.917304, abs=1e-6)
    assert r.net_acc_front[0] == pytest.approx(a_net, rel=1e-13)
    assert r.acc_front[0] == pytest.approx(a_net, rel=1e-13)
    assert r.net_acc_rear[0] == pytest.approx(2 * a_net, rel=1e-13)
    assert r.acc_rear[0] == pytest.approx(2 * a_net, rel=1e-13)


def test_eq16_hand_values_at_half_wave():
    # x = s/2 = 2 m: t = 2/3 s, omega t = 2pi/3 (cos -1/2, sin sqrt3/2); kappa x = pi (cos -1, sin 0).
    #   u_A1 = h(-1) + h [1 + 1](-1/2) = -h - h = -2h = -0.06 m;  delta_A = u_A1 - y_A = -h
    #   u_B1 = h + 2h * 2 * (-1/2) = -h = -0.03 m;               delta_B = -2h = -0.06 m
    #   d2delta_A/dt2 = h [(9pi^2/4)(-1)(-1/2) - 0 - pi^2 (2)(-1/2)] = h pi^2 (9/8 + 1) = 17 pi^2 h/8
    #   d2y_A/dt2 = -h (9pi^2/4)(-1) = 9 pi^2 h/4  ->  d2u_A/dt2 = 35 pi^2 h/8 = 1.295386 m/s^2
    #   rear: d2u_B/dt2 = d2delta_B/dt2 = 2 * 17 pi^2 h/8 = 17 pi^2 h/4
    # Eq. (11) residual d2u_A/dt2 + w^2 delta_A = 35 pi^2 h/8 - pi^2 h = 27 pi^2 h/8 = 0.999297:
    # the printed "solution" does not satisfy the paper's own ODE.
    r = at("I", 2.0)
    assert r.u_front[0] == pytest.approx(-0.06, abs=1e-15)
    assert r.u_rear[0] == pytest.approx(-0.03, abs=1e-15)
    assert r.net_front[0] == pytest.approx(-0.03, abs=1e-15)
    assert r.net_rear[0] == pytest.approx(-0.06, abs=1e-15)
    assert r.net_acc_front[0] == pytest.approx(17 * PI**2 * H / 8, rel=1e-13)
    assert r.acc_front[0] == pytest.approx(35 * PI**2 * H / 8, rel=1e-13)
    assert r.acc_front[0] == pytest.approx(1.295386, abs=1e-6)
    assert r.acc_rear[0] == pytest.approx(17 * PI**2 * H / 4, rel=1e-13)
    assert r.ode_residual[0] == pytest.approx(27 * PI**2 * H / 8, rel=1e-13)


def test_eq16_satisfies_eq14_at_section_start():
    # Eq. (14): u_A = h, du_A/dt = 0 at x = 0 -- the one boundary condition the printed forms meet.
    r = at("I", 0.0, GENERIC)
    assert r.u_front[0] == pytest.approx(GENERIC["h"], abs=1e-15)
    assert r.vel_front[0] == pytest.approx(0.0, abs=1e-15)
    assert r.u_rear[0] == pytest.approx(GENERIC["h"], abs=1e-15)


def test_eq13_in_condition_i():
    # Eq. (13): u_B = (b/c)(u_A - y_A) + y_B, with y_B = h in condition I.
    x = np.linspace(0.0, L, 401)
    r = at("I", x, GENERIC)
    y_a = GENERIC["h"] * np.cos(2 * PI * x / GENERIC["s"])
    np.testing.assert_allclose(r.u_rear - GENERIC["h"], 2.0 * (r.u_front - y_a), atol=1e-15)
    np.testing.assert_allclose(r.y_rear, GENERIC["h"])


@pytest.mark.parametrize("cond", ["I", "II", "III"])
def test_net_rear_is_b_over_c_times_net_front_in_every_condition(cond):
    x = np.linspace(0.0, GENERIC["section_length"] + L, 301)
    r = at(cond, x, GENERIC)
    np.testing.assert_allclose(r.net_rear, 2.0 * r.net_front, atol=1e-15)
    np.testing.assert_allclose(r.net_acc_rear, 2.0 * r.net_acc_front, atol=1e-12)


# ------------------------------------------------------------------------------------------
# Transcription: the module against the printed formulas written out again literally
# ------------------------------------------------------------------------------------------
def _printed(cond, x, h, s, k, mass, b, c, v, section_length, clock="absolute"):
    """Eqs. (16), (21), (26) typed in again from the paper's LaTeX, 2ns -> section_length."""
    t = x / v
    w = (b + c) / math.sqrt(b**2 + c**2) * math.sqrt(k / mass)
    ns = section_length / 2.0
    if cond == "I":
        ua = h * np.cos(2 * PI / s * x) + h * (1 - np.cos(2 * PI / s * x)) * np.cos(w * t)
        ub = h + b * h / c * (1 - np.cos(2 * PI / s * x)) * np.cos(w * t)
        return ua, ub
    if cond == "II":
        # theta read as 2(b+c) sqrt(k) n s / (sqrt(b^2+c^2) sqrt(m) v) -- see the module docstring.
        th = 2 * (b + c) * math.sqrt(k) * ns / (math.sqrt(b**2 + c**2) * math.sqrt(mass) * v)
        num = -h + h * math.cos(2 * (-b - c + 2 * ns) * PI / s)
        csc, cot = 1 / math.sin(th), math.cos(th) / math.sin(th)
        c12 = -c * num * math.cos(th) / (b * (math.cos(th) ** 2 + math.sin(th) ** 2))
        c22 = -c * num * csc / (b * (1 + cot**2))
        ua = h * np.cos(2 * PI / s * x) + c12 * np.cos(w * t) + c22 * np.sin(w * t)
        ub = (h * np.cos(2 * PI / s * (x - b - c))
              - num * math.cos(th) / (math.cos(th) ** 2 + math.sin(th) ** 2) * np.cos(w * t)
              - num * csc / (1 + cot**2) * np.sin(w * t))
        return ua, ub
    tt = t if clock == "absolute" else t - section_length / v
    ua = h + h * (1 - np.cos(2 * PI / s * x)) * np.cos(w * tt)
    ub = (h * np.cos(2 * PI / s * (x - b - c))
          + b * h / c * (1 - np.cos(2 * PI / s * x)) * np.cos(w * tt))
    return ua, ub


@pytest.mark.parametrize("clock", ["absolute", "phase"])
@pytest.mark.parametrize("cond", ["I", "II", "III"])
def test_module_matches_literal_transcription(cond, clock):
    x = np.linspace(0.0, GENERIC["section_length"] + L, 517)
    r = at(cond, x, GENERIC, condition_iii_clock=clock)
    ua, ub = _printed(cond, x, clock=clock, **GENERIC)
    np.testing.assert_allclose(r.u_front, ua, atol=1e-14)
    np.testing.assert_allclose(r.u_rear, ub, atol=1e-14)


def test_condition_ii_coefficients_equal_printed_eq20():
    c12, c22 = paper_condition_ii_coefficients(**GENERIC)
    p = GENERIC
    th = paper_omega(p["k"], p["mass"], p["b"], p["c"]) * p["section_length"] / p["v"]
    num = -p["h"] + p["h"] * math.cos(2 * (-p["b"] - p["c"] + p["section_length"]) * PI / p["s"])
    printed_c12 = -p["c"] * num * math.cos(th) / (p["b"] * (math.cos(th) ** 2 + math.sin(th) ** 2))
    printed_c22 = (-p["c"] * num * (1 / math.sin(th))
                   / (p["b"] * (1 + (math.cos(th) / math.sin(th)) ** 2)))
    assert c12 == pytest.approx(printed_c12, rel=1e-13)
    assert c22 == pytest.approx(printed_c22, rel=1e-13)
    # Hand set: num = -h + h cos(2 pi 7/4) = -h; theta = pi*16/3 -> cos -1/2, sin -sqrt3/2;
    # C12 = -(c/b) num cos(theta) = -(1/2)(-h)(-1/2) = -h/4, C22 = -(1/2)(-h)(-sqrt3/2) = -sqrt3 h/4.
    c12, c22 = paper_condition_ii_coefficients(**HAND)
    assert c12 == pytest.approx(-H / 4, rel=1e-12)
    assert c22 == pytest.approx(-SQ3 * H / 4, rel=1e-12)


# ------------------------------------------------------------------------------------------
# Derivatives against central differences of the displacement
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("clock", ["absolute", "phase"])
@pytest.mark.parametrize("cond", ["I", "II", "III"])
def test_accelerations_against_central_differences(cond, clock):
    p = GENERIC
    x = np.linspace(0.3, p["section_length"] + L - 0.3, 97)
    # Central-difference truncation error is ~dt^2/6 |d3u/dt3| (first derivative) and
    # ~dt^2/12 |d4u/dt4| (second); round-off ~eps|u|/dt and ~eps|u|/dt^2.  dt = 1e-6 s for the
    # velocity and 1e-4 s for the acceleration keep both far below the tolerances.
    dt_v, dt = 1e-6, 1e-4
    mid = at(cond, x, p, condition_iii_clock=clock)
    plus, minus = (at(cond, x + d * p["v"] * dt, p, condition_iii_clock=clock) for d in (1, -1))
    plus_v, minus_v = (at(cond, x + d * p["v"] * dt_v, p, condition_iii_clock=clock)
                       for d in (1, -1))
    for name_u, name_v, name_a in (("u_front", "vel_front", "acc_front"),
                                   ("u_rear", "vel_rear", "acc_rear")):
        up, um, u0 = getattr(plus, name_u), getattr(minus, name_u), getattr(mid, name_u)
        fd_v = (getattr(plus_v, name_u) - getattr(minus_v, name_u)) / (2 * dt_v)
        np.testing.assert_allclose(getattr(mid, name_v), fd_v, atol=1e-8)
        np.testing.assert_allclose(getattr(mid, name_a), (up - 2 * u0 + um) / dt**2, atol=2e-5)
    for name_d, name_a in (("net_front", "net_acc_front"), ("net_rear", "net_acc_rear")):
        dp, dm, d0 = getattr(plus, name_d), getattr(minus, name_d), getattr(mid, name_d)
        np.testing.assert_allclose(getattr(mid, name_a), (dp - 2 * d0 + dm) / dt**2, atol=2e-5)


def test_net_and_absolute_acceleration_differ_by_road_term():
    # d2u/dt2 - d2delta/dt2 = d2y/dt2 = -h (kappa v)^2 cos(kappa x_wheel) where the wheel is on the
    # wave; zero on the flat.
    p = GENERIC
    kv2 = (2 * PI / p["s"] * p["v"]) ** 2
    x = np.linspace(0.0, p["section_length"] + L, 211)
    r1, r2, r3 = (at(cond, x, p) for cond in ("I", "II", "III"))
    np.testing.assert_allclose(r1.acc_front - r1.net_acc_front, -p["h"] * kv2 * np.cos(2 * PI * x / p["s"]),
                               atol=1e-12)
    np.testing.assert_allclose(r1.acc_rear - r1.net_acc_rear, 0.0, atol=1e-12)
    np.testing.assert_allclose(r2.acc_rear - r2.net_acc_rear,
                               -p["h"] * kv2 * np.cos(2 * PI * (x - L) / p["s"]), atol=1e-12)
    np.testing.assert_allclose(r3.acc_front - r3.net_acc_front, 0.0, atol=1e-12)


# ------------------------------------------------------------------------------------------
# Phase boundaries: what the printed formulas actually give
# ------------------------------------------------------------------------------------------
def test_jump_at_x_equal_L_between_eq16_and_eq21():
    # Eq. (17) claims continuity u_A1 = u_A2, u_B1 = u_B2 at x = b + c.  Hand set at x = 9:
    # t = 3 s, omega t = 3 pi (cos -1, sin 0); kappa x = 9 pi/2 (cos 0, sin 1) -> y_A = 0.
    #   Eq. 16: delta_A1 = h (1 - 0)(-1) = -h,  u_A1 = -h;  u_B1 = h + 2(-h) = -h.
    #   Eq. 21: C12 cos 3pi + C22 sin 3pi = (-h/4)(-1) = h/4 -> u_A2 = h/4; y_B = h cos 0 = h,
    #           u_B2 = h + (b/c) h/4 = 3h/2.
    # So u_A jumps by +5h/4 = 3.75 cm and u_B by +5h/2 = 7.5 cm: the printed forms are NOT continuous.
    r1, r2 = at("I", L), at("II", L)
    assert r1.u_front[0] == pytest.approx(-H, abs=1e-15)
    assert r1.u_rear[0] == pytest.approx(-H, abs=1e-15)
    assert r2.u_front[0] == pytest.approx(H / 4, abs=1e-15)
    assert r2.u_rear[0] == pytest.approx(1.5 * H, abs=1e-15)
    # Velocity jumps too: du_A1/dt = -3pi h/2 + h(3pi/2)(1)(-1) = -3 pi h;
    # du_A2/dt = -3pi h/2 + pi (-C12 sin 3pi + C22 cos 3pi) = -3pi h/2 + sqrt3 pi h/4.
    assert r1.vel_front[0] == pytest.approx(-3 * PI * H, rel=1e-12)
    assert r2.vel_front[0] == pytest.approx(-1.5 * PI * H + SQ3 * PI * H / 4, rel=1e-12)


def test_state_at_section_end_from_eq21_and_eq26():
    # x = Lambda = 16 m: t = 16/3 s = Lambda/v, so omega (t - Lambda/v) = 0;
    # kappa x = 8 pi (cos 1), kappa (x - L) = 7 pi/2 (cos 0, sin -1).
    # Eq. 21: delta_A2 = (c/b) h (1 - cos 7pi/2) cos 0 = h/2 -> u_A2 = h + h/2 = 1.5 h;
    #         u_B2 = y_B + h = 0 + h = h  (the first half of Eq. 18 holds, at x = 2ns);
    #         du_B2/dt = -h kv sin(7pi/2) + 0 = +3 pi h/2 = 0.1414 m/s  (Eq. 18's du_B/dt = 0 does
    #         NOT hold: the coefficients make only the homogeneous part rest).
    r2 = at("II", 16.0)
    assert r2.u_front[0] == pytest.approx(1.5 * H, abs=1e-15)
    assert r2.u_rear[0] == pytest.approx(H, abs=1e-15)
    assert r2.vel_rear[0] == pytest.approx(1.5 * PI * H, rel=1e-12)
    assert r2.vel_rear[0] - (-H * (PI / 2) * 3 * math.sin(3.5 * PI)) == pytest.approx(0.0, abs=1e-15)
    # Eq. 26 at x = 16: C13 = h(1 - cos 8pi) = 0 whatever the clock, so u_A3 = h, du_A3/dt = 0 and
    # delta_A3 = delta_B3 = 0, u_B3 = y_B = h cos(7pi/2) = 0: condition III starts at rest (the
    # spring unloaded), contradicting Eq. (22)'s continuity with Eq. 21 (jumps -h/2 and -h).
    for clock in ("absolute", "phase"):
        r3 = at("III", 16.0, condition_iii_clock=clock)
        assert r3.u_front[0] == pytest.approx(H, abs=1e-15)
        assert r3.vel_front[0] == pytest.approx(0.0, abs=1e-14)
        assert r3.net_front[0] == pytest.approx(0.0, abs=1e-15)
        assert r3.u_rear[0] == pytest.approx(0.0, abs=1e-15)


def test_eq26_does_not_satisfy_eq23_at_its_end():
    # Eq. (23): u_A = h, du_A/dt = 0 at x = 2ns + b + c = 25 m.  kappa x = 25 pi/2 (cos 0, sin 1).
    # Absolute clock: omega t = 25 pi/3 (cos 1/2, sin sqrt3/2): u_A3 = h + h/2 = 1.5 h,
    #   du_A3/dt = h [kv sin(kx) cos(wt) - w sin(wt)] = h pi (3/4 - sqrt3/2) != 0.
    # Phase clock: omega tau = 3 pi (cos -1, sin 0): u_A3 = h - h = 0, du_A3/dt = -3 pi h/2.
    ra = at("III", 25.0, condition_iii_clock="absolute")
    assert ra.u_front[0] == pytest.approx(1.5 * H, abs=1e-15)
    assert ra.vel_front[0] == pytest.approx(H * PI * (0.75 - SQ3 / 2), rel=1e-12)
    rp = at("III", 25.0, condition_iii_clock="phase")
    assert rp.u_front[0] == pytest.approx(0.0, abs=1e-15)
    assert rp.vel_front[0] == pytest.approx(-1.5 * PI * H, rel=1e-12)


# ------------------------------------------------------------------------------------------
# The stitched crossing and the peak table
# ------------------------------------------------------------------------------------------
def test_labels_and_range():
    x = np.array([0.0, 9.0, 9.0 + 1e-9, 16.0, 16.0 + 1e-9, 25.0])
    r = paper_closed_form(x, **HAND)
    assert r.condition.tolist() == ["I", "I", "II", "II", "III", "III"]
    np.testing.assert_allclose(r.t, x / 3.0)
    assert r.omega == pytest.approx(PI)
    # Each sample equals its own condition's formula.
    np.testing.assert_array_equal(r.u_front[[0, 1]], at("I", x[[0, 1]]).u_front)
    np.testing.assert_array_equal(r.u_front[[2, 3]], at("II", x[[2, 3]]).u_front)
    np.testing.assert_array_equal(r.u_front[[4, 5]], at("III", x[[4, 5]]).u_front)
    with pytest.raises(ValueError, match="outside the allowed range"):
        paper_closed_form([25.01], **HAND)
    with pytest.raises(ValueError, match="section_length"):
        paper_closed_form([0.0], **{**HAND, "section_length": 8.0})
    with pytest.raises(ValueError, match="condition_iii_clock"):
        paper_closed_form([0.0], **HAND, condition_iii_clock="relative")
    data = json.loads(json.dumps(r.to_dict()))
    assert data["condition"][-1] == "III" and data["units"]["acc_front"] == "m/s^2"
    with pytest.raises(ValueError):
        r.u_front[0] = 1.0  # read-only


def test_peak_table_hand_values():
    table = paper_peak_table(**HAND)
    # I: delta_A = h(1 - cos(pi x/2)) cos(pi x/3) reaches 2h at x = 6 (cos 3pi = -1, cos 2pi = 1).
    assert table["I"].max_net_front == pytest.approx(2 * H, rel=1e-4)
    assert table["I"].max_net_rear == pytest.approx(4 * H, rel=1e-4)
    # II: delta_A2 = (h/2) cos(pi (t - 16/3)), t in [3, 16/3], peaks at the endpoint x = 16:
    # max |delta_A| = h/2 = 1.5 cm, max |delta_B| = h; max |d2delta_A/dt2| = pi^2 h/2.
    assert table["II"].max_net_front == pytest.approx(H / 2, rel=1e-12)
    assert table["II"].max_net_rear == pytest.approx(H, rel=1e-12)
    assert table["II"].max_net_acc_front == pytest.approx(PI**2 * H / 2, rel=1e-12)
    assert table["II"].max_net_acc_rear == pytest.approx(PI**2 * H, rel=1e-12)
    assert [row.condition for row in table.rows] == ["I", "II", "III"]
    assert "II" in table.format()
    json.dumps(table.to_dict())


def test_condition_ii_peaks_do_not_depend_on_speed():
    # Eq. (21) reduces to delta_A2 = (c/b) h [1 - cos(2 pi (Lambda - L)/s)] cos(omega (t - Lambda/v)):
    # a constant amplitude whose argument is 0 at the phase's end x = Lambda, so the condition-II
    # maxima are that amplitude (and omega^2 times it) at EVERY speed.  The paper's Table 4
    # (2.65 -> 4.20 cm front as v goes 4 -> 8 m/s, rear/front ratio 0.89, "resonance at 8 m/s")
    # therefore cannot have been computed from Eq. (21).
    p = dict(GENERIC)
    amp = (p["c"] / p["b"]) * p["h"] * (1 - math.cos(2 * PI * (p["section_length"] - L) / p["s"]))
    w2 = paper_omega(p["k"], p["mass"], p["b"], p["c"]) ** 2
    for v in (4.0, 6.0, 8.0, 10.0):
        row = paper_peak_table(**{**p, "v": v})["II"]
        assert row.max_net_front == pytest.approx(amp, rel=1e-12)
        assert row.max_net_rear == pytest.approx(2 * amp, rel=1e-12)
        assert row.max_net_acc_front == pytest.approx(w2 * amp, rel=1e-12)
