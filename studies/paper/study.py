"""``busopt study paper``: reproduce the seed paper section by section and audit its conclusions.

:func:`run_paper_study` writes into one (staging) folder:

- ``report.md`` (figures linked relatively) and ``report.html`` (figures embedded), generated from the tables only;
- ``tables.json``: every number of the report (and the paper's printed values it compares with);
- one CSV per table, one PNG per figure.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from busopt.bus import Bus

from . import compute
from .audit import audit_sections
from .figures import draw_figures
from .models import CONDITIONS
from .report import build_report
from .settings import StudySettings
from .values import QUANTITIES, paper_values

__all__ = ["run_paper_study"]


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _write_csv(path: Path, header, rows) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for row in rows:
            writer.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in row])


def _with_display_units(tables: dict) -> None:
    """Stored unit conversions the report shows (kN/m), so that it formats only stored numbers."""
    tables["settings"]["k_min_kN"] = tables["settings"]["k_min"] / 1e3
    tables["settings"]["k_max_kN"] = tables["settings"]["k_max"] / 1e3
    for pset in tables["sets"].values():
        pset["k_kN"] = pset["k"] / 1e3
        pset["k_over_nominal"] = pset["k"] / tables["sets"]["nominal"]["k"]
    for spec in tables["fits"]["specs"]:
        for key in ("fit_all", "fit_reachable"):
            spec[key]["k_kN"] = spec[key]["k"] / 1e3
    for g in tables["paper"]["table6"]["groups"]:
        g["k_front_kN"] = g["k_front"] / 1e3
        g["k_rear_kN"] = g["k_rear"] / 1e3


def _csv_files(tables: dict, folder: Path) -> list[str]:
    written = []

    def out(name, header, rows):
        _write_csv(folder / name, header, rows)
        written.append(name)

    loads = tables["loads"]["rows"]
    out("axle_loads.csv", ["acceleration [m/s^2]", "F_front [N]", "F_rear [N]", "front_share [1]", "rear_share [1]"],
        [[r["acceleration"], r["F_front"], r["F_rear"], r["front_share"], r["rear_share"]] for r in loads])
    pv = tables["paper"]
    out("paper_values.csv", ["source", "table", "row", "condition", "v [m/s]"] + list(QUANTITIES),
        [["Tables 3-5", r["table"], r["row"], r["condition"], r["v"]] + [r[q] for q in QUANTITIES] for r in pv["tables_3_5"]]
        + [[r["where"], "", "", r["condition"], ""] + [r[q] for q in QUANTITIES] for r in pv["section3_text"]])
    fits = tables["fits"]
    out("fit_specs.csv",
        ["spec", "model", "reading", "periods", "clock", "all: s [m]", "all: k [N/m]", "all: rms", "cells fitted",
         "reachable: s [m]", "reachable: k [N/m]", "reachable: rms", "reachable: max |r|", "rms Tables 3, 5",
         "converged", "on bound"],
        [[d["spec"]["key"], d["spec"]["model"], d["spec"]["reading"], d["spec"]["periods"], d["spec"]["clock"] or "",
          d["fit_all"]["s"], d["fit_all"]["k"], d["fit_all"]["rms"], d["n_cells_reachable"], d["fit_reachable"]["s"],
          d["fit_reachable"]["k"], d["fit_reachable"]["rms"], d["fit_reachable"]["max_abs"], d["rms_tables_3_5"],
          d["fit_reachable"]["success"], " ".join(d["fit_reachable"]["on_bound"])] for d in fits["specs"]])
    rows = []
    for d in fits["specs"]:
        fr = d["fit_reachable"]
        for c in d["cells"]:
            rows.append([d["spec"]["key"], c["key"], c["table"], c["condition"], c["v"], c["quantity"], c["printed"],
                         c["model_min"], c["model_max"], c["reachable_alone"], c["key"] not in set(d["excluded"]),
                         fr["verified"].get(c["key"], ""), fr["residuals"].get(c["key"], "")])
    out("fit_cells.csv", ["spec", "cell", "table", "condition", "v [m/s]", "quantity", "printed", "model min (box)",
                          "model max (box)", "reachable alone", "fitted", "fitted value", "relative residual"], rows)
    out("fit_pairs.csv", ["spec", "table", "condition", "v [m/s]", "kind", "printed rear/front", "model min", "model max",
                          "reachable"],
        [[d["spec"]["key"], p["table"], p["condition"], p["v"], p["kind"], p["printed_ratio"], p["model_ratio_min"],
          p["model_ratio_max"], p["reachable"]] for d in fits["specs"] for p in d["pairs"]])
    models = ("closed_form",) + compute.SIM_MODELS
    for name, d in tables["comparison"].items():
        qs = list(d["rows"][0]["closed_form"])
        out(f"tables_3_5_{name}.csv",
            ["v [m/s]", "condition", "table"] + [f"printed {q}" for q in QUANTITIES] + [f"{m} {q}" for m in models for q in qs],
            [[r["v"], r["condition"], r["table"]] + [r["printed"][q] for q in QUANTITIES] + [r[m][q] for m in models for q in qs]
             for r in d["rows"]])
    summary = []
    for name, d in tables["resonance"].items():
        curve_models = list(d["models"])
        keys = [k for k in d["models"]["paper"] if k.startswith(("II_", "all_"))]
        out(f"resonance_{name}.csv", ["v [m/s]"] + [f"{m} {k}" for m in curve_models for k in keys],
            [[v] + [d["models"][m][k][i] for m in curve_models for k in keys] for i, v in enumerate(d["speeds"])])
        for m, c in d["models"].items():
            summary.append([name, m, " ".join(f"{v:.6g}" for v in c["implied_resonance_speeds"]), c["argmax_II"],
                            c["argmax_II_net"], " ".join(f"{v:g}" for v in c["local_maxima_II"]), c["largest_paper_speed_II"]]
                           + [a["worst_acc"] for a in c["at_paper_speeds_II"]])
    out("resonance_summary.csv", ["set", "model", "implied resonance speeds [m/s]", "argmax II acceleration [m/s]",
                                  "argmax II net displacement [m/s]", "local maxima II [m/s]", "largest of paper speeds [m/s]"]
        + [f"worst II |a| at {v:g} m/s [m/s^2]" for v in pv["speeds"]["values"]], summary)
    for name, d in tables["groups"].items():
        qs = ["net_front_cm", "net_rear_cm", "absacc_front", "absacc_rear", "netacc_front", "netacc_rear"]
        wins = CONDITIONS + ("all",)
        out(f"groups_{name}.csv", ["v [m/s]", "group", "k_front [N/m]", "k_rear [N/m]", "model", "worst |a| [m/s^2]"]
            + [f"{w} {q}" for w in wins for q in qs],
            [[r["v"], r["group"], r["k_front"], r["k_rear"], r["model"], r.get("worst_acc", "")]
             + ([r["peaks"][w][q] for w in wins for q in qs] if r["defined"] else [""] * (len(wins) * len(qs)))
             for r in d["rows"]])
    rows = []
    concl = tables["conclusions"]
    for name in concl["c1"]:
        for m, c in concl["c1"][name].items():
            rows.append(["1 rear bumpier", name, m, c["verdict"], f"rear/front {c['ratio_min']:.4g}..{c['ratio_max']:.4g}"])
        for m, c in concl["c2"][name].items():
            rows.append(["2 slower better", name, m, c["verdict"], f"largest gain from faster {c['largest_gain_from_faster']:.4g}"])
        for m, c in concl["c3"][name].items():
            rows.append(["3 stiffer rear", name, m, c["verdict_table6_speed"], f"all speeds: {c['verdict_all_speeds']}"])
    if tables.get("nlp"):
        out("nlp.csv", ["set", "model", "constraints", "success", "status", "k_front [N/m]", "k_rear [N/m]", "ratio",
                        "worst |a| [m/s^2]", "active constraints", "message"],
            [[r["set"], r["model"], r["variant"], r["success"], r["status"], r["k_front"], r["k_rear"], r["ratio"],
              r["objective"], " ".join(c["name"] for c in r["active"]), r["message"]] for r in tables["nlp"]["runs"]])
    out("conclusions.csv", ["conclusion", "set", "model", "verdict", "numbers"], rows)
    for name, d in tables["design"].items():
        for m, e in d.items():
            ks = e["k"]
            out(f"design_{name}_{m}.csv", ["k_front [N/m]", "k_rear [N/m]", "worst |a| four speeds [m/s^2]",
                                            "worst |a| Table 6 speed [m/s^2]", "travel [cm]"],
                [[kf, kr, e["J_all_speeds"][i][j], e["J_table6_speed"][i][j], e["travel_all_speeds_cm"][i][j]]
                 for i, kf in enumerate(ks) for j, kr in enumerate(ks)])
    return written


def run_paper_study(out_folder: Path, fast: bool = False, progress=None) -> dict:
    """Run the whole study and write its report, tables and figures into ``out_folder``.

    Parameters
    ----------
    out_folder : pathlib.Path
        An existing (empty, staging) folder; everything is written into it.
    fast : bool
        Coarse grids (seconds, indicative numbers) instead of the full run (minutes).
    progress : callable, optional
        Called with one-line messages as the study proceeds.

    Returns
    -------
    dict
        The content of ``tables.json``.
    """
    progress = progress or (lambda message: None)
    folder = Path(out_folder)
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    settings = StudySettings.for_run(fast)
    bus = Bus.yutong_zk6105()
    tables = {
        "study": "paper",
        "settings": settings.to_dict(),
        "bus": {**dataclasses.asdict(bus), "wheelbase": bus.wheelbase,
                "b_over_c": bus.cg_to_front_axle / bus.cg_to_rear_axle, "units": "SI (kg, m, N/m, N s/m, kg m^2)"},
        "paper": paper_values(),
        "units": {"net_*_cm": "cm", "*acc*": "m/s^2", "s": "m", "k": "N/m", "k_kN": "kN/m", "v": "m/s",
                  "residuals": "relative (model - printed)/printed"},
    }
    dampers = compute.dampers_of(bus, settings)
    tables["settings"]["dampers"] = {"c_front": dampers[0], "c_rear": dampers[1], "units": "N s/m"}
    progress("§2: axle loads")
    tables["loads"] = compute.loads_section(bus)
    tables["fits"] = compute.fit_section(bus, settings, progress)
    tables["sets"] = compute.parameter_sets(tables["fits"], settings)
    tables["comparison"] = compute.comparison_section(bus, tables["sets"], settings, progress)
    tables["resonance"] = compute.resonance_section(bus, tables["sets"], settings, progress)
    tables["groups"], crossings = compute.groups_section(bus, tables["sets"], settings, progress)
    tables["design"] = compute.design_section(bus, tables["sets"], settings, progress)
    tables["nlp"] = compute.nlp_section(bus, tables["sets"], tables["design"], settings, progress)
    tables["conclusions"] = compute.conclusions_section(tables["resonance"], tables["groups"], tables["design"], settings,
                                                        tables["nlp"])
    tables["audit"] = audit_sections(tables, bus, settings, progress)
    _with_display_units(tables)
    progress("figures")
    tables["figures"] = draw_figures(tables, crossings, bus, folder)
    csvs = _csv_files(tables, folder)
    tables["files"] = ["report.md", "report.html", "tables.json"] + csvs + sorted(tables["figures"].values())
    progress("report")
    doc = build_report(tables)
    (folder / "report.md").write_text(doc.to_markdown())
    (folder / "report.html").write_text(doc.to_html(folder))
    (folder / "tables.json").write_text(json.dumps(tables, indent=1, default=_json_default) + "\n")
    progress(f"paper study done in {time.perf_counter() - start:.1f} s")
    return json.loads((folder / "tables.json").read_text())
