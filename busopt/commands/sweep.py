"""``busopt sweep``: the ``[sweep]`` rows on threads, a LocalCluster or a Dask cluster, into a
resumable Parquet store (``--out DIR``), a figure of the first output and a summary."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from .. import interrupt
from ..bus import PRESETS, ParameterError
from ..humps import catalogue_names, standard_hump
from ..load_cases import preset_load_cases
from ..road import Profile, Route
from ..outputs import default_output_path
from ..sensitivity.parameters import available_parameters, perturbed, resolve_parameters
from ..sensitivity.samples import default_criteria
from ..speed_limit import check_scan_size
from ..validation import check_on_body
from ..sweep import Store, SweepProblem, load as load_store, open_engine, run_sweep, sweep_config
from ..sweep.limits import LimitSearch, check_columns
from ..sweep.optima import Optimisation
from ..sweep.spec import SpecRows
from .common import load, progress

__all__ = ["main", "problem_of", "warn_engine", "FIGURE_MAX_ROWS"]

#: The figure reads the whole store back: above this many rows it is left out (``busopt.sweep.load``
#: and :func:`busopt.plotting_sweep.plot_sweep` draw it on request).
FIGURE_MAX_ROWS = 1_000_000


def problem_of(cfg):
    """The config's sweep: ``(SweepProblem, rows, chunk)``, the rows a :class:`busopt.sweep.spec.SpecRows`
    (made a chunk at a time); one-line ParameterError without ``[sweep]``."""
    spec = cfg.sweep
    if spec is None:
        raise ParameterError("busopt sweep needs a [sweep] section with [sweep.grid] or [sweep.samples] (README, Sweeps)")
    rows = SpecRows(spec, cfg.speeds)
    columns = rows.names
    metric = cfg.criterion.metric if cfg.criterion.metric in ("peak", "weighted_rms", "vdv") else "peak"
    criteria = () if spec.search else spec.outputs or default_criteria(cfg.seat_positions, metric)
    choices = tuple((name, names, _variants(cfg, name, names)) for name, names in spec.labels().items())
    problem = SweepProblem(cfg.bus, tuple(cfg.routes), columns, tuple(criteria), cfg.model, cfg.tail, cfg.options,
                           choices=choices, road_fields=_road_fields(cfg, spec), search=_search(cfg, spec))
    return problem, rows, spec.chunk


def _search(cfg, spec):
    """The search of each row: a limit search (it needs ``[speed_limit]``), an optimisation (it
    needs ``[optimize]``), or None (a crossing per row)."""
    if spec.search is None:
        return None
    check_columns(spec.parameters)
    if spec.search == "optimum":
        if "optimize" not in cfg.extra:
            raise ParameterError(f"sweep.outputs {', '.join(spec.outputs)} need an [optimize] section (the "
                                 "objective, bounds and constraints of each row's optimisation)")
        return Optimisation(spec.outputs, cfg.optimize, cfg.criterion, cfg.seats, tuple(cfg.speeds))
    if "speed_limit" not in cfg.extra:
        raise ParameterError(f"sweep.outputs {', '.join(spec.outputs)} need a [speed_limit] section (v_min, v_max, "
                             "and the criterion: metric and limit, else [comfort]'s)")
    check_scan_size(cfg.speed_limit)
    seats = cfg.speed_limit.seats if cfg.speed_limit.seats is not None else cfg.seat_positions
    check_on_body(seats, cfg.bus.body_range, "speed_limit.seats", range_unit="m")
    return LimitSearch(spec.outputs, cfg.speed_limit, cfg.criterion, cfg.seat_positions)


def _road_fields(cfg, spec) -> tuple:
    """The ``road.<field>`` parameters as :mod:`busopt.sensitivity.parameters` names them (one
    route of one feature), every value given checked as that field; one-line ParameterError."""
    names = spec.road_fields
    if not names:
        return ()
    if "road" in spec.parameters:
        raise ParameterError(f"sweep: {names[0]} changes the [road], which sweep.grid.road replaces; use one of them")
    if len(cfg.routes) != 1 or len(cfg.routes[0].features) != 1:
        count = f"{len(cfg.routes)} roads" if len(cfg.routes) != 1 else f"{len(cfg.routes[0].features)} features"
        raise ParameterError(f"sweep: {names[0]} is a field of the road feature, but the config has {count}; "
                             "road fields need one [road] of one feature")
    route = cfg.routes[0]
    fields = [p.name for p in available_parameters(cfg.bus, route, cfg.model, 1.0) if p.kind == "road"]
    for name in names:
        if name not in fields:
            raise ParameterError(f"sweep: {name} is not a field of the road ({route.names[0]}); allowed: "
                                 f"{', '.join(fields) or 'none (a measured profile has no dimension)'}")
    found = resolve_parameters(names, cfg.bus, route, cfg.model, 1.0, "sweep parameters")
    for parameter in found:
        for where, value in _values_of(spec, parameter.name):
            try:
                perturbed(cfg.bus, route, 1.0, parameter, value)
            except ParameterError as err:
                raise ParameterError(f"{where}: {err}") from None
    return found


def _values_of(spec, name: str):
    """``(where, value)`` of every value a spec gives the column ``name`` (a grid axis, a range's
    ends, a CSV column)."""
    j = spec.parameters.index(name)
    if spec.grid is not None:
        return [(f"sweep.grid.{name}", v) for v in spec.grid[j]]
    if spec.method == "csv":
        return [(f"sweep.samples.file line {i}", row[j]) for i, row in enumerate(spec.csv_rows, start=2)]
    return [(f"sweep.samples.ranges.{name}", v) for v in spec.ranges[j]]


def _variants(cfg, name: str, names: tuple) -> tuple:
    """The Route of each ``road`` name (a catalogue hump, or a profile CSV file) or the Bus of each
    ``load_case`` (the preset's load cases of the config's bus); one-line ParameterError otherwise."""
    if name == "road":
        if len(cfg.routes) > 1:
            raise ParameterError("sweep.grid.road replaces the road: use it with one [road], not [[roads]]")
        return tuple(_road(n) for n in names)
    preset = cfg.bus_name.removesuffix(" (edited)")
    cases = preset_load_cases(preset, cfg.bus) if preset in PRESETS else {"as given": cfg.bus}
    for n in names:
        if n not in cases:
            raise ParameterError(f"sweep.grid.load_case = {n!r} is not a load case of {preset}; "
                                 f"allowed: {', '.join(cases)}")
    return tuple(cases[n] for n in names)


def _road(name: str) -> Route:
    if name.endswith(".csv"):
        return Route.single(Profile.from_csv(Path(name)), Path(name).stem)
    if name not in catalogue_names():
        raise ParameterError(f"sweep.grid.road = {name!r} is neither a catalogue hump (busopt humps --list: "
                             f"{', '.join(catalogue_names())}) nor a profile .csv file")
    return Route.single(standard_hump(name).feature, name)


def warn_engine(engine) -> None:
    """The engine's warning (workers of an existing cluster that trim memory) on stderr."""
    if engine.warning:
        print(f"busopt: warning: {engine.warning}", file=sys.stderr, flush=True)


