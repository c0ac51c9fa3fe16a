"""Every subcommand's error paths through the installed ``busopt`` executable (a real process).

A user error exits 2 with ONE line ``busopt: error: ...`` on stderr (argparse's own errors: its usage
lines and one ``error:`` line), no traceback, nothing at ``--out`` and no hidden staging folder left
beside it.  The documented exit-1 cases (optimize not converging, speed-limit finding no comfortable
speed) end without a traceback and with exit status 1.
"""

from __future__ import annotations

import json

import pytest

from busopt_exe import run_busopt

COMMANDS = ("simulate", "comfort", "loads", "optimize", "speed-limit")


def _assert_user_error(proc, out, fragment, tmp_path, before):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("busopt: error:")]
    assert errors == lines and len(errors) == 1, proc.stderr  # progress lines would be a bug too
    assert fragment in errors[0], (fragment, errors[0])
    assert proc.stdout == ""
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no hidden staging folder left


BAD_CONFIGS = {
    "bad-toml": ("[bus\nmass = 1", "TOML"),
    "unknown-section": ("[buss]\nmass = 1.0\n", "buss"),
    "unknown-key": ("[bus]\nmas = 12000.0\n", "mas"),
    "unknown-preset": ('[bus]\npreset = "tram"\n', "tram"),
    "negative-mass": ("[bus]\nmass = -5.0\n", "mass"),
    "speed-zero": ("[run]\nspeeds = [0.0]\n", "speed"),
    "seat-off-body": ("[seats]\npositions = [42.0]\n", "42"),
    "road-type": ('[road]\ntype = "pothole"\n', "pothole"),
}


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case", ["bad-toml", "unknown-key", "negative-mass"])
def test_bad_config_is_one_line_exit_2_for_every_command(tmp_path, command, case):
    text, fragment = BAD_CONFIGS[case]
    (tmp_path / "run.toml").write_text(text)
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "out"
    proc = run_busopt(command, "run.toml", "--out", out, cwd=tmp_path)
    _assert_user_error(proc, out, fragment, tmp_path, before)


# the checks that depend on the command: which config sections it reads
@pytest.mark.parametrize("command, case", [
    ("simulate", "unknown-section"), ("comfort", "unknown-preset"), ("optimize", "speed-zero"),
    ("speed-limit", "seat-off-body"), ("simulate", "road-type"), ("comfort", "seat-off-body"),
    ("loads", "unknown-preset"),
])
def test_command_specific_bad_input_is_one_line_exit_2(tmp_path, command, case):
    text, fragment = BAD_CONFIGS[case]
    (tmp_path / "run.toml").write_text(text)
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "out"
    _assert_user_error(run_busopt(command, "run.toml", "--out", out, cwd=tmp_path), out, fragment, tmp_path, before)


@pytest.mark.parametrize("command", COMMANDS)
def test_missing_config_file_is_one_line_exit_2(tmp_path, command):
    out = tmp_path / "out"
    proc = run_busopt(command, "nowhere.toml", "--out", out, cwd=tmp_path)
    _assert_user_error(proc, out, "nowhere.toml", tmp_path, [])


@pytest.mark.parametrize("argv", [("simulate",), ("loads",), ("study", "paper", "--fast")])
def test_an_existing_output_folder_is_never_written_over(tmp_path, argv):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("a user's file")
    proc = run_busopt(*argv, "--out", out, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and errors[0].startswith("busopt: error:") and "out" in errors[0], proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["mine.txt"]
    assert (out / "mine.txt").read_text() == "a user's file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize("argv, fragment", [
    ((), "required"),
    (("fly",), "invalid choice"),
    (("simulate", "--bogus"), "unrecognized arguments"),
    (("simulate", "a.toml", "b.toml"), "unrecognized arguments"),
    (("study",), "required"),
    (("study", "novel"), "invalid choice"),
    (("speed-limit", "--out"), "expected one argument"),
])
def test_argparse_errors_exit_2_with_usage_and_one_error_line(tmp_path, argv, fragment):
    proc = run_busopt(*argv, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and fragment in errors[0], proc.stderr
    assert proc.stderr.startswith("usage: busopt")
    assert list(tmp_path.iterdir()) == []


CITY = """
[bus]
preset = "city-bus-12m"
[seats]
positions = [-2.7, 9.3]
[run]
speeds = [6.0]
tail = 5.0
sample_spacing = 0.1
min_samples = 21
"""


def test_optimize_that_does_not_converge_exits_1_and_keeps_the_best_point(tmp_path):
    (tmp_path / "run.toml").write_text(CITY + "[optimize]\nscan_points = 5\nstarts = 1\nmax_iter = 2\n")
    out = tmp_path / "out"
    proc = run_busopt("optimize", "run.toml", "--out", out, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("busopt: no optimum:")]
    assert len(errors) == 1 and "not converged" in errors[0] and "Maximum_Iterations_Exceeded" in errors[0]
    result = json.loads((out / "result.json").read_text())
    assert result["success"] is False and result["status"] == "Maximum_Iterations_Exceeded"
    assert result["k_front"] > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "run.toml"]


def test_speed_limit_with_no_comfortable_speed_exits_1(tmp_path):
    (tmp_path / "run.toml").write_text(CITY + "[comfort]\nlimit = 0.001\n[speed_limit]\nv_max = 4.0\nscan_step = 0.5\n")
    out = tmp_path / "out"
    proc = run_busopt("speed-limit", "run.toml", "--out", out, cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
