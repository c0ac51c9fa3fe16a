"""``busopt ride``: exact ensemble comfort on an ISO 8608 random road (``ride.json``, ``ride.md``,
``ride.csv`` and the figures ``road_psd.png``, ``seat_psd.png``, ``aw_speed.png``, ``seat_map.png``)."""

from __future__ import annotations

import json
from pathlib import Path

from ..outputs import write_json, write_records_csv
from ..ride import ride, ride_road
from ..speed_limit import KMH
from .common import load_one_road, progress, write_outputs

__all__ = ["main", "ride_markdown", "CSV_COLUMNS", "RIDE_DEFAULTS"]

#: What ``busopt ride`` rides when the config does not say: the global defaults are the paper's
#: case (an undamped bus on a cosine road), which has no stationary response to a random road. A
#: section the config has is used as written (an undamped bus, a deterministic road: exit 2).
RIDE_DEFAULTS = {
    "road": {"type": "iso8608", "class": "C", "length": 200.0},  # a ordinary road, ISO 8608's middle class
    "bus": {"preset": "city-bus-12m"},  # damped (18.4 / 32.7 kN s/m), sags 0.21 / 0.17 m
}


def _default_text(cfg, name: str) -> str:
    """What ``busopt ride`` rides in place of a missing section (its default, with any ``--set``)."""
    if name == "bus":
        return f"the {cfg.bus_name} preset (damped: {cfg.bus.c_front:g} / {cfg.bus.c_rear:g} N s/m)"
    road = ride_road(cfg.route)
    return f"an ISO 8608 class {road.label} road, {road.length:g} m, seed {road.seed}"

#: The columns of ``ride.csv`` (keys of a ``ride.json`` record).
CSV_COLUMNS = ("road", "class", "speed", "point", "method", "weighted_rms", "rms_acceleration", "vdv", "msdv",
               "comfort_label", "duration", "deflection_rms", "tyre_load_rms", "tyre_unloaded_fraction",
               "realisations", "mean", "std", "p05", "p95", "lift_off_probability")


def _cell(value) -> str:
    if value is None:
        return "-"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def ride_markdown(result: dict) -> str:
    """``ride.md``: the records as a table and the speed limit of every class, from ``ride.json``."""
    crit = result["criterion"]
    lines = [f"# Ride on an ISO 8608 road: {result['road']}", "",
             f"Class {result['class']} (Gd(n0) = {result['gd']:.4g} m^3, waviness {result['waviness']:g}), "
             f"length {result['length']:g} m, band {result['band'][0]:g}-{result['band'][1]:g} cycles/m; "
             f"model {result['model']}.", "", f"Method: {result['method']}.", "",
             *[f"Not in the config, busopt ride's default: [{name}] {text}." for name, text in
               result.get("defaults", {}).items()], *([""] if result.get("defaults") else []),
             "| speed [m/s] | point | a_w [m/s^2] | r.m.s. [m/s^2] | eVDV [m/s^1.75] | MSDV [m/s^1.5] | label "
             "| deflection r.m.s. [m] | tyre load r.m.s. [N] |", "|---:|---|---:|---:|---:|---:|---|---:|---:|"]
    for r in (r for r in result["records"] if r["method"] == "spectral"):
        lines.append(f"| {r['speed']:g} | {r['point']} | {r['weighted_rms']:.4g} | {r['rms_acceleration']:.4g} | "
                     f"{r['vdv']:.4g} | {r['msdv']:.4g} | {r['comfort_label']} | {_cell(r.get('deflection_rms'))} | "
                     f"{_cell(r.get('tyre_load_rms'))} |")
    lines += _monte_carlo_markdown(result)
    lines += ["", f"## Speed limit per class: {crit['text']}, worst of {', '.join(crit['seats'])}", "",
              "| class | Gd(n0) [m^3] | limit [m/s] | limit [km/h] | limited by | criterion at v_min |",
              "|---|---:|---:|---:|---|---:|"]
    for name, entry in result["speed_limits"].items():
        lim = entry["recommended_limit"]
        shown = ("-", "-") if lim is None else (f"{lim:.2f}", f"{lim * KMH:.1f}")
        lines.append(f"| {name} | {entry['gd']:.4g} | {shown[0]} | {shown[1]} | {entry['limited_by']} | "
                     f"{entry['criterion_at_v_min']:.4g} |")
    return "\n".join(lines) + "\n"


def _monte_carlo_markdown(result: dict) -> list:
    """The Monte Carlo records beside the spectral a_w of the same speed and seat (none: no lines)."""
    records = [r for r in result["records"] if r["method"] == "monte_carlo"]
    if not records:
        return []
    spectral = {(r["speed"], r["point"]): r["weighted_rms"] for r in result["records"] if r["method"] == "spectral"}
    lines = ["", f"## Monte Carlo in the time domain ({records[0]['realisations']} realisations per speed, window "
             f"{records[0]['window']}: both wheels on the road)", "",
             "| speed [m/s] | point | a_w mean [m/s^2] | std | p05 | p95 | spectral a_w | VDV mean | MTVV mean "
             "| peak mean [m/s^2] | P(lift-off) |", "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in records:
        lines.append(f"| {r['speed']:g} | {r['point']} | {r['mean']:.4g} | {r['std']:.3g} | {r['p05']:.4g} | "
                     f"{r['p95']:.4g} | {spectral[(r['speed'], r['point'])]:.4g} | {r['vdv']:.4g} | "
                     f"{r['mtvv']:.4g} | {r['peak_acceleration']:.4g} | "
                     f"{r['lift_off_probability']:.2g} |")
    return lines


def write_ride_outputs(result: dict, folder) -> None:
    """Write ``ride.json``, ``ride.md``, ``ride.csv`` and the four figures into ``folder``."""
    from ..plotting_ride import plot_ride  # matplotlib only when figures are written

    folder = Path(folder)
    write_json(folder / "ride.json", result)
    (folder / "ride.md").write_text(ride_markdown(result))
    write_records_csv(folder / "ride.csv", CSV_COLUMNS, result["records"])
    plot_ride(result, folder)


def main(args) -> int:
    """Exit status 0 (a class without a comfortable speed is a result, not a failure)."""
    cfg = load_one_road(args, "busopt ride", RIDE_DEFAULTS)
    for name in cfg.defaulted:
        progress(f"busopt ride: no [{name}] in the config: {_default_text(cfg, name)} (set [{name}] to choose)")

    def compute() -> dict:
        result = ride(cfg.bus, cfg.route, cfg.speeds, cfg.seat_positions, cfg.speed_limit, criterion=cfg.criterion,
                      model=cfg.model, frequencies=cfg.ride.frequencies, realisations=cfg.ride.realisations,
                      options=cfg.options, progress=progress)
        return {**result, "defaults": {name: _default_text(cfg, name) for name in cfg.defaulted}}

    _, result = write_outputs(args, "ride", compute, write_ride_outputs)
    if args.json:
        print(json.dumps({k: v for k, v in result.items() if k not in ("spectra", "seat_map")}, indent=2))
    else:
        print(ride_markdown(result), end="")
    return 0
