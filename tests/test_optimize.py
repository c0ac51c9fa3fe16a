"""The NLP layer: gradients, optimum against a brute-force grid, prices, loud failures, settings, outputs."""

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import nlp_jacobian_errors, run_benchmark_quick

from busopt.bus import Bus, ParameterError
from busopt.comfort import ComfortCriterion
from busopt.config import DEFAULT_COMPARISONS
from busopt.optimize import (
    LoadCase,
    OptimizeSettings,
    OptimizeInputs,
    Run,
    frequencies,
    optimize,
    sags,
)
from busopt.commands.optimize import write_optimize_outputs
from busopt.road import CosineSection, Route
from busopt.simulate import SolverOptions, simulate
from busopt.speed_limit import SpeedLimitSettings, speed_limits

OPTIONS = SolverOptions(sample_spacing=0.1, min_samples=21)
SECTION = Route.single(CosineSection(0.03, 10.6, 2), "paper section")
CITY = Bus.city_bus_12m()
PAPER = Bus.yutong_zk6105()
CITY_SEATS = (-2.7, 3.0, 9.3)


def _cfg(bus=CITY, speeds=(6.0,), seats=CITY_SEATS, limit=0.5, routes=(SECTION,)):
    return OptimizeInputs(bus=bus, routes=routes, speeds=speeds, seats=seats, tail=5.0, options=OPTIONS,
                          criterion=ComfortCriterion("peak", limit))


def _optimize(cfg, settings, comparisons=()):
    """The ``result.json`` content of :func:`optimize` on ``cfg`` (OptimizeInputs or RunConfig)."""
    return optimize(cfg.bus, cfg.routes, cfg.speeds, settings, model=cfg.model, tail=cfg.tail, options=cfg.options,
                    criterion=cfg.criterion, seats=cfg.seats, comparisons=comparisons).to_dict()


def _limit(bus, settings):
    """The recommended limit [m/s] of ``bus`` on the section at peak |a| <= 0.5 m/s^2."""
    result = speed_limits(bus, (SECTION,), settings, tail=5.0, options=OPTIONS, criterion=ComfortCriterion("peak", 0.5),
                          seats=CITY_SEATS)
    return result.roads[0].recommended_limit


def _fresh_peak(bus, design, speeds, seat):
    bus = bus.replace(k_front=design["k_front"], k_rear=design["k_rear"], c_front=design["c_front"], c_rear=design["c_rear"])
    return max(simulate(bus, SECTION, v, seats=(seat,), tail=5.0, options=OPTIONS).peak(f"seat@{seat}", "acceleration")
               for v in speeds)


# -- gradients -----------------------------------------------------------------------------------


def test_constraint_jacobian_against_central_differences_stiffness_and_damping():
    # Five directions at once (4 design variables + gamma): casadi#4383 appears with three or more.
    settings = OptimizeSettings(free_damping=True, comfort_constraint=True, frequency_bounds=(0.5, 3.0))
    errors, kinds, n = nlp_jacobian_errors(settings, _cfg(speeds=(4.0, 7.0), limit=2.0))
    assert n == 5
    assert {"objective", "comfort", "travel", "sag", "frequency"} <= set(kinds)
    assert max(errors) < 1e-5, errors


def test_constraint_jacobian_against_central_differences_iso_weighted_rms():
    # The weighted crossing carries running integrals as states whose right-hand side does not
    # depend on them: the casadi#4383 pattern, here with five directions.
    cfg = dataclasses.replace(_cfg(speeds=(5.0,)), criterion=ComfortCriterion("weighted_rms", 0.3))
    settings = OptimizeSettings(objective="comfort", free_damping=True, comfort_constraint=True)
    errors, kinds, n = nlp_jacobian_errors(settings, cfg)
    assert n == 5 and "objective" in kinds
    assert max(errors) < 1e-5, errors


