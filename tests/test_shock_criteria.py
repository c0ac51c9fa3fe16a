"""Criteria for single shocks: peak |a_w|, MTVV, the daily VDV of N passes, and tail independence.

``peak_weighted`` (max |a_w|) and ``mtvv`` (largest 1 s running r.m.s. of a_w, ISO 2631-1 6.3.1)
are checked against the independent oracle (``tests/exact.py``: the bus and the Wk filter written
again, solved exactly), the running r.m.s. computed there with numpy on a fine grid. The speed
limits of every criterion must not depend on the flat tail after a hump.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

from busopt.batch import Crossing
from busopt.bus import Bus, ParameterError
from busopt.comfort import G, ComfortCriterion, comfort_metrics, comfort_metrics_by_window
from busopt.humps import standard_hump
from busopt.models import parameter_vector
from busopt.phases import SolverOptions
from busopt.road import Route, Table
from busopt.simulate import simulate
from busopt.speed_limit import speed_limits
from busopt.speed_limit_settings import SpeedLimitSettings

from busopt_exe import run_busopt
from exact import ExactRoute

CITY = Bus.city_bus_12m()
#: A 75 mm table with 1 m ramps: the oracle solves every phase by expm (a round-top hump's arc
#: phases take DOP853, ~100x slower with the weighting filters). The ramps' slope steps make the
#: damper force, so the acceleration, jump: a shock with a fast Wk transient.
TABLE = Table(0.075, 1.0, 4.0)
TAIL = 8.0
SEATS = (-2.0, 4.0, 9.0)
#: Output grid fine enough for the Hermite refinement of the Wk transient after each jump.
FINE = dataclasses.replace(SolverOptions(), sample_spacing=0.005)


def _oracle(speed: float) -> ExactRoute:
    bus = dict(m=CITY.mass, I=CITY.pitch_inertia, b=CITY.cg_to_front_axle, c=CITY.cg_to_rear_axle, k_f=CITY.k_front,
               k_r=CITY.k_rear, c_f=CITY.c_front, c_r=CITY.c_rear)
    return ExactRoute("halfcar", bus, [(0.0, "table", dict(height=0.075, ramp_length=1.0, plateau_length=4.0))],
                      speed, TAIL, {f"seat{x}": x for x in SEATS}, weighted=True)


def _oracle_mtvv(oracle: ExactRoute, dt: float = 2.5e-4) -> dict:
    """{point: max over t0 of sqrt((1/1 s) int_{t0-1}^{t0} a_w^2 dt)}, a_w = 0 before the crossing
    (rest): a_w sampled on a fine grid, its square integrated by Simpson's rule (scipy). Halving dt
    from 5e-4 s changes the result by < 1.5e-6 relative (measured)."""
    t = np.linspace(0.0, oracle.duration, int(np.ceil(oracle.duration / dt)) + 1)
    names = [f"seat{x}_weighted" for x in SEATS]
    sampled = oracle.sample(t, names)
    out = {}
    for x, name in zip(SEATS, names):
        integral = cumulative_simpson(sampled[name] ** 2, x=t, initial=0.0)
        back = np.interp(t - 1.0, t, integral, left=0.0)
        out[x] = float(np.sqrt(np.max(integral - back)))
    return out


def _crossing(tail: float = TAIL, options: SolverOptions = SolverOptions()) -> Crossing:
    return Crossing(Route.single(TABLE, "table"), CITY.wheelbase, tail, "halfcar", options, "table")


@pytest.mark.parametrize("speed", [3.0, 8.0])
def test_peak_weighted_and_mtvv_match_the_exact_oracle(speed):
    """Measured (relative): on the 5 mm grid within 3e-8 (peak) and 3.6e-7 (MTVV); on the default
    0.05 m grid within 3.9e-4 (peak) and 1.5e-4 (MTVV) at 3 m/s and 6.7e-6 at 8 m/s. The default
    grid's error is the cubic Hermite across the fast Wk transient that follows each slope step of
    the ramps (at 3 m/s a sample is 16.7 ms, the transient's own time scale); the scans' 0.2 m grid
    is within 2.8e-3, and every speed near a limit is evaluated again on the run's grid."""
    oracle = _oracle(speed)
    want_peak = {x: oracle.peak(f"seat{x}_weighted") for x in SEATS}
    want_mtvv = _oracle_mtvv(oracle)
    bus = np.asarray(parameter_vector(CITY, "halfcar"), float)
    for options, rel in ((FINE, 1e-6), (SolverOptions(), 1e-3)):
        crossing = _crossing(options=options)
        got_peak = crossing.comfort(bus, [speed], SEATS, "peak_weighted")[:, 0]
        got_mtvv = crossing.comfort(bus, [speed], SEATS, "mtvv")[:, 0]
        for k, x in enumerate(SEATS):
            assert got_peak[k] == pytest.approx(want_peak[x], rel=rel), (x, options.sample_spacing)
            assert got_mtvv[k] == pytest.approx(want_mtvv[x], rel=rel), (x, options.sample_spacing)
    # the batch's in-model path and comfort_metrics (summary.json) are the same numbers; the
    # filtered batch (the default, above against the oracle) is tests/test_filtering.py's
    res = simulate(CITY, Route.single(TABLE, "table"), speed, seats=SEATS, tail=TAIL, comfort=True)
    model_peak = crossing.comfort(bus, [speed], SEATS, "peak_weighted", filtered=False)[:, 0]
    model_mtvv = crossing.comfort(bus, [speed], SEATS, "mtvv", filtered=False)[:, 0]
    for k, x in enumerate(SEATS):
        m = comfort_metrics(res, f"seat@{x}")
        assert m["peak_weighted_acceleration"] == pytest.approx(model_peak[k], rel=1e-9)
        assert m["mtvv"] == pytest.approx(model_mtvv[k], rel=1e-9)
        assert m["mtvv"] > m["weighted_rms"]  # a shock: the running r.m.s. above the whole crossing's



@pytest.mark.parametrize("metric, limit", [("mtvv", 1.0), ("peak_weighted", 2.0)])
def test_shock_speed_limit_brackets_the_oracle(metric, limit):
    """The recommended limit v meets the criterion by the exact oracle, and v + tolerance does not
    (measured: 3.332 m/s for MTVV <= 1 m/s^2, 3.275 m/s for |a_w| <= 2 m/s^2; the oracle 0.9997
    and 1.0027, 1.9983 and 2.0021 there)."""
    settings = SpeedLimitSettings()
    road = speed_limits(CITY, [Route.single(TABLE, "table")], settings, tail=TAIL, seats=SEATS,
                        criterion=ComfortCriterion(metric, limit)).roads[0]
    assert road.limited_by == "comfort"

    def exact(speed):
        oracle = _oracle(speed)
        if metric == "mtvv":
            return max(_oracle_mtvv(oracle).values())
        return max(oracle.peak(f"seat{x}_weighted") for x in SEATS)

    v = road.recommended_limit
    assert exact(v) <= limit < exact(v + settings.tolerance)

def test_weighted_rms_over_the_exposure_and_vdv_over_the_crossing_are_exact():
    """weighted_rms = sqrt(int_0^T a_w^2 / T), T the exposure (until the rear wheel leaves the
    table: (table length + L) / v); vdv = (int a_w^4)^(1/4) over the whole crossing (tail
    included): against the oracle's Gauss-Legendre integrals, in the speed-limit batch and in
    simulate's comfort table alike."""
    speed = 5.0
    oracle = _oracle(speed)
    exposure = (TABLE.length + CITY.wheelbase) / speed
    bus = np.asarray(parameter_vector(CITY, "halfcar"), float)
    crossing = _crossing()
    aw = crossing.comfort(bus, [speed], SEATS, "weighted_rms")[:, 0]
    vdv = crossing.comfort(bus, [speed], SEATS, "vdv")[:, 0]
    res = simulate(CITY, Route.single(TABLE, "table"), speed, seats=SEATS, tail=TAIL, comfort=True)
    for k, x in enumerate(SEATS):
        g, whole = oracle.integrals(f"seat{x}", until=exposure), oracle.integrals(f"seat{x}")
        assert aw[k] == pytest.approx(np.sqrt(g["aw2"] / exposure), rel=1e-5)
        assert vdv[k] == pytest.approx(whole["aw4"] ** 0.25, rel=1e-5)
        m = comfort_metrics_by_window(res, f"seat@{x}", ["all", "tail"])
        assert m["all"]["weighted_rms"] == pytest.approx(aw[k], rel=1e-9)
        assert m["all"]["duration"] == pytest.approx(exposure, rel=1e-12)
        assert m["tail"]["duration"] == pytest.approx(TAIL / speed, rel=1e-12)  # the tail's own window


def test_vdv_daily_dose_of_n_passes():
    c = ComfortCriterion("vdv", 1.0, passes=16)
    assert c.dose_factor == pytest.approx(2.0)  # (16 VDV^4)^(1/4) = 2 VDV
    assert c.meets(0.5) and not c.meets(0.51)
    assert ComfortCriterion("mtvv", 1.0).dose_factor == 1.0
    assert "16 passes a day" in c.describe() and c.to_dict()["passes"] == 16
    route = [Route.single(TABLE, "table")]
    one = speed_limits(CITY, route, SpeedLimitSettings(), tail=TAIL, criterion=ComfortCriterion("vdv", 0.5))
    day = speed_limits(CITY, route, SpeedLimitSettings(), tail=TAIL, criterion=ComfortCriterion("vdv", 1.0, 16))
    assert day.roads[0].recommended_limit == pytest.approx(one.roads[0].recommended_limit, abs=1e-12)
    assert day.roads[0].scan_criterion == pytest.approx(2 * one.roads[0].scan_criterion, rel=1e-12)
    # [speed_limit] passes overrides [comfort]'s
    s = SpeedLimitSettings(metric="vdv", passes=16, limit=1.0)
    assert s.criterion(ComfortCriterion("vdv", 1.0)).passes == 16


@pytest.mark.parametrize("metric, limit", [("peak", 0.5 * G), ("peak_weighted", 0.5 * G), ("mtvv", 0.63),
                                           ("vdv", 1.0), ("weighted_rms", 0.5)])
def test_speed_limit_does_not_depend_on_the_tail(metric, limit):
    """A damped bus over a 75 mm round-top hump: tails of 5 m and 100 m give the same limit."""
    bus = Bus.preset("city-bus-12m")
    entry = standard_hump("uk-round-top-75")
    settings = SpeedLimitSettings()
    limits = [speed_limits(bus, [Route.single(entry.feature, entry.name)], settings, tail=tail,
                           criterion=ComfortCriterion(metric, limit)).roads[0] for tail in (5.0, 100.0)]
    assert all(r.limited_by == "comfort" for r in limits)
    assert abs(limits[0].recommended_limit - limits[1].recommended_limit) <= settings.tolerance


def test_weighted_rms_of_an_undamped_bus_does_not_depend_on_the_tail():
    """The paper's undamped bus never settles on the tail: the exposure a_w is the same for tails of
    5 and 100 m (the tail's own window is not), in the speed-limit batch as in simulate."""
    bus = Bus.yutong_zk6105()
    vector = np.asarray(parameter_vector(bus, "halfcar"), float)
    route = Route.single(TABLE, "table")
    seats, values, tails = (0.0, 4.0, 9.0), [], []
    for tail in (5.0, 100.0):
        crossing = Crossing(route, bus.wheelbase, tail, "halfcar", SolverOptions(), "table")
        values.append(crossing.comfort(vector, [6.0], seats, "weighted_rms")[:, 0])
        res = simulate(bus, route, 6.0, seats=seats, tail=tail, comfort=True)
        assert [comfort_metrics(res, f"seat@{x}")["weighted_rms"] for x in seats] == pytest.approx(values[-1], rel=1e-9)
        tails.append(comfort_metrics(res, f"seat@{seats[-1]}", "tail")["weighted_rms"])
    assert values[0] == pytest.approx(values[1], rel=1e-9)
    assert abs(tails[0] - tails[1]) > 1e-3 * tails[1]


def test_named_limits_are_the_iso_band_ends_and_g():
    """A limit may be named: an ISO 2631-1 Annex C.2.3 band's upper end, or N g."""
    assert ComfortCriterion("mtvv", "a little uncomfortable").limit == 0.63
    assert ComfortCriterion("weighted_rms", "not uncomfortable").limit == 0.315
    assert ComfortCriterion("peak_weighted", "uncomfortable").limit == 1.6
    assert ComfortCriterion("peak", "0.5 g").limit == 0.5 * 9.80665
    assert ComfortCriterion("peak_weighted", " 1g").limit == 9.80665
    assert ComfortCriterion("mtvv", "a little uncomfortable").describe() == "MTVV <= 0.63 m/s^2"

def test_criterion_bad_input_in_python():
    for kwargs, fragment in ((dict(metric="vdv", passes=0), "comfort.passes = 0 must be a whole number >= 1"),
                             (dict(metric="vdv", passes=1.5), "comfort.passes = 1.5"),
                             (dict(metric="mtvv", passes=2), "applies to metric = 'vdv' only"),
                             (dict(metric="rms"), "allowed values are"),
                             (dict(metric="vdv", limit="0.5 g"), "comfort.limit = '0.5 g' is not a limit of metric = 'vdv'; give a number"),
                             (dict(metric="peak", limit="uncomfortable"), "give a number or 'N g'"),
                             (dict(metric="mtvv", limit="bumpy"), "or one of 'not uncomfortable', 'a little uncomfortable'")):
        with pytest.raises(ParameterError, match=fragment.replace("(", r"\(").replace(".", r"\.")):
            ComfortCriterion(**{"limit": 1.0, **kwargs})
    with pytest.raises(ParameterError, match="speed_limit.passes = -1"):
        SpeedLimitSettings(passes=-1)


@pytest.mark.parametrize("toml, message", [
    ('[comfort]\nmetric = "vdv"\nlimit = 1.0\npasses = 0\n', "comfort.passes = 0 must be a whole number >= 1"),
    ('[comfort]\nmetric = "mtvv"\nlimit = 1.0\npasses = 3\n', "applies to metric = 'vdv' only"),
    ('[speed_limit]\nmetric = "vdv"\npasses = -2\n', "speed_limit.passes = -2 must be a whole number >= 1"),
    ('[speed_limit]\nmetric = "jerk"\n', "speed_limit.metric = 'jerk'; allowed values are peak, peak_weighted, mtvv"),
    ('[comfort]\nmetric = "shock"\n', "comfort.metric = 'shock'; allowed values are"),
])
def test_bad_criterion_is_one_line_and_exit_2(tmp_path, toml, message):
    (tmp_path / "c.toml").write_text('[bus]\npreset = "city-bus-12m"\n' + toml)
    done = run_busopt("speed-limit", "c.toml", "--out", "out", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("busopt: error:") and message in lines[0], done.stderr
    assert not (tmp_path / "out").exists()


def test_humps_bad_passes_is_one_line_and_exit_2(tmp_path):
    (tmp_path / "c.toml").write_text('[humps]\ncriteria = [{metric = "vdv", limit = 1.0, passes = 0}]\n')
    done = run_busopt("humps", "c.toml", "--out", "out", cwd=tmp_path)
    assert done.returncode == 2
    assert "comfort.passes = 0" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_optimize_refuses_a_shock_metric_in_one_line(tmp_path):
    (tmp_path / "c.toml").write_text('[bus]\npreset = "city-bus-12m"\n[comfort]\nmetric = "mtvv"\nlimit = 0.63\n')
    done = run_busopt("optimize", "c.toml", "--out", "out", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "busopt optimize bounds comfort.metric in peak, weighted_rms, vdv" in lines[0]
    assert not (tmp_path / "out").exists()


def test_humps_default_criteria_and_mtvv_limit_through_the_executable(tmp_path):
    """``busopt humps`` tabulates peak |a| <= 0.5 g and MTVV <= 0.63 m/s^2 beside [comfort]; and a
    speed-limit run with the mtvv criterion writes its limit."""
    (tmp_path / "c.toml").write_text('[bus]\npreset = "city-bus-12m"\n[comfort]\nmetric = "peak_weighted"\n'
                                     f'limit = {0.5 * G}\n[humps]\nnames = ["uk-round-top-75"]\n')
    done = run_busopt("humps", "c.toml", "--out", "out", "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    records = json.loads(done.stdout)["records"]
    assert [(r["metric"], r["limit"]) for r in records] == [("peak", 0.5 * G), ("mtvv", 0.63),
                                                            ("peak_weighted", 0.5 * G)]
    assert all(r["limited_by"] == "comfort" for r in records)
    kmh = {r["metric"]: r["recommended_limit_kmh"] for r in records}
    # the weighting attenuates the hump's high frequencies: |a_w| < |a| allows a faster crossing
    assert kmh["peak_weighted"] > kmh["peak"]
    assert "MTVV <= 0.63 m/s^2" in (tmp_path / "out" / "humps.md").read_text()
