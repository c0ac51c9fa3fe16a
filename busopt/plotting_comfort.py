"""Comfort figures: the seat map along the body, from a ``comfort.json`` report (plain data only).

Like :mod:`busopt.plotting`, every function builds its own :class:`matplotlib.figure.Figure` and
writes it with :func:`busopt.plotting.save_figure` (Agg canvas, legible at its saved size); pyplot
is never imported. ``draw_*`` builds a figure, ``plot_*`` draws and writes it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .comfort import COMFORT_BANDS
from .plotting import metric_label, save_figure, unit_text

__all__ = ["plot_seat_map", "plot_seat_metrics", "draw_seat_map", "draw_seat_metrics"]

_DPI = 120


def _body(ax, report: dict) -> None:
    """Axle positions, so the curve reads as a position along the bus.

    Each axle's name sits inside the axes on the side of its line that has room (the rear axle is
    only ``rear_overhang`` from the right edge, so its name goes to the left of the line).
    """
    L = report["seat_rows"]["wheelbase"]
    lo, hi = report["seat_rows"]["body_range"]
    for x, name in ((0.0, "front axle"), (L, "rear axle")):
        ax.axvline(x, color="0.6", lw=0.8, ls=":")
        left_half = x - lo < 0.5 * (hi - lo)
        ax.annotate(name, (x, 1.0), xycoords=("data", "axes fraction"), xytext=(3 if left_half else -3, -4),
                    textcoords="offset points", ha="left" if left_half else "right", va="top",
                    fontsize="small", color="0.35")
    ax.set_xlim(lo, hi)


def _curves(ax, report: dict, key: str, rows: bool = True) -> None:
    xs = np.asarray(report["seat_map"]["x_seat"])
    colours = [f"C{i}" for i in range(10)]
    for k, entry in enumerate(report["seat_map"]["by_speed"]):
        values = np.array([np.nan if v is None else v for v in entry[key]], dtype=float)
        ax.plot(xs, values, color=colours[k % 10], lw=1.6, label=f"v = {entry['speed']:g} m/s")
        if rows:
            run = report["runs"][k]
            rx = [s["x_seat"] for s in run["seats"].values()]
            ry = [s["all"][key] for s in run["seats"].values()]
            ax.plot(rx, ry, "o", ms=3.5, color=colours[k % 10])
    ax.set_ylabel(metric_label(key))
    ax.set_xlabel("seat position behind the front axle [m]")
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.set_ylim(bottom=0)
    _body(ax, report)


def _iso_bands(ax) -> None:
    """The ISO 2631-1 comfort bands of a_w: a line at each band's lower limit, the band's name on a
    right-hand axis (outside the panel, so no name hides a curve)."""
    top = ax.get_ylim()[1]
    # Lower limits of the ISO bands, where busopt's label changes (comfort.LABEL_RULE).
    bands = [(lower, label) for lower, _, label in COMFORT_BANDS[1:] if lower < top]
    for lower, _ in bands:
        ax.axhline(lower, color="0.5", lw=0.6)
    names = ax.secondary_yaxis("right")
    names.set_yticks([lower for lower, _ in bands], [label for _, label in bands])
    names.tick_params(labelsize="small", labelcolor="0.3", length=0)
    names.set_ylabel("ISO 2631-1 C.2.3 band (its lower limit)", fontsize="small", color="0.3")


def plot_seat_map(report: dict, path) -> Path:
    """The criterion's metric along the body, one curve per speed, the limit as a line.

    Dots mark the seat rows of the report; the curve is the same metric on a fine grid.
    """
    return save_figure(draw_seat_map(report), path, _DPI)


def plot_seat_metrics(report: dict, path) -> Path:
    """Four panels along the body: peak |a|, a_w with the ISO 2631-1 comfort bands, VDV, MTVV."""
    return save_figure(draw_seat_metrics(report), path, _DPI)


def draw_seat_map(report: dict) -> Figure:
    """The figure of :func:`plot_seat_map`."""
    crit = report["criterion"]
    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    _curves(ax, report, crit["field"])
    ax.axhline(crit["limit"], color="k", ls="--", lw=1.2, label=f"limit {crit['limit']:g} {unit_text(crit['unit'])}")
    if crit["field"] == "weighted_rms":
        _iso_bands(ax)
    ax.set_title(f"Seat map: {report['bus_name']}, {', '.join(report['road'])} ({report['model']})", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    return fig


def draw_seat_metrics(report: dict) -> Figure:
    """The figure of :func:`plot_seat_metrics`."""
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    axes = fig.subplots(2, 2)
    crit = report["criterion"]
    for ax, key in zip(axes.flat, ("peak_acceleration", "weighted_rms", "vdv", "mtvv")):
        _curves(ax, report, key)
        if key == crit["field"]:
            ax.axhline(crit["limit"], color="k", ls="--", lw=1.0,
                       label=f"limit {crit['limit']:g} {unit_text(crit['unit'])}")
        if key == "weighted_rms":
            _iso_bands(ax)
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Comfort along the body: {report['bus_name']}, {', '.join(report['road'])} ({report['model']})",
                 fontsize=10)
    return fig