def test_static_constraints_formulas():
    vec = [12000.0, 127000.0, 6.0, 3.0, 150e3, 150e3, 0.0, 0.0]
    front, rear = sags(vec)
    assert front == pytest.approx(4000 * 9.81 / 150e3, rel=1e-14) and rear == pytest.approx(8000 * 9.81 / 150e3, rel=1e-14)
    # the paper model's single mode is its Eq. 12 for equal springs (its own vector, packed by
    # name: mass, b, c, k_front, k_rear; no pitch inertia, no dampers)
    f = frequencies("paper", [12000.0, 6.0, 3.0, 150e3, 150e3])
    assert f[0] == f[1] == pytest.approx(9 / math.sqrt(36 + 9) * math.sqrt(150e3 / 12000) / (2 * math.pi))
    # halfcar modes: eigenvalues of M^-1 K
    K = np.array([[300e3, 150e3 * 6 - 150e3 * 3], [150e3 * 6 - 150e3 * 3, 150e3 * 36 + 150e3 * 9]])
    lam = np.sort(np.linalg.eigvals(np.diag([1 / 12000, 1 / 127000]) @ K).real)
    assert frequencies("halfcar", vec) == pytest.approx(np.sqrt(lam) / (2 * math.pi), rel=1e-12)


# -- optimum ---------------------------------------------------------------------------------------


def test_optimum_no_worse_than_a_fine_grid_and_equal_to_a_fresh_simulation():
    cfg = _cfg(speeds=(6.0,))
    result = _optimize(cfg, OptimizeSettings(scan_points=7, starts=2))
    assert result["success"], result["message"]
    # brute force by fresh simulations (not through Problem.assess, which the optimiser uses): the
    # default box, sag 0.05-0.25 m (m_axle g / k) and travel 0.08 m at both axles
    L, g = CITY.wheelbase, 9.81
    grid_best = math.inf
    for kf in np.linspace(5e4, 2e6, 25):
        for kr in np.linspace(5e4, 2e6, 25):
            sag_f, sag_r = CITY.mass * CITY.cg_to_rear_axle / L * g / kf, CITY.mass * CITY.cg_to_front_axle / L * g / kr
            if not (0.05 <= sag_f <= 0.25 and 0.05 <= sag_r <= 0.25):
                continue
            res = simulate(CITY.replace(k_front=kf, k_rear=kr), SECTION, 6.0, seats=(9.3,), tail=5.0, options=OPTIONS)
            if max(res.peak(a, "deflection") for a in ("front_axle", "rear_axle")) > 0.08 * (1 + 1e-3):
                continue
            grid_best = min(grid_best, res.peak("seat@9.3", "acceleration"))
    assert math.isfinite(grid_best)
    assert result["objective"] <= grid_best * (1 + 1e-6), (result["objective"], grid_best)
    fresh = _fresh_peak(CITY, result, (6.0,), 9.3)
    assert result["objective"] == pytest.approx(fresh, rel=1e-9)
    assert result["ratio"] == pytest.approx(result["k_rear"] / result["k_front"])
    assert result["start_won"].startswith("scan")


def test_iso_weighted_rms_objective_equals_the_weighted_simulation():
    from busopt.comfort import comfort_metrics

    cfg = dataclasses.replace(_cfg(speeds=(6.0,)), criterion=ComfortCriterion("weighted_rms", 0.3))
    result = _optimize(cfg, OptimizeSettings(objective="comfort", scan_points=5, starts=2))
    assert result["success"], result["message"]
    assert result["objective_unit"] == "m/s^2" and "a_w at the worst seat" in result["objective_text"]
    bus = CITY.replace(k_front=result["k_front"], k_rear=result["k_rear"])
    res = simulate(bus, SECTION, 6.0, seats=CITY_SEATS, tail=5.0, options=OPTIONS, comfort=True)
    aw = {x: comfort_metrics(res, f"seat@{x}")["weighted_rms"] for x in CITY_SEATS}
    # a_w is convex in the seat position: the worst seat is an end seat, as the NLP assumes
    assert max(aw.values()) == max(aw[CITY_SEATS[0]], aw[CITY_SEATS[-1]]) > aw[3.0]
    assert result["objective"] == pytest.approx(max(aw.values()), rel=1e-6)


