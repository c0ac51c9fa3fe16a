"""Figures of ``busopt sweep``: one output against one parameter (a line per value of the others'
combination, up to a few) or two (a filled map of the output over the pair)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .plotting import save_figure

__all__ = ["draw_sweep", "plot_sweep"]

#: Most lines drawn against one parameter (the other columns' combinations beyond it are dropped).
MAX_LINES = 8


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
        ax.set_xlabel(x)
        ax.set_ylabel(output)
    else:
        table = ok.pivot_table(index=y, columns=x, values=output, aggfunc="mean")
        if table.isna().to_numpy().mean() > 0.5:  # samples, not a grid: one coloured point per row
            mesh = ax.scatter(ok[x], ok[y], c=ok[output], s=12)
        else:
            mesh = ax.pcolormesh(table.columns.to_numpy(float), table.index.to_numpy(float), table.to_numpy(float),
                                 shading="nearest")
        fig.colorbar(mesh, ax=ax, label=output)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
    ax.set_title(f"{output} over the sweep ({len(ok)} rows, {len(frame) - len(ok)} failed)", fontsize=10)
    return fig


def plot_sweep(frame, output: str, parameters, path, x: str, y: str | None = None) -> None:
    """Write :func:`draw_sweep` to ``path`` (PNG)."""
    save_figure(draw_sweep(frame, output, parameters, x, y), path)
