"""``busopt sweep``: the [sweep] rows, the engines, the Parquet store, resume and failed rows.

Oracles: the rows against their definition (itertools.product, numpy's linspace/geomspace written
again here), a row's outputs against the exact matrix-exponential crossing (tests/exact.py, no
busopt code), the cluster's store against the in-process one bit for bit, a killed and resumed
store against an uninterrupted one bit for bit.
"""

import itertools
import json
import signal

import numpy as np
import pytest

from busopt.bus import Bus, ParameterError
from busopt.config import load_config
from busopt.commands.sweep import problem_of
from busopt.sweep import Store, load, open_engine, run_sweep, sweep_config, sweep_rows
from busopt.sweep.spec import SweepSpec, parse_output
from busopt.sweep.store import chunk_name

from busopt_exe import interrupt_busopt, run_busopt
from exact import exact_halfcar, exact_peaks

TAIL = 5.0
BASE = f"""
[road]
type = "cosine-section"
amplitude = 0.03
wavelength = 10.6
periods = 1
[run]
tail = {TAIL}
"""
GRID = BASE + """
[sweep]
outputs = ["peak_acceleration@0.0", "peak_deflection@front_axle"]
chunk = 10
[sweep.grid]
k_front = { linspace = [1.0e5, 2.0e5, 4] }
c_front = [0.0, 8000.0]
speed = { geomspace = [4.0, 12.0, 5] }
"""


def _config(tmp_path, text, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _run(cfg_path, out, engine=None, resume=False):
    problem, X, chunk = problem_of(load_config(cfg_path))
    store = Store(out, sweep_config(problem, problem.parameters, X, chunk), resume=resume)
    if engine is not None:
        return run_sweep(problem, X, store, engine, chunk=chunk)
    with open_engine() as local:
        return run_sweep(problem, X, store, local, chunk=chunk)


def _same_rows(a, b):
    """Two stores' rows equal bit for bit (NaN where both failed)."""
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for column in a.columns:
        x, y = a[column].to_numpy(), b[column].to_numpy()
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), column
        else:
            assert (x == y).all(), column


# -- the [sweep] section ---------------------------------------------------------------------------


def test_grid_rows_are_the_cartesian_product_with_the_last_parameter_fastest(tmp_path):
    names, X = sweep_rows(load_config(_config(tmp_path, GRID)).sweep, (5.0,))
    assert names == ("k_front", "c_front", "speed")
    want = list(itertools.product([1e5, 1e5 + 1e5 / 3, 1e5 + 2e5 / 3, 2e5], [0.0, 8000.0],
                                  [4.0 * 3.0 ** (i / 4) for i in range(5)]))
    assert X.shape == (40, 3)
    np.testing.assert_allclose(X, np.array(want), rtol=1e-15)


def test_without_speed_every_row_is_crossed_with_run_speeds(tmp_path):
    text = BASE + "speeds = [4.0, 9.0]\n[sweep.grid]\nmass = [10000.0, 12000.0]\n"
    names, X = sweep_rows(load_config(_config(tmp_path, text)).sweep, (4.0, 9.0))
    assert names == ("mass", "speed")
    assert X.tolist() == [[1e4, 4.0], [1e4, 9.0], [1.2e4, 4.0], [1.2e4, 9.0]]


def test_samples_random_sobol_and_csv(tmp_path):
    ranges = "ranges = { k_front = [1.0e5, 2.0e5], speed = [4.0, 12.0] }\n"
    random = SweepSpec.from_table({"samples": {"method": "random", "n": 5, "seed": 3,
                                               "ranges": {"k_front": [1e5, 2e5], "speed": [4.0, 12.0]}}})
    _, X = sweep_rows(random, ())
    unit = np.random.default_rng(3).random((5, 2))
    np.testing.assert_allclose(X, [1e5, 4.0] + unit * [1e5, 8.0], rtol=1e-15)
    sobol = load_config(_config(tmp_path, BASE + "[sweep.samples]\nmethod = 'sobol'\nn = 4\n" + ranges)).sweep
    _, X = sweep_rows(sobol, ())
    # The first points of the Sobol sequence in 2-D: 0, 1/2, (3/4, 1/4), (1/4, 3/4).
    np.testing.assert_allclose(X, [[1e5, 4.0], [1.5e5, 8.0], [1.75e5, 6.0], [1.25e5, 10.0]], rtol=1e-15)
    (tmp_path / "rows.csv").write_text("k_front,speed\n1.5e5,6\n1.2e5,7.5\n")
    csv = load_config(_config(tmp_path, BASE + "[sweep.samples]\nmethod = 'csv'\nfile = 'rows.csv'\n")).sweep
    assert sweep_rows(csv, ())[1].tolist() == [[1.5e5, 6.0], [1.2e5, 7.5]]


