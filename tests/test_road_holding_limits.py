"""The road-holding keys of ``[optimize]`` in ``max-speed-limit`` and in the post-optimal
sensitivity (issue 12, part 2).

* ``max-speed-limit`` (:mod:`busopt.optimize.limit_search`): the tyre rows are imposed at the
  verified limit ``L(d)``; the search's linear model of them, ``value + (dF/dd + dF/dv dL/dd) s``,
  against central differences of the refined tyre load at the limit re-located to 1e-7 m/s; the
  road-friendly rows against the directive's formulas written again; an active
  ``dynamic_tyre_load_max`` lowers the maximum speed limit and binds at the result, checked by a
  fresh ``simulate`` at the reported design and limit and by ``busopt speed-limit``'s search.
* post-optimal sensitivity: the derivatives of the optimum with an active tyre row against
  central differences of re-solved optima.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from busopt.bus import Bus
from busopt.comfort import ComfortCriterion
from busopt.optimize import OptimizeInputs, OptimizeSettings, Run, optimize
from busopt.road import Hump, Route
from busopt.simulate import SolverOptions, simulate
from busopt.speed_limit import speed_limits
from busopt.speed_limit_settings import SpeedLimitSettings

CITY = Bus.city_bus_12m()
OPTIONS = SolverOptions(sample_spacing=0.1, min_samples=21)
SEATS = (-2.7, 3.0, 9.3)
HUMP = Route.single(Hump(0.05, 3.7), "hump 50 mm")
LIMITS = SpeedLimitSettings(v_min=1.0, v_max=12.0, scan_step=0.5)
#: peak |a| <= 1.5 m/s^2 over the 50 mm hump: the city bus's limit is ~4 m/s, where its tyres
#: see 12-14 % dynamic load.
CRITERION = ComfortCriterion("peak", 1.5)


def _inputs(options=OPTIONS):
    return OptimizeInputs(bus=CITY, routes=(HUMP,), speeds=(8.0,), seats=SEATS, model="halfcar4", tail=5.0,
                          options=options, criterion=CRITERION)


def _limit_settings(**keys):
    return OptimizeSettings(objective="max-speed-limit", scan_points=3, starts=1, speed_limit=LIMITS, **keys)


def _directive(bus, axle: int) -> tuple[float, float]:
    """The directive's F^2 [rad^2/s^2] and damping ratio, written again (tests/test_optimize_tyres.py)."""
    M = bus.mass * (bus.cg_to_rear_axle if axle == 0 else bus.cg_to_front_axle) / bus.wheelbase
    k, c, kt = ((bus.k_front, bus.c_front, bus.tyre_stiffness_front) if axle == 0
                else (bus.k_rear, bus.c_rear, bus.tyre_stiffness_rear))
    K, C = k * kt / (k + kt), c * (kt / (k + kt)) ** 2
    return K / M - C**2 / (4 * M**2), C / (2 * math.sqrt(K * M))


def _fraction_at(bus, speed) -> float:
    """max over the axles of a fresh simulate's peak |F - F0| / F0 at ``speed`` [m/s]."""
    res = simulate(bus, HUMP, speed, model="halfcar4", tail=5.0, options=OPTIONS)
    summary = res.summary()
    return max(summary[axle]["all"]["peak_dynamic_tyre_load"] / res.tyres[axle].static_load
               for axle in ("front_axle", "rear_axle"))


def test_a_design_breaking_the_tyre_bound_at_its_limit_is_penalised_by_simulates_tyre_load():
    # The search's violation of a design is the worst row over its bound, less 1, at the design's
    # verified limit: against the dynamic tyre load of a fresh simulate at that limit.
    settings = _limit_settings(dynamic_tyre_load_max=0.05)
    search = Run(_inputs(), settings, lambda m: None).limit_search
    assert search.at_limit == {"travel": settings.travel_max, "tyre-load": 0.05}
    free = np.array([300e3, 500e3])
    point = search.evaluate(free)
    limit = point.limits[0]
    bus = CITY.replace(k_front=free[0], k_rear=free[1])
    assert limit == pytest.approx(speed_limits(bus, (HUMP,), search.sl, model="halfcar4", tail=5.0, options=OPTIONS,
                                               criterion=CRITERION, seats=SEATS).roads[0].recommended_limit, abs=1e-9)
    assert point.violation == pytest.approx(_fraction_at(bus, limit) / 0.05 - 1, rel=1e-5)
    assert point.merit == pytest.approx(limit - 20.0 * point.violation, rel=1e-12)


