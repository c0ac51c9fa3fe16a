"""Figures of the design commands (``optimize``, ``speed-limit``), drawn from their result dicts.

Like :mod:`busopt.plotting`: matplotlib's object API, written by :func:`busopt.plotting.save_figure`,
pyplot never imported. Every function reads only the JSON-ready result, so a figure can be redrawn
from ``result.json`` or ``speed_limits.json`` alone. ``draw_*`` builds a figure, ``plot_*`` draws
and writes it.

Each axis is labelled by the quantity it shows (peak |a| and a_w in m/s², VDV in m/s^1.75, a speed
limit in m/s), and a limit is drawn as a line only on an axis of its own quantity: a VDV or a_w
limit is not an acceleration, so on an acceleration-history axis it is stated, not drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .plotting import metric_label, save_figure, unit_text

__all__ = ["plot_landscape", "plot_histories", "plot_speed_limits", "draw_landscape", "draw_histories",
           "draw_speed_limits", "objective_label"]


def objective_label(result: dict) -> str:
    """Axis label of an optimize result's objective: ``peak |a| [m/s²]``, ``VDV (Wk) [m/s^1.75]``,
    ``ISO 2631-1 a_w (Wk) [m/s²]`` or ``speed limit [m/s]``."""
    name = result.get("objective_name")
    if name == "max-speed-limit":
        return "speed limit [m/s]"
    if name == "peak":
        return metric_label("peak")
    return metric_label(result["criterion"]["metric"])


def plot_landscape(result: dict, path, *, dpi: int = 150) -> Path:
    """Objective over the (k_front, k_rear) plane: filled contours, the feasible region outlined
    and the infeasible part hatched, the optimum, the starting design and the paper's Table 6 pairs.
    """
    return save_figure(draw_landscape(result), path, dpi)


def plot_histories(result: dict, path, *, dpi: int = 150) -> Path:
    """Seat acceleration and axle deflections against time, starting design against the optimum,
    in the scenario that sets the optimum's objective."""
    return save_figure(draw_histories(result), path, dpi)


def plot_speed_limits(result: dict, path, *, dpi: int = 150) -> Path:
    """The comfort criterion against speed for each road, the threshold, the comfortable bands
    shaded and the recommended limit marked (or, with none, a note that no speed is comfortable)."""
    return save_figure(draw_speed_limits(result), path, dpi)