def test_rows_are_made_a_block_at_a_time_equal_to_the_whole(tmp_path):
    """SpecRows blocks at any offset against the rows written out whole: the grid by
    itertools.product, random by default_rng(seed).random((n, D)), Sobol by SALib's sequence."""
    import hashlib

    from SALib.sample import sobol_sequence

    from busopt.sweep.spec import SpecRows

    grid = SpecRows(SweepSpec.from_table({"grid": {"k_front": [1e5, 2e5, 3e5], "mass": [1e4, 1.2e4]}}), (4.0, 7.0))
    whole = np.array([(a, b, v) for a, b in itertools.product([1e5, 2e5, 3e5], [1e4, 1.2e4]) for v in (4.0, 7.0)])
    ranges = {"k_front": [1e5, 2e5], "mass": [1e4, 2e4]}
    sobol = SpecRows(SweepSpec.from_table({"samples": {"method": "sobol", "n": 300, "ranges": ranges}}), (5.0,))
    random = SpecRows(SweepSpec.from_table({"samples": {"method": "random", "n": 300, "seed": 7, "ranges": ranges}}), (5.0,))
    low, span = np.array([1e5, 1e4]), np.array([1e5, 1e4])
    cases = [(grid, whole),
             (sobol, np.column_stack([low + sobol_sequence.sample(300, 2) * span, np.full(300, 5.0)])),
             (random, np.column_stack([low + np.random.default_rng(7).random((300, 2)) * span, np.full(300, 5.0)]))]
    for rows, want in cases:
        assert rows.count == want.shape[0]
        for first, stop in ((0, rows.count), (1, 5), (7, 8), (rows.count - 3, rows.count), (5, 5)):
            assert np.array_equal(rows.block(first, stop), want[first:stop].reshape(-1, 3))
        assert rows.sha256() == hashlib.sha256(want.tobytes()).hexdigest()


@pytest.mark.parametrize("table, message", [
    ({"grid": {"k_frnt": [1e5]}}, "sweep.grid.k_frnt is not a sweep parameter; allowed: speed,"),
    ({"grid": {"k_front": []}}, "sweep.grid.k_front must be a non-empty list"),
    ({"grid": {}}, "sweep.grid must be a non-empty table"),
    ({"grid": {"k_front": {"linspace": [1e5, 2e5]}}}, "sweep.grid.k_front.linspace must be [first, last, count]"),
    ({"grid": {"k_front": [-1.0]}}, "sweep.grid.k_front = -1.0 N/m is outside the allowed range"),
    ({"grid": {"speed": [0.0]}}, "sweep.grid.speed = 0.0 m/s must be a positive number"),
    ({"grid": {"k_front": [1e5]}, "samples": {}}, "exactly one of [sweep.grid] and [sweep.samples]"),
    ({"grid": {"k_front": [1e5]}, "chunk": 0}, "sweep.chunk = 0 must be a whole number >= 1"),
    ({"samples": {"method": "lhs"}}, "sweep.samples.method = 'lhs'; allowed values are random, sobol, csv"),
    ({"samples": {"method": "sobol", "n": 4, "ranges": {"mass": [2.0, 1.0]}}}, "lower 2 > upper 1"),
    ({"grid": {"road": [1.0]}}, "sweep.grid.road must be a non-empty list of names"),
    ({"grid": {"load_case": ["full", "full"]}}, "sweep.grid.load_case names a value twice"),
    ({"samples": {"method": "sobol", "n": 4, "ranges": {"road": [1, 2]}}}, "road takes names, so it is a [sweep.grid]"),
])
def test_bad_sweep_sections_are_one_line_errors(table, message):
    with pytest.raises(ParameterError) as err:
        SweepSpec.from_table(table)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_outputs_parse_as_criteria():
    assert parse_output("weighted_rms@4.5").label == "seat@4.5.weighted_rms"
    assert parse_output("peak_deflection@rear_axle").label == "rear_axle.peak_deflection"
    with pytest.raises(ParameterError, match="is not QUANTITY@POINT"):
        parse_output("peak_acceleration")


# -- the engine and the store --------------------------------------------------------------------


def test_rows_match_the_exact_crossing(tmp_path):
    """Stacked rows (>= 8 per chunk) against the matrix-exponential crossing: rel 1e-6."""
    _run(_config(tmp_path, GRID), tmp_path / "store")
    frame = load(tmp_path / "store")
    assert len(frame) == 40 and (frame["status"] == "ok").all() and frame["row"].tolist() == list(range(40))
    bus = Bus.yutong_zk6105()
    for i in (0, 17, 39):
        row = frame.iloc[i]
        exact = exact_halfcar(bus.mass, bus.pitch_inertia, bus.cg_to_front_axle, bus.cg_to_rear_axle, row["k_front"],
                              bus.k_rear, row["c_front"], bus.c_rear, h=0.03, s=10.6, section_length=10.6,
                              v=row["speed"], tail=TAIL)
        peaks = exact_peaks(exact)
        assert row["seat@0.0.peak_acceleration"] == pytest.approx(peaks["front_axle_acceleration"], rel=1e-6)
        assert row["front_axle.peak_deflection"] == pytest.approx(peaks["front_axle_deflection"], rel=1e-6)


def test_in_process_chunks_evaluated_together_equal_each_chunk_alone(tmp_path, monkeypatch):
    """The in-process engine evaluates THREADS chunks at once, each chunk stacked as if alone
    (Crossing.evaluate's blocks): every chunk's values equal its own evaluation bit for bit."""
    from busopt.batch import Crossing
    from busopt.sweep.engine import evaluate_chunk, evaluate_chunks

    problem, X, chunk = problem_of(load_config(_config(tmp_path, GRID)))
    chunks = [X.block(i * chunk, (i + 1) * chunk) for i in range(3)]
    seen, call = [], Crossing._call_stacks
    monkeypatch.setattr(Crossing, "_call_stacks", lambda self, *args: seen.append(len(args[-2])) or call(self, *args))
    together = evaluate_chunks(problem, chunks)
    assert seen == [6]  # one call of the three chunks' stacks (two each)
    for result, rows in zip(together, chunks):
        alone = evaluate_chunk(problem, rows)
        assert np.array_equal(result.values.view(np.int64), alone.values.view(np.int64))
        assert result.errors == alone.errors == ("",) * chunk


