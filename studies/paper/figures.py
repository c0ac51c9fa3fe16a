"""Figures of the paper study (PNG), drawn from the tables dict and the crossings it came from.

matplotlib's object API only (no pyplot), written by :func:`busopt.plotting.save_figure` as every
busopt figure is (legible at its saved size).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.ticker import NullFormatter
from matplotlib.figure import Figure

from busopt.bus import Bus
from .closed_form import paper_closed_form
from busopt.plotting import MIN_DPI, plot_axle_loads, save_figure

from .compute import SIM_MODELS, bus_of, road_of, spec_by_key
from .figures_audit import draw_verdict_maps
from .models import CONDITIONS, MODEL_LABELS, net_acceleration_series, simulate_model
from .values import paper_values

__all__ = ["draw_figures"]

COLORS = {"closed_form": "tab:purple", "paper": "tab:blue", "halfcar": "tab:orange", "halfcar_damped": "tab:green"}
GROUP_COLORS = {"low": "black", "medium": "tab:red", "high": "tab:blue"}
SET_LABELS = {"nominal": "nominal set", "fit": "fitted set", "fit_ode": "ODE-fitted set"}


#: Resolution of the full and the fast run's figures [dots per inch]: the fast run's figures are as
#: legible as the full run's (only its grids are coarser).
DPI = {"full": MIN_DPI, "fast": MIN_DPI}


def _save(fig: Figure, path: Path, dpi: int, **margins) -> Path:
    # Fixed margins: matplotlib's automatic layouts cost seconds on many-panel figures.
    fig.subplots_adjust(**{"left": 0.07, "right": 0.98, "bottom": 0.08, "top": 0.9, "wspace": 0.32, "hspace": 0.42,
                           **margins})
    return save_figure(fig, path, dpi)


def _quantity_columns(reading: str) -> list[tuple[str, str, str]]:
    acc = "netacc" if reading == "net" else "absacc"
    return [
        ("net_front_cm", "net_front_cm", "front net displacement [cm]"),
        ("net_rear_cm", "net_rear_cm", "rear net displacement [cm]"),
        ("acc_front", f"{acc}_front", "front acceleration [m/s²]"),
        ("acc_rear", f"{acc}_rear", "rear acceleration [m/s²]"),
    ]


def fig_tables(tables: dict, set_name: str, path: Path, dpi: int = DPI["full"]) -> Path:
    """Tables 3–5 against speed: printed values and every model, one panel per condition and column."""
    rows = tables["comparison"][set_name]["rows"]
    reading = tables["fits"]["reading"]
    cols = _quantity_columns(reading)
    fig = Figure(figsize=(13, 8.5))
    axes = fig.subplots(3, 4, squeeze=False)
    for i, cond in enumerate(CONDITIONS):
        sub = [r for r in rows if r["condition"] == cond]
        v = [r["v"] for r in sub]
        for j, (printed_key, model_key, label) in enumerate(cols):
            ax = axes[i, j]
            ax.plot(v, [r["printed"][printed_key] for r in sub], "kx", ms=8, mew=2, label="printed (paper)")
            for model in ("closed_form",) + SIM_MODELS:
                ax.plot(v, [r[model][model_key] for r in sub], "o-", color=COLORS[model], lw=1.2, ms=4,
                        label=MODEL_LABELS[model])
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
            if i == 0:
                ax.set_title(label, fontsize="medium")
            if j == 0:
                ax.set_ylabel(f"condition {cond}")
            if i == 2:
                ax.set_xlabel("speed v [m/s]")
    axes[0, 0].legend(fontsize="x-small")
    p = tables["sets"][set_name]
    fig.suptitle(f"Tables 3–5 side by side, {SET_LABELS[set_name]}: s = {p['s']:.2f} m, k = {p['k'] / 1e3:.0f} kN/m, "
                 f"P = {p['periods']}; accelerations read as {reading}")
    return _save(fig, path, dpi)


def fig_fit_landscape(tables: dict, path: Path, dpi: int = DPI["full"]) -> Path:
    """RMS relative residual over the (s, k) grid for the headline spec and the best ODE spec."""
    fits = tables["fits"]
    keys = [fits["headline"], fits["best_ode"]]
    fig = Figure(figsize=(13, 5.2))
    axes = fig.subplots(1, 2, squeeze=False)[0]
    nominal = tables["sets"]["nominal"]
    # One colour range for both panels, in per cent, so that their residuals compare by colour.
    grids = [100 * np.asarray(spec_by_key(fits, key)["grid"]["rms_reachable"]) for key in keys]
    norm = LogNorm(vmin=max(min(g.min() for g in grids), 0.1), vmax=max(g.max() for g in grids))
    for ax, key, rms in zip(axes, keys, grids):
        d = spec_by_key(fits, key)
        s, k = np.asarray(d["grid"]["s"]), np.asarray(d["grid"]["k"])
        mesh = ax.pcolormesh(s, k / 1e3, rms.T, shading="nearest", norm=norm, cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="RMS relative residual [%] (reachable cells)")
        f = d["fit_reachable"]
        ax.plot(f["s"], f["k"] / 1e3, "r*", ms=14, label=f"IPOPT: s = {f['s']:.2f} m, k = {f['k'] / 1e3:.0f} kN/m")
        ax.plot(nominal["s"], nominal["k"] / 1e3, "wo", mec="k", ms=8, label="nominal set")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("wavelength s [m]")
        ax.set_ylabel("stiffness k [kN/m]")
        ax.set_title(d["name"], fontsize="medium")
        ax.legend(fontsize="small", loc="lower left")
    fig.suptitle("Least-squares landscape of Tables 3–5 over (s, k)")
    return _save(fig, path, dpi, left=0.06, right=0.97, bottom=0.12, top=0.85, wspace=0.35)


def fig_resonance(tables: dict, path: Path, dpi: int = DPI["full"]) -> Path:
    """Peak |acceleration| against speed: condition II and the whole crossing, every model and set."""
    res = tables["resonance"]
    pv = paper_values()
    claim = pv["resonance_claim"]["v"]
    t4 = [r for r in pv["tables_3_5"] if r["condition"] == "II"]
    names = list(res)
    fig = Figure(figsize=(12, 3.6 * len(names)))
    axes = fig.subplots(len(names), 2, squeeze=False)
    for i, name in enumerate(names):
        speeds = res[name]["speeds"]
        for j, (key, title) in enumerate((("II", "condition II"), ("all", "whole crossing (I–III and tail)"))):
            ax = axes[i, j]
            for model, cur in res[name]["models"].items():
                worst = np.maximum(cur[f"{key}_acc_front"], cur[f"{key}_acc_rear"])
                ax.plot(speeds, worst, color=COLORS[model], lw=1.4, label=MODEL_LABELS[model])
            for v in res[name]["models"]["paper"]["implied_resonance_speeds"]:
                ax.axvline(v, color=COLORS["paper"], ls="--", lw=0.9)
            for v in res[name]["models"]["halfcar"]["implied_resonance_speeds"]:
                ax.axvline(v, color=COLORS["halfcar"], ls=":", lw=0.9)
            ax.axvline(claim, color="k", lw=0.6, alpha=0.5)
            if key == "II":
                ax.plot([r["v"] for r in t4], [max(r["acc_front"], r["acc_rear"]) for r in t4], "kx", ms=8, mew=2,
                        label=f"Table 4 (printed; the fit reads it as {tables['fits']['reading']} acceleration, "
                              "the curves are absolute)")
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
            p = tables["sets"][name]
            ax.set_title(f"{title}, {SET_LABELS[name]}\ns = {p['s']:.2f} m, k = {p['k'] / 1e3:.0f} kN/m", fontsize="medium")
            ax.set_xlim(speeds[0], speeds[-1])
            ax.set_xlabel("speed v [m/s]")
            ax.set_ylabel("max(front, rear) peak |a| [m/s²]")
        axes[i, 0].legend(fontsize="x-small")
    fig.suptitle("Resonance: dashed = speed where the road frequency meets Eq. 11's ω; dotted = halfcar modes\n"
                 "absolute accelerations (Table 4 printed, read as net in the fit); undamped curves zig-zag with the "
                 "exit phase (fig_envelope)", fontsize="medium")
    return _save(fig, path, dpi)


def fig_groups(tables: dict, crossings: dict, set_name: str, path: Path, dpi: int = DPI["full"]) -> Path:
    """Figs. 14–16: net displacement and absolute acceleration of the three stiffness groups."""
    road = road_of(tables["sets"][set_name])
    fig = Figure(figsize=(13, 9))
    axes = fig.subplots(len(SIM_MODELS), 4, squeeze=False, sharex=True)
    for i, model in enumerate(SIM_MODELS):
        for group in ("low", "medium", "high"):
            res = crossings[set_name].get((model, group))
            if res is None:
                continue
            series = [
                100 * res.points["front_axle"].deflection,
                100 * res.points["rear_axle"].deflection,
            ]
            for point in ("front_axle", "rear_axle"):
                series.append(res.points[point].acceleration)
            for j, y in enumerate(series):
                axes[i, j].plot(res.x, y, color=GROUP_COLORS[group], lw=1.0, label=f"{group} ratio")
        for j, title in enumerate(("front net displacement [cm]", "rear net displacement [cm]",
                                   "front acceleration d²u/dt² [m/s²]", "rear acceleration d²u/dt² [m/s²]")):
            ax = axes[i, j]
            ax.grid(alpha=0.3)
            L = tables["bus"]["wheelbase"]
            for edge in (L, road.section_length, road.section_length + L):
                ax.axvline(edge, color="0.5", lw=0.8, ls=":")
            if i == 0:
                ax.set_title(title, fontsize="medium")
            if j == 0:
                ax.set_ylabel(MODEL_LABELS[model])
            if i == len(SIM_MODELS) - 1:
                ax.set_xlabel("front-wheel travel x [m]")
    axes[0, 0].legend(fontsize="x-small")
    v = tables["groups"][set_name]["v"]
    fig.suptitle(f"Table 6 stiffness groups at {v:g} m/s, {SET_LABELS[set_name]} (dotted: ends of conditions I, II, III)")
    return _save(fig, path, dpi)


def fig_conclusions(tables: dict, path: Path, dpi: int = DPI["full"]) -> Path:
    """The three conclusions: rear/front ratio, peak versus speed, stiffness groups."""
    concl = tables["conclusions"]
    res = tables["resonance"]
    fig = Figure(figsize=(13, 8))
    axes = fig.subplots(2, 3, squeeze=False)
    for i, name in enumerate(("nominal", "fit")):
        speeds = res[name]["speeds"]
        ax = axes[i, 0]
        for model in SIM_MODELS + ("closed_form",):
            ax.plot(speeds, concl["c1"][name][model]["ratio"], color=COLORS[model], label=MODEL_LABELS[model])
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_ylabel(f"{SET_LABELS[name]}\nrear / front peak |a|")
        ax.set_xlabel("speed v [m/s]")
        ax.set_title("(1) rear seats bumpier? (> 1: rear worse)", fontsize="medium")
        ax.grid(alpha=0.3)
        ax = axes[i, 1]
        for model in SIM_MODELS + ("closed_form",):
            ax.plot(speeds, concl["c2"][name][model]["worst"], color=COLORS[model], label=MODEL_LABELS[model])
        ax.axhline(concl["threshold"], color="k", ls="--", lw=0.8, label="0.5 m/s² (paper §3)")
        ax.set_yscale("log")
        ax.set_xlabel("speed v [m/s]")
        ax.set_ylabel("max(front, rear) peak |a| [m/s²]")
        ax.set_title("(2) slower is more comfortable?", fontsize="medium")
        ax.grid(alpha=0.3, which="both")
        ax = axes[i, 2]
        rows = [r for r in tables["groups"][name]["rows"] if r["v"] == tables["groups"][name]["v"] and r["defined"]]
        width = 0.25
        for g_i, group in enumerate(("low", "medium", "high")):
            vals = [next((r["worst_acc"] for r in rows if r["model"] == m and r["group"] == group), np.nan) for m in SIM_MODELS]
            ax.bar(np.arange(len(SIM_MODELS)) + (g_i - 1) * width, vals, width, color=GROUP_COLORS[group], label=f"{group} ratio")
        ax.set_xticks(np.arange(len(SIM_MODELS)), [MODEL_LABELS[m].split(",")[0].replace(" (Eq. 11) by CVODES", "")
                                                  + ("\ndamped" if m == "halfcar_damped" else "") for m in SIM_MODELS],
                      fontsize="small")
        ax.set_ylabel("max(front, rear) peak |a| [m/s²]")
        ax.set_title(f"(3) stiffer rear better? ({tables['groups'][name]['v']:g} m/s)", fontsize="medium")
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].legend(fontsize="x-small")
    axes[0, 2].legend(fontsize="x-small")
    fig.suptitle("Conclusions audit: whole-crossing peaks of the absolute acceleration above the axles\n"
                 "undamped curves zig-zag with the phase at which the bus leaves the section (fig_envelope)",
                 fontsize="medium")
    return _save(fig, path, dpi)


def fig_design(tables: dict, set_name: str, path: Path, dpi: int = DPI["full"]) -> Path:
    """Brute-force (k_front, k_rear) landscape with the paper's three groups marked."""
    design = tables["design"][set_name]
    t6 = paper_values()["table6"]["groups"]
    fig = Figure(figsize=(13, 5.2))
    axes = fig.subplots(1, len(design), squeeze=False)[0]
    for ax, (model, d) in zip(axes, design.items()):
        k = np.asarray(d["k"]) / 1e3
        J = np.asarray(d["J_all_speeds"])
        # A log colour scale: the grid spans an order of magnitude or more and the groups differ by per cent.
        mesh = ax.pcolormesh(k, k, J.T, shading="nearest", cmap="magma_r", norm=LogNorm(vmin=J.min(), vmax=J.max()))
        fig.colorbar(mesh, ax=ax, label="worst peak |a| over the four speeds [m/s²]")
        for g in t6:
            ax.plot(g["k_front"] / 1e3, g["k_rear"] / 1e3, "o", color=GROUP_COLORS[g["group"]], mec="w", ms=9,
                    label=f"Table 6 {g['group']}")
        o = d["optimum_all_speeds"]
        ax.plot(o["k_front"] / 1e3, o["k_rear"] / 1e3, "c*", ms=15, mec="k", label="grid optimum")
        ax.plot(k, k, "w--", lw=0.8, label="k_rear = k_front (ratio 1)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("k_front [kN/m]")
        ax.set_ylabel("k_rear [kN/m]")
        ax.set_title(MODEL_LABELS[model], fontsize="medium")
        ax.legend(fontsize="x-small")
    fig.suptitle(f"Brute-force stiffness grid, {SET_LABELS[set_name]}")
    return _save(fig, path, dpi, left=0.06, right=0.97, bottom=0.12, top=0.85, wspace=0.35)


def fig_crossings(tables: dict, bus: Bus, set_name: str, path: Path, dpi: int = DPI["full"]) -> Path:
    """Figs. 5–13 analogue: the printed closed forms against the ODE over the crossing, per speed."""
    pset = tables["sets"][set_name]
    road = road_of(pset)
    reading = tables["fits"]["reading"]
    b = bus_of(bus, pset["k"], pset["k"])
    speeds = paper_values()["speeds"]["values"]
    end = road.section_length + bus.wheelbase
    fig = Figure(figsize=(13, 3.0 * len(speeds)))
    axes = fig.subplots(len(speeds), 4, squeeze=False, sharex=True)
    for i, v in enumerate(speeds):
        x = np.linspace(0.0, end, 3001)
        cf = paper_closed_form(x, h=road.h, s=road.s, k=road.k, mass=bus.mass, b=bus.cg_to_front_axle,
                               c=bus.cg_to_rear_axle, v=v, section_length=road.section_length,
                               condition_iii_clock=pset["clock"])
        res = simulate_model("paper", b, road, v, tail=0.0)
        cf_acc = (cf.net_acc_front, cf.net_acc_rear) if reading == "net" else (cf.acc_front, cf.acc_rear)
        ode_acc = [net_acceleration_series(res, road, p).acceleration if reading == "net" else res.points[p].acceleration
                   for p in ("front_axle", "rear_axle")]
        data = [
            (100 * cf.net_front, 100 * res.points["front_axle"].deflection),
            (100 * cf.net_rear, 100 * res.points["rear_axle"].deflection),
            (cf_acc[0], ode_acc[0]),
            (cf_acc[1], ode_acc[1]),
        ]
        for j, (y_cf, y_ode) in enumerate(data):
            ax = axes[i, j]
            for cond in CONDITIONS:
                mask = cf.condition == cond
                ax.plot(x[mask], y_cf[mask], color=COLORS["closed_form"], lw=1.0,
                        label=MODEL_LABELS["closed_form"] if cond == "I" else None)
            ax.plot(res.x, y_ode, color=COLORS["paper"], lw=1.0, label=MODEL_LABELS["paper"])
            for edge in (bus.wheelbase, road.section_length):
                ax.axvline(edge, color="0.5", lw=0.8, ls=":")
            ax.grid(alpha=0.3)
            if i == 0:
                ax.set_title(("front net displacement [cm]", "rear net displacement [cm]",
                              f"front acceleration ({reading}) [m/s²]", f"rear acceleration ({reading}) [m/s²]")[j],
                             fontsize="medium")
            if j == 0:
                ax.set_ylabel(f"v = {v:g} m/s")
        axes[-1, 0].set_xlabel("front-wheel travel x [m]")
    axes[0, 0].legend(fontsize="x-small")
    fig.suptitle(f"Printed closed forms (jumps at x = L and x = 2ns) against the ODE they claim to solve, {SET_LABELS[set_name]}")
    return _save(fig, path, dpi)


def fig_envelope(tables: dict, path: Path, dpi: int = DPI["full"]) -> Path:
    """Conclusion 2: the undamped whole-crossing peak (jagged), Eq. 11's envelope over exit phases and
    its phase average, and the damped halfcar, per parameter set."""
    env = tables["audit"]["envelope"]
    names = list(env["sets"])
    fig = Figure(figsize=(12, 4.2))
    axes = fig.subplots(1, len(names), squeeze=False)[0]
    speeds = env["speeds"]
    for ax, name in zip(axes, names):
        e = env["sets"][name]
        cur = tables["resonance"][name]["models"]["halfcar_damped"]
        ax.plot(speeds, e["raw_worst"], color=COLORS["paper"], lw=1.0, marker=".", label="Eq. 11 by CVODES, whole crossing (jagged)")
        ax.plot(e["fine_speeds"], e["fine_envelope"], color="k", lw=1.6,
                label="Eq. 11 envelope over exit phases (vibration after the section)")
        ax.plot(e["fine_speeds"], 2 / np.pi * np.asarray(e["fine_envelope"]), color="k", lw=1.2, ls="--",
                label="Eq. 11 phase average (2/π of it)")
        ax.plot(speeds, e["tail_estimate"], color="tab:gray", lw=0.8, ls=":", label="envelope x exit factor |sin(ωΛ/2v)|")
        ax.plot(speeds, np.maximum(cur["all_acc_front"], cur["all_acc_rear"]), color=COLORS["halfcar_damped"], lw=1.6,
                label=MODEL_LABELS["halfcar_damped"])
        ax.axvline(e["v_resonance"], color=COLORS["paper"], ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        ax.set_xlim(speeds[0], speeds[-1])
        ax.set_xlabel("speed v [m/s]")
        ax.set_ylabel("max(front, rear) peak |a| [m/s²]")
        ax.set_title(f"{SET_LABELS[name]}{' (what-if)' if name == 'nominal' else ''}", fontsize="medium")
    axes[0].legend(fontsize="x-small")
    fig.suptitle("Conclusion 2 judged on the envelope: the zig-zag is the exit phase of an undamped vibration")
    return _save(fig, path, dpi, top=0.86, bottom=0.12)


def draw_figures(tables: dict, crossings: dict, bus: Bus, folder: Path) -> dict:
    """Write every figure into ``folder``; returns ``{figure id: file name}``."""
    dpi = DPI["fast" if tables["settings"]["fast"] else "full"]
    folder = Path(folder)
    loads = tables["loads"]["geometry"]
    out = {}
    out["axle_loads"] = plot_axle_loads(loads["mass"], loads["b"], loads["c"], loads["cg_height"],
                                        folder / "fig_axle_loads.png", dpi=dpi).name
    out["fit_landscape"] = fig_fit_landscape(tables, folder / "fig_fit_landscape.png", dpi).name
    for name in tables["comparison"]:
        out[f"tables_{name}"] = fig_tables(tables, name, folder / f"fig_tables_{name}.png", dpi).name
    out["crossings_fit"] = fig_crossings(tables, bus, "fit", folder / "fig_crossings_fit.png", dpi).name
    out["resonance"] = fig_resonance(tables, folder / "fig_resonance.png", dpi).name
    for name in tables["groups"]:
        out[f"groups_{name}"] = fig_groups(tables, crossings, name, folder / f"fig_groups_{name}.png", dpi).name
    out["conclusions"] = fig_conclusions(tables, folder / "fig_conclusions.png", dpi).name
    out["envelope"] = fig_envelope(tables, folder / "fig_envelope.png", dpi).name
    out.update(draw_verdict_maps(tables, folder, dpi))
    for name in tables["design"]:
        out[f"design_{name}"] = fig_design(tables, name, folder / f"fig_design_{name}.png", dpi).name
    return out