def test_parallel_starts_and_abandoned_starts_leave_the_winner_unchanged(monkeypatch):
    # The paper's undamped bus has a rough landscape: of 4 starts some are abandoned.
    import busopt.optimize.run as run_module

    cfg = _cfg(bus=PAPER, seats=(0.0, 4.5, 9.0))
    settings = OptimizeSettings(scan_points=9, starts=4)
    fast = _optimize(cfg, settings)
    monkeypatch.setattr(run_module, "THREADS", 1)
    monkeypatch.setattr(run_module, "ABANDON_MARGIN", math.inf)
    serial = _optimize(cfg, settings)
    assert fast["success"] and serial["success"]
    assert any(s["abandoned"] for s in fast["starts"]) and not any(s["abandoned"] for s in serial["starts"])
    for start in fast["starts"]:
        if start["abandoned"]:
            assert not start["converged"] and "above a finished start's" in start["abandoned"]
    assert fast["start_won"] == serial["start_won"]
    for key in ("objective", "k_front", "k_rear"):
        assert fast[key] == pytest.approx(serial[key], rel=1e-12)
    assert fast["iterations_all_starts"] < serial["iterations_all_starts"]


def test_a_start_is_abandoned_only_when_feasible_clearly_behind_and_converging_or_stalled():
    from busopt.optimize.run import ABANDON_GAP, ABANDON_MARGIN, ABANDON_WINDOW

    run = Run(_cfg(), OptimizeSettings(), lambda m: None)
    behind = 1.0 * (1 + ABANDON_MARGIN) * 1.01
    small, large = 0.5 * ABANDON_GAP, 10.0
    assert not run.losing(1, behind, True, small, [])  # no start has finished yet
    run.best_finished = 1.0
    assert run.losing(1, behind, True, small, [])  # converging to a worse point
    assert not run.losing(1, behind, False, small, [])  # an infeasible iterate says nothing
    assert not run.losing(1, 1.0 * (1 + ABANDON_MARGIN) * 0.99, True, small, [])  # within the margin
    assert not run.losing(1, behind, True, large, [])  # far from converged: it may still win
    # Stalled: the gap not below half its largest over the window before.
    flat = [large] * ABANDON_WINDOW
    assert run.losing(1, behind, True, 0.6 * large, list(flat))
    assert not run.losing(1, behind, True, 0.4 * large, list(flat))
    assert not run.losing(1, behind, True, large, flat[:-1])  # not a whole window yet
    # A gap that first rises (IPOPT's start multipliers) and then falls is not stalled.
    assert not run.losing(1, behind, True, large, [1.0, 50.0, 400.0] + [100.0] * (ABANDON_WINDOW - 3))
    gaps = []
    run.losing(1, behind, True, 3.0, gaps)
    assert gaps == [3.0]  # every gap is recorded, abandoned or not


def test_complementarity_counts_each_multiplier_against_its_own_bound():
    from busopt.optimize.nlp import complementarity

    value = np.array([0.5, 0.5, 2.0, 1.0])
    lo = np.array([0.0, 0.0, -np.inf, 1.0])
    hi = np.array([1.0, 1.0, 3.0, np.inf])
    lam = np.array([2.0, -4.0, 0.5, -1.0])  # upper, lower, upper, lower (the last one at its bound)
    assert complementarity(value, lo, hi, lam) == pytest.approx(2.0 * 0.5 + 4.0 * 0.5 + 0.5 * 1.0 + 0.0)
    assert complementarity(value, lo, hi, np.zeros(4)) == 0.0


