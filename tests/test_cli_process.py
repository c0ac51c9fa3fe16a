"""The busopt process as a user meets it: signals, exit codes, output folders, runs too large to fit.

Every test runs the installed ``busopt`` executable in a subprocess (:mod:`busopt_exe`).
"""

from __future__ import annotations

import datetime as dt
import json
import os
import re
import signal
import stat
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from busopt_exe import interrupt_busopt, run_busopt  # noqa: E402

# -- Ctrl-C and SIGTERM ----------------------------------------------------------------------------

#: Per command: its arguments (config text or None), the stderr text after which the signal is
#: sent, and how long after it [s] (so that the signal lands inside CasADi: CVODES, IPOPT).
INTERRUPTED = {
    # 40 speeds on a 2 km tail (40,000 samples a crossing): the signal lands inside a crossing.
    "simulate": ("[run]\ntail = 2000\nspeeds = [" + ", ".join(str(v) for v in range(1, 41)) + "]\n",
                 "simulating v = 1 m/s", 0.3),
    # 19,001 scan speeds of halfcar4 (CVODES; the half car's exact discretisation scans them in
    # ~1.3 s, before the first progress line): the scan reports progress block by block.
    "speed-limit": ("[run]\nmodel = \"halfcar4\"\n[speed_limit]\nscan_step = 0.001\ntolerance = 0.001\n",
                    "speed-limit cosine-section: scanned ", 0.3),
    # The IPOPT starts run in worker threads after the design scan.
    "optimize": (None, "optimize: scanned", 0.5),
    # CasADi swallowed a Ctrl-C inside the IPOPT fits of the ODE (the study then exited 0).
    "study": (None, "fit: IPOPT for paper ODE, net", 1.0),
}


def _command_args(tmp_path: Path, command: str, config: str | None, out: Path) -> list:
    args = ["study", "paper", "--fast"] if command == "study" else [command]
    if config is not None:
        path = tmp_path / "run.toml"
        path.write_text(config)
        args.append(path)
    return [*args, "--out", out]


def _leftovers(out: Path) -> list[str]:
    """The output folder and any hidden staging folder ``.NAME.*`` beside it."""
    return sorted(p.name for p in out.parent.iterdir() if p.name == out.name or p.name.startswith(f".{out.name}."))


# SIGTERM takes the path of SIGINT: on the two long commands it is a slow test.
CASES = [pytest.param(command, sig, id=f"{command}-{sig.name}",
                      marks=[pytest.mark.slow] if sig == signal.SIGTERM and command in ("speed-limit", "study") else [])
         for command in INTERRUPTED for sig in (signal.SIGINT, signal.SIGTERM)]


@pytest.mark.parametrize("command, sig", CASES)
def test_a_signal_stops_the_command_promptly_and_leaves_nothing(tmp_path, command, sig):
    config, when, after = INTERRUPTED[command]
    out = tmp_path / "result"
    code, stderr, seconds = interrupt_busopt(*_command_args(tmp_path, command, config, out), when=when, sig=sig,
                                             cwd=tmp_path, after=after, timeout=300)
    name = signal.Signals(sig).name
    assert code == 128 + sig, stderr[-3000:]
    assert seconds < 10, f"{seconds:.1f} s from {name} to the exit"
    assert _leftovers(out) == [], "output or staging folder left behind"
    after_signal = stderr.split(when, 1)[1].splitlines()[1:]
    assert after_signal[-1] == f"busopt: interrupted by {name}; nothing was written"
    for noise in ("Traceback", "KeyboardInterrupt", "CasADi", "Error", "wrote "):
        assert noise not in stderr, stderr[-3000:]


# -- output folders --------------------------------------------------------------------------------


