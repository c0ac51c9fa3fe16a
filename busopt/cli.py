"""The ``busopt`` command line: one subcommand per job, each reading an optional TOML config.

Exit status: 0 the command did its job; 1 it ran and wrote its result in full, but the result has
no answer (``speed-limit``: no speed meets the criterion on some road; ``optimize``: not
converged); 2 a user error (bad TOML, unknown key or preset, non-physical value, a run too large
to fit; one line ``busopt: error: ...``, nothing written); 130 / 143 stopped by SIGINT (Ctrl-C) /
SIGTERM (one line, nothing written, no staging folder left; :mod:`busopt.interrupt`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from importlib.metadata import entry_points
from pathlib import Path

from . import __version__, interrupt
from .bus import ParameterError
from .config import DEFAULT_COMPARISONS, PAPER_REAR_SEAT_CLAIM, load_config
from .outputs import default_output_path, output_folder, write_json
from .comfort import UNITS
from .simulate import simulate

__all__ = ["main"]


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _print_warnings(warnings) -> None:
    """One stderr line per range warning (JSON-ready dicts), each distinct message once.

    The road's warnings hold at every speed and come with every run; printing them once is enough.
    """
    for message in dict.fromkeys(w["message"] for w in warnings):
        print(f"busopt: warning: {message}", file=sys.stderr, flush=True)


def _bus_dict(bus) -> dict:
    return dataclasses.asdict(bus)


def _simulate_all(cfg, label: str = "simulating"):
    results = []
    seats = cfg.seat_positions
    for i, speed in enumerate(cfg.speeds, start=1):
        start = time.perf_counter()
        results.append(
            simulate(cfg.bus, cfg.route, speed, seats=seats, model=cfg.model, tail=cfg.tail, options=cfg.options,
                     comfort=True)
        )
        _progress(f"{label} v = {speed:g} m/s ({i}/{len(cfg.speeds)}) in {time.perf_counter() - start:.3f} s")
    return results


def _speed_tag(speed: float) -> str:
    return f"{speed:g}".replace(".", "p")


def _write_outputs(args, command: str, compute, write):
    """Compute a result and write it into the output folder (all of it, or nothing)."""
    out = args.out or default_output_path(command)
    with output_folder(out) as staging:
        result = compute()
        write(result, staging)
    _progress(f"wrote {out}")
    return out, result


def _load(args):
    """The command's config: its file (if any) with the ``--set`` overrides merged in."""
    return load_config(args.config, overrides=args.overrides)


def _one_road_config(args, command: str):
    """The config of a command that runs on a single road."""
    cfg = _load(args)
    if len(cfg.routes) > 1:
        raise ParameterError(f"{command} takes one road: use [road], not [[roads]]")
    return cfg


def cmd_simulate(args) -> int:
    from .plotting import plot_crossings  # matplotlib only when figures are written

    cfg = _one_road_config(args, "simulate")
    out = args.out or default_output_path("simulate")
    with output_folder(out) as staging:
        results = _simulate_all(cfg)
        summary = {
            "model": cfg.model,
            "units": {**UNITS, "peak_displacement": "m", "peak_deflection": "m"},
            "comfort": cfg.criterion.to_dict(),
            "bus": _bus_dict(cfg.bus),
            "road": list(cfg.route.names),
            "tail": cfg.tail,
            "runs": [{"speed": r.speed, "points": r.summary(cfg.criterion),
                      "warnings": [w.to_dict() for w in r.warnings]} for r in results],
        }
        write_json(staging / "summary.json", summary)
        for r in results:
            r.to_csv(staging / f"timeseries_v{_speed_tag(r.speed)}.csv")
        plot_crossings(results, staging, bus=cfg.bus, road_names=cfg.route.names)
    _progress(f"wrote {out}")
    _print_warnings([w for run in summary["runs"] for w in run["warnings"]])
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_peaks(summary)
    return 0


