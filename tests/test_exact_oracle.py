"""Self-checks of the independent exact oracle in tests/exact.py.

The reference here is written once more from the conventions (direct right-hand sides and road
formulas, no augmented state) and integrated by scipy's DOP853 phase by phase.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

try:
    from exact import QUANTITIES, exact_halfcar, exact_paper, exact_peaks, exact_value
except ImportError:  # tests/ made a package
    from tests.exact import QUANTITIES, exact_halfcar, exact_paper, exact_peaks, exact_value

# paper bus: m = 12 t, b = 6 m, c = 3 m; pitch inertia of a 10 m x 3 m box ~ 1.1e5
BUS = dict(m=12000.0, I=1.1e5, b=6.0, c=3.0, k_f=3.0e5, k_r=2.4e5)
DAMP = dict(c_f=2.0e4, c_r=1.6e4)
L = BUS["b"] + BUS["c"]
H = 0.05
TAIL = 12.0
# (s, P): a long section (ell = 12 > L) and a short one (ell = 5 < L: front leaves before rear arrives)
ROADS = [(4.0, 3), (5.0, 1)]
AXLE_QTY = [q for q in QUANTITIES if q.startswith(("front_axle", "rear_axle"))] + ["pitch", "heave"]
N = 301  # samples per phase in the solve_ivp comparisons (oracle accuracy does not depend on it)


def paper_omega(m, b, c, k_f, k_r):
    rho = k_f * b / (k_r * c)
    M = m * (c + b * rho) / (b + c)
    K = k_f * (b + c) / c
    return M, K, rho, math.sqrt(K / M)


def halfcar(**kw):
    p = {**BUS, "c_f": 0.0, "c_r": 0.0, "h": H, "tail": TAIL, "n_per_phase": N}
    p.update(kw)
    return exact_halfcar(**p)


def paper(**kw):
    p = {k: BUS[k] for k in ("m", "b", "c", "k_f", "k_r")}
    p.update(h=H, tail=TAIL, n_per_phase=N)
    p.update(kw)
    return exact_paper(**p)


# ------------------------------------------------------------------------ reference by solve_ivp
def road(h, s, on):
    """y, dy/dx, d2y/dx2 of the road at position x (0 when the wheel is off the section)."""
    w = 2 * math.pi / s

    def f(x):
        if not on:
            return 0.0, 0.0, 0.0
        a = w * x
        return h * (math.cos(a) - 1.0), -h * w * math.sin(a), -h * w * w * math.cos(a)

    return f


def reference(model, p, h, s, ell, v, tail, result):
    """DOP853 phase by phase on the oracle's own sample times; returns {quantity: array}."""
    m, b, c, k_f, k_r = (p[k] for k in ("m", "b", "c", "k_f", "k_r"))
    c_f, c_r, I = p.get("c_f", 0.0), p.get("c_r", 0.0), p.get("I")
    cuts = sorted({0.0, ell, L, ell + L}) + [ell + L + tail]
    M, K, rho, _ = paper_omega(m, b, c, k_f, k_r)
    state = np.zeros(4 if model == "halfcar" else 2)
    out = {q: [] for q in AXLE_QTY}
    x_all = []
    ph = result["phase"]
    starts = [0] + [i for i in range(1, len(ph)) if ph[i] != ph[i - 1]] + [len(ph)]
    runs = [np.arange(a, b) for a, b in zip(starts[:-1], starts[1:])]
    for x0, x1 in zip(cuts[:-1], cuts[1:]):
        if x1 <= x0:
            continue
        xm = 0.5 * (x0 + x1)
        yA = road(h, s, 0.0 < xm < ell)
        yB = road(h, s, 0.0 < xm - L < ell)

        def inputs(t):
            x = v * t
            a, ap, app = yA(x)
            bq, bp, bpp = yB(x - L)
            return a, v * ap, v * v * app, bq, v * bp, v * v * bpp

        if model == "halfcar":
            def rhs(t, X):
                z, th, zd, thd = X
                a, ad, _, bq, bd, _ = inputs(t)
                FA = -k_f * (z + b * th - a) - c_f * (zd + b * thd - ad)
                FB = -k_r * (z - c * th - bq) - c_r * (zd - c * thd - bd)
                return [zd, thd, (FA + FB) / m, (b * FA - c * FB) / I]
        else:
            def rhs(t, X):
                a = inputs(t)[0]
                return [X[1], -K / M * (X[0] - a)]

        # the oracle's samples of this phase: its next run of one phase label, which must span
        # exactly [x0, x1] (a boundary x appears once in each of its two phases)
        idx = runs.pop(0)
        tq = result["t"][idx]
        assert abs(result["x"][idx[0]] - x0) < 1e-12 and abs(result["x"][idx[-1]] - x1) < 1e-9
        sol = solve_ivp(rhs, (x0 / v, x1 / v), state, method="DOP853", rtol=1e-12, atol=1e-14,
                        dense_output=True)
        assert sol.success
        Y = sol.sol(tq)
        Y[:, 0] = state
        Y[:, -1] = sol.y[:, -1]
        state = sol.y[:, -1].copy()
        for k, t in enumerate(tq):
            a, ad, add, bq, bd, bdd = inputs(t)
            X = Y[:, k]
            if model == "halfcar":
                z, th, zd, thd = X
                _, _, zdd, thdd = rhs(t, X)
                vals = dict(fd=z + b * th, fv=zd + b * thd, fa=zdd + b * thdd,
                            rd=z - c * th, rv=zd - c * thd, ra=zdd - c * thdd, th=th)
            else:
                uA, uAd = X
                uAdd = rhs(t, X)[1]
                uB = rho * (uA - a) + bq
                vals = dict(fd=uA, fv=uAd, fa=uAdd, rd=uB, rv=rho * (uAd - ad) + bd,
                            ra=rho * (uAdd - add) + bdd, th=(uA - uB) / L)
            out["front_axle_displacement"].append(vals["fd"])
            out["front_axle_velocity"].append(vals["fv"])
            out["front_axle_acceleration"].append(vals["fa"])
            out["front_axle_deflection"].append(vals["fd"] - a)
            out["rear_axle_displacement"].append(vals["rd"])
            out["rear_axle_velocity"].append(vals["rv"])
            out["rear_axle_acceleration"].append(vals["ra"])
            out["rear_axle_deflection"].append(vals["rd"] - bq)
            out["pitch"].append(vals["th"])
            out["heave"].append((c * vals["fd"] + b * vals["rd"]) / L)
        x_all.append(result["x"][idx])
    assert not runs
    return {q: np.array(vs) for q, vs in out.items()}, np.concatenate(x_all)