def test_free_damping_abandonment_keeps_a_winner_that_overshoots_early():
    # City bus, damping free, 4 and 8 m/s: the best start's objective rises to 13 % above its final
    # value at IPOPT iterations 5-9, with a large complementarity. Run it again as if another
    # start had already finished 2 % above its optimum: the session-2 rule (5 % above a finished
    # start from iteration 6) would have abandoned it; this one must let it converge.
    route = Route.single(CosineSection(0.03, 10.6, 2), "paper section")
    cfg = OptimizeInputs(bus=CITY, routes=(route,), speeds=(4.0, 8.0), seats=(0.0, 4.5, 9.0), tail=20.0,
                         options=SolverOptions(), criterion=ComfortCriterion("peak", 0.5))
    run = Run(cfg, OptimizeSettings(free_damping=True), lambda m: None)
    scan = run.scan()
    design = scan["designs"][scan["minima"][0]]
    alone = run.run_start("alone", design)
    assert alone["converged"]
    final = float(alone["x_scaled"][-1])
    run.best_finished = 1.02 * final
    seen = []
    judge = run.losing
    run.losing = lambda it, objective, feasible, gap, gaps: seen.append((len(gaps), objective, feasible)) or judge(
        it, objective, feasible, gap, gaps)
    again = run.run_start("again", design)
    assert not again["abandoned"] and again["converged"]
    assert float(again["x_scaled"][-1]) == pytest.approx(final, rel=1e-9)
    old_rule = [it for it, objective, feasible in seen if it > 6 and feasible and objective > 1.05 * run.best_finished]
    assert old_rule, "the case no longer overshoots: the test would prove nothing"


def test_the_watch_judges_the_largest_selected_sample_not_the_epigraph_variable():
    # The epigraph variable gamma can sit far above the samples it bounds: the judge is given
    # gamma less the smallest slack, i.e. the largest selected |value| at the iterate.
    run = Run(_cfg(speeds=(6.0,)), OptimizeSettings(travel_max=None), lambda m: None)  # rows: peaks, sag
    p, solver = run.p, run.solver
    design = p.full_design([np.mean(p.box[n]) for n in p.design_names])
    sims = p.simulate_designs(design[None, :], accuracy="nlp")
    top = run.objective_top(sims)
    selection, _ = run.select(sims, top, None)
    seen = []
    judge = lambda it, objective, feasible, gap: seen.append((objective, feasible, gap)) or True  # noqa: E731
    nlp, lbg, ubg, rows, watch = solver.build({k: v for k, v in selection.items() if v}, judge=judge)
    x0 = np.r_[design[:2], 2.0 * top]  # physical units; gamma twice the sampled peak
    result = solver.solve(nlp, lbg, ubg, x0)
    assert result["status"] == "User_Requested_Stop" and len(seen) == 1
    objective, feasible, gap = seen[0]
    assert feasible and objective == pytest.approx(top, rel=1e-6) and math.isfinite(gap) and gap >= 0


def test_sag_multiplier_is_the_price_of_the_bound():
    # At 3 m/s the softest springs win, so the rear sag limit is active; relaxing it by 0.01 m must
    # change the optimum by about the multiplier times 0.01.
    cfg = _cfg(speeds=(3.0,))
    base = _optimize(cfg, OptimizeSettings(scan_points=7, starts=2, sag_bounds=(0.05, 0.25)))
    relaxed = _optimize(cfg, OptimizeSettings(scan_points=7, starts=2, sag_bounds=(0.05, 0.26)))
    active = [c for c in base["constraints"] if c["active"]]
    assert [(c["name"], c["sense"]) for c in active] == [("sag rear axle", "<=")]
    price = active[0]["multiplier"]
    assert price > 0
    observed = (base["objective"] - relaxed["objective"]) / 0.01
    assert observed == pytest.approx(price, rel=0.15)
    inactive = [c["multiplier"] for c in base["constraints"] if not c["active"]]
    assert max(inactive) < 1e-6 * price


