"""``busopt speed-limit``: the recommended crossing speed per road (``speed_limits.json``, ``.md``, ``.png``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..outputs import write_json
from ..speed_limit import KMH, speed_limits
from .common import load, print_warnings, progress, write_outputs

__all__ = ["main", "speed_limit_table", "write_speed_limit_outputs"]


def speed_limit_table(result: dict) -> str:
    """The Markdown table of roads and limits, from the ``speed_limits.json`` content."""
    lines = [
        f"Speed limits: {result['criterion']} at seats {', '.join(result['seats'])}; "
        f"speeds {result['v_min']:g}-{result['v_max']:g} m/s, edges to {result['tolerance']:g} m/s.",
        "",
        "| road | limit [m/s] | limit [km/h] | limited by | comfortable bands [m/s] |",
        "|---|---:|---:|---|---|",
    ]
    for road in result["roads"]:
        lim = road["recommended_limit"]
        bands = ", ".join(f"{lo:.2f}-{hi:.2f}" for lo, hi in road["bands"]) or "none"
        lims = ("-", "-") if lim is None else (f"{lim:.2f}", f"{lim * KMH:.1f}")
        lines.append(f"| {road['name']} | {lims[0]} | {lims[1]} | {road['limited_by']} | {bands} |")
    return "\n".join(lines) + "\n"


def write_speed_limit_outputs(result: dict, folder) -> None:
    """Write ``speed_limits.json``, ``speed_limits.md`` and ``speed_limits.png`` (from the
    ``speed_limits.json`` content) into ``folder``."""
    from ..plotting_design import plot_speed_limits  # matplotlib only when figures are written

    folder = Path(folder)
    write_json(folder / "speed_limits.json", result)
    (folder / "speed_limits.md").write_text(speed_limit_table(result))
    plot_speed_limits(result, folder / "speed_limits.png")


def main(args) -> int:
    """Exit status 0, or 1 when some road has no comfortable speed (written in full all the same)."""
    cfg = load(args)

    def compute() -> dict:
        return speed_limits(cfg.bus, cfg.routes, cfg.speed_limit, model=cfg.model, tail=cfg.tail,
                            options=cfg.options, criterion=cfg.criterion, seats=cfg.seat_positions,
                            progress=progress).to_dict()

    out, result = write_outputs(args, "speed-limit", compute, write_speed_limit_outputs)
    print_warnings([w for road in result["roads"] for w in road["warnings"]])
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
