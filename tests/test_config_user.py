"""What a new user meets in the config: default seats that follow the bus, one file for every
command, range-checked solver settings, ``--set`` overrides, profile CSV headers, and one-line
errors that name the key. CLI behaviour is checked through the installed ``busopt`` executable."""

from __future__ import annotations

import json

import numpy as np
import pytest

from busopt.bus import Bus, ParameterError
from busopt.config import apply_overrides, load_config, parse_override
from busopt.optimize.settings import OptimizeSettings
from busopt.road import Profile
from busopt.simulate import SolverOptions
from busopt.speed_limit import SpeedLimitSettings

from busopt_exe import run_busopt

#: A bus shorter than the paper's (b = 4 m, c = 2.5 m: body [-0.5, 7] m), without [seats].
SHORT_BUS = """
[bus]
cg_to_front_axle = 4.0
cg_to_rear_axle = 2.5
[run]
speeds = [6.0]
"""

#: Every documented section in one file.
EVERY_SECTION = """
[bus]
preset = "city-bus-12m"
[seats]
positions = [-2.0, 3.0, 8.5]
[comfort]
metric = "peak"
limit = 3.0
[road]
type = "bump"
height = 0.05
length = 2.0
[run]
speeds = [6.0]
tail = 5.0
[speed_limit]
v_min = 2.0
v_max = 6.0
scan_step = 1.0
[optimize]
scan_points = 3
starts = 1
max_iter = 5
"""


