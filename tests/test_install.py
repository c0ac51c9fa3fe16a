"""The installed form of busopt: the wheel a user builds, installed into a fresh virtual environment.

Nothing here leans on the editable checkout the suite runs in. The wheel is built from a copy of the
source tree (a stale ``build/`` folder cannot leak into it), installed into a new venv, and run from an
empty folder with ``PYTHONPATH`` cleared, so every file busopt and the studies read must come from the
wheel. Two venvs:

- ``wheel_venv`` (fast suite): the wheel alone (``--no-deps``); casadi, numpy and matplotlib are
  borrowed from the suite's site-packages through a ``.pth`` line, appended after the venv's own
  site-packages (so it cannot shadow the installed busopt) and not processed as a site directory (so
  the checkout's editable finder is not installed). ~2 s, no network.
- ``user_venv`` (slow): ``pip install`` of the wheel with its declared dependencies, as a user does;
  ``.ci/run`` does the same with a venv of its own.
"""

from __future__ import annotations

import ast
import importlib
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from busopt_exe import run_busopt

ROOT = Path(__file__).resolve().parents[1]
#: What a source checkout holds that a build must not see: local environments and build leftovers.
NOT_SOURCE = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "runs", "__pycache__",
                                    ".pytest_cache")
#: The import name the repository's ``studies/`` folder is installed under.
STUDIES_PACKAGE = "busopt_studies"


def _clean_env() -> dict:
    """The environment of a user's shell: no PYTHONPATH that could reach the checkout."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


@pytest.fixture(scope="module")
def built_wheel(tmp_path_factory):
    """Build the wheel from a clean copy of the source tree: ``(wheel path, build log)``."""
    base = tmp_path_factory.mktemp("wheel")
    source = base / "source"
    shutil.copytree(ROOT, source, ignore=NOT_SOURCE)
    # -v so the build backend's warnings are in the log whatever pip's default verbosity.
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "-v", "-w",
                           str(base / "dist")], capture_output=True, text=True, timeout=600, env=_clean_env())
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    (wheel,) = (base / "dist").glob("busopt-*.whl")
    return wheel, log


def _new_venv(base: Path) -> Path:
    venv = base / "v"
    # --without-pip: the suite's pip installs into it (--python), no second pip to bootstrap.
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    return venv


def _pip_install(venv: Path, *args) -> None:
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install",
                           "--quiet", *map(str, args)], capture_output=True, text=True, timeout=900,
                          env=_clean_env())
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]


def _purelib(venv: Path) -> Path:
    return Path(subprocess.run([str(venv / "bin" / "python"), "-c", "import sysconfig; "
                                "print(sysconfig.get_path('purelib'))"], capture_output=True, text=True,
                               check=True, env=_clean_env()).stdout.strip())


@pytest.fixture(scope="module")
def wheel_venv(built_wheel, tmp_path_factory):
    """A fresh venv holding the wheel only; the dependencies come from the suite's site-packages."""
    wheel, _ = built_wheel
    venv = _new_venv(tmp_path_factory.mktemp("wheel-venv"))
    _pip_install(venv, "--no-deps", wheel)
    dependencies = {Path(importlib.import_module(name).__file__).parents[1] for name in ("casadi", "numpy", "matplotlib")}
    (_purelib(venv) / "suite_dependencies.pth").write_text("".join(f"{d}\n" for d in sorted(dependencies)))
    return venv


@pytest.fixture
def user_venv(built_wheel, tmp_path):
    """A fresh venv with the wheel and its declared dependencies installed by pip (~460 MB, removed after)."""
    wheel, _ = built_wheel
    venv = _new_venv(tmp_path)
    _pip_install(venv, wheel)
    yield venv
    shutil.rmtree(venv)


