"""``busopt comfort``: ISO 2631-1 comfort at every seat row (``comfort.json``, ``.csv``, ``.md``, seat-map figures)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from ..config import PAPER_REAR_SEAT_CLAIM
from ..seats import comfort_report
from .common import load_one_road, print_warnings, progress, write_outputs

__all__ = ["main", "comfort_markdown", "write_comfort_outputs"]

_CSV_KEYS = ("peak_acceleration", "rms_acceleration", "weighted_rms", "peak_weighted_acceleration", "vdv", "mtvv",
             "crest_factor", "msdv", "comfort_label", "meets_limit", "margin")


def _fmt(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def write_comfort_outputs(report: dict, folder) -> list[Path]:
    """Write ``comfort.json``, ``comfort.csv``, ``comfort.md`` and the seat-map figures into ``folder``.

    ``folder`` must exist (the CLI's staging folder); nothing is written outside it. Returns the
    paths written.
    """
    from ..plotting_comfort import plot_seat_map, plot_seat_metrics  # matplotlib only when figures are written

    folder = Path(folder)
    written = []
    path = folder / "comfort.json"
    path.write_text(json.dumps(report, indent=2) + "\n")
    written.append(path)

    path = folder / "comfort.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["speed [m/s]", "seat", "x_seat [m]", "window", *_CSV_KEYS])
        for run in report["runs"]:
            for name, entry in run["seats"].items():
                for window in run["windows"]:
                    m = entry[window]
                    writer.writerow([_fmt(run["speed"]), name, _fmt(entry["x_seat"]), window,
                                     *(_fmt(m.get(k)) for k in _CSV_KEYS)])
    written.append(path)

    path = folder / "comfort.md"
    path.write_text(comfort_markdown(report))
    written.append(path)

    written.append(plot_seat_map(report, folder / "seat_map.png"))
    written.append(plot_seat_metrics(report, folder / "seat_metrics.png"))
    return written


def comfort_markdown(report: dict) -> str:
    """The seat-selection report as Markdown: verdict, ranked table, every row at every speed."""
    crit = report["criterion"]
    unit = crit["unit"]
    lines = [
        f"# Ride comfort and seat selection: {report['bus_name']}, {', '.join(report['road'])}",
        "",
        f"Model `{report['model']}`, speeds {', '.join(f'{v:g}' for v in report['speeds'])} m/s, "
        f"flat tail {report['tail']:g} m. Criterion: **{crit['text']}** over the whole crossing.",
        "",
        f"**{report['rear_seats']['statement']}**",
        "",
        "## Seat selection (best to worst, worst case over the speeds)",
        "",
        f"| rank | seat | x [m] | worst {crit['metric']} [{unit}] | at v [m/s] | margin [{unit}] | meets at every speed |",
        "|---:|---|---:|---:|---:|---:|:---:|",
    ]
    for r in report["ranking"]:
        lines.append(f"| {r['rank']} | {r['seat']} | {r['x_seat']:g} | {r['worst_value']:.4g} | {r['worst_speed']:g} | "
                     f"{r['margin']:+.4g} | {'yes' if r['meets_limit_at_every_speed'] else 'no'} |")
    lines += ["", "## Every row at every speed (whole crossing)", ""]
    for run in report["runs"]:
        lines += [
            f"### v = {run['speed']:g} m/s",
            "",
            "| rank | seat | x [m] | peak a [m/s^2] | a_w [m/s^2] | VDV [m/s^1.75] | MTVV [m/s^2] | crest | MSDV [m/s^1.5] "
            f"| ISO 2631-1 label | margin [{unit}] |",
            "|---:|---|---:|---:|---:|---:|---:|---:|---:|---|---:|",
        ]
        for r in run["ranking"]:
            m = run["seats"][r["seat"]]["all"]
            cf = "" if m["crest_factor"] is None else f"{m['crest_factor']:.3g}"
            lines.append(
                f"| {r['rank']} | {r['seat']} | {r['x_seat']:g} | {m['peak_acceleration']:.4g} | {m['weighted_rms']:.4g} | "
                f"{m['vdv']:.4g} | {m['mtvv']:.4g} | {cf} | {m['msdv']:.4g} | {m['comfort_label']} | {r['margin']:+.4g} |"
            )
        lines.append("")
    lines += [
        "## Notes",
        "",
        f"- Comfort labels: {report['label_rule']}.",
        f"- Rear seats: {report['rear_seats']['rule']}.",
    ]
    if report["seat_rows"]["pitch_source"]:
        lines.append(f"- Seat rows: {report['seat_rows']['pitch_source']}.")
    lines += [f"- {note}." for note in report["notes"]]
    return "\n".join(lines) + "\n"


def main(args) -> int:
    """Exit status 0: the report, its table on stdout and the rear-seat verdict."""
    cfg = load_one_road(args, "comfort")

    def compute() -> dict:
        return comfort_report(cfg.bus, cfg.route, cfg.speeds, seats=cfg.seats, model=cfg.model, tail=cfg.tail,
                              options=cfg.options, criterion=cfg.criterion, progress=progress,
                              claim=PAPER_REAR_SEAT_CLAIM).to_dict()

    out, report = write_outputs(args, "comfort", compute, write_comfort_outputs)
    print_warnings([w for run in report["runs"] for w in run["warnings"]])
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print((Path(out) / "comfort.md").read_text())
        print(report["rear_seats"]["statement"])
    return 0