V_RES = paper_omega(**{k: BUS[k] for k in ("m", "b", "c", "k_f", "k_r")})[3] * 4.0 / (2 * math.pi)

CASES = [
    ("halfcar", "damped", s, P, v) for (s, P) in ROADS for v in (4.0, 11.0, 25.0)
] + [
    ("halfcar", "undamped", s, P, v) for (s, P) in ROADS for v in (4.0, 11.0)
] + [
    ("paper", "undamped", s, P, v) for (s, P) in ROADS for v in (V_RES, 11.0, 25.0)  # V_RES: s=4 resonance
]


@pytest.mark.parametrize("model,damping,s,P,v", CASES)
def test_against_solve_ivp(model, damping, s, P, v):
    ell = P * s
    if model == "halfcar":
        p = {**BUS, **(DAMP if damping == "damped" else {"c_f": 0.0, "c_r": 0.0})}
        r = halfcar(s=s, section_length=ell, v=v, c_f=p["c_f"], c_r=p["c_r"])
    else:
        p = dict(BUS)
        r = paper(s=s, section_length=ell, v=v)
    ref, xref = reference(model, p, H, s, ell, v, TAIL, r)
    # the reference visited every oracle sample exactly once, phase by phase
    assert len(xref) == len(r["x"]) and np.array_equal(xref, r["x"])
    for q in AXLE_QTY:
        peak = np.abs(r[q]).max()
        assert peak > 0
        err = np.abs(r[q] - ref[q]).max() / peak
        assert err < 3e-10, (q, err)  # the README: the oracle agrees with DOP853 to 3e-11


