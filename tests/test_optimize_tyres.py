"""Road holding in the design problem (issue 12): ``dynamic_tyre_load_max``, ``no_lift_off`` and
``road_friendly`` in ``[optimize]``.

* Gradients: every new row (tyre load, unloading, the directive's frequency and damping) against
  central differences.
* The optimiser honours each constraint where the unconstrained optimum breaks it, verified
  independently of the NLP: the tyre metrics of a fresh ``simulate`` and the directive's formulas
  written again here; the objective is no better than the unconstrained one.
* The directive's one-degree-of-freedom frequency and damping against the eigenvalues of a
  quarter car (numpy).
* Bad input: one line, exit 2, nothing written.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from busopt_exe import run_busopt
from conftest import nlp_jacobian_errors

from busopt.bus import Bus
from busopt.comfort import ComfortCriterion
from busopt.models import halfcar, halfcar4, parameter_vector
from busopt.optimize import OptimizeInputs, OptimizeSettings, Run, optimize
from busopt.optimize.post_optimal import PostOptimal
from busopt.optimize.road_holding import frequency_hz, road_friendly_values
from busopt.peaks import hermite_interpolate, hermite_max
from busopt.road import Hump, Route
from busopt.simulate import SolverOptions, simulate

CITY = Bus.city_bus_12m()
OPTIONS = SolverOptions(sample_spacing=0.1, min_samples=21)
SEATS = (-2.7, 3.0, 9.3)
HUMP = Route.single(Hump(0.05, 3.7), "hump 50 mm")
HIGH_HUMP = Route.single(Hump(0.075, 3.7), "hump 75 mm")
#: A lightly damped city bus: over the 75 mm hump at 11 m/s its unconstrained optimum lifts a wheel.
LIGHT = CITY.replace(c_front=1000.0, c_rear=5000.0)


def _cfg(bus=CITY, route=HUMP, speed=8.0, model="halfcar4"):
    return OptimizeInputs(bus=bus, routes=(route,), speeds=(speed,), seats=SEATS, model=model, tail=5.0,
                          options=OPTIONS, criterion=ComfortCriterion("peak", 0.5))


def _optimize(cfg, settings) -> dict:
    return optimize(cfg.bus, cfg.routes, cfg.speeds, settings, model=cfg.model, tail=cfg.tail, options=cfg.options,
                    criterion=cfg.criterion, seats=cfg.seats).to_dict()


def _designed(cfg, result) -> Bus:
    return cfg.bus.replace(**{name: result[name] for name in ("k_front", "k_rear", "c_front", "c_rear")})


def _road_holding(cfg, result) -> dict:
    """Per axle: peak |F - F0| / F0, min F [N] and the airborne intervals of a fresh simulate."""
    res = simulate(_designed(cfg, result), cfg.routes[0], cfg.speeds[0], model="halfcar4", tail=cfg.tail,
                   options=cfg.options)
    summary = res.summary()
    return {axle: {"fraction": summary[axle]["all"]["peak_dynamic_tyre_load"] / res.tyres[axle].static_load,
                   "min": summary[axle]["all"]["min_tyre_load"], "airborne": summary[axle]["all"]["airborne"]}
            for axle in ("front_axle", "rear_axle")}


def _directive(bus, axle: int) -> tuple[float, float]:
    """The directive's frequency [Hz] and damping ratio, written again: M the axle's share of the
    sprung mass, K the suspension in series with the tyres, C = c (k_t / (k + k_t))^2."""
    L = bus.wheelbase
    M = bus.mass * (bus.cg_to_rear_axle if axle == 0 else bus.cg_to_front_axle) / L
    k, c, kt = ((bus.k_front, bus.c_front, bus.tyre_stiffness_front) if axle == 0
                else (bus.k_rear, bus.c_rear, bus.tyre_stiffness_rear))
    K, C = k * kt / (k + kt), c * (kt / (k + kt)) ** 2
    return math.sqrt(max(K / M - C**2 / (4 * M**2), 0.0)) / (2 * math.pi), C / (2 * math.sqrt(K * M))


@pytest.fixture(scope="module")
def free_damping_optimum():
    """The unconstrained optimum with free damping over the 50 mm hump at 8 m/s (~6-9 s)."""
    settings = OptimizeSettings(free_damping=True, scan_points=5, scan_points_damping=2, starts=1)
    return _optimize(_cfg(), settings)


# -- gradients -----------------------------------------------------------------------------------


def test_road_holding_rows_against_central_differences():
    # Every design variable free (five directions: casadi#4383 appears with three or more); at the
    # box centre no wheel leaves the road, so the rows are smooth in the design.
    settings = OptimizeSettings(free_damping=True, dynamic_tyre_load_max=0.3, no_lift_off=True, road_friendly=True)
    errors, by_kind, n = nlp_jacobian_errors(settings, _cfg(speed=6.0))
    assert n == 5
    assert {"objective", "travel", "tyre-load", "lift-off", "sag", "rf-frequency", "rf-damping"} <= set(by_kind)
    assert max(errors) < 1e-5, errors
    assert max(by_kind.values()) < 1e-5, by_kind


def test_tyre_rows_are_the_unclipped_demand_of_a_fresh_simulation():
    """The NLP's rows against ``simulate``'s contact demand at the same samples: tyre load
    ``(demand - F0) / F0 / r`` in [-1, 1], unloading ``(F0 - demand) / F0`` <= 1 (one-sided), also
    where the wheel is airborne (demand < 0: the clipped force would stop at unloading 1)."""
    cfg, r = _cfg(bus=LIGHT, route=HIGH_HUMP, speed=11.0), 0.3
    run = Run(cfg, OptimizeSettings(dynamic_tyre_load_max=r, no_lift_off=True, travel_max=None), lambda m: None)
    p, solver = run.p, run.solver
    design = p.full_design([6e5, 5e5])
    res = simulate(_designed(cfg, dict(zip(("k_front", "k_rear", "c_front", "c_rear"), design))), HIGH_HUMP, 11.0,
                   model="halfcar4", tail=cfg.tail, options=cfg.options)
    np.testing.assert_array_equal(res.x, p.crossings[0].x)
    every_third = set(range(0, res.x.size, 3))  # no neighbours: no interpolated rows between samples
    selection = {k: every_third for k, ser in enumerate(p.series) if ser.kind != "objective"}
    nlp, lbg, ubg, rows, _ = solver.build(selection)
    g = np.asarray(nlp.get_function("nlp_g")(np.r_[design[:2], 1.0] / solver.scales, [])).ravel()
    idx, pos, seen = sorted(every_third), 0, set()
    for kind, key, _, n in rows:
        block = slice(pos, pos + n)
        pos += n
        if kind != "series":
            continue
        ser = p.series[p.series_index[key]]
        tyre = res.tyres[f"{ser.quantity[1]}_axle"]
        dynamic = (tyre.demand[idx] - tyre.static_load) / tyre.static_load
        if ser.kind == "tyre-load":
            expected, lower = dynamic / r, -1.0
        else:
            expected, lower = -dynamic, -np.inf
            assert np.max(expected) > 1  # this design lifts the wheel: the rows go on past the clip
        seen.add((ser.kind, ser.quantity[1]))
        np.testing.assert_allclose(g[block], expected, rtol=0, atol=1e-6 * np.max(np.abs(expected)))
        assert np.all(lbg[block] == lower) and np.all(ubg[block] == 1.0)
    assert seen == {(kind, axle) for kind in ("tyre-load", "lift-off") for axle in ("front", "rear")}


# -- the optimiser honours each constraint -----------------------------------------------------------


def test_dynamic_tyre_load_max_is_met_by_the_re_simulated_optimum(free_damping_optimum):
    cfg, bound = _cfg(), 0.4
    free = free_damping_optimum
    assert free["success"], free["message"]
    assert _road_holding(cfg, free)["front_axle"]["fraction"] > 0.7  # the unconstrained optimum: 0.81
    settings = OptimizeSettings(free_damping=True, scan_points=5, scan_points_damping=2, starts=1,
                                dynamic_tyre_load_max=bound)
    result = _optimize(cfg, settings)
    assert result["success"], result["message"]
    fresh = _road_holding(cfg, result)
    tol = settings.constraint_tolerance
    for axle in ("front_axle", "rear_axle"):
        assert fresh[axle]["fraction"] <= bound * (1 + tol), (axle, fresh[axle])
        # result.json's road holding is simulate's (the same tolerances and grid)
        assert result["tyres"][axle]["peak_dynamic_tyre_load_fraction"] == pytest.approx(fresh[axle]["fraction"],
                                                                                         rel=1e-9)
        assert result["tyres"][axle]["min_tyre_load"] == pytest.approx(fresh[axle]["min"], rel=1e-9)
    rows = [c for c in result["constraints"] if c["kind"] == "tyre-load"]
    assert len(rows) == 2 and any(c["active"] and c["multiplier"] > 0 for c in rows), rows
    assert result["objective"] >= free["objective"] * (1 - 1e-9)
    assert result["settings"]["dynamic_tyre_load_max"] == bound and json.loads(json.dumps(result))["tyres"]


def test_no_lift_off_keeps_every_wheel_on_the_road():
    cfg = _cfg(bus=LIGHT, route=HIGH_HUMP, speed=11.0)
    base = dict(scan_points=5, starts=1, travel_max=None)
    free = _optimize(cfg, OptimizeSettings(**base))
    assert free["success"], free["message"]
    assert _road_holding(cfg, free)["front_axle"]["airborne"]  # unconstrained, the front wheel leaves the road
    result = _optimize(cfg, OptimizeSettings(**base, no_lift_off=True))
    assert result["success"], result["message"]
    fresh = _road_holding(cfg, result)
    reported = {c["name"].split(" axle")[0].split()[-1]: c["value"] for c in result["constraints"] if c["kind"] == "lift-off"}
    for axle in ("front_axle", "rear_axle"):
        assert fresh[axle]["airborne"] == [] and fresh[axle]["min"] > 0, (axle, fresh[axle])
        assert result["tyres"][axle]["airborne"] is False
        # the reported unloading (refined, signed) is simulate's 1 - min F / F0 (in contact: demand = force)
        static = result["tyres"][axle]["static_tyre_load"]
        assert reported[axle.split("_")[0]] == pytest.approx(1 - fresh[axle]["min"] / static, rel=1e-9)
    assert result["objective"] >= free["objective"] * (1 - 1e-9)


def test_road_friendly_limits_are_met_and_reported():
    """Fixed damping (the city bus's): the damping ratio limits how stiff a spring may be."""
    cfg = _cfg(speed=6.0)
    base = dict(scan_points=5, starts=1)
    free = _optimize(cfg, OptimizeSettings(**base))
    assert free["success"], free["message"]
    assert _directive(_designed(cfg, free), 0)[1] < 0.2  # the unconstrained optimum is too stiff at the front
    result = _optimize(cfg, OptimizeSettings(**base, road_friendly=True))
    assert result["success"], result["message"]
    bus = _designed(cfg, result)
    reported = {c["name"]: c for c in result["constraints"] if c["kind"].startswith("rf-")}
    assert len(reported) == 4
    for axle, side in enumerate(("front", "rear")):
        frequency, damping = _directive(bus, axle)
        assert frequency <= 2.0 and damping >= 0.2 * (1 - 1e-3), (side, frequency, damping)
        assert reported[f"road-friendly: sprung-mass frequency {side} axle"]["value"] == pytest.approx(frequency, rel=1e-12)
        assert reported[f"road-friendly: damping ratio (of critical) {side} axle"]["value"] == pytest.approx(damping, rel=1e-12)
    assert reported["road-friendly: damping ratio (of critical) front axle"]["active"]
    assert result["objective"] >= free["objective"] * (1 - 1e-9)


# -- the directive's closed forms ------------------------------------------------------------------


def _quarter_car_body_mode(M, m_u, k, c, k_t) -> tuple[float, float]:
    """Damped frequency [Hz] and damping ratio of the body mode of a quarter car (numpy eigenvalues)."""
    mass, stiff, damp = np.diag([M, m_u]), np.array([[k, -k], [-k, k + k_t]]), np.array([[c, -c], [-c, c]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(mass, stiff), -np.linalg.solve(mass, damp)]])
    body = min((lam for lam in np.linalg.eigvals(A) if lam.imag > 0), key=abs)
    return body.imag / (2 * math.pi), -body.real / abs(body)


