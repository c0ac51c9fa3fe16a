"""``busopt loads``: static axle loads under longitudinal acceleration (``loads.json``, ``axle_loads.png``)."""

from __future__ import annotations

import dataclasses
import json

from ..loads import axle_load_table, unloading_accelerations
from ..outputs import default_output_path, output_folder, write_json
from .common import load, progress

__all__ = ["main", "ACCELERATIONS"]

#: The table's accelerations [m/s^2]: hard braking (-10) to strong acceleration (+8).
ACCELERATIONS = tuple(range(-10, 9))


def main(args) -> int:
    """Exit status 0: the table and the unloading accelerations on stdout (or JSON)."""
    from ..plotting import plot_axle_loads  # matplotlib only when figures are written

    cfg = load(args)
    bus = cfg.bus
    geometry = (bus.mass, bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.cg_height)
    table = axle_load_table(*geometry, list(ACCELERATIONS))
    unload = unloading_accelerations(*geometry)
    out = args.out or default_output_path("loads")
    result = {
        "units": {"acceleration": "m/s^2", "force": "N"},
        "bus": dataclasses.asdict(bus),
        "unloading_acceleration": {"front": unload.front, "rear": unload.rear},
        "table": table,
    }
    with output_folder(out) as staging:
        write_json(staging / "loads.json", result)
        plot_axle_loads(*geometry, staging / "axle_loads.png")
    progress(f"wrote {out}")
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{'a [m/s^2]':>10} {'F_front [N]':>12} {'F_rear [N]':>12}")
        for row in table:
            print(f"{row['acceleration']:10g} {row['F_front']:12.0f} {row['F_rear']:12.0f}")
        print(f"front axle unloads at a = {unload.front:.3f} m/s^2, rear axle at a = {unload.rear:.3f} m/s^2")
    return 0