def _write(tmp_path, text: str, name: str = "cfg.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _one_line_error(proc, *fragments):
    """The process exited 2 with one ``busopt: error:`` line containing every fragment."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("busopt: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


# -- item 2: default seats follow the bus ------------------------------------------------------------


def test_default_seats_follow_the_bus():
    assert Bus.yutong_zk6105().default_seats() == (0.0, 4.5, 9.0)  # the paper's axles
    assert Bus.city_bus_12m().default_seats() == (-2.2, 2.95, 8.8)  # the overhangs are covered
    short = Bus.yutong_zk6105().replace(cg_to_front_axle=4.0, cg_to_rear_axle=2.5)
    assert short.default_seats() == (0.0, 3.25, 6.5)
    rng = np.random.default_rng(7)
    for _ in range(200):
        bus = Bus.yutong_zk6105().replace(
            cg_to_front_axle=float(rng.uniform(0.01, 8)), cg_to_rear_axle=float(rng.uniform(0.01, 8)),
            front_overhang=float(rng.uniform(0, 4)), rear_overhang=float(rng.uniform(0, 4)))
        first, last = bus.body_range
        seats = bus.default_seats()
        assert first <= seats[0] < seats[1] < seats[2] <= last, (bus, seats)


def test_short_bus_simulates_at_seats_on_its_body(tmp_path):
    proc = run_busopt("simulate", _write(tmp_path, SHORT_BUS), "--out", tmp_path / "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    points = json.loads(proc.stdout)["runs"][0]["points"]
    assert set(points) == {"front_axle", "rear_axle", "seat@0.0", "seat@3.25", "seat@6.5"}


def test_short_bus_speed_limit_uses_seats_on_its_body(tmp_path):
    proc = run_busopt("speed-limit", _write(tmp_path, SHORT_BUS), "--out", tmp_path / "out", "--json",
                      "--set", "speed_limit.v_max=8.0", "--set", "speed_limit.scan_step=1.0", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["success"]


def test_short_bus_optimize_passes_the_seat_check(tmp_path):
    proc = run_busopt("optimize", _write(tmp_path, SHORT_BUS), "--out", tmp_path / "out", "--set", "optimize.scan_points=3",
                      "--set", "optimize.starts=1", "--set", "optimize.max_iter=3", cwd=tmp_path)
    # Three IPOPT iterations need not converge (exit 1); the run must get past the seats.
    assert proc.returncode in (0, 1), proc.stderr
    assert "off the body" not in proc.stderr
    seats = json.loads((tmp_path / "out" / "result.json").read_text())["seats"]
    assert seats == {"objective": ["seat@6.5"], "comfort": ["seat@0.0", "seat@3.25", "seat@6.5"]}


def test_city_bus_default_seats_include_the_overhangs(tmp_path):
    proc = run_busopt("simulate", "--set", "bus.preset=city-bus-12m", "--set", "run.speeds=[6]",
                      "--out", tmp_path / "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert {"seat@-2.2", "seat@2.95", "seat@8.8"} <= set(json.loads(proc.stdout)["runs"][0]["points"])


# -- item 3: one config file drives every command ---------------------------------------------------------


@pytest.mark.parametrize("command", ["simulate", "comfort", "loads", "speed-limit"])
def test_every_command_accepts_every_section(tmp_path, command):
    proc = run_busopt(command, _write(tmp_path, EVERY_SECTION), "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out").is_dir()


def test_load_config_checks_every_section():
    cfg = load_config(overrides=["speed_limit.v_max=7.0", "optimize.starts=2"])
    assert isinstance(cfg.speed_limit, SpeedLimitSettings) and cfg.speed_limit.v_max == 7.0
    assert isinstance(cfg.optimize, OptimizeSettings) and cfg.optimize.starts == 2
    assert cfg.optimize.speed_limit.v_max == 7.0


@pytest.mark.parametrize("command", ["simulate", "comfort", "loads", "speed-limit", "optimize"])
def test_a_typo_in_any_section_stops_every_command(tmp_path, command):
    cfg = _write(tmp_path, "[optimize]\nstrats = 3\n")
    proc = run_busopt(command, cfg, "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "unknown key optimize.strats")
    assert not (tmp_path / "out").exists()


def test_an_unknown_section_stays_an_error(tmp_path):
    proc = run_busopt("loads", _write(tmp_path, "[speedlimit]\nv_max = 3.0\n"), "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "unknown key config.speedlimit")


def test_a_section_that_is_not_a_table_is_named(tmp_path):
    proc = run_busopt("loads", _write(tmp_path, "optimize = 3\n"), "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "optimize must be a table [optimize]")


# -- item 4: solver settings are range-checked ----------------------------------------------------------


@pytest.mark.parametrize(
    "setting, fragment",
    [
        ("run.abstol=1.0", "run.abstol = 1.0 is outside the allowed range [1e-16, 1e-05]"),
        ("run.reltol=1.0", "run.reltol = 1.0 is outside the allowed range [1e-14, 0.001]"),
        ("run.reltol=10", "run.reltol = 10 is outside the allowed range"),
        ("run.reltol=1e-16", "run.reltol = 1e-16 is outside"),
        ("run.sample_spacing=1e-4", "run.sample_spacing = 0.0001 m is outside the allowed range [0.001, inf]"),
        ("run.min_samples=2", "run.min_samples = 2 is outside the allowed range [3, 100000]"),
        ("run.min_samples=4.5", "run.min_samples must be a whole number"),
        ("run.method='rk4'", "run.method = 'rk4'"),
        ("optimize.nlp_reltol=0.1", "optimize.nlp_reltol = 0.1 is outside the allowed range [1e-14, 0.001]"),
        ("optimize.tol=1", "optimize.tol = 1.0 is outside the allowed range [1e-14, 0.01]"),
        ("optimize.constraint_tolerance=0.5", "optimize.constraint_tolerance = 0.5 is outside"),
        ("speed_limit.tolerance=1e-12", "speed_limit.tolerance = 1e-12 m/s must be >= 1e-09 m/s"),
        ("speed_limit.scan_step=1e-4", "speed_limit.scan_step = 0.0001 m/s must be >= 0.001 m/s"),
    ],
)
def test_nonsense_solver_settings_are_rejected(tmp_path, setting, fragment):
    proc = run_busopt("simulate", "--set", setting, "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, fragment)
    assert not (tmp_path / "out").exists()


def test_abstol_from_the_file_is_rejected_too(tmp_path):
    proc = run_busopt("simulate", _write(tmp_path, "[run]\nabstol = 1.0\n"), "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "run.abstol = 1.0")


def test_solver_ranges_keep_every_accepted_edge():
    for options in (SolverOptions(reltol=1e-3, abstol=1e-5), SolverOptions(reltol=1e-14, abstol=1e-16),
                    SolverOptions(sample_spacing=1e9, min_samples=11), SolverOptions(sample_spacing=1e-3)):
        options.loosened(1e-6)  # the scans' loosened copies stay valid
    with pytest.raises(ParameterError, match="run.min_samples must be a whole number"):
        SolverOptions(min_samples=True)


# -- item 11: a bad nlpsol option is one line ------------------------------------------------------------


@pytest.mark.parametrize(
    "table, fragment",
    [
        ('{"ipopt.frobnicate" = 1}', "optimize.nlpsol_options.ipopt.frobnicate = 1 is refused by casadi.nlpsol "
                                     "(ipopt): No such IPOPT option: frobnicate"),
        ('{frobnicate = 1}', "optimize.nlpsol_options.frobnicate = 1 is refused by casadi.nlpsol (ipopt): "
                             "Unknown option: frobnicate"),
        ('{"ipopt.tol" = -1.0}', 'optimize.nlpsol_options.ipopt.tol = -1.0 is refused'),
    ],
)
def test_bad_nlpsol_option_is_one_line(tmp_path, table, fragment):
    cfg = _write(tmp_path, f"[run]\nspeeds = [6.0]\n[optimize]\nnlpsol_options = {table}\n")
    proc = run_busopt("optimize", cfg, "--out", tmp_path / "out", "--json", cwd=tmp_path)
    _one_line_error(proc, fragment)
    assert proc.stdout == ""  # IPOPT's own complaint went into the message, not onto stdout
    assert not (tmp_path / "out").exists()


def test_good_nlpsol_options_pass():
    OptimizeSettings(nlpsol_options={"ipopt.print_level": 5, "ipopt": {"acceptable_tol": 1e-4}})


# -- item 13: profile CSV columns by header name --------------------------------------------------------------


def _profile_rows():
    x = np.linspace(0.0, 4.0, 9)
    y = 0.01 * x * (4.0 - x) / 4.0  # zero at both ends: nothing to detrend
    return x, y, [dict(x=float(a), y=float(b)) for a, b in zip(x, y)]


@pytest.mark.parametrize("header", ["y,x", "x,y", "X [m],Y [m]", "y (m), x"])
def test_profile_columns_are_read_by_name(tmp_path, header):
    x, y, rows = _profile_rows()
    names = [cell.strip()[0].lower() for cell in header.split(",")]
    (tmp_path / "p.csv").write_text(header + "\n" + "\n".join(",".join(f"{r[n]!r}" for n in names) for r in rows))
    profile = Profile.from_csv(tmp_path / "p.csv")
    np.testing.assert_array_equal(profile.x, x)
    np.testing.assert_allclose(profile.y, y, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("x,y,z\n0,0,1\n1,0,1\n2,0,1\n3,0,1\n", "unexpected column 'z'"),
        ("0,0,1\n1,0,1\n2,0,1\n3,0,1\n", "has 3 columns and no header"),
        ("x [mm],y\n0,0\n1,0\n2,0\n3,0\n", "column 'x [mm]' is in 'mm'"),
        ("x,h\n0,0\n1,0\n2,0\n3,0\n", "unexpected column 'h'"),
        ("x,y\n0,0\n1\n2,0\n3,0\n", "line 3: 1 values, expected 2"),
    ],
)
def test_bad_profile_columns_are_named(tmp_path, text, fragment):
    (tmp_path / "p.csv").write_text(text)
    with pytest.raises(ParameterError, match=fragment.replace("[", r"\[")):
        Profile.from_csv(tmp_path / "p.csv")


def test_profile_with_an_extra_column_is_one_cli_line(tmp_path):
    (tmp_path / "p.csv").write_text("x,y,z\n0,0,1\n1,0.01,1\n2,0,1\n3,0,1\n")
    cfg = _write(tmp_path, '[road]\ntype = "profile"\nfile = "p.csv"\n[run]\nspeeds = [6.0]\n')
    proc = run_busopt("simulate", cfg, "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "p.csv", "unexpected column 'z'")


# -- item 18: load cases name the field --------------------------------------------------------------------


def test_negative_load_case_mass_names_the_field(tmp_path):
    cfg = _write(tmp_path, '[[optimize.load_cases]]\nname = "empty"\nmass = -5000.0\n')
    proc = run_busopt("optimize", cfg, "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "optimize.load_cases[1].mass = -5000.0 kg is outside the allowed range (0, 1e+06]")


def test_load_case_field_types_are_named():
    with pytest.raises(ParameterError, match=r"optimize.load_cases\[2\].cg_height must be a number in m, got 'high'"):
        OptimizeSettings.from_table({"load_cases": [{"mass": 13000.0}, {"cg_height": "high"}]})


# -- item 20: --set overrides -------------------------------------------------------------------------------


def test_set_overrides_values_in_toml(tmp_path):
    cfg = _write(tmp_path, "[run]\nspeeds = [4.0]\n[bus]\nk_front = 2e5\n")
    proc = run_busopt("simulate", cfg, "--set", "run.speeds=[5, 6.5]", "--set", "bus.mass=14000",
                      "--out", tmp_path / "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert [run["speed"] for run in summary["runs"]] == [5.0, 6.5]
    assert summary["bus"]["mass"] == 14000.0 and summary["bus"]["k_front"] == 2e5  # the file's other keys stay


def test_set_edits_the_default_road_and_replaces_it_with_a_type():
    assert load_config(overrides=["road.amplitude=0.05"]).route.features[0][1].amplitude == 0.05
    bump = load_config(overrides=["road.type='bump'", "road.height=0.04", "road.length=1.5"]).route.features[0][1]
    assert (type(bump).__name__, bump.height) == ("Bump", 0.04)
    features = load_config(overrides=['road.features=[{type = "bump", height = 0.02, length = 1.0}]']).route.features
    assert [(pos, type(f).__name__) for pos, f in features] == [(0.0, "Bump")]


def test_set_reaches_deeper_keys_and_leaves_the_file_data_alone():
    data = {"optimize": {"tol": 1e-6}}
    merged = apply_overrides(data, ['optimize.nlpsol_options."ipopt.print_level"=5', "optimize.tol=1e-8"])
    assert merged["optimize"] == {"tol": 1e-8, "nlpsol_options": {"ipopt.print_level": 5}}
    assert data == {"optimize": {"tol": 1e-6}}
    assert parse_override('bus.preset="city-bus-12m"') == (("bus", "preset"), "city-bus-12m")
    assert parse_override("bus.preset=city-bus-12m") == (("bus", "preset"), "city-bus-12m")


@pytest.mark.parametrize("command", ["simulate", "comfort", "optimize", "speed-limit", "loads"])
def test_every_command_takes_set(tmp_path, command):
    proc = run_busopt(command, "--set", "bus.mass=-1", "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "bus.mass = -1 kg is outside the allowed range")


def test_loads_uses_set_values(tmp_path):
    proc = run_busopt("loads", "--set", "bus.mass=14000", "--out", tmp_path / "out", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["bus"]["mass"] == 14000.0


@pytest.mark.parametrize(
    "argument, fragment",
    [
        ("run.speeds", "--set 'run.speeds': expected SECTION.KEY=VALUE"),
        ("=5", "expected SECTION.KEY=VALUE"),
        ("speeds=[5]", "give SECTION.KEY (e.g. run.speeds)"),
        ("run.speeds=[5,", "'[5,' is not a TOML value"),
        ("run..speeds=5", "is not a dotted key"),
        ("run.nope=1", "unknown key run.nope"),
        ("run.speeds=[5, -1]", "run.speeds contains -1 m/s"),
        ("run.speeds.x=1", "run.speeds must be a non-empty list"),
        ("bus.mass=heavy", "bus.mass must be a number in kg, got 'heavy'"),
    ],
)
def test_bad_set_is_one_line(tmp_path, argument, fragment):
    proc = run_busopt("loads", "--set", argument, "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, fragment)
    assert not (tmp_path / "out").exists()


def test_set_into_an_array_of_tables_is_named(tmp_path):
    cfg = _write(tmp_path, '[[roads]]\nname = "a"\ntype = "bump"\nheight = 0.05\nlength = 2.0\n')
    proc = run_busopt("loads", cfg, "--set", "roads.height=0.1", "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "roads is not a table, it can only be replaced as a whole")


def test_roads_that_are_not_tables_are_named(tmp_path):
    proc = run_busopt("loads", _write(tmp_path, "roads = [1]\n"), "--out", tmp_path / "out", cwd=tmp_path)
    _one_line_error(proc, "roads[1] must be a road table ([[roads]]), got 1")


def test_study_paper_takes_no_set(tmp_path):
    proc = run_busopt("study", "paper", "--set", "bus.mass=1", "--out", tmp_path / "out", cwd=tmp_path)
    assert proc.returncode == 2 and "unrecognized arguments: --set" in proc.stderr
    assert not (tmp_path / "out").exists()