def draw_landscape(result: dict) -> Figure:
    """The figure of :func:`plot_landscape`."""
    land = result["landscape"]
    kf = np.asarray(land["k_front"]) / 1e3
    kr = np.asarray(land["k_rear"]) / 1e3
    obj = np.array([[np.nan if v is None else v for v in row] for row in land["objective"]], float).T  # rows: k_rear
    feasible = np.asarray(land["feasible"], bool).T
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    ax = fig.add_subplot()
    # A speed limit is better high, every comfort metric better low: the better end is yellow.
    higher_is_better = result.get("objective_name") == "max-speed-limit"
    if kf.size > 1 and kr.size > 1:
        filled = ax.contourf(kf, kr, obj, levels=20, cmap="viridis" if higher_is_better else "viridis_r")
        fig.colorbar(filled, ax=ax, label=objective_label(result))
        if feasible.any() and not feasible.all():
            ax.contour(kf, kr, feasible.astype(float), levels=[0.5], colors="white", linewidths=1.5)
            ax.contourf(kf, kr, (~feasible).astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"])
    ax.plot(result["k_front"] / 1e3, result["k_rear"] / 1e3, marker="*", ms=16, color="red", ls="none",
            label=f"optimum ({'feasible' if result['success'] else 'best point, not feasible'})")
    for comp in result.get("comparisons", []):
        marker = "s" if comp["name"].startswith("start") else "o"
        ax.plot(comp["k_front"] / 1e3, comp["k_rear"] / 1e3, marker=marker, ms=7, ls="none",
                mfc="none", mew=1.5, label=comp["name"])
    ax.set_xlabel("k_front [kN/m]")
    ax.set_ylabel("k_rear [kN/m]")
    damping = ""
    if land.get("c_front") or land.get("c_rear"):
        damping = f", c = {land['c_front']:.0f} / {land['c_rear']:.0f} N s/m"
    ax.set_title(f"{result.get('objective_text', result.get('objective_name', 'objective'))} over the stiffness plane"
                 f"{damping}\n"
                 "(hatched: a constraint violated on the scan grid)", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    return fig


def _comfort_bound(result: dict) -> dict | None:
    """The comfort limit on the histories' seat (objective or constraint), if there is one."""
    seat = result["histories"]["seat"]
    for c in result.get("constraints", []):
        if c["kind"] == "comfort-objective" or (c["kind"] == "comfort" and seat in c["name"]):
            return c
    return None


def draw_histories(result: dict) -> Figure:
    """The figure of :func:`plot_histories`."""
    h = result["histories"]
    fig = Figure(figsize=(8.0, 6.4), layout="constrained")
    ax_a, ax_d = fig.subplots(2, 1, sharex=True)
    styles = {"start": dict(color="0.5", lw=1.0, label="start (config bus)"),
              "optimum": dict(color="C3", lw=1.3, label="optimum")}
    for key in ("start", "optimum"):
        series = h[key]
        t = np.asarray(series["t"])
        ax_a.plot(t, series["acceleration"], **styles[key])
        ax_d.plot(t, series["deflection_front"], ls="-", **{**styles[key], "label": f"{styles[key]['label']}, front"})
        ax_d.plot(t, series["deflection_rear"], ls="--", **{**styles[key], "label": f"{styles[key]['label']}, rear"})
    bound = _comfort_bound(result)
    if bound is not None:
        metric = result["criterion"]["metric"]
        text = f"{metric_label(metric).split(' [')[0]} ≤ {bound['bound']:g} {unit_text(bound['unit'])}"
        if metric == "peak":
            # A peak |a| limit is a bound on this very acceleration: draw it at ±limit.
            for sign in (1, -1):
                ax_a.axhline(sign * bound["bound"], color="k", lw=0.8, ls=":", label=f"limit {text}" if sign > 0 else None)
        else:
            # a_w and VDV are weighted averages or doses over the crossing, not values of a(t).
            ax_a.plot([], [], ls="none", label=f"limit {text} (not an acceleration: no line)")
    travel = [c["bound"] for c in result.get("constraints", []) if c["kind"] == "travel"]
    if travel:
        for sign in (1, -1):
            ax_d.axhline(sign * travel[0], color="k", lw=0.8, ls=":",
                         label=f"travel limit ±{travel[0]:g} m" if sign > 0 else None)
    ax_a.set_ylabel(f"{h['seat']} acceleration a [m/s²]")
    ax_d.set_ylabel("suspension deflection [m]")
    ax_d.set_xlabel("t [s]")
    objective = result.get("objective_text", result.get("objective_name", "objective"))
    ax_a.set_title(f"{h['road']} at {h['speed']:.3g} m/s ({h['load_case']}): the scenario that sets "
                   f"the optimum's {objective}", fontsize=10)
    ax_a.legend(fontsize=8)
    ax_d.legend(fontsize=7, ncol=2)
    return fig


def draw_speed_limits(result: dict) -> Figure:
    """The figure of :func:`plot_speed_limits`."""
    roads = result["roads"]
    fig = Figure(figsize=(8.0, 2.8 + 2.2 * len(roads)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(roads), 1, sharex=True, squeeze=False)[:, 0])
    for ax, road in zip(axes, roads):
        v = np.asarray(road["scan"]["speed"])
        c = np.asarray(road["scan"]["criterion"])
        unit = unit_text(result.get("units", {}).get("limit", "m/s^2"))
        label = metric_label(road["metric"])
        ax.plot(v, c, color="C0", marker=".", ms=3, lw=1.2, label=f"{label.split(' [')[0]}, worst seat (scan)")
        ax.axhline(road["limit"], color="k", ls="--", lw=0.9, label=f"threshold {road['limit']:g} {unit}")
        for i, (lo, hi) in enumerate(road["bands"]):
            ax.axvspan(lo, hi, color="C2", alpha=0.18, label="comfortable" if i == 0 else None)
        lim = road["recommended_limit"]
        if lim is not None:
            ax.axvline(lim, color="C3", lw=1.5, label=f"limit {lim:.2f} m/s = {lim * 3.6:.1f} km/h")
        title = road["name"]
        if not road["bands"]:
            lo, hi = result.get("v_min", float(v.min())), result.get("v_max", float(v.max()))
            title += f": no comfortable speed in [{lo:g}, {hi:g}] m/s"
            ax.text(0.5, 0.5, f"no comfortable speed in [{lo:g}, {hi:g}] m/s", transform=ax.transAxes,
                    ha="center", va="center", fontsize="large", color="C3",
                    bbox=dict(boxstyle="round", facecolor="white", edgecolor="C3"))
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=10)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=7, loc="upper left")
    axes[-1].set_xlabel("speed [m/s]")
    return fig
