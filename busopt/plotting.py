"""Figures of busopt, drawn with matplotlib's object API.

Every function builds its own :class:`matplotlib.figure.Figure` and renders it through the Agg
canvas explicitly.  pyplot is never imported, so nothing here touches matplotlib's global backend or
its global figure registry: plotting works headless, from threads, and inside a notebook whose
backend is something else, and importing busopt never calls ``matplotlib.use``.

Every busopt figure (this module's, :mod:`busopt.plotting_comfort`'s, :mod:`busopt.plotting_design`'s
and the paper study's) is written by :func:`save_figure`, the one place that sets the legibility
floor: at least :data:`MIN_DPI` and :data:`MIN_WIDTH_PX`, and no text smaller than
:data:`MIN_TEXT_PX` pixels in the saved PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text
from numpy.typing import ArrayLike

from busopt.bus import PRESETS
from busopt.loads import GRAVITY, axle_loads, unloading_accelerations

__all__ = ["plot_axle_loads", "plot_crossings", "draw_crossing", "save_figure", "smallest_text_px",
           "unit_text", "metric_label", "describe_bus"]

# -- the shared style --------------------------------------------------------------------------------

#: Lowest resolution of a saved figure [dots per inch].
MIN_DPI = 100
#: Narrowest saved figure [px]: a figure drawn small is saved at a higher resolution instead.
MIN_WIDTH_PX = 640
#: Smallest text height in the saved PNG [px] (the font size in points times dpi / 72): below
#: ~10 px legend entries and tick labels stop being readable at the PNG's own size.
MIN_TEXT_PX = 10.0


def _saved_dpi(fig: Figure, dpi: float) -> float:
    """``dpi`` raised to the floor of :data:`MIN_DPI` and of :data:`MIN_WIDTH_PX`."""
    return max(float(dpi), MIN_DPI, MIN_WIDTH_PX / fig.get_figwidth())


def _raise_small_text(fig: Figure, dpi: float) -> None:
    """Enlarge every text of ``fig`` that would be under :data:`MIN_TEXT_PX` pixels at ``dpi``."""
    floor = MIN_TEXT_PX * 72.0 / dpi  # points
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for which in ("major", "minor"):
                # tick_params, not the Text objects: ticks are re-created at draw time from its keywords
                labels = axis.get_ticklabels(which=which)
                if labels and min(label.get_fontsize() for label in labels) < floor:
                    ax.tick_params(axis=axis.axis_name, which=which, labelsize=floor)
    for text in fig.findobj(Text):
        if text.get_fontsize() < floor:
            text.set_fontsize(floor)


def save_figure(fig: Figure, path: str | Path, dpi: float = MIN_DPI) -> Path:
    """Write ``fig`` to ``path`` as PNG through the Agg canvas, legible at its saved size.

    The resolution is ``dpi`` raised, if needed, to :data:`MIN_DPI` and to what makes the PNG
    :data:`MIN_WIDTH_PX` wide; every text (titles, labels, ticks, legends, annotations) smaller
    than :data:`MIN_TEXT_PX` pixels at that resolution is enlarged to it. The PNG's ``Title``
    text chunk holds :func:`figure_title`.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or pathlib.Path
        Output PNG file; parent folders are created.
    dpi : float, optional
        Requested resolution [dots per inch].

    Returns
    -------
    pathlib.Path
        The path written.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Attaching the canvas explicitly pins the renderer to Agg whatever the global backend is.
    FigureCanvasAgg(fig)
    dpi = _saved_dpi(fig, dpi)
    _raise_small_text(fig, dpi)
    # The title also goes into the PNG's Title text chunk: file browsers show it, tests read it.
    fig.savefig(out, format="png", dpi=dpi, metadata={"Title": figure_title(fig), "Software": "busopt"})
    return out


def figure_title(fig: Figure) -> str:
    """The figure's suptitle, else its axes titles joined by `` | ``."""
    if fig.get_suptitle():
        return fig.get_suptitle()
    return " | ".join(t for ax in fig.axes if (t := ax.get_title()))