def test_a_row_cvodes_fails_on_is_stored_as_failed_and_the_others_succeed(tmp_path):
    # mass = 1e-300 kg is a valid Bus field (> 0) whose accelerations overflow: CVODES fails.
    text = BASE + "[sweep]\noutputs = ['peak_acceleration@0.0']\nchunk = 4\n[sweep.grid]\n" \
                  "mass = [11000.0, 1.0e-300]\nspeed = [5.0, 8.0]\n"
    summary = _run(_config(tmp_path, text), tmp_path / "store")
    frame = load(tmp_path / "store")
    assert summary.failed == 2 and frame["status"].tolist() == ["ok", "ok", "failed", "failed"]
    assert all(e.startswith("CVODES failed") and "CVode returned" in e for e in frame["error"][2:])
    assert frame["error"][:2].tolist() == ["", ""] and np.isnan(frame["seat@0.0.peak_acceleration"][2:]).all()
    good = BASE + "[sweep]\noutputs = ['peak_acceleration@0.0']\n[sweep.grid]\nmass = [11000.0]\nspeed = [5.0, 8.0]\n"
    _run(_config(tmp_path, good, "good.toml"), tmp_path / "good")
    alone = load(tmp_path / "good")["seat@0.0.peak_acceleration"].to_numpy()
    np.testing.assert_allclose(frame["seat@0.0.peak_acceleration"][:2], alone, rtol=1e-12)


CHOICE = """
[bus]
preset = "city-bus-12m"
[run]
tail = 5.0
[sweep]
outputs = ["peak_acceleration@0.0", "peak_deflection@front_axle"]
chunk = 12
[sweep.grid]
road = ["uk-round-top-75", "bump.csv"]
load_case = ["empty", "full"]
k_front = [2.0e5, 3.0e5]
speed = [4.0, 6.0, 8.0]
"""


def test_roads_and_load_cases_as_sweep_parameters(tmp_path):
    """Every row against the CrossingSampler of its own road (a catalogue hump, a profile file)
    and load-case bus, each row alone; names stored as strings; unknown names are one line."""
    from busopt.humps import standard_hump
    from busopt.load_cases import preset_load_cases
    from busopt.road import Profile, Route
    from busopt.sensitivity.samples import CrossingSampler, Criterion

    x = np.linspace(0.0, 3.0, 31)
    (tmp_path / "bump.csv").write_text("x,y\n" + "".join(f"{a},{0.05 * np.sin(np.pi * a / 3) ** 2}\n" for a in x))
    _run(_config(tmp_path, CHOICE), tmp_path / "store")
    frame = load(tmp_path / "store")
    assert len(frame) == 24 and (frame["status"] == "ok").all()
    assert frame["road"].tolist()[::6] == ["uk-round-top-75", "uk-round-top-75", f"{tmp_path}/bump.csv", f"{tmp_path}/bump.csv"]
    cases = preset_load_cases("city-bus-12m")
    roads = {"uk-round-top-75": Route.single(standard_hump("uk-round-top-75").feature),
             f"{tmp_path}/bump.csv": Route.single(Profile.from_csv(tmp_path / "bump.csv"))}
    criteria = (Criterion("peak_acceleration", 0.0), Criterion("peak_deflection", "front_axle"))
    for i in (0, 7, 14, 23):
        row = frame.iloc[i]
        alone = CrossingSampler(cases[row["load_case"]], roads[row["road"]], ("k_front", "speed"), criteria, tail=5.0)
        want = alone.evaluate([[row["k_front"], row["speed"]]])[0]
        got = row[["seat@0.0.peak_acceleration", "front_axle.peak_deflection"]].to_numpy(float)
        np.testing.assert_allclose(got, want, rtol=1e-12)
    for bad, message in ((CHOICE.replace('"empty", "full"', '"empty", "crowded"'), "'crowded' is not a load case of "
                          "city-bus-12m; allowed: empty, seated, full"),
                         (CHOICE.replace('"uk-round-top-75", "bump.csv"', '"uk-hump"'), "'uk-hump' is neither a "
                          "catalogue hump")):
        with pytest.raises(ParameterError, match=message):
            problem_of(load_config(_config(tmp_path, bad, "bad.toml")))


ROAD_FIELDS = BASE + """
[sweep]
outputs = ["peak_acceleration@0.0", "peak_deflection@front_axle"]
[sweep.grid]
road.amplitude = [0.02, 0.04]                 # unquoted: TOML's table road = {amplitude = ...}
"road.wavelength" = [8.0, 10.6]
speed = [6.0]
"""