@pytest.mark.slow  # ~60 s on the shared machine: five speed-limit searches located to 1e-7 m/s
def test_the_search_models_the_tyre_rows_along_the_verified_limit():
    settings = _limit_settings(dynamic_tyre_load_max=0.3, no_lift_off=True, road_friendly=True)
    search = Run(_inputs(), settings, lambda m: None).limit_search
    search.sl = dataclasses.replace(search.sl, tolerance=1e-7)
    free = np.array([300e3, 500e3])
    point = search.evaluate(free)
    (road,) = search.model(point)["roads"]
    assert point.per_road[0]["limited_by"] == "comfort"
    assert set(road["at_limit"]) == {"travel", "tyre-load", "lift-off"}
    fd = {kind: np.zeros(2) for kind in road["at_limit"]}
    for i in range(2):
        step = np.zeros(2)
        step[i] = 2e-3 * free[i]
        ends = []
        for sign in (1, -1):
            moved = search.evaluate(free + sign * step)
            ends.append(search.peaks(0, moved.design[None, :], np.array([moved.limits[0]]))[1])
        for kind in fd:
            fd[kind][i] = (ends[0][kind][0] - ends[1][kind][0]) / (2 * step[i])
    # Measured: travel and tyre load within 1e-4 of the differences. Not the unloading: at this
    # design its maximum is where two of its local maxima trade places (its slope in k_front is
    # -0.00386 by 1e-4 steps, -0.00376 by 1e-3 steps, per unit relative change): a kink of the row
    # itself, which the search's model sees from one side (0.6 % off), not an error of the model.
    for kind in ("travel", "tyre-load"):
        value, grad, rate = road["at_limit"][kind]
        total = (grad + rate * road["dlimit"]) * free  # per unit relative change of each stiffness
        assert np.max(np.abs(total - fd[kind] * free)) < 1e-3 * np.max(np.abs(fd[kind] * free)), (kind, total, fd[kind])
    # The road-friendly rows: F^2 / F^2_max and the damping ratio over 0.2, from the formulas again.
    upper, lower = search._road_friendly(free)
    bus = CITY.replace(k_front=free[0], k_rear=free[1])
    for axle in range(2):
        f2, zeta = _directive(bus, axle)
        assert upper[axle] == pytest.approx(f2 / (2 * math.pi * 2.0) ** 2, rel=1e-12)
        assert lower[axle] == pytest.approx(zeta / 0.2, rel=1e-12)


@pytest.mark.slow  # ~50 s: two max-speed-limit searches
def test_an_active_dynamic_tyre_load_bound_lowers_the_maximum_speed_limit_and_binds():
    def run(**keys):
        return optimize(CITY, (HUMP,), (8.0,), _limit_settings(**keys), model="halfcar4", tail=5.0, options=OPTIONS,
                        criterion=CRITERION, seats=SEATS).to_dict()

    free = run()
    assert free["success"], free["message"]
    bus = CITY.replace(k_front=free["k_front"], k_rear=free["k_rear"])
    worst = _fraction_at(bus, free["objective"])  # measured 0.135 at 3.949 m/s
    bound = 0.9 * worst
    result = run(dynamic_tyre_load_max=bound)
    assert result["success"], result["message"]
    assert result["objective"] < free["objective"] - 0.1, (result["objective"], free["objective"])  # measured 2.744
    designed = CITY.replace(k_front=result["k_front"], k_rear=result["k_rear"])
    # The reported limit is busopt speed-limit's at the reported design; its tyre load binds there.
    assert result["objective"] == pytest.approx(speed_limits(designed, (HUMP,), LIMITS, model="halfcar4", tail=5.0,
                                                             options=OPTIONS, criterion=CRITERION, seats=SEATS)
                                                .roads[0].recommended_limit, abs=1e-3)
    fraction = _fraction_at(designed, result["objective"])
    tol = _limit_settings().constraint_tolerance
    assert bound * (1 - 2e-3) <= fraction <= bound * (1 + tol), (fraction, bound)
    rows = [c for c in result["constraints"] if c["kind"] == "tyre-load"]
    assert len(rows) == 2 and any(c["active"] for c in rows) and all(c["satisfied"] for c in rows), rows


# -- post-optimal sensitivity -------------------------------------------------------------------------


def test_post_optimal_rows_are_the_nlps_tyre_rows_and_the_directives_limits():
    """The parametric rows at the nominal parameters: the tyre load and the unloading equal the
    problem's own series at the selected samples, the road-friendly rows the directive's formulas
    written again (F^2 / F^2_max - 1 <= 0, 1 - zeta / 0.2 <= 0)."""
    import casadi as ca

    from busopt.optimize.post_optimal import PostOptimal

    # A lightly damped bus over a 75 mm hump at 11 m/s: its front wheel nearly leaves the road, so
    # the unloading rows are selected (within CANDIDATE_FRACTION of their bound).
    light = CITY.replace(c_front=1000.0, c_rear=5000.0)
    design = np.array([3e5, 4e5, light.c_front, light.c_rear])
    settings = OptimizeSettings(dynamic_tyre_load_max=0.1, no_lift_off=True, road_friendly=True)
    inputs = dataclasses.replace(_inputs(), bus=light, routes=(Route.single(Hump(0.075, 3.7)),), speeds=(11.0,))
    po = PostOptimal(inputs, settings, design)
    assert "dynamic_tyre_load_max" in po.names
    x = np.r_[design[:2], po.top] / po.solver.scales
    sims = po.p.simulate_designs(design[None, :], accuracy="nlp")
    kinds = set()
    for k, (value, _, _) in po.signals.items():
        kinds.add(po.p.series[k].kind)
        got = np.asarray(ca.Function("row", [po.X, po.P], [value])(x, po.values)).ravel()
        np.testing.assert_allclose(got, po.p.series_values(sims, k, refined=False)[0][0], rtol=0, atol=1e-9)
    assert {"tyre-load", "lift-off"} <= kinds, kinds
    c = np.asarray(po.function(x, po.values)).ravel()
    bus = light.replace(k_front=design[0], k_rear=design[1])
    for i, row in enumerate(po.rows):
        if row["kind"] in ("rf-frequency", "rf-damping"):
            f2, zeta = _directive(bus, row["index"])
            want = f2 / (2 * math.pi * 2.0) ** 2 - 1 if row["kind"] == "rf-frequency" else 1 - zeta / 0.2
            assert c[i] == pytest.approx(want, rel=1e-12, abs=1e-14), po.label(i)
    assert sum(row["kind"].startswith("rf-") for row in po.rows) == 4