def test_road_friendly_values_against_quarter_car_eigenvalues():
    for axle in range(2):
        M = CITY.mass * (CITY.cg_to_rear_axle, CITY.cg_to_front_axle)[axle] / CITY.wheelbase
        k, c = (CITY.k_front, CITY.c_front) if axle == 0 else (CITY.k_rear, CITY.c_rear)
        k_t, m_u = ((CITY.tyre_stiffness_front, CITY.unsprung_mass_front) if axle == 0
                    else (CITY.tyre_stiffness_rear, CITY.unsprung_mass_rear))
        # halfcar (rigid tyres): the directive's one degree of freedom is the body mode exactly
        values = road_friendly_values(halfcar, parameter_vector(CITY, "halfcar"))
        f_exact, zeta_exact = _quarter_car_body_mode(M, 1e-3, k, c, 1e13)
        assert frequency_hz(values["frequency_squared"])[axle] == pytest.approx(f_exact, rel=1e-6)
        assert values["damping"][axle] == pytest.approx(zeta_exact, rel=1e-6)
        # halfcar4: the equivalent spring and damper through the tyres, measured within 1.2 % of the
        # body mode's frequency and 0.5 % of its damping ratio (city bus, both axles)
        values = road_friendly_values(halfcar4, parameter_vector(CITY, "halfcar4"))
        f_body, zeta_body = _quarter_car_body_mode(M, m_u, k, c, k_t)
        assert frequency_hz(values["frequency_squared"])[axle] == pytest.approx(f_body, rel=0.013)
        assert values["damping"][axle] == pytest.approx(zeta_body, rel=0.006)
        assert values["damping"][axle] == pytest.approx(_directive(CITY, axle)[1], rel=1e-12)
        # C = c would claim 0.267 where the body mode has 0.206
        assert c / (2 * math.sqrt(k * k_t / (k + k_t) * M)) > 1.25 * zeta_body