def test_road_fields_as_sweep_parameters_match_the_exact_crossing_of_that_road(tmp_path):
    """Each road.amplitude x road.wavelength row (a row alone: its own road) against the
    matrix-exponential crossing of that cosine section (tests/exact.py), rel 1e-6; a Watts hump's
    road.height row against busopt.simulate of the hump built directly."""
    from busopt.road import Hump, Route
    from busopt.simulate import simulate

    _run(_config(tmp_path, ROAD_FIELDS), tmp_path / "store")
    frame = load(tmp_path / "store")
    assert frame[["road.amplitude", "road.wavelength"]].to_numpy().tolist() == [[0.02, 8.0], [0.02, 10.6],
                                                                                [0.04, 8.0], [0.04, 10.6]]
    assert (frame["status"] == "ok").all()
    bus = Bus.yutong_zk6105()
    outputs = ["seat@0.0.peak_acceleration", "front_axle.peak_deflection"]
    for i in (0, 3):  # the exact peaks are refined between samples: 201 a phase give them to 1e-13
        row = frame.iloc[i]
        exact = exact_halfcar(bus.mass, bus.pitch_inertia, bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.k_front,
                              bus.k_rear, bus.c_front, bus.c_rear, h=row["road.amplitude"], s=row["road.wavelength"],
                              section_length=row["road.wavelength"], v=6.0, tail=TAIL, n_per_phase=201)
        peaks = exact_peaks(exact, quantities=("front_axle_acceleration", "front_axle_deflection"))
        np.testing.assert_allclose(row[outputs].to_numpy(float), list(peaks.values()), rtol=1e-6)
    # The model is linear in the road height: rows 1 and 2 are rows 3 and 0 at half and twice the amplitude.
    values = frame[outputs].to_numpy()
    np.testing.assert_allclose(values[[1, 2]], values[[3, 0]] * [[0.5], [2.0]], rtol=1e-6)
    hump = ("[road]\ntype = 'hump'\nheight = 0.075\nchord = 3.7\n[run]\ntail = 5.0\n[sweep]\n"
            "outputs = ['peak_deflection@rear_axle']\n[sweep.grid]\n'road.height' = [0.05]\nspeed = [5.0]\n")
    _run(_config(tmp_path, hump, "hump.toml"), tmp_path / "hump")
    got = load(tmp_path / "hump")["rear_axle.peak_deflection"][0]
    direct = simulate(bus, Route.single(Hump(0.05, 3.7)), 5.0, tail=5.0).peak("rear_axle", "deflection")
    assert got == pytest.approx(direct, rel=1e-6)


def test_sampled_road_fields_valid_alone_but_not_together_fail_that_row(tmp_path):
    (tmp_path / "rows.csv").write_text("road.height,road.chord\n0.05,3.7\n1.0,1.5\n")
    text = ("[road]\ntype = 'hump'\nheight = 0.075\nchord = 3.7\n[run]\ntail = 5.0\nspeeds = [5.0]\n[sweep]\n"
            "outputs = ['peak_deflection@rear_axle']\n[sweep.samples]\nmethod = 'csv'\nfile = 'rows.csv'\n")
    summary = _run(_config(tmp_path, text), tmp_path / "store")
    frame = load(tmp_path / "store")
    assert summary.failed == 1 and frame["status"].tolist() == ["ok", "failed"]
    assert frame["error"][1] == ("ParameterError: road.height = 1.0 m must not exceed half the chord (0.75 m) for a "
                                 "circular-arc hump")
    assert frame["rear_axle.peak_deflection"][0] > 0 and np.isnan(frame["rear_axle.peak_deflection"][1])


TWO_FEATURES = ROAD_FIELDS.replace('type = "cosine-section"\namplitude = 0.03\nwavelength = 10.6\nperiods = 1\n',
                                  "features = [{type = 'hump', height = 0.075, chord = 3.7},\n"
                                  "            {type = 'hump', height = 0.075, chord = 3.7, position = 30.0}]\n")
TWO_ROADS = ROAD_FIELDS.replace("[road]\n", "[[roads]]\nname = 'a'\n").replace(
    "[run]", "[[roads]]\nname = 'b'\ntype = 'hump'\nheight = 0.075\nchord = 3.7\n[run]")


@pytest.mark.parametrize("text, message", [
    (ROAD_FIELDS.replace("road.amplitude", "road.height"), "sweep: road.height is not a field of the road "
     "(cosine-section); allowed: road.amplitude, road.wavelength"),
    (TWO_FEATURES, "sweep: road.amplitude is a field of the road feature, but the config has 2 features"),
    (TWO_ROADS, "is a field of the road feature, but the config has 2 roads; road fields need one [road]"),
    (ROAD_FIELDS.replace("[0.02, 0.04]", "[0.02, -0.04]"), "sweep.grid.road.amplitude: road.amplitude = -0.04 m "
     "must be > 0"),
    (ROAD_FIELDS.replace("speed = [6.0]", "road = ['uk-round-top-75']").replace("road.amplitude =", '"road.amplitude" ='),
     "which sweep.grid.road replaces"),
])
def test_bad_road_fields_are_one_line_errors(tmp_path, text, message):
    with pytest.raises(ParameterError) as err:
        problem_of(load_config(_config(tmp_path, text)))
    assert message in str(err.value) and "\n" not in str(err.value)


LIMITS = BASE + """
[speed_limit]
v_min = 2.0
v_max = 14.0
scan_step = 0.5
[sweep]
outputs = ["recommended_limit", "criterion_at_v_min"]
[sweep.grid]
k_front = [1.5e5, 3.0e5]
road.amplitude = [0.03, 0.2]
"""


