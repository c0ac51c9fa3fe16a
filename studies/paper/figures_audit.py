"""Figures of the paper study's audit: one verdict map per conclusion (PNG, matplotlib's object API).

A verdict map is the grid of :func:`busopt_studies.paper.robustness.map_section`: wavelength s along
x, the other unknowns (section length, damping ratio, pitch inertia, geometry reading) as rows; each
cell coloured by the claim's outcome there and labelled with the number that decides it; cells whose
road the printed tables rule out (not plausible) are faded and hatched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from busopt.plotting import save_figure

__all__ = ["MAP_FIGURES", "draw_verdict_maps"]

OUTCOME_COLORS = {"holds": "#4daf4a", "depends": "#ff9f1c", "tie": "#9ecae1", "fails": "#e41a1c", None: "#ffffff"}
#: One figure per conclusion: figure id -> the claim ids it shows (one panel each).
MAP_FIGURES = {"map_c1": ("c1",), "map_c2": ("c2", "c2_similar"), "map_resonance": ("resonance",),
               "map_c3": ("c3", "c3_low")}
TITLES = {"c1": "Conclusion 1: rear bumpier (label: smallest rear/front ratio)",
          "c2": "Conclusion 2: faster is worse (label: smallest step ratio)",
          "c2_similar": "Conclusion 2: similar at every speed (label: largest/smallest)",
          "resonance": "Resonance at 8 m/s (label: speed of the largest condition II peak)",
          "c3": "Conclusion 3: high ratio best (label: group spread)",
          "c3_low": "Conclusion 3: low ratio worst (label: group spread)"}


def _label(cid: str, numbers: dict) -> str:
    if cid == "c1":
        return f"{numbers['ratio_min']:.2f}"
    if cid == "c2":
        return f"{numbers['smallest_step']:.2f}"
    if cid == "c2_similar":
        return f"{numbers['max_over_min']:.1f}"
    if cid == "resonance":
        return f"{numbers['largest_II_speed']:g}"
    return f"{100 * numbers['spread']:.1f}%"


def _panel(ax, vmap: dict, cid: str, s_fit: float) -> None:
    rows, ws = vmap["rows"], vmap["wavelengths"]
    order = list(OUTCOME_COLORS)
    grid = np.zeros((len(rows), len(ws)))
    cells = {(c["row"], c["s"]): c for c in vmap["cells"]}
    for i, r in enumerate(rows):
        for j, s in enumerate(ws):
            grid[i, j] = order.index(cells[(r, s)]["outcomes"][cid])
    ax.imshow(grid, cmap=ListedColormap(list(OUTCOME_COLORS.values())), vmin=-0.5, vmax=len(order) - 0.5,
              aspect="auto", origin="upper")
    for i, r in enumerate(rows):
        for j, s in enumerate(ws):
            c = cells[(r, s)]
            ax.text(j, i, _label(cid, c["numbers"][cid]), ha="center", va="center", fontsize="x-small")
            if not c["plausible"]:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor="white", alpha=0.55, hatch="///",
                                       edgecolor="0.5", lw=0))
    ax.set_xticks(range(len(ws)), [f"{s:.1f}" for s in ws], fontsize="small")
    ax.set_yticks(range(len(rows)), rows, fontsize="small")
    j_fit = int(np.argmin(np.abs(np.asarray(ws) - s_fit)))
    ax.axvline(j_fit, color="k", lw=0.8, ls=":")
    ax.set_xlabel("wavelength s [m] (each with its own best-fitting k; dotted: fitted s)")
    ax.set_title(TITLES[cid], fontsize="medium")


def fig_verdict_map(tables: dict, claim_ids: tuple, path: Path, dpi: int) -> Path:
    """One verdict map figure: a panel per claim of a conclusion."""
    vmap = tables["audit"]["map"]
    fig = Figure(figsize=(7.5 * len(claim_ids) + 1.0, 0.45 * len(vmap["rows"]) + 2.4))
    axes = fig.subplots(1, len(claim_ids), squeeze=False)[0]
    for ax, cid in zip(axes, claim_ids):
        _panel(ax, vmap, cid, tables["sets"]["fit"]["s"])
    handles = [Patch(facecolor=c, edgecolor="0.4", label=o or "cannot judge") for o, c in OUTCOME_COLORS.items()]
    handles.append(Patch(facecolor="white", edgecolor="0.5", hatch="///", label="road ruled out by the printed tables"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize="small", frameon=False)
    fig.suptitle("Verdict map: damped halfcar over the paper's unknowns (rows) and the wavelength (columns)",
                 fontsize="medium")
    # Fixed margins wide enough for the longest row label ("front wheel 1/3 from the CG") left of each panel.
    width = fig.get_figwidth()
    fig.subplots_adjust(left=2.0 / width, right=0.98, bottom=0.24, top=0.86, wspace=2.7 / (width / len(claim_ids)))
    return save_figure(fig, path, dpi)


def draw_verdict_maps(tables: dict, folder: Path, dpi: int) -> dict:
    """Every verdict map into ``folder``: ``{figure id: file name}``."""
    return {fid: fig_verdict_map(tables, ids, Path(folder) / f"fig_{fid}.png", dpi).name for fid, ids in MAP_FIGURES.items()}