def _run_in(venv: Path, command: str, *args, cwd: Path, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run ``venv/bin/COMMAND ARGS...`` from ``cwd`` with a user's environment (no PYTHONPATH)."""
    return subprocess.run([str(venv / "bin" / command), *map(str, args)], cwd=cwd, env=_clean_env(),
                          capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def _assert_busopt_is_the_installed_copy(venv: Path, cwd: Path) -> None:
    proc = _run_in(venv, "python", "-c", "import busopt, busopt_studies.paper; print(busopt.__file__); "
                   "print(busopt_studies.paper.__file__)", cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    purelib = _purelib(venv)
    assert purelib.is_relative_to(venv)
    for module in map(Path, proc.stdout.split()):
        assert module.is_relative_to(purelib), f"{module} is not the installed copy (inside {purelib})"


def _wheel_names(wheel: Path) -> list[str]:
    with zipfile.ZipFile(wheel) as archive:
        return archive.namelist()


def _wheel_text(wheel: Path, suffix: str) -> str:
    with zipfile.ZipFile(wheel) as archive:
        (name,) = [n for n in archive.namelist() if n.endswith(suffix)]
        return archive.read(name).decode()


def test_wheel_installs_the_studies_under_their_own_name_with_their_data(built_wheel):
    wheel, _ = built_wheel
    names = _wheel_names(wheel)
    top_level = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert top_level == {"busopt", STUDIES_PACKAGE}, "no generic top-level package such as `studies`"
    assert set(_wheel_text(wheel, ".dist-info/top_level.txt").split()) == {"busopt", STUDIES_PACKAGE}
    # Every source and data file of the repository's packages is in the wheel (a new sub-package or
    # data file that the packaging does not list fails here, not on a user's machine).
    expected = {f"busopt/{p.relative_to(ROOT / 'busopt').as_posix()}" for p in (ROOT / "busopt").rglob("*.py")}
    expected |= {f"{STUDIES_PACKAGE}/{p.relative_to(ROOT / 'studies').as_posix()}"
                 for pattern in ("*.py", "*.json") for p in (ROOT / "studies").rglob(pattern)}
    assert f"{STUDIES_PACKAGE}/paper/paper_values.json" in expected
    assert expected <= set(names), sorted(expected - set(names))


def test_wheel_registers_the_paper_study_as_an_entry_point(built_wheel):
    wheel, _ = built_wheel
    entry_points = _wheel_text(wheel, ".dist-info/entry_points.txt")
    assert "[busopt.studies]" in entry_points
    assert f"paper = {STUDIES_PACKAGE}.paper" in entry_points
    assert "busopt = busopt.cli:main" in entry_points


def test_wheel_license_is_an_spdx_expression_built_without_license_warnings(built_wheel):
    wheel, log = built_wheel
    assert "License-Expression: MIT" in _wheel_text(wheel, ".dist-info/METADATA").splitlines()
    warnings = [line for line in log.splitlines()
                if "license" in line.lower() and ("warn" in line.lower() or "deprecat" in line.lower())]
    assert not warnings, warnings


def test_installed_wheel_reads_the_paper_values_from_an_empty_folder(wheel_venv, tmp_path):
    _assert_busopt_is_the_installed_copy(wheel_venv, tmp_path)
    # The study's one data file, found through the installed package (it was missing from the wheel).
    proc = _run_in(wheel_venv, "python", "-c", "from busopt_studies.paper.values import PAPER_VALUES_PATH, "
                   "paper_values; print(PAPER_VALUES_PATH); print(len(paper_values()))", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    path, count = proc.stdout.split()
    assert Path(path).is_relative_to(_purelib(wheel_venv)) and int(count) > 0


def test_installed_busopt_finds_the_paper_study_through_its_entry_point(wheel_venv, tmp_path):
    proc = _run_in(wheel_venv, "busopt", "study", "paper", "--help", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Reproduce the seed paper" in proc.stdout


def test_installed_study_runs_as_a_module_under_its_new_name(wheel_venv, tmp_path):
    proc = _run_in(wheel_venv, "python", "-m", f"{STUDIES_PACKAGE}.paper", "--help", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert f"python -m {STUDIES_PACKAGE}.paper" in proc.stdout


@pytest.mark.slow  # measured 88 s on the shared 2-core machine (27 s pip install, 61 s study), 41 s CPU
def test_wheel_installed_with_its_dependencies_runs_the_paper_study(user_venv, tmp_path):
    work = tmp_path / "elsewhere"
    work.mkdir()
    _assert_busopt_is_the_installed_copy(user_venv, work)
    proc = _run_in(user_venv, "busopt", "study", "paper", "--fast", "--out", "X", cwd=work, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    for name in ("report.md", "report.html", "tables.json"):
        assert (work / "X" / name).stat().st_size > 0, name
    assert "wrote X/report.md and report.html" in proc.stderr


def test_library_does_not_import_the_studies():
    # busopt is the library; studies plug into it (entry point group busopt.studies), never the reverse.
    offenders = []
    for path in (ROOT / "busopt").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            offenders += [f"{path.relative_to(ROOT)}: {n}" for n in names
                          if n.split(".")[0] in ("studies", STUDIES_PACKAGE)]
    assert not offenders, offenders


def test_study_paper_help_describes_the_study(tmp_path):
    proc = run_busopt("study", "paper", "--help", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # The text between the usage block and the options: what the study is and writes.
    description = proc.stdout.split("\n\n", 1)[1].split("options:")[0]
    assert "Reproduce the seed paper" in description
    assert "report.md" in description and "--fast" in description
    study = run_busopt("study", "--help", cwd=tmp_path)
    assert study.returncode == 0, study.stderr
    assert "reproduce the seed paper" in study.stdout.split("\nstudies:\n")[1]