def smallest_text_px(fig: Figure, dpi: float) -> float:
    """Height [px] at ``dpi`` of the smallest visible, non-empty text of a drawn ``fig``."""
    sizes = [t.get_fontsize() for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
    return min(sizes) * dpi / 72.0


def unit_text(unit: str) -> str:
    """A unit as busopt writes it in JSON (``m/s^2``, ``m/s^1.75``) as a figure shows it."""
    return unit.replace("^2", "²").replace("^1.75", "$^{1.75}$").replace("^1.5", "$^{1.5}$")


#: Name and unit of each seat metric, keyed by its field in the results (comfort_metrics, summary.json).
METRIC_LABELS = {
    "peak_acceleration": ("peak |a|", "m/s²"),
    "weighted_rms": ("ISO 2631-1 $a_w$ (Wk)", "m/s²"),
    "vdv": ("VDV (Wk)", "m/s$^{1.75}$"),
    "mtvv": ("MTVV (Wk, 1 s)", "m/s²"),
    "rms_acceleration": ("r.m.s. |a|", "m/s²"),
    "msdv": ("MSDV (Wf)", "m/s$^{1.5}$"),
}
#: The field of each comfort criterion metric (the ``[comfort] metric`` of a config).
CRITERION_FIELDS = {"peak": "peak_acceleration", "weighted_rms": "weighted_rms", "vdv": "vdv"}


def metric_label(name: str) -> str:
    """Axis label ``"name [unit]"`` of a metric field (``vdv``) or a criterion metric (``peak``)."""
    label, unit = METRIC_LABELS[CRITERION_FIELDS.get(name, name)]
    return f"{label} [{unit}]"


def describe_bus(bus) -> str:
    """The bus as a title names it: its preset, else its mass and wheelbase."""
    for name, make in PRESETS.items():
        if make() == bus:
            return name
    return f"bus m = {bus.mass:g} kg, L = {bus.wheelbase:g} m"


# -- Fig. 2: axle loads ------------------------------------------------------------------------------

#: Fig. 2's acceleration range: braking at -10 m/s² to the bus's maximum 8 m/s², every 0.1 m/s².
#: Read-only so the shared default argument cannot be changed by a caller.
FIG2_ACCELERATIONS = np.linspace(-10.0, 8.0, 181)
FIG2_ACCELERATIONS.setflags(write=False)


def plot_axle_loads(
    mass: float,
    b: float,
    c: float,
    h: float,
    path: str | Path,
    accelerations: ArrayLike = FIG2_ACCELERATIONS,
    *,
    g: float = GRAVITY,
    dpi: int = 150,
) -> Path:
    """Draw the paper's Fig. 2: support force of each axle against longitudinal acceleration.

    Plots ``F_front(a)`` and ``F_rear(a)`` of Eq. 5 (:func:`busopt.loads.axle_loads`), the zero
    line, and marks each axle's take-off point (support force zero) when it lies inside the plotted
    range; take-off points outside the range are stated in the legend so the figure still says how
    far away lift-off is.

    Parameters
    ----------
    mass : float
        Bus mass, kg.
    b : float
        CG to front axle, m.
    c : float
        CG to rear axle, m.
    h : float
        CG height above the road, m.
    path : str or pathlib.Path
        Output PNG file; parent folders are created.
    accelerations : array_like, optional
        Accelerations to plot, m/s².  Default: 181 points on [-10, 8] m/s², the range of Fig. 2
        (braking -10 m/s² to the bus's maximum 8 m/s²).
    g : float, optional
        Acceleration of gravity, m/s² (default 9.81).
    dpi : int, optional
        Requested resolution of the PNG, dots per inch (:func:`save_figure` keeps it legible).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    a = np.sort(np.asarray(accelerations, dtype=float).ravel())
    if a.size < 2:
        raise ValueError(f"accelerations must hold at least 2 values, got {a.size}")
    loads, lift = axle_loads(mass, b, c, h, a, g=g), unloading_accelerations(mass, b, c, h, g=g)
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    _draw_axle_loads(ax, a, loads, lift)
    ax.set_title(f"Axle loads (m = {mass:g} kg, b = {b:g} m, c = {c:g} m, h_cg = {h:g} m)")
    return save_figure(fig, path, dpi)


def _draw_axle_loads(ax, a: np.ndarray, loads, lift) -> None:
    """The support force of each axle [kN] against the accelerations ``a`` [m/s², ascending],
    the zero line and each axle's take-off point ``lift`` (in the legend when off the range)."""
    front, rear = loads
    # kN keeps the tick labels short; the axis label states the unit.
    ax.plot(a, front / 1e3, color="tab:blue", label="front axle $F_{NA}$")
    ax.plot(a, rear / 1e3, color="tab:red", label="rear axle $F_{NB}$")
    ax.axhline(0.0, color="black", linewidth=0.8, label="zero load")

    for name, a_off, color in (("front", lift.front, "tab:blue"), ("rear", lift.rear, "tab:red")):
        if a[0] <= a_off <= a[-1]:
            ax.plot([a_off], [0.0], marker="o", linestyle="none", color=color,
                    label=f"{name} take-off, a = {a_off:.2f} m/s²")
        else:
            # An invisible handle: the legend entry records where take-off would be.
            ax.plot([], [], linestyle="none",
                    label=f"{name} take-off at a = {a_off:.2f} m/s² (off range)")

    ax.set_xlabel("longitudinal acceleration $a$ [m/s²]")
    ax.set_ylabel("ground support force [kN]")
    ax.set_xlim(a[0], a[-1])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="upper left")