def _print_peaks(summary: dict) -> None:
    print(f"model {summary['model']}: peak |acceleration| [m/s^2] over the whole crossing")
    names = list(summary["runs"][0]["points"])
    print(f"{'v [m/s]':>8} " + " ".join(f"{n:>12}" for n in names))
    for run in summary["runs"]:
        row = " ".join(f"{run['points'][n]['all']['peak_acceleration']:12.4f}" for n in names)
        print(f"{run['speed']:8g} {row}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="busopt", description="Bus suspension design and ride comfort.")
    parser.add_argument("--version", action="version", version=f"busopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name, handler, help_text):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("config", nargs="?", help="TOML run configuration (default: the paper's bus and road)")
        p.add_argument("--out", metavar="DIR", help="output folder, must not exist (default: runs/NAME-TIMESTAMP)")
        p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override one config value, VALUE in TOML (--set bus.mass=14000, "
                            "--set run.speeds=[5,6]); repeatable")
        p.set_defaults(handler=handler)
        return p

    command("simulate", cmd_simulate, "simulate crossings at each speed and write peaks, time series and figures")
    command("comfort", cmd_comfort, "ISO 2631-1 comfort at every seat row: seat map and seat selection")
    command("optimize", cmd_optimize, "optimise suspension stiffness (and damping) with IPOPT over the config's scenarios")
    command("speed-limit", cmd_speed_limit, "recommended crossing speed per road under the comfort criterion")
    _add_study_parsers(sub)
    command("loads", cmd_loads, "static axle loads under longitudinal acceleration (paper Eq. 5, Fig. 2)")
    return parser


def cmd_comfort(args) -> int:
    from .comfort import run_comfort, write_comfort_outputs

    cfg = _one_road_config(args, "comfort")
    out, report = _write_outputs(
        args, "comfort",
        lambda: run_comfort(cfg.bus, cfg.route, cfg.speeds, cfg.seats, cfg.model, cfg.tail, cfg.options,
                            cfg.criterion, progress=_progress, claim=PAPER_REAR_SEAT_CLAIM),
        write_comfort_outputs)
    _print_warnings([w for run in report["runs"] for w in run["warnings"]])
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print((Path(out) / "comfort.md").read_text())
        print(report["rear_seats"]["statement"])
    return 0


def cmd_optimize(args) -> int:
    from .optimize import run_optimize, write_optimize_outputs

    cfg = _load(args)
    # cfg.optimize carries [speed_limit] too: the speed range and tolerance of "max-speed-limit".
    out, result = _write_outputs(args, "optimize", lambda: run_optimize(cfg, cfg.optimize, progress=_progress,
                                                                     comparisons=DEFAULT_COMPARISONS),
                                 write_optimize_outputs)
    if args.json:
        print(json.dumps(result, indent=2))
    elif result["success"]:
        print(result["message"])
        print(f"k_front = {result['k_front']:.6g} N/m, k_rear = {result['k_rear']:.6g} N/m, "
              f"ratio k_rear/k_front = {result['ratio']:.4g}, objective = {result['objective']:.6g}")
    if not result["success"]:
        # A result, not a user error (that is status 2): written in full, best point included, status 1.
        print(f"busopt: no optimum: {result['message']} (best point found is in {out}/result.json)", file=sys.stderr)
        return 1
    return 0


def cmd_speed_limit(args) -> int:
    from .speed_limit import run_speed_limit, speed_limit_table, write_speed_limit_outputs

    cfg = _load(args)
    out, result = _write_outputs(args, "speed-limit", lambda: run_speed_limit(cfg, cfg.speed_limit, progress=_progress),
                                 write_speed_limit_outputs)
    _print_warnings([w for road in result["roads"] for w in road["warnings"]])
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(speed_limit_table(result))
    if not result["success"]:
        # A result, not a user error: written in full (recommended_limit null), exit status 1.
        print(f"busopt: no speed meets the criterion: {result['message']} (see {out}/speed_limits.json)",
              file=sys.stderr)
        return 1
    return 0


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
        args.study_module.run(staging, fast=args.fast, progress=_progress)
    _progress(f"wrote {out}/report.md and report.html")
    return 0


def cmd_loads(args) -> int:
    from .loads import axle_load_table, unloading_accelerations
    from .plotting import plot_axle_loads

    cfg = _load(args)
    bus = cfg.bus
    geometry = (bus.mass, bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.cg_height)
    table = axle_load_table(*geometry, list(range(-10, 9)))
    unload = unloading_accelerations(*geometry)
    out = args.out or default_output_path("loads")
    result = {
        "units": {"acceleration": "m/s^2", "force": "N"},
        "bus": _bus_dict(bus),
        "unloading_acceleration": {"front": unload.front, "rear": unload.rear},
        "table": table,
    }
    with output_folder(out) as staging:
        write_json(staging / "loads.json", result)
        plot_axle_loads(*geometry, staging / "axle_loads.png")
    _progress(f"wrote {out}")
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{'a [m/s^2]':>10} {'F_front [N]':>12} {'F_rear [N]':>12}")
        for row in table:
            print(f"{row['acceleration']:10g} {row['F_front']:12.0f} {row['F_rear']:12.0f}")
        print(f"front axle unloads at a = {unload.front:.3f} m/s^2, rear axle at a = {unload.rear:.3f} m/s^2")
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