@pytest.mark.slow  # 183 s idle (~30 min on the loaded shared machine): 16 re-solves, Newton refined
def test_post_optimal_derivatives_with_an_active_tyre_bound_match_re_solved_optima():
    """Free damping over the 50 mm hump at 8 m/s with ``dynamic_tyre_load_max = 0.4``: the front
    tyre row is active at the optimum (multiplier 1.72); every derivative against central
    differences of the refined optimum (IPOPT re-solve and Newton on the refined KKT equations).
    Measured (run piecewise on the loaded machine): mass 1.4e-4, pitch inertia 6e-5, CG 1e-5,
    speed 5e-4 (at 1e-6 steps), dynamic_tyre_load_max 2e-5, sag_max 1e-3 relative (7e-5 as an
    elasticity); travel_max inactive (0 and 0), sag_min inactive (noise, elasticity 7e-5)."""
    from busopt.optimize.post_optimal import PostOptimal
    from busopt.optimize.problem import DESIGN

    inputs = dataclasses.replace(_inputs(), criterion=ComfortCriterion("peak", 0.5))
    settings = OptimizeSettings(free_damping=True, scan_points=5, scan_points_damping=2, starts=1,
                                dynamic_tyre_load_max=0.4, tol=1e-10)
    result = optimize(inputs.bus, inputs.routes, inputs.speeds, settings, model="halfcar4", tail=5.0,
                      options=OPTIONS, criterion=inputs.criterion, seats=SEATS)
    assert result.success, result.message
    po = PostOptimal(inputs, settings, [getattr(result, n) for n in DESIGN])
    out = po.sensitivities()
    active = [a["name"] for a in out.to_dict()["active"]]
    assert any(name.startswith("dynamic tyre load") for name in active), active
    x0 = po.solve()["x"]

    def outputs(values):
        opt = po.optimum_at(values, x0)
        assert opt["sol"]["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        # On halfcar4 the Newton (chord) steps of the refined KKT point stall at a residual of
        # 2e-9 to 2.4e-8 (measured), above the 1e-10 they ask for: the crossing's noise with
        # bounded steps. A residual r moves the optimum by ~r, the differences by ~r / h: below
        # 1e-7 that stays under the 1e-3 asked of them at h = 1e-4 p.
        residuals = [float(w.split("residual ")[1].rstrip(")")) for w in opt["warnings"]
                     if "refined KKT point did not converge" in w]
        assert len(residuals) == len(opt["warnings"]) and all(r < 1e-7 for r in residuals), opt["warnings"]
        kf, kr, cf, cr, gamma = opt["physical"]
        return np.array([kf, kr, cf, cr, kr / kf, gamma])

    y0 = outputs(po.values)
    assert list(out.outputs) == ["k_front", "k_rear", "c_front", "c_rear", "ratio", "objective"]
    # Two refined optima from two starts (sensitivities' own and x0): each Newton stalls at its
    # residual (above: < 1e-7, measured 2e-9..2.4e-8), so they agree to ~that, not to 1e-9 (measured
    # 7.6e-9 in k_front, 1.7e-8 in c_front; the assertion read 1e-9 and failed on every whole run).
    assert np.allclose([out.optimum[o] for o in out.outputs], y0, rtol=1e-7)
    for j, name in enumerate(out.parameters):
        # The speed's active set holds only within ~1e-4 of it: at +-1e-4 the re-solves land on
        # another one (differences ~1e8 against a derivative of -1.1e5 N/m per m/s); at +-1e-6
        # they agree within 5e-4 (measured, as the other parameters' within 1e-3 at 1e-4).
        h = (1e-6 if name.startswith("speed@") else 1e-4) * abs(po.values[j])
        up, down = po.values.copy(), po.values.copy()
        up[j] += h
        down[j] -= h
        fd = (outputs(up) - outputs(down)) / (2 * h)
        d = out.derivatives[:, j]
        # A parameter with no effect (sag_min, inactive) shows the re-solves' noise: a KKT residual
        # of ~1e-8 over h = 1e-4 p, an elasticity of ~1e-4 (measured 7e-5).
        floor = 3e-4 * np.abs(y0) / abs(po.values[j])
        assert np.all(np.abs(d - fd) <= 1e-3 * np.abs(d) + floor), (name, d, fd)