def test_speed_limits_per_row_equal_the_speed_limit_search_of_that_bus_and_road(tmp_path):
    """Every row against busopt.speed_limit.speed_limits called directly for the row's bus and
    road; the 0.2 m road is uncomfortable at v_min: failed, with the search's own message."""
    import dataclasses

    from busopt.speed_limit import speed_limits

    cfg = load_config(_config(tmp_path, LIMITS))
    summary = _run(_config(tmp_path, LIMITS), tmp_path / "store")
    # a row is a search of many crossings: its rate is in rows/s, not crossings/s
    assert summary.crossings_per_second is None and summary.rows_per_second > 0
    assert summary.rate().endswith(" rows/s") and summary.to_dict()["rows_per_second"] == summary.rows_per_second
    frame = load(tmp_path / "store")
    assert list(frame.columns) == ["row", "k_front", "road.amplitude", "recommended_limit", "criterion_at_v_min",
                                   "status", "error"]
    assert frame["status"].tolist() == ["ok", "failed", "ok", "failed"]
    for _, row in frame.iterrows():
        feature = dataclasses.replace(cfg.route.features[0][1], amplitude=row["road.amplitude"])
        route = dataclasses.replace(cfg.route, features=((cfg.route.features[0][0], feature),))
        want = speed_limits(cfg.bus.replace(k_front=row["k_front"]), [route], cfg.speed_limit, model=cfg.model,
                            tail=cfg.tail, options=cfg.options, criterion=cfg.criterion, seats=cfg.seat_positions)
        road = want.roads[0]
        assert row["criterion_at_v_min"] == road.criterion_at_v_min
        if want.success:
            assert row["recommended_limit"] == road.recommended_limit and 2.0 < road.recommended_limit < 14.0
        else:
            assert np.isnan(row["recommended_limit"]) and row["error"] == want.message
            assert "already at v_min = 2 m/s" in row["error"]
    without = LIMITS.replace("[speed_limit]\nv_min = 2.0\nv_max = 14.0\nscan_step = 0.5\n", "")
    for text, message in ((without, "sweep.outputs recommended_limit, criterion_at_v_min need a [speed_limit] "
                                    "section"),):
        with pytest.raises(ParameterError) as err:
            problem_of(load_config(_config(tmp_path, text, "bad.toml")))
        assert message in str(err.value)
    for table, message in (({"grid": {"speed": [4.0]}, "outputs": ["recommended_limit"]}, "are a search per "
                            "row over its own speeds"),
                           ({"grid": {"mass": [1e4]}, "outputs": ["recommended_limit", "vdv@1.0"]}, "mixes limit "
                            "outputs"),
                           ({"grid": {"mass": [1e4]}, "outputs": ["optimum.k_front", "recommended_limit"]}, "mixes "
                            "limit outputs")):
        with pytest.raises(ParameterError, match=message):
            SweepSpec.from_table(table)


OPTIMA = BASE + """speeds = [6.0]
[optimize]
starts = 1
scan_points = 5
[sweep]
outputs = ["optimum.objective", "optimum.k_front", "optimum.k_rear"]
[sweep.grid]
mass = [11000.0, 13000.0]
"""


def test_an_optimisation_per_row_equals_optimize_called_directly(tmp_path):
    from busopt.optimize import optimize

    cfg = load_config(_config(tmp_path, OPTIMA))
    _run(_config(tmp_path, OPTIMA), tmp_path / "store")
    frame = load(tmp_path / "store")
    assert (frame["status"] == "ok").all() and len(frame) == 2
    for _, row in frame.iterrows():
        want = optimize(cfg.bus.replace(mass=row["mass"]), cfg.routes, cfg.speeds, cfg.optimize, model=cfg.model,
                        tail=cfg.tail, options=cfg.options, criterion=cfg.criterion, seats=cfg.seats)
        assert want.success
        assert row[["optimum.objective", "optimum.k_front", "optimum.k_rear"]].tolist() == [want.objective,
                                                                                         want.k_front, want.k_rear]
    with pytest.raises(ParameterError) as err:
        problem_of(load_config(_config(tmp_path, OPTIMA.replace("[optimize]\nstarts = 1\nscan_points = 5\n", ""),
                                       "bad.toml")))
    assert "sweep.outputs optimum.objective, optimum.k_front, optimum.k_rear need an [optimize] section" in str(err.value)


def test_an_optimisation_row_that_cannot_be_posed_is_stored_failed_with_its_message(tmp_path):
    """A row whose design space is empty (no spring meets the sag bounds at that mass) is stored as
    failed with optimize's own message; the sweep goes on."""
    _run(_config(tmp_path, OPTIMA.replace("mass = [11000.0, 13000.0]", "mass = [1.0e-300]")), tmp_path / "store")
    frame = load(tmp_path / "store")
    assert frame["status"].tolist() == ["failed"] and np.isnan(frame["optimum.objective"]).all()
    assert frame["error"][0].startswith("ParameterError: optimize.sag_bounds") and "\n" not in frame["error"][0]


def test_resume_skips_stored_chunks_and_a_left_over_temporary(tmp_path):
    cfg = _config(tmp_path, GRID)
    _run(cfg, tmp_path / "full")
    partial = tmp_path / "partial"
    problem, rows, chunk = problem_of(load_config(cfg))
    config = sweep_config(problem, problem.parameters, rows, chunk)
    store = Store(partial, config)
    X = rows.block(0, rows.count)
    with open_engine() as engine:
        store.begin()
        for first, result in engine.map(problem, [(0, X[:10]), (20, X[20:30])]):
            store.write_chunk(chunk_name(store.digest, first, X[first:first + 10]), first, problem.parameters,
                              X[first:first + 10], config["outputs"], result.values, result.errors)
    (partial / "chunks" / ".deadbeef.parquet.0000.tmp").write_bytes(b"half a chunk")
    summary = _run(cfg, partial, resume=True)
    assert (summary.skipped, summary.chunks) == (20, 2)
    assert not list((partial / "chunks").glob(".*"))
    _same_rows(load(partial), load(tmp_path / "full"))
    assert json.loads((partial / "manifest.json").read_text())["config"] == config