def test_hermite_max_is_the_signed_maximum_between_samples():
    t = np.linspace(0.0, 1.0, 41)
    f, df = -2.0 + np.sin(7 * t), 7 * np.cos(7 * t)  # negative throughout: max f is not max |f|
    runs = [slice(0, 20), slice(20, 41)]  # two phases: the interval between them is not interpolated
    got = hermite_max(t, f, df, runs)
    # the maximum of the same interpolant evaluated densely, phase by phase
    dense = max(np.max(hermite_interpolate(t[run], f[run], df[run], np.linspace(t[run][0], t[run][-1], 200001)[1:]))
                for run in runs)
    assert got == pytest.approx(dense, abs=1e-9) and got > np.max(f)
    # and the continuous maximum -1 within the interpolation error h^4 max|d4f| / 384 = 2.4e-6
    assert got == pytest.approx(-1.0, abs=2.5e-6)
    both = hermite_max(np.stack([t, t]), np.stack([f, -f]), np.stack([df, -df]), runs)
    assert both[0] == got and both[1] == pytest.approx(3.0, abs=2.5e-6)


# -- reports and bad input -------------------------------------------------------------------------


def test_only_a_model_with_tyres_reports_road_holding():
    run = Run(_cfg(model="halfcar"), OptimizeSettings(), lambda message: None)
    assert "tyres" not in run.report_design("x", run.p.start_design)
    run = Run(_cfg(), OptimizeSettings(), lambda message: None)
    tyres = run.report_design("x", run.p.start_design)["tyres"]
    assert set(tyres) == {"front_axle", "rear_axle"}
    assert tyres["front_axle"]["static_tyre_load"] == pytest.approx(
        9.81 * (CITY.mass * CITY.cg_to_rear_axle / CITY.wheelbase + CITY.unsprung_mass_front), rel=1e-12)