# -- Figs. 5-13: crossings ---------------------------------------------------------------------------

_AXLE_QUANTITIES = (
    ("displacement", "displacement [m]"),
    ("deflection", "deflection z - y [m]"),
    ("acceleration", "acceleration [m/s²]"),
)
_AXLES = (("front_axle", "front axle"), ("rear_axle", "rear axle"))


def _phase_spans(res) -> list[tuple[str, float, float]]:
    """(label, x_start, x_end) of each run of one phase label, in the order they occur."""
    starts = np.flatnonzero(np.r_[True, res.phase[1:] != res.phase[:-1]])
    stops = np.r_[starts[1:] - 1, res.x.size - 1]
    return [(str(res.phase[i]), float(res.x[i]), float(res.x[j])) for i, j in zip(starts, stops)]


def _label_levels(spans, x_range, width_pt: float, fontsize_pt: float) -> list[int]:
    """A row (0, 1, ...) for each phase label so that no two labels on one row overlap.

    A label is centred on its span; its width is estimated as 0.62 em per character plus an em of
    space, against the label row's width ``width_pt`` [points] over ``x_range`` [m].
    """
    lo, hi = x_range
    scale = width_pt / max(hi - lo, 1e-12)  # points per metre
    row_ends: list[float] = []  # right end [pt] of the last label on each row
    levels = []
    for label, x0, x1 in spans:
        centre = 0.5 * (x0 + x1) - lo
        half = 0.5 * fontsize_pt * (0.62 * len(label) + 1.0)
        left, right = centre * scale - half, centre * scale + half
        level = next((k for k, end in enumerate(row_ends) if left >= end), len(row_ends))
        if level == len(row_ends):
            row_ends.append(right)
        else:
            row_ends[level] = right
        levels.append(level)
    return levels


def _draw_phase_row(ax, res, x_range, width_pt: float) -> None:
    """Every phase label on a row of its own axes: a bar over the phase's span, the label centred
    above it, labels stacked on as many rows as they need so that none overlaps another."""
    lo, hi = x_range
    spans = [(label, max(x0, lo), min(x1, hi)) for label, x0, x1 in _phase_spans(res) if x1 > lo and x0 < hi]
    fontsize = 8.0
    levels = _label_levels(spans, x_range, width_pt, fontsize)
    for k, ((label, x0, x1), level) in enumerate(zip(spans, levels)):
        ax.plot([x0, x1], [level, level], color=f"C{k % 10}", lw=3.0, solid_capstyle="butt")
        ax.text(0.5 * (x0 + x1), level + 0.12, label, ha="center", va="bottom", fontsize=fontsize, color="0.15")
    ax.set_ylim(-0.3, max(levels, default=0) + 0.9)
    ax.set_yticks([])
    ax.set_ylabel("phase", rotation=0, ha="right", va="center")
    for spine in ax.spines.values():
        spine.set_visible(False)
    ax.tick_params(axis="x", which="both", bottom=False, labelbottom=False)