# ---------------------------------------------------------------------------- phases and layout
def test_phase_labels_and_boundaries():
    r = halfcar(s=4.0, section_length=12.0, v=10.0)
    labels = [r["phase"][0]] + [b for a, b in zip(r["phase"][:-1], r["phase"][1:]) if a != b]
    assert labels == ["I", "II", "III", "tail"]
    r = halfcar(s=5.0, section_length=5.0, v=10.0)
    labels = [r["phase"][0]] + [b for a, b in zip(r["phase"][:-1], r["phase"][1:]) if a != b]
    assert labels == ["I", "between", "III", "tail"]
    assert len(r["x"]) == 4 * N
    # ell == L: no zero-length phase; tail = 0: no tail
    r9 = halfcar(s=3.0, section_length=L, v=10.0, tail=0.0)
    assert list(dict.fromkeys(r9["phase"])) == ["I", "III"] and len(r9["x"]) == 2 * N
    for xb in (5.0, 9.0, 14.0):  # every boundary twice, once per phase, same state both times
        (i, j), = [np.nonzero(np.abs(r["x"] - xb) < 1e-12)[0]]
        assert r["phase"][i] != r["phase"][j]
        for q in ("front_axle_displacement", "front_axle_velocity", "pitch"):  # carried states
            assert r[q][i] == r[q][j]
        for q in ("front_axle_deflection", "rear_axle_deflection", "road_front", "road_rear"):
            # the road state is restarted from its formula: equal up to rounding
            assert abs(r[q][i] - r[q][j]) <= 1e-14 * np.abs(r[q]).max()
    # road heights: the section formula under each wheel
    y = lambda x: np.where((x >= 0) & (x <= 5.0), H * (np.cos(2 * np.pi * x / 5.0) - 1), 0.0)
    assert np.allclose(r["road_front"], y(r["x"]), rtol=0, atol=1e-15)
    assert np.allclose(r["road_rear"], y(r["x"] - L), rtol=0, atol=1e-15)
    assert np.allclose(r["t"], r["x"] / 10.0, rtol=1e-15)


def test_propagation_methods_agree():
    kw = dict(s=4.0, section_length=12.0, v=9.0, n_per_phase=2001)
    a, d, st = (halfcar(method=mth, **kw) for mth in ("two-level", "direct", "step"))
    for q in AXLE_QTY:
        peak = np.abs(d[q]).max()
        assert np.abs(a[q] - d[q]).max() / peak < 1e-12
        assert np.abs(st[q] - d[q]).max() / peak < 1e-10


# ------------------------------------------------------------------------------------ energy
@pytest.mark.parametrize("s,P,v", [(4.0, 3, 7.0), (5.0, 1, 12.0), (4.0, 3, 23.0)])
def test_undamped_energy_constant_when_flat(s, P, v):
    m, I, b, c, k_f, k_r = (BUS[k] for k in ("m", "I", "b", "c", "k_f", "k_r"))
    r = halfcar(s=s, section_length=P * s, v=v, tail=40.0, n_per_phase=1001)
    vA, vB = r["front_axle_velocity"], r["rear_axle_velocity"]
    zd, thd = (c * vA + b * vB) / L, (vA - vB) / L
    E = 0.5 * m * zd**2 + 0.5 * I * thd**2 + 0.5 * k_f * r["front_axle_deflection"] ** 2 \
        + 0.5 * k_r * r["rear_axle_deflection"] ** 2
    M, K, _, _ = paper_omega(m, b, c, k_f, k_r)
    rp = paper(s=s, section_length=P * s, v=v, tail=40.0, n_per_phase=1001)
    Ep = 0.5 * M * rp["front_axle_velocity"] ** 2 + 0.5 * K * rp["front_axle_deflection"] ** 2
    flat = {"tail", "between"}
    for res, e in ((r, E), (rp, Ep)):
        for lab in flat & set(res["phase"]):
            seg = e[res["phase"] == lab]
            assert seg.max() > 0
            assert (seg.max() - seg.min()) / seg.max() < 1e-10, (lab, (seg.max() - seg.min()) / seg.max())
    # and it is not constant while a wheel is on the section (the check can fail)
    seg = E[r["phase"] == "I"]
    assert (seg.max() - seg.min()) / seg.max() > 1e-3