def test_result_fields_comparisons_and_outputs(tmp_path):
    result = _optimize(_cfg(speeds=(5.0, 7.0)), OptimizeSettings(scan_points=5, starts=1, start_from_bus=True),
                       comparisons=DEFAULT_COMPARISONS)
    for key in ("success", "status", "message", "k_front", "k_rear", "ratio", "c_front", "c_rear", "objective",
                "constraints", "iterations", "seconds", "start_won", "starts", "comparisons"):
        assert key in result
    assert {s["label"] for s in result["starts"]} == {"scan 1", "bus"}
    names = [c["name"] for c in result["comparisons"]]
    assert names == ["start (config bus)"] + [name for name, _, _ in DEFAULT_COMPARISONS]
    for comp in result["comparisons"][1:]:
        assert comp["objective"] >= result["objective"] or not comp["feasible"]
    constraint = result["constraints"][0]
    assert {"name", "value", "bound", "active", "multiplier", "sense", "unit", "satisfied"} <= set(constraint)
    write_optimize_outputs(result, tmp_path)
    assert json.loads((tmp_path / "result.json").read_text())["k_front"] == result["k_front"]
    for name in ("landscape.png", "histories.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_load_cases_are_scenarios_and_sag_applies_to_each():
    laden = LoadCase("laden", (("mass", 16000.0), ("pitch_inertia", 195000.0)))
    result = _optimize(_cfg(speeds=(6.0,)), OptimizeSettings(scan_points=5, starts=1, load_cases=(laden,)))
    assert {s["load_case"] for s in result["scenarios"]} == {"config", "laden"}
    sag_names = {c["name"] for c in result["constraints"] if c["kind"] == "sag"}
    assert "sag rear axle (laden)" in sag_names and "sag rear axle (config)" in sag_names


# -- loud failures -------------------------------------------------------------------------------


def test_infeasible_threshold_fails_loudly_with_the_best_point(tmp_path):
    cfg = _cfg(bus=PAPER, seats=(0.0, 4.5, 9.0), speeds=(10.0,), limit=0.5)
    result = _optimize(cfg, OptimizeSettings(scan_points=5, starts=1, comfort_constraint=True))
    assert result["success"] is False
    message = result["message"]
    assert message.startswith("infeasible: comfort: peak |a| at seat@") and "cannot be met" in message
    assert "> 0.5 m/s^2" in message and "\n" not in message
    assert result["k_front"] > 0 and result["objective"] > 0.5
    failing = [c for c in result["constraints"] if not c["satisfied"]]
    assert failing and all(c["kind"].startswith("comfort") for c in failing)
    write_optimize_outputs(result, tmp_path)
    assert json.loads((tmp_path / "result.json").read_text())["success"] is False


def test_sag_limits_that_exclude_the_stiffness_bounds_are_a_parameter_error():
    with pytest.raises(ParameterError, match=r"optimize.sag_bounds \[0.05, 0.25\] m need k_rear in"):
        _optimize(_cfg(), OptimizeSettings(k_rear_bounds=(50e3, 100e3)))


@pytest.mark.parametrize(
    "table, message",
    [
        ({"k_front_bounds": [2e5, 1e5]}, "optimize.k_front_bounds: lower 200000 > upper 100000"),
        ({"k_rear_bounds": [-1.0, 1e5]}, "optimize.k_rear_bounds: lower -1 N/m must be > 0"),
        ({"c_front_bounds": [-5.0, 1e4]}, "optimize.c_front_bounds: lower -5 N s/m must be >= 0"),
        ({"k_front_bounds": [1e5]}, "optimize.k_front_bounds must be [lower, upper] in N/m"),
        ({"sag_bounds": [0.3, 0.1]}, "optimize.sag_bounds: lower 0.3 > upper 0.1"),
        ({"travel_max": 0}, "optimize.travel_max = 0 m must be > 0"),
        ({"objective": "fast"}, "optimize.objective = 'fast'; allowed values are peak, comfort, max-speed-limit, ride"),
        ({"stiffness": 1}, "unknown key optimize.stiffness; allowed keys are"),
        ({"scan_points": 1}, "optimize.scan_points = 1 must be a whole number >= 2"),
        ({"free_damping": "yes"}, "optimize.free_damping = 'yes' must be true or false"),
        ({"load_cases": [{"name": "x", "mass": -3}]}, "optimize.load_cases[1].mass = -3 kg is outside the allowed range (0, 1e+06]"),
        ({"load_cases": [{"name": "x", "wheels": 6}]}, "unknown key optimize.load_cases[1].wheels"),
    ],
)
def test_bad_optimize_settings_are_one_line_errors(table, message):
    with pytest.raises(ParameterError) as err:
        OptimizeSettings.from_table(table)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_from_table_defaults_and_switches():
    settings = OptimizeSettings.from_table({"travel_max": False, "sag_bounds": False, "speeds": [3, 5],
                                            "nlpsol_options": {"ipopt.print_level": 0}})
    assert settings.travel_max is None and settings.sag_bounds is None and settings.speeds == (3.0, 5.0)
    default = OptimizeSettings.from_table(None)
    assert default == OptimizeSettings()
    assert default.sag_bounds == (0.05, 0.25) and default.travel_max == 0.08 and default.objective == "peak"
    with_limits = OptimizeSettings.from_table({"objective": "max-speed-limit"}, SpeedLimitSettings(v_max=9.0))
    assert with_limits.speed_limit.v_max == 9.0


def test_wheelbase_changing_load_case_is_rejected():
    case = LoadCase("moved", (("cg_to_front_axle", 4.0),))
    with pytest.raises(ParameterError, match="the wheelbase must stay 5.9 m"):
        _optimize(_cfg(), OptimizeSettings(load_cases=(case,)))


# -- max speed limit -------------------------------------------------------------------------------


def test_max_speed_limit_is_verified_by_the_speed_limit_search():
    speed_limit = SpeedLimitSettings(v_min=1.0, v_max=10.0, scan_step=0.5)
    cfg = _cfg(limit=0.5)
    result = _optimize(cfg, OptimizeSettings(objective="max-speed-limit", scan_points=3, starts=1,
                                                speed_limit=speed_limit))
    assert result["success"], result["message"]
    assert result["objective_unit"] == "m/s"
    bus = CITY.replace(k_front=result["k_front"], k_rear=result["k_rear"])
    assert result["objective"] == pytest.approx(_limit(bus, speed_limit), abs=1e-9)
    # The config's own design is sag-feasible and no better (IPOPT starts from the scan, not from it).
    start = _limit(CITY, speed_limit)
    assert result["objective"] >= start - 0.01, (result["objective"], start)
    assert result["objective_kmh"] == pytest.approx(result["objective"] * 3.6)


def test_limit_gradient_and_threshold_price_against_differences_of_the_verified_limit():
    # The search's model: dL/dk = -(dC/dk) / (dC/dv) at the crossing (implicit function theorem,
    # central differences of the refined criterion). Oracle: central differences of the limit
    # itself, located by the speed-limit search to 1e-7 m/s, on a smooth piece (damped city bus).
    settings = OptimizeSettings(objective="max-speed-limit", speed_limit=SpeedLimitSettings(v_min=1.0, v_max=12.0))
    run = Run(_cfg(limit=0.5), settings, lambda m: None)
    search = run.limit_search
    free = np.array([300e3, 500e3])
    point = search.evaluate(free)
    (road,) = search.model(point)["roads"]
    assert point.limits[0] is not None and point.per_road[0]["limited_by"] == "comfort"
    fine = dataclasses.replace(search.sl, tolerance=1e-7)
    search.sl = fine
    fd = np.zeros(2)
    for i in range(2):
        h = np.zeros(2)
        h[i] = 2e-3 * free[i]
        fd[i] = (search.evaluate(free + h).limits[0] - search.evaluate(free - h).limits[0]) / (2 * h[i])
    # Per unit relative change of each stiffness [m/s], so that both components weigh alike.
    model, oracle = road["dlimit"] * free, fd * free
    assert np.max(np.abs(model - oracle)) < 2e-3 * np.max(np.abs(oracle)), (model, oracle)
    # The price of the comfort threshold, 1 / (dC/dv), against the limits at thresholds 0.5 -+ 2e-3.
    price = search.threshold_price(point, search.model(point))
    limits = []
    for threshold in (0.498, 0.502):
        search.limit = threshold
        limits.append(search.evaluate(free).limits[0])
    assert price == pytest.approx((limits[1] - limits[0]) / 4e-3, rel=2e-3)


@pytest.mark.slow  # ~100 s on the shared 2-core machine: 81 independent speed-limit searches
def test_max_speed_limit_beats_a_brute_force_grid_on_the_undamped_paper_bus():
    # The default config's bus (undamped) has a rugged limit landscape: pieces 2-8 % of the
    # stiffness wide, drops of 0.3-0.7 m/s where a lower resonance hump reaches the threshold.
    # The oracle is the best verified limit over a 9 x 9 grid of the box.
    from busopt.config import load_config

    cfg = load_config(None)
    settings = OptimizeSettings(objective="max-speed-limit", speed_limit=SpeedLimitSettings(v_max=8.0))
    result = _optimize(cfg, settings)
    assert result["success"], result["message"]
    assert all(s["converged"] for s in result["starts"])
    # brute force through the speed-limit search of `busopt speed-limit` (not the optimiser's own
    # Run.true_limit): the best verified limit over a 9 x 9 grid of the box
    def limit(kf, kr):
        bus = cfg.bus.replace(k_front=kf, k_rear=kr)
        return speed_limits(bus, cfg.routes, settings.speed_limit, model=cfg.model, tail=cfg.tail, options=cfg.options,
                            criterion=cfg.criterion, seats=cfg.seat_positions).roads[0].recommended_limit

    # the box: the stiffness bounds cut by the default sag bounds 0.05-0.25 m, m_axle g / k (g = 9.81)
    bus, (sag_lo, sag_hi) = cfg.bus, settings.sag_bounds
    axle_mass = (bus.mass * bus.cg_to_rear_axle / bus.wheelbase, bus.mass * bus.cg_to_front_axle / bus.wheelbase)
    box = [(max(lo, m * 9.81 / sag_hi), min(hi, m * 9.81 / sag_lo))
           for m, (lo, hi) in zip(axle_mass, (settings.k_front_bounds, settings.k_rear_bounds))]
    grid = [limit(a, b) or 0.0 for a in np.linspace(*box[0], 9) for b in np.linspace(*box[1], 9)]
    assert result["objective"] >= max(grid), (result["objective"], max(grid))
    # The reported limit is the speed-limit search's at the reported design.
    assert result["objective"] == pytest.approx(limit(result["k_front"], result["k_rear"]), abs=1e-9)


# -- the benchmark runs (its timings are never asserted: the machine is shared) --------------------


def test_bench_optimize_quick_runs_and_reports_both_cases():
    out = run_benchmark_quick("bench_optimize.py")
    stiffness, limit = out["cases"]
    assert set(stiffness["methods"]) == {"busopt", "busopt fast", "scipy DE", "scipy NM"}
    for r in stiffness["methods"].values():
        assert r["median_s"] > 0 and math.isfinite(r["objective_exact"])
    # busopt's reported objective is the exact one (to the integration tolerance)
    assert stiffness["busopt_error_vs_exact"] < 1e-6
    assert set(limit["methods"]) == {"busopt", "scipy"}
    assert limit["busopt_limit_bracketed_by_exact"] and limit["limits_agree"]
    assert isinstance(stiffness["pass"], bool) and isinstance(limit["pass"], bool)