def _dashboard(engine) -> str:
    """Where a cluster's Dask dashboard is (it needs bokeh); nothing in process."""
    if engine.name == "in-process":
        return ""
    return f", dashboard {engine.dashboard}" if engine.dashboard else ", no dashboard (pip install bokeh)"


def _write_figure(out: Path, config: dict) -> str | None:
    """``sweep.png``: the first output against the first two varied columns (one if only one varies)."""
    if config["rows"] > FIGURE_MAX_ROWS:
        return None
    from ..plotting_sweep import plot_sweep  # matplotlib only when the figure is drawn

    frame = load_store(out)
    numbers = [c for c in config["columns"] if c not in config.get("choices", {})]  # names are averaged over
    varied = [c for c in numbers if frame[c].nunique() > 1] or numbers[:1]
    tmp = out / ".sweep.png.tmp.png"
    plot_sweep(frame, config["outputs"][0], config["columns"], tmp, *varied[:2])
    os.replace(tmp, out / "sweep.png")
    return "sweep.png"


def main(args) -> int:
    """Exit status 0 (failed rows are stored as such, not an error); 130/143 when stopped, with the
    chunks stored so far kept for ``--resume``."""
    cfg = load(args)
    problem, rows, chunk = problem_of(cfg)
    config = sweep_config(problem, problem.parameters, rows, chunk)  # builds the functions: checks every name
    out = Path(args.out or default_output_path("sweep"))
    store = Store(out, config, resume=args.resume)
    try:
        with open_engine(args.workers, args.scheduler, args.connect_timeout) as engine:
            warn_engine(engine)
            progress(f"sweep: {rows.count} rows x {len(problem.routes)} roads in chunks of {chunk} "
                     f"on {engine.name}{_dashboard(engine)}")
            summary = run_sweep(problem, rows, store, engine, chunk=chunk, progress=progress, live=sys.stderr.isatty())
    except KeyboardInterrupt:
        if not (out / "manifest.json").is_file():
            raise
        name = interrupt.SIGNALS.get(interrupt.received(), "SIGINT")
        interrupt.report(f"busopt: interrupted by {name}; the chunks stored so far are in {out}: "
                         "run again with --resume to finish")
        return interrupt.exit_status(interrupt.received())
    figure = _write_figure(out, config)
    result = {**summary.to_dict(), "store": str(out), "figure": figure, "outputs": config["outputs"],
              "columns": config["columns"]}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"sweep: {summary.rows} rows ({summary.failed} failed, {summary.skipped} already stored) in "
              f"{summary.seconds:.1f} s, {summary.rate()} on {summary.engine}; "
              f"stored in {out}")
    if summary.failed:
        print(f"busopt: warning: {summary.failed} rows failed (status 'failed', their message in 'error')",
              file=sys.stderr)
    return 0