# -------------------------------------------------------------------------------- linearity, zero
@pytest.mark.parametrize("model", ["halfcar", "paper"])
def test_linear_in_h_and_zero(model):
    f = (lambda **k: halfcar(**DAMP, **k)) if model == "halfcar" else paper
    kw = dict(s=5.0, section_length=5.0, v=13.0)
    r1, r3, rm, r0 = f(h=0.02, **kw), f(h=0.06, **kw), f(h=-0.02, **kw), f(h=0.0, **kw)
    for q in QUANTITIES:
        peak = np.abs(r1[q]).max()
        assert peak > 0
        assert np.abs(r3[q] - 3 * r1[q]).max() / peak < 1e-12, q
        assert np.abs(rm[q] + r1[q]).max() / peak < 1e-14, q
        assert np.all(r0[q] == 0.0), q
    p0 = exact_peaks(r0)
    assert all(v == 0.0 for v in p0.values())


# ----------------------------------------------------------------------- paper natural frequency
def test_paper_natural_frequency_equal_springs():
    m, b, c, k = BUS["m"], BUS["b"], BUS["c"], 2.7e5
    omega = L / math.sqrt(b * b + c * c) * math.sqrt(k / m)
    assert math.isclose(paper_omega(m, b, c, k, k)[3], omega, rel_tol=1e-15)
    r = paper(k_f=k, k_r=k, s=4.0, section_length=12.0, v=8.0, tail=60.0)
    tail = np.nonzero(r["phase"] == "tail")[0]
    seg = len(r["_segments"]) - 1
    x, u = r["t"][tail], r["front_axle_displacement"][tail]
    ups = np.nonzero((u[:-1] < 0) & (u[1:] >= 0))[0]
    assert len(ups) >= 3
    f = lambda t: exact_value(r, "front_axle_displacement", t, seg)
    roots = [brentq(f, x[i], x[i + 1], xtol=1e-15, rtol=1e-15) for i in ups]
    periods = np.diff(roots)
    assert np.all(np.abs(periods - 2 * math.pi / omega) / (2 * math.pi / omega) < 1e-10), periods
    # with unequal springs the same formula is wrong (the test would notice a mix-up of k_f, k_r)
    w_uneq = paper_omega(m, b, c, 3e5, 2e5)[3]
    assert abs(w_uneq - L / math.sqrt(b * b + c * c) * math.sqrt(3e5 / m)) / w_uneq > 1e-3


# -------------------------------------------------------------------------------------- peaks
@pytest.mark.parametrize("model", ["halfcar", "paper"])
def test_peaks_are_continuous_maxima(model):
    kw = dict(s=4.0, section_length=12.0, v=17.0)
    mk = (lambda **k: halfcar(**DAMP, **kw, **k)) if model == "halfcar" else (lambda **k: paper(**kw, **k))
    fine, coarse = mk(n_per_phase=2001), mk(n_per_phase=157)
    for window in (None, "I", "II", ["III", "tail"], (3.0, 15.5)):
        pf = exact_peaks(fine, window, with_location=True)
        pc = exact_peaks(coarse, window)
        for q in QUANTITIES:
            val, t, x = pf[q]
            # independent of where the samples are
            assert abs(pc[q] - val) <= 1e-12 * val, (window, q, pc[q], val)
            # at least the sampled max of the window
            if window is None:
                sel = np.ones(len(fine["x"]), bool)
            elif isinstance(window, tuple):
                sel = (fine["x"] >= window[0]) & (fine["x"] <= window[1])
            else:
                sel = np.isin(fine["phase"], [window] if isinstance(window, str) else window)
            assert val >= np.abs(fine[q][sel]).max() * (1 - 1e-15)
            assert math.isclose(x, t * 17.0, rel_tol=1e-14)
    # the refinement matters: somewhere the coarse sampled max is visibly below the peak
    pc = exact_peaks(coarse)
    assert any(pc[q] - np.abs(coarse[q]).max() > 1e-6 * pc[q] for q in QUANTITIES)
    # acceleration peak of the front axle in phase I: a local maximum of the exact solution
    val, t, _ = exact_peaks(fine, "I", with_location=True)["front_axle_acceleration"]
    seg = 0
    t0, t1 = fine["_segments"][0]["t0"], fine["_segments"][0]["t1"]
    for dt in (1e-4, 1e-6):
        for tt in (t - dt, t + dt):
            if t0 <= tt <= t1:
                assert abs(exact_value(fine, "front_axle_acceleration", tt, seg)) <= val


def test_bad_window_is_loud():
    r = paper(s=4.0, section_length=12.0, v=10.0)
    with pytest.raises(ValueError, match="between"):
        exact_peaks(r, "between")