def test_post_optimal_reads_the_suspension_deflection_of_halfcar4():
    """Its travel rows are body over wheel, as the NLP's (they were body over road)."""
    import casadi as ca

    design = np.array([3e5, 4e5, CITY.c_front, CITY.c_rear])
    po = PostOptimal(_cfg(speed=6.0), OptimizeSettings(), design)
    travel = [k for k in po.signals if po.p.series[k].kind == "travel"]
    assert travel  # the selected ones (within 0.6 of travel_max)
    x = np.r_[design[:2], po.top] / po.solver.scales
    sims = po.p.simulate_designs(design[None, :], accuracy="nlp")
    for k in travel:
        value = np.asarray(ca.Function("travel", [po.X, po.P], [po.signals[k][0]])(x, po.values)).ravel()
        np.testing.assert_allclose(value, po.p.series_values(sims, k, refined=False)[0][0], rtol=0, atol=1e-9)


def test_from_table_switches_the_tyre_load_off_with_false():
    assert OptimizeSettings.from_table({"dynamic_tyre_load_max": False}).dynamic_tyre_load_max is None
    settings = OptimizeSettings.from_table({"dynamic_tyre_load_max": 0.3, "no_lift_off": True, "road_friendly": True})
    assert (settings.dynamic_tyre_load_max, settings.no_lift_off, settings.road_friendly) == (0.3, True, True)


BAD = [
    (["--set", "optimize.dynamic_tyre_load_max=0.3"],
     "optimize.dynamic_tyre_load_max = 0.3 needs a model with tyres, but run.model 'halfcar' has none"),
    (["--set", "run.model=paper", "--set", "optimize.no_lift_off=true"],
     "optimize.no_lift_off = true needs a model with tyres, but run.model 'paper' has none"),
    (["--set", "run.model=paper", "--set", "optimize.road_friendly=true"],
     "optimize.road_friendly = true needs a model with dampers, but run.model 'paper' has none"),
    (["--set", "run.model=halfcar4", "--set", "optimize.dynamic_tyre_load_max=-0.1"],
     "optimize.dynamic_tyre_load_max = -0.1 (fraction of the static tyre load) must be > 0"),
    (["--set", "run.model=halfcar4", "--set", "optimize.no_lift_off=1"], "optimize.no_lift_off = 1 must be true or false"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_road_holding_input_is_one_line_and_exit_2(tmp_path, args, message):
    command = "sensitivity" if "post-optimal" in message else "optimize"
    proc = run_busopt(command, *args, "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("busopt: error: ") and message in lines[0], proc.stderr
    assert not (tmp_path / "out").exists() and not list(tmp_path.iterdir())