def _broken(res, mask, y):
    """x and y of the samples in ``mask``, NaN-separated wherever the selection has a gap, so a
    window that occurs twice (``flat`` between features) is not drawn as one joined line."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return np.array([]), np.array([])
    gaps = np.flatnonzero(np.diff(idx) > 1) + 1
    xs, ys = [], []
    for part in np.split(idx, gaps):
        xs += [res.x[part], [np.nan]]
        ys += [np.asarray(y)[part], [np.nan]]
    return np.concatenate(xs[:-1]), np.concatenate(ys[:-1])


def _seat_names(res) -> list[str]:
    return sorted((name for name in res.points if name.startswith("seat@")), key=lambda n: res.points[n].x_seat)


def draw_crossing(results, window: str = "all", *, title: str) -> Figure:
    """One crossing figure: phases, road profile, axle responses and seat accelerations.

    Rows from the top: the phase labels; the road height under the front and the rear wheel; the
    displacement, suspension deflection and acceleration at the front and the rear axle (one line
    per speed); the acceleration at each seat the results carry (two panels a row). All against
    front-wheel travel x [m], over the whole crossing (``window="all"``) or one phase window.

    Parameters
    ----------
    results : sequence of busopt.simulate.SimulationResult
        One crossing per speed, same bus and road.
    window : str
        ``all`` or a phase label of the results (:attr:`SimulationResult.windows`).
    title : str
        The figure's title (names bus, road and model).
    """
    first = results[0]
    seats = _seat_names(first)
    width = 11.0
    fig, grid = _crossing_layout(first, len(seats), width)
    road_ax = fig.add_subplot(grid[1, :])
    phase_ax = fig.add_subplot(grid[0, :], sharex=road_ax)
    mask = _window_mask(first, window)
    x_range = (float(first.x[mask].min()), float(first.x[mask].max()))
    # The phase row spans the figure less its margins and the y-label column (~1.3 in).
    _draw_phase_row(phase_ax, first, x_range, 72.0 * (width - 1.3))
    _draw_road(road_ax, first, mask)
    placed = {}  # (grid row, column) -> axes
    _draw_axle_panels(fig, grid, road_ax, results, window, placed)
    _draw_seat_panels(fig, grid, road_ax, results, window, seats, placed)
    _finish_panels(placed, first, window)
    # One legend for the speeds, outside the panels so that it hides no curve.
    handles, labels = placed[2, 0].get_legend_handles_labels()
    fig.legend(handles, labels, title="speed", loc="outside lower center", ncols=min(len(labels), 6), fontsize="small")
    road_ax.set_xlim(*x_range)
    fig.suptitle(title)
    return fig


def _crossing_layout(first, n_seats: int, width: float):
    """The figure [``width`` in wide] and its grid: the phase row (tall enough for its label
    levels), the road, the axle quantities and the seats, two panels a row."""
    seat_rows = (n_seats + 1) // 2
    n_rows = 2 + len(_AXLE_QUANTITIES) + seat_rows
    levels = 1 + max(_label_levels(_phase_spans(first), (first.x[0], first.x[-1]), 72.0 * (width - 1.3), 8.0))
    ratios = [0.15 + 0.2 * levels, 0.9] + [1.0] * (len(_AXLE_QUANTITIES) + seat_rows)
    fig = Figure(figsize=(width, 1.0 + 2.0 * sum(ratios)), layout="constrained")
    return fig, fig.add_gridspec(n_rows, 2, height_ratios=ratios)


def _window_mask(res, window: str) -> np.ndarray:
    """The samples of ``res`` in ``window`` (``all`` or a phase label)."""
    return np.ones(res.x.size, bool) if window == "all" else res.phase == window


def _draw_road(road_ax, first, mask) -> None:
    """The road under each wheel [mm]: it depends on x only, not on the speed, so drawn once."""
    for series, label, style in ((first.road_front, "under the front wheel", "-"),
                                 (first.road_rear, "under the rear wheel", "--")):
        road_ax.plot(*_broken(first, mask, 1e3 * np.asarray(series)), color="0.25", ls=style, lw=1.2, label=label)
    road_ax.set_ylabel("road height [mm]")
    road_ax.grid(alpha=0.3)
    road_ax.legend(fontsize="small", loc="upper right")
    road_ax.tick_params(labelbottom=False)


def _draw_axle_panels(fig, grid, road_ax, results, window: str, placed: dict) -> None:
    """One column per axle, one row per axle quantity, one line per speed (added to ``placed``)."""
    for col, (point, point_label) in enumerate(_AXLES):
        for row, (quantity, ylabel) in enumerate(_AXLE_QUANTITIES):
            ax = placed[2 + row, col] = fig.add_subplot(grid[2 + row, col], sharex=road_ax)
            for res in results:
                ax.plot(*_broken(res, _window_mask(res, window), getattr(res.points[point], quantity)), lw=1.2,
                        label=f"{res.speed:g} m/s")
            if col == 0:
                ax.set_ylabel(ylabel)
            if row == 0:
                ax.set_title(point_label)


def _draw_seat_panels(fig, grid, road_ax, results, window: str, seats, placed: dict) -> None:
    """The acceleration at each seat, two panels a row below the axles (added to ``placed``)."""
    first = results[0]
    for k, name in enumerate(seats):
        cell = (2 + len(_AXLE_QUANTITIES) + k // 2, k % 2)
        ax = placed[cell] = fig.add_subplot(grid[cell], sharex=road_ax)
        for res in results:
            ax.plot(*_broken(res, _window_mask(res, window), res.points[name].acceleration), lw=1.2,
                    label=f"{res.speed:g} m/s")
        ax.set_title(f"{name} ({first.points[name].x_seat:g} m behind the front axle)")
        ax.set_ylabel("seat acceleration [m/s²]")


def _finish_panels(placed: dict, first, window: str) -> None:
    """Grids, the x label on each column's lowest panel only, and (whole crossing) dotted lines
    at the phase boundaries."""
    lowest = {col: max(r for r, c in placed if c == col) for col in (0, 1)}
    for (row, col), ax in placed.items():
        ax.grid(alpha=0.3)
        if row == lowest[col]:
            ax.set_xlabel("front-wheel travel x [m]")
        else:
            ax.tick_params(labelbottom=False)
        if window == "all":
            for _, x0, _ in _phase_spans(first)[1:]:
                ax.axvline(x0, color="0.5", lw=0.8, ls=":")


def crossing_title(results, bus=None, road_names=None) -> str:
    """``bus, road, model``: the bus by preset (or mass and wheelbase), the road by feature names."""
    first = results[0]
    bus_text = describe_bus(bus) if bus is not None else f"bus L = {first.wheelbase:g} m"
    road_text = ", ".join(road_names) if road_names else "road"
    return f"{bus_text} on {road_text}, model {first.model}"


def plot_crossings(results, folder, *, bus=None, road_names=None) -> list[Path]:
    """The paper's Figs. 5-13 for a set of crossings (one per speed, same bus and road).

    Writes ``crossing.png`` (the whole crossing) and ``phase_LABEL.png`` per phase window, each
    drawn by :func:`draw_crossing` (phase labels, road profile, axle displacement, deflection and
    acceleration, seat accelerations) against front-wheel travel [m].

    Parameters
    ----------
    results : sequence of busopt.simulate.SimulationResult
    folder : str or pathlib.Path
    bus : busopt.bus.Bus, optional
        The bus simulated, named in the titles (by preset, else mass and wheelbase).
    road_names : sequence of str, optional
        Names of the road's features (``Route.names``), named in the titles.

    Returns
    -------
    list of Path
        The files written.
    """
    folder = Path(folder)
    subject = crossing_title(results, bus, road_names)
    written = [save_figure(draw_crossing(results, "all", title=f"Crossing: {subject}"), folder / "crossing.png")]
    for window in results[0].windows[1:]:
        fig = draw_crossing(results, window, title=f"Phase {window}: {subject}")
        safe = "".join(ch if ch.isalnum() else "_" for ch in window)
        written.append(save_figure(fig, folder / f"phase_{safe}.png"))
    return written