def test_default_output_names_never_collide(tmp_path):
    """Runs within one second get distinct default folders; an existing one is never touched."""
    now = dt.datetime.now()
    taken = []
    for s in range(0, 30):  # the next 30 s are taken already: the run must pick a free name
        folder = tmp_path / "runs" / f"loads-{(now + dt.timedelta(seconds=s)).strftime('%Y%m%d-%H%M%S')}"
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "mine.txt").write_text("precious")
        taken.append(folder)
    for _ in range(2):
        proc = run_busopt("loads", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    for folder in taken:
        assert [p.name for p in folder.iterdir()] == ["mine.txt"]
    new = sorted(p.name for p in (tmp_path / "runs").iterdir() if not any(p == t for t in taken))
    # Each run's own second was taken: it got the first free counter of that second.
    assert len(new) == 2 and all(re.fullmatch(r"loads-\d{8}-\d{6}-0[12]", name) for name in new), new
    assert all((tmp_path / "runs" / name / "loads.json").exists() for name in new)


@pytest.mark.parametrize("umask", [0o022, 0o027], ids=["umask022", "umask027"])
def test_output_folder_and_files_follow_the_umask(tmp_path, umask):
    out = tmp_path / "out"
    previous = os.umask(umask)  # inherited by the child process
    try:
        proc = run_busopt("loads", "--out", out, cwd=tmp_path)
    finally:
        os.umask(previous)
    assert proc.returncode == 0, proc.stderr
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~umask
    for f in out.iterdir():
        assert stat.S_IMODE(f.stat().st_mode) == 0o666 & ~umask, f.name


def test_out_below_something_that_is_not_a_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    for out, parent in (("/dev/null/x", "/dev/null"), (tmp_path / "notes.txt" / "x", tmp_path / "notes.txt")):
        proc = run_busopt("loads", "--out", out, cwd=tmp_path)
        assert proc.returncode == 2
        assert proc.stderr.splitlines() == [proc.stderr.strip()], proc.stderr
        assert f"{str(parent)!r} is not a folder" in proc.stderr and "File exists" not in proc.stderr
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_out_that_is_a_file(tmp_path):
    target = tmp_path / "notes.txt"
    target.write_text("mine")
    proc = run_busopt("loads", "--out", target, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"busopt: error: output folder {str(target)!r} is a file, not a folder; choose another --out"
    assert target.read_text() == "mine"


# -- runs too large to fit -----------------------------------------------------------------------


@pytest.mark.parametrize("run, keys", [("tail = 1e7", ("run.tail = 1e+07 m", "2e+08 output samples")),
                                       ("sample_spacing = 0.001\ntail = 2000", ("run.sample_spacing = 0.001 m", "2.03e+06 output samples"))])
def test_a_crossing_too_large_to_fit_is_refused_at_once(tmp_path, run, keys):
    config = tmp_path / "run.toml"
    config.write_text(f"[run]\n{run}\n")
    out = tmp_path / "out"
    proc = run_busopt("simulate", config, "--out", out, cwd=tmp_path, timeout=60)
    assert proc.returncode == 2, proc.stderr[-2000:]
    line = proc.stderr.strip()
    assert line.startswith("busopt: error: ") and "\n" not in line
    for key in (*keys, "at most 1,000,000", "shorten run.tail or raise run.sample_spacing"):
        assert key in line, line
    assert _leftovers(out) == []


def test_a_speed_scan_too_long_is_refused_at_once(tmp_path):
    """39,001 scan speeds (1-40 m/s at 1 mm/s): more than the 20,000 allowed, refused before any."""
    config = tmp_path / "run.toml"
    config.write_text("[speed_limit]\nv_min = 1\nv_max = 40\nscan_step = 0.001\ntolerance = 0.001\n")
    out = tmp_path / "out"
    proc = run_busopt("speed-limit", config, "--out", out, cwd=tmp_path, timeout=60)
    assert proc.returncode == 2, proc.stderr[-2000:]
    line = proc.stderr.strip()
    assert "\n" not in line and "39,001 speeds" in line and "at most 20,000" in line and "scan_step" in line, line
    assert _leftovers(out) == []


# -- a result without an answer --------------------------------------------------------------------


def test_no_comfortable_speed_is_a_result_written_in_full(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text("[speed_limit]\nlimit = 0.01\n")  # 0.021 m/s^2 already at v_min = 1 m/s
    out = tmp_path / "out"
    proc = run_busopt("speed-limit", config, "--out", out, "--json", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "busopt: error" not in proc.stderr
    assert proc.stderr.splitlines()[-1].startswith("busopt: no speed meets the criterion: road 'cosine-section'")
    result = json.loads((out / "speed_limits.json").read_text())
    assert result == json.loads(proc.stdout)
    assert result["success"] is False and result["roads"][0]["recommended_limit"] is None
    assert {"speed_limits.json", "speed_limits.md", "speed_limits.png"} <= {p.name for p in out.iterdir()}


def test_the_command_line_starts_without_the_heavy_optional_imports():
    """Every CLI test and every user's command pays the start-up: importing the CLI must not pull
    in scipy.optimize (~1 s: it once came in through busopt.ride's brentq and cost 1.2 of 2.3 s),
    matplotlib, or the sweep's dask, pandas, pyarrow and tqdm (the `cluster` extra); each is imported
    where it is used."""
    heavy = "{'scipy', 'matplotlib', 'dask', 'distributed', 'pyarrow', 'pandas', 'tqdm'}"
    code = f"import sys, busopt.cli; print(sorted({{m.split('.')[0] for m in sys.modules}} & {heavy}))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
