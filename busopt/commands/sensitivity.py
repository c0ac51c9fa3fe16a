"""``busopt sensitivity``: exact local derivatives, elasticities, tornado and speed-limit derivatives;
with ``[sensitivity.ranges]`` the global (Sobol or Morris) indices, with ``[optimize]`` the
post-optimal sensitivity of the design (``sensitivity.json``, ``sensitivity.md``, ``report.html``,
``tornado.png``, ``elasticity_vs_speed.png``, ``sobol.png``)."""

from __future__ import annotations

import json
from pathlib import Path

from ..outputs import write_json
from ..sensitivity import report_sections, sensitivity, to_html, to_markdown
from ..sensitivity.further import global_section, post_optimal_section
from ..sweep.engine import open_engine
from ..sensitivity.report import global_sections, post_optimal_sections
from .common import load, progress, write_outputs
from .sweep import warn_engine

__all__ = ["main", "write_sensitivity_outputs", "report_title"]


def report_title(data: dict) -> str:
    return f"Sensitivity: {data['model']} model on {', '.join(data['roads'])}"


def write_sensitivity_outputs(data: dict, folder, extra_sections=()) -> None:
    """Write the JSON, the figures, the Markdown and the self-contained HTML into ``folder``.

    ``extra_sections`` (:class:`busopt.sensitivity.report.Section`) follow the local analysis's.
    """
    from ..plotting_sensitivity import plot_elasticity_vs_speed, plot_sobol, plot_tornado  # matplotlib only here

    folder = Path(folder)
    write_json(folder / "sensitivity.json", data)
    plot_tornado(data, folder / "tornado.png")
    plot_elasticity_vs_speed(data, folder / "elasticity_vs_speed.png")
    further = []
    if "global" in data:
        further += global_sections(data["global"])
        if "S1" in data["global"]:
            plot_sobol(data["global"], folder / "sobol.png")
    if "post_optimal" in data:
        further += post_optimal_sections(data["post_optimal"])
    notes = report_sections(data)
    sections = notes[:-1] + further + list(extra_sections) + notes[-1:]  # the notes stay last
    (folder / "sensitivity.md").write_text(to_markdown(report_title(data), sections))
    images = {name: (folder / name).read_bytes() for s in sections for kind, name, *_ in s.blocks if kind == "img"}
    (folder / "report.html").write_text(to_html(report_title(data), sections, images))


def main(args) -> int:
    """Exit status 0: the answer (the parameters that matter most) on stdout, or the JSON."""
    cfg = load(args)
    speed_limit = cfg.speed_limit if "speed_limit" in cfg.extra else None

    run = dict(model=cfg.model, tail=cfg.tail, options=cfg.options, criterion=cfg.criterion,
               seats=cfg.seat_positions, progress=progress)

    def compute() -> dict:
        data = sensitivity(cfg.bus, cfg.routes, cfg.sensitivity, speeds=cfg.speeds, speed_limit=speed_limit,
                           **run).to_dict()
        if cfg.sensitivity.ranges:
            data["global"] = global_section(cfg.bus, cfg.routes, cfg.sensitivity, speeds=cfg.speeds,
                                            engine=engine, **run)
        if "optimize" in cfg.extra:
            data["post_optimal"] = post_optimal_section(cfg.bus, cfg.routes, cfg.speeds, cfg.optimize, **run)
        return data

    # The cluster is reached (or refused, one line) before minutes of analyses, not after them.
    with open_engine(args.workers, args.scheduler, args.connect_timeout) as engine:
        warn_engine(engine)
        engine = None if args.workers is None and args.scheduler is None else engine
        out, data = write_outputs(args, "sensitivity", compute, write_sensitivity_outputs)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(data["answer"])
    return 0
