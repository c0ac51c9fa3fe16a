"""Figures of ``busopt sweep``: one output against one parameter (a line per value of the others'
combination, up to a few) or two (a filled map of the output over the pair)."""

from __future__ import annotations

import dataclasses

import numpy as np
from matplotlib.figure import Figure

from .bus import Bus
from .plotting import save_figure
from .sensitivity.samples import QUANTITIES

__all__ = ["draw_sweep", "plot_sweep"]

#: Most lines drawn against one parameter (the other columns' combinations beyond it are dropped).
MAX_LINES = 8


def _label(column: str) -> str:
    """A parameter or output column with its SI unit: ``k_front [N/m]``, ``seat@9.0.vdv [m/s^1.75]``."""
    units = {f.name: f.metadata.get("unit") for f in dataclasses.fields(Bus)} | {"speed": "m/s"}
    unit = units.get(column) or QUANTITIES.get(column.rsplit(".", 1)[-1])
    return f"{column} [{unit}]" if unit else column


def draw_sweep(frame, output: str, parameters, x: str, y: str | None = None) -> Figure:
    """``output`` of the stored rows (``busopt.sweep.load``) against column ``x`` or ``x`` and ``y``.

    Failed rows are left out. With two parameters each (x, y) cell of a grid shows the mean over
    the other columns (samples: one point per row, coloured by the output); with one, each combination of the other varied ``parameters`` is one line (a scatter
    of every row when there are more than :data:`MAX_LINES` of them, as in a sampled sweep).
    """
    ok = frame[frame["status"] == "ok"]
    fig = Figure(figsize=(6.4, 4.6), layout="constrained")
    ax = fig.add_subplot()
    if y is None:
        others = [c for c in parameters if c != x and frame[c].nunique() > 1]
        groups = list(ok.groupby(others)) if others else [((), ok)]
        if len(groups) > MAX_LINES:
            ax.scatter(ok[x], ok[output], s=4)
        else:
            for key, group in groups:
                group = group.sort_values(x)
                label = ", ".join(f"{c}={v:.4g}" for c, v in zip(others, np.atleast_1d(key))) or None
                ax.plot(group[x], group[output], marker=".", label=label)
            if others:
                ax.legend(fontsize=7)
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(output))
        note = ""
    else:
        table = ok.pivot_table(index=y, columns=x, values=output, aggfunc="mean")
        if table.isna().to_numpy().mean() > 0.5:  # samples, not a grid: one coloured point per row
            mesh = ax.scatter(ok[x], ok[y], c=ok[output], s=12)
        else:
            mesh = ax.pcolormesh(table.columns.to_numpy(float), table.index.to_numpy(float), table.to_numpy(float),
                                 shading="nearest")
        fig.colorbar(mesh, ax=ax, label=_label(output))
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        others = [c for c in parameters if c not in (x, y) and frame[c].nunique() > 1]
        note = f"; each cell the mean over {', '.join(others)}" if others else ""
    ax.set_title(f"{output} over the sweep ({len(ok)} rows, {len(frame) - len(ok)} failed{note})", fontsize=9)
    return fig


def plot_sweep(frame, output: str, parameters, path, x: str, y: str | None = None) -> None:
    """Write :func:`draw_sweep` to ``path`` (PNG)."""
    save_figure(draw_sweep(frame, output, parameters, x, y), path)
