"""The ``busopt`` command line: one subcommand per job, each reading an optional TOML config.

This module only parses the command line and maps outcomes to exit statuses; each command (read the
config, call the API, write the output folder, print) is a module of :mod:`busopt.commands`.

Exit status: 0 the command did its job; 1 it ran and wrote its result in full, but the result has
no answer (``speed-limit``: no speed meets the criterion on some road; ``optimize``: not
converged); 2 a user error (bad TOML, unknown key or preset, non-physical value, a run too large
to fit; one line ``busopt: error: ...``, nothing written); 130 / 143 stopped by SIGINT (Ctrl-C) /
SIGTERM (one line, nothing written, no staging folder left; :mod:`busopt.interrupt`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from importlib.metadata import entry_points

from . import __version__, interrupt
from .bus import ParameterError
from .commands.common import progress
from .outputs import default_output_path, output_folder

__all__ = ["main"]


def _command_main(module: str):
    """The ``main`` of :mod:`busopt.commands.<module>`, imported when the command runs (``busopt
    --help`` stays quick)."""
    def run(args) -> int:
        return importlib.import_module(f"{__package__}.commands.{module}").main(args)
    return run


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="busopt", description="Bus suspension design and ride comfort.")
    parser.add_argument("--version", action="version", version=f"busopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name, module, help_text):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("config", nargs="?", help="TOML run configuration (default: the paper's bus and road)")
        p.add_argument("--out", metavar="DIR", help="output folder, must not exist (default: runs/NAME-TIMESTAMP)")
        p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override one config value, VALUE in TOML (--set bus.mass=14000, "
                            "--set run.speeds=[5,6]); repeatable")
        p.set_defaults(handler=_command_main(module))
        return p

    command("simulate", "simulate", "simulate crossings at each speed and write peaks, time series and figures")
    command("comfort", "comfort", "ISO 2631-1 comfort at every seat row: seat map and seat selection")
    command("optimize", "optimize", "optimise suspension stiffness (and damping) with IPOPT over the config's scenarios")
    command("speed-limit", "speed_limit", "recommended crossing speed per road under the comfort criterion")
    command("ride", "ride", "exact ensemble ISO 2631-1 comfort on an ISO 8608 random road, per seat, speed and class")
    sensitivity = command("sensitivity", "sensitivity",
                          "exact local derivatives, elasticities and tornado of the comfort criteria")
    _engine_options(sensitivity, "the global (Sobol/Morris) analysis: ")
    _add_study_parsers(sub)
    command("loads", "loads", "static axle loads under longitudinal acceleration (paper Eq. 5, Fig. 2)")
    humps = command("humps", "humps", "speed limits over the catalogue of standard humps and tables (--list: the catalogue)")
    humps.add_argument("--list", action="store_true", help="print the catalogue of standard humps and exit")
    sweep = command("sweep", "sweep", "the [sweep] rows (grids or samples of bus fields and speed) in process or on "
                                      "a Dask cluster, into a resumable Parquet store")
    _engine_options(sweep, "")
    sweep.add_argument("--resume", action="store_true", help="continue the store at --out DIR (same config)")
    return parser


def _engine_options(parser, what: str) -> None:
    """``--workers [N]``, ``--scheduler ADDRESS``, ``--connect-timeout S`` (:mod:`busopt.sweep.engine`)."""
    parser.add_argument("--workers", type=int, nargs="?", const=os.cpu_count() or 1, metavar="N",
                        help=f"{what}start a dask LocalCluster of N worker processes (N: default the core count)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help=f"{what}use a running Dask scheduler (tcp://host:8786)")
    parser.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                        help="seconds to wait for --scheduler (default 10)")


#: The entry-point group where studies register (``pyproject.toml``); busopt never imports a study.
STUDY_ENTRY_POINTS = "busopt.studies"


def installed_studies() -> dict:
    """The studies registered in the ``busopt.studies`` entry-point group, by name.

    Each entry point names a module with ``SUMMARY`` (one line), ``DESCRIPTION`` (the ``--help``
    text) and ``run(out_folder, fast=False, progress=None)``. Loading one imports only that light
    module; the study's own imports wait for ``run``. Of two entry points with one name, the first
    on ``sys.path`` wins, as for imports.
    """
    found = {}
    for entry in entry_points(group=STUDY_ENTRY_POINTS):
        found.setdefault(entry.name, entry)
    return {name: found[name].load() for name in sorted(found)}


def _add_study_parsers(sub) -> None:
    """``busopt study NAME [--out DIR] [--fast]``, one NAME per installed study."""
    study = sub.add_parser(
        "study", help="runnable studies: each writes a report, tables and figures into one folder",
        description="Runnable studies: each writes a report (Markdown and HTML), its tables and its figures "
                    "into one output folder. `busopt study NAME --help` describes one.")
    study_sub = study.add_subparsers(dest="study", required=True, title="studies")
    for name, module in installed_studies().items():
        p = study_sub.add_parser(name, help=module.SUMMARY, description=module.DESCRIPTION,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("--out", metavar="DIR",
                       help=f"output folder, must not exist (default: runs/study-{name}-TIMESTAMP)")
        p.add_argument("--fast", action="store_true", help="coarse grids: the same pipeline in seconds")
        p.set_defaults(handler=cmd_study, study_module=module, json=False)


def cmd_study(args) -> int:
    out = args.out or default_output_path(f"study-{args.study}")
    with output_folder(out) as staging:
        args.study_module.run(staging, fast=args.fast, progress=progress)
    progress(f"wrote {out}/report.md and report.html")
    return 0


def main(argv=None) -> int:
    """Run one command; returns the exit status (see the module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with interrupt.handling():
        try:
            return args.handler(args)
        except BaseException as err:
            # A signal may surface as the failed CasADi evaluation it interrupted (a RuntimeError)
            # rather than as KeyboardInterrupt: the recorded signal decides.
            if isinstance(err, KeyboardInterrupt) or interrupt.received() is not None:
                signum = interrupt.received()
                name = interrupt.SIGNALS.get(signum, "SIGINT")
                interrupt.report(f"busopt: interrupted by {name}; nothing was written")
                return interrupt.exit_status(signum)
            if isinstance(err, ParameterError):
                print(f"busopt: error: {err}", file=sys.stderr)
                return 2
            raise


if __name__ == "__main__":
    sys.exit(main())
