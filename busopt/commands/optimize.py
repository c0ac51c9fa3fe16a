"""``busopt optimize``: the suspension design by IPOPT (``result.json``, ``landscape.png``, ``histories.png``;
no histories for the ``ride`` objective: a random road has no single crossing to show)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..config import DEFAULT_COMPARISONS
from ..optimize import optimize
from ..outputs import write_json
from .common import load, progress, write_outputs

__all__ = ["main", "write_optimize_outputs"]


def write_optimize_outputs(result: dict, folder) -> None:
    """Write ``result.json``, ``landscape.png`` and ``histories.png`` (from the ``result.json``
    content) into ``folder``."""
    from ..plotting_design import plot_histories, plot_landscape  # matplotlib only when figures are written

    folder = Path(folder)
    write_json(folder / "result.json", result)
    plot_landscape(result, folder / "landscape.png")
    if result["histories"]:  # none on a random road (objective "ride")
        plot_histories(result, folder / "histories.png")


def main(args) -> int:
    """Exit status 0, or 1 without an optimum (the best point is written in full all the same)."""
    cfg = load(args)

    def compute() -> dict:
        # cfg.optimize carries [speed_limit] too: the speed range and tolerance of "max-speed-limit".
        return optimize(cfg.bus, cfg.routes, cfg.speeds, cfg.optimize, model=cfg.model, tail=cfg.tail,
                        options=cfg.options, criterion=cfg.criterion, seats=cfg.seats,
                        comparisons=DEFAULT_COMPARISONS, progress=progress).to_dict()

    out, result = write_outputs(args, "optimize", compute, write_optimize_outputs)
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