def test_a_store_is_never_overwritten_and_resume_refuses_another_config(tmp_path):
    cfg = _config(tmp_path, GRID)
    _run(cfg, tmp_path / "store")
    with pytest.raises(ParameterError, match="already exists; add --resume"):
        _run(cfg, tmp_path / "store")
    other = _config(tmp_path, GRID.replace("periods = 1", "periods = 2"), "other.toml")
    with pytest.raises(ParameterError, match="was made from a different config"):
        _run(other, tmp_path / "store", resume=True)
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("mine")
    with pytest.raises(ParameterError, match="is not a sweep store"):
        _run(cfg, tmp_path / "notes", resume=True)


def test_without_the_cluster_extra_one_line_says_how_to_install_it(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # None in sys.modules: the import fails
    with pytest.raises(ParameterError) as err, open_engine(workers=2):
        pass
    assert str(err.value) == "busopt sweep --workers/--scheduler needs distributed: pip install 'busopt[cluster]'"
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    with pytest.raises(ParameterError, match=r"^busopt sweep needs pyarrow: pip install 'busopt\[cluster\]'$"):
        Store(tmp_path / "store", {})
    assert not (tmp_path / "store").exists()
    with open_engine() as engine:  # the in-process engine needs neither
        assert engine.name == "in-process"


# -- the command line ------------------------------------------------------------------------------


def _listing(folder):
    return sorted((p.relative_to(folder).as_posix(), p.stat().st_mtime_ns) for p in folder.rglob("*"))


@pytest.mark.parametrize("extra, args, message", [
    ("[sweep.grid]\nk_frnt = [1.0e5]\n", [], "sweep.grid.k_frnt is not a sweep parameter"),
    ("[sweep.grid]\nk_front = []\n", [], "sweep.grid.k_front must be a non-empty list"),
    ("[sweep.grid]\nk_front = [1.0e5]\n", ["--resume", "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"],
     "cannot be reached within 1 s"),
    ("[sweep.grid]\nk_front = [1.0e5, 2.0e5]\n", ["--resume"], "was made from a different config"),
    ("[sweep.grid]\nroad.chord = [3.0]\n", [], "sweep: road.chord is not a field of the road (cosine-section)"),
    ("outputs = ['recommended_limit']\n[sweep.grid]\nk_front = [1.0e5]\n", [], "need a [speed_limit] section"),
])
def test_cli_bad_input_is_one_line_exit_2_and_the_store_untouched(tmp_path, extra, args, message):
    store = tmp_path / "store"
    _run(_config(tmp_path, BASE + "[sweep]\n[sweep.grid]\nk_front = [1.0e5]\n", "ok.toml"), store)
    before = _listing(store)
    proc = run_busopt("sweep", _config(tmp_path, BASE + "[sweep]\n" + extra), "--out", store, *args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("busopt: error: ") and message in proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stdout == ""
    assert _listing(store) == before


def test_cli_sigkill_mid_run_then_resume_equals_an_uninterrupted_run(tmp_path):
    cfg = _config(tmp_path, GRID.replace("chunk = 10", "chunk = 8"))
    code, stderr, _ = interrupt_busopt("sweep", cfg, "--out", tmp_path / "killed", when="rows stored", sig=signal.SIGKILL,
                                       cwd=tmp_path)
    assert code == -signal.SIGKILL, stderr
    stored = len(load(tmp_path / "killed"))
    assert 8 <= stored < 40 and stored % 8 == 0
    proc = run_busopt("sweep", cfg, "--out", tmp_path / "killed", "--resume", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["skipped_stored_rows"] == stored and result["failed"] == 0 and result["figure"] == "sweep.png"
    _run(cfg, tmp_path / "whole")
    _same_rows(load(tmp_path / "killed"), load(tmp_path / "whole"))


# -- a real LocalCluster of 2 workers (one per module: it takes a few seconds to start) -------------


@pytest.fixture(scope="module")
def cluster():
    with open_engine(workers=2) as engine:
        yield engine


FAILING = GRID.replace("c_front = [0.0, 8000.0]", "mass = [11000.0, 1.0e-300]")


def test_the_cluster_gives_the_in_process_rows_bit_for_bit(tmp_path, cluster):
    assert cluster.workers == 2 and cluster.name == "LocalCluster of 2 workers"
    cfg = _config(tmp_path, FAILING)
    summary = _run(cfg, tmp_path / "cluster", engine=cluster)
    assert summary.rows == 40 and summary.failed == 20 and summary.chunks == 4
    _run(cfg, tmp_path / "local")
    frame = load(tmp_path / "cluster")
    assert (frame["status"] == np.where(frame["mass"] < 1, "failed", "ok")).all()
    _same_rows(frame, load(tmp_path / "local"))


def test_a_worker_is_one_core_its_maps_on_one_thread(tmp_path, cluster):
    """busopt's workers are single-threaded: their CasADi maps run on one thread (two workers on two
    cores would otherwise run four), while this process keeps its THREADS; the rows stay equal
    (the test above)."""
    from busopt import threads

    _run(_config(tmp_path, GRID), tmp_path / "cluster", engine=cluster)
    assert set(cluster.client.run(lambda: threads.MAP_THREAD_LIMIT).values()) == {1}
    assert threads.MAP_THREAD_LIMIT is None and threads.map_threads(8, 2) == 2
    threads.limit_map_threads(1)
    try:
        assert threads.map_threads(8, 2) == 1
    finally:
        threads.limit_map_threads(None)


def test_the_cluster_gives_road_field_and_limit_rows_bit_for_bit(tmp_path, cluster):
    """Rows of road fields (a route per row group, pickled with the problem) and limit searches
    (the search pickled with the problem) on the 2 workers, against in process."""
    for name, text in (("fields", ROAD_FIELDS.replace("[sweep]", "[sweep]\nchunk = 2")),
                       ("limits", LIMITS.replace("[sweep]", "[sweep]\nchunk = 2"))):
        cfg = _config(tmp_path, text, f"{name}.toml")
        summary = _run(cfg, tmp_path / f"{name}-cluster", engine=cluster)
        assert summary.chunks == 2 and summary.failed == (2 if name == "limits" else 0)
        _run(cfg, tmp_path / f"{name}-local")
        _same_rows(load(tmp_path / f"{name}-cluster"), load(tmp_path / f"{name}-local"))


def test_the_cluster_gives_optimisation_rows_bit_for_bit(tmp_path, cluster):
    """A whole optimisation a row (IPOPT through CasADi in the worker) gives the in-process row."""
    cfg = _config(tmp_path, OPTIMA)
    _run(cfg, tmp_path / "cluster", engine=cluster)
    _run(cfg, tmp_path / "local")
    frame = load(tmp_path / "cluster")
    assert (frame["status"] == "ok").all() and len(frame) == 2
    _same_rows(frame, load(tmp_path / "local"))


def test_a_worker_killed_mid_run_loses_nothing(tmp_path, cluster):
    import os

    cfg = _config(tmp_path, GRID.replace("chunk = 10", "chunk = 4"))
    problem, X, chunk = problem_of(load_config(cfg))
    store = Store(tmp_path / "store", sweep_config(problem, problem.parameters, X, chunk))
    pids = cluster.client.run(os.getpid)
    killed = []

    class KillOnce:
        name, workers = cluster.name, cluster.workers

        def map(self, problem, tasks):
            for item in cluster.map(problem, tasks):
                if not killed:
                    victim = sorted(pids.values())[0]
                    os.kill(victim, signal.SIGKILL)
                    killed.append(victim)
                yield item

    summary = run_sweep(problem, X, store, KillOnce(), chunk=chunk)
    assert killed and summary.chunks == 10 and summary.failed == 0
    _run(cfg, tmp_path / "local")
    _same_rows(load(tmp_path / "store"), load(tmp_path / "local"))


def test_cli_ctrl_c_keeps_the_stored_chunks_for_resume(tmp_path):
    cfg = _config(tmp_path, GRID.replace("chunk = 10", "chunk = 8"))
    code, stderr, _ = interrupt_busopt("sweep", cfg, "--out", tmp_path / "store", when="rows stored", cwd=tmp_path)
    assert code == 130, stderr
    assert stderr.splitlines()[-1] == (f"busopt: interrupted by SIGINT; the chunks stored so far are in "
                                       f"{tmp_path / 'store'}: run again with --resume to finish")
    assert len(load(tmp_path / "store")) >= 8 and not (tmp_path / "store" / "summary.json").exists()


def test_the_figure_draws_a_grid_as_a_map_and_samples_as_points(tmp_path):
    from busopt.plotting_sweep import draw_sweep

    _run(_config(tmp_path, GRID), tmp_path / "store")
    frame = load(tmp_path / "store")
    columns = ["k_front", "c_front", "speed"]
    two = draw_sweep(frame, "front_axle.peak_deflection", columns, "k_front", "speed").axes[0]
    (mesh,) = two.collections
    assert mesh.get_array().size == 4 * 5  # the k_front x speed cells, each the mean over c_front
    means = frame.groupby(["speed", "k_front"])["front_axle.peak_deflection"].mean().to_numpy()
    np.testing.assert_allclose(np.asarray(mesh.get_array()).ravel(), means, rtol=1e-15)
    one = draw_sweep(frame, "front_axle.peak_deflection", columns, "speed").axes[0]
    assert len(one.lines) == 8 and one.get_xlabel() == "speed [m/s]"  # 4 k_front x 2 c_front lines
    assert one.get_ylabel() == "front_axle.peak_deflection [m]" and two.get_xlabel() == "k_front [N/m]"
    assert two.get_title().endswith("each cell the mean over c_front)")


def test_the_global_analysis_runs_on_the_same_engine(cluster):
    """Morris screening of the sensitivity command, its rows on the 2-worker cluster and in one batch:
    the same means of |elementary effects| within the stacked tolerances (differences ~1e-9)."""
    from busopt.comfort import ComfortCriterion
    from busopt.sensitivity.further import global_section
    from busopt.sensitivity.settings import SensitivitySettings

    cfg = load_config(None, overrides=["road.periods=1", f"run.tail={TAIL}"])
    settings = SensitivitySettings.from_table({"method": "morris", "samples": 4,
                                               "ranges": {"k_front": [1.2e5, 1.8e5], "speed": [5.0, 9.0]}})
    run = dict(speeds=(6.0,), model="halfcar", tail=TAIL, options=cfg.options, seats=(0.0, 9.0),
               criterion=ComfortCriterion())
    alone = global_section(cfg.bus, cfg.routes, settings, **run)
    spread = global_section(cfg.bus, cfg.routes, settings, engine=cluster, **run)
    assert alone["method"] == spread["method"] == "morris (SALib elementary effects)"
    assert alone["evaluations"] == spread["evaluations"] == 4 * 3
    values = {k: [v for o in r["mu_star"].values() for v in o.values()] for k, r in (("a", alone), ("s", spread))}
    assert len(values["a"]) == 2 * 4 and max(values["a"]) > 0  # 4 criteria x 2 parameters
    np.testing.assert_allclose(values["s"], values["a"], rtol=1e-6, atol=1e-12)


def test_cli_sensitivity_refuses_an_unreachable_scheduler_before_any_analysis(tmp_path):
    proc = run_busopt("sensitivity", "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1",
                      "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("busopt: error: --scheduler 'tcp://127.0.0.1:9' cannot be reached within 1 s")
    assert not (tmp_path / "out").exists() and list(tmp_path.iterdir()) == []


def test_workers_alone_means_one_worker_per_core():
    import os

    from busopt.cli import build_parser
    parse = build_parser().parse_args
    assert parse(["sweep", "--workers"]).workers == (os.cpu_count() or 1)
    assert parse(["sweep", "--workers", "3"]).workers == 3 and parse(["sweep"]).workers is None
    assert parse(["sensitivity", "--workers"]).workers == (os.cpu_count() or 1)


def test_the_cluster_s_workers_run_without_dask_s_malloc_trim_threshold(cluster):
    """Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536, which made every task ~1.3x slower (page
    faults on every large array): busopt's LocalCluster leaves it unset; other clusters are warned."""
    from busopt.sweep.engine import environment, trim_warning

    assert set(cluster.client.run(environment, "MALLOC_TRIM_THRESHOLD_").values()) == {None}
    assert cluster.warning is None and trim_warning({"a": None}) is None
    text = trim_warning({"tcp://a": "65536", "tcp://b": None})
    assert text.startswith("1 of 2 workers run with MALLOC_TRIM_THRESHOLD_=65536") and "\n" not in text


@pytest.mark.parametrize("m, inertia, kf, kr", [(12000.0, 1.5e5, 1.5e5, 1.5e5), (1e-300, 1.5e5, 1.5e5, 1.5e5),
                                                (5e-324, 1.5e5, 1e9, 1e9), (1e6, 1e8, 1e-300, 1e9), (1e-300, 1e8, 1e-3, 1e9)])
def test_the_halfcar_frequency_estimate_holds_at_extreme_rows(m, inertia, kf, kr):
    """The eigenvalues of M^-1 K against the textbook roots in 800-digit decimals (a sweep row of
    1e-300 kg overflowed the float roots' square and then took the square root of NaN)."""
    import decimal
    import warnings

    from busopt.models.halfcar import _eigenvalues

    with decimal.localcontext(decimal.Context(prec=800, Emax=10**6, Emin=-10**6)):
        m_, i_, b_, c_, kf_, kr_ = (decimal.Decimal(x) for x in (m, inertia, 4.0, 5.0, kf, kr))
        a11, a22 = (kf_ + kr_) / m_, (kf_ * b_ * b_ + kr_ * c_ * c_) / i_
        disc = ((a11 - a22) ** 2 + 4 * (kf_ * b_ - kr_ * c_) ** 2 / (m_ * i_)).sqrt()
        want = [(a11 + a22 - disc) / 2, (a11 + a22 + disc) / 2]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = _eigenvalues(m, inertia, 4.0, 5.0, kf, kr)
    for g, w in zip(got, want):
        if w > decimal.Decimal(np.finfo(float).max):
            assert g == np.inf  # the root exceeds the float range: inf, never NaN or an error
        else:
            assert abs(float(w) / g - 1) < 1e-14


def test_progress_is_a_live_bar_on_a_terminal_and_lines_elsewhere():
    import io

    from busopt.sweep.run import Progress

    stream = io.StringIO()
    bar = Progress(100, 36, 1, 2, live=True, stream=stream)
    bar.update(32, 1)
    bar.update(32, 0)
    bar.close()
    text = stream.getvalue()
    assert "100/100" in text and "1 failed" in text and "row/s" in text and "\r" in text  # redrawn in place
    lines = []
    log = Progress(100, 36, 2, 2, lines=lines.append)
    log.update(32, 1)
    log.update(32, 0)
    assert lines[0] == "sweep: 36 of 100 rows already stored, 64 to go" and len(lines) == 3
    assert lines[-1].startswith("sweep: 100/100 rows stored (1 failed), ") and lines[-1].endswith("ETA 0 s")


def test_the_store_writer_thread_writes_in_order_and_raises_a_failed_write():
    """Chunks are written by a thread of their own (an fsync no longer holds up the tasks); a write
    that fails is raised to the sweep, and the writes after it are not attempted."""
    from busopt.sweep.run import ChunkWriter

    class Store:
        def __init__(self):
            self.written = []

        def write_chunk(self, name, *rest):
            if name == "bad":
                raise OSError("disk full")
            self.written.append(name)

    store, told = Store(), []
    writer = ChunkWriter(store, lambda rows, failed: told.append((rows, failed)))
    for name, errors in (("a", ("", "")), ("b", ("x",)), ("c", ())):
        writer.write(name, 0, (), None, (), None, errors)
    writer.close()
    assert store.written == ["a", "b", "c"] and told == [(2, 0), (1, 1), (0, 0)]
    writer = ChunkWriter(store)
    writer.write("bad", 0, (), None, (), None, ())
    writer.write("after", 0, (), None, (), None, ())  # queued before the failure may be seen, never written
    with pytest.raises(OSError, match="disk full"):
        writer.close()
    assert store.written == ["a", "b", "c"]
