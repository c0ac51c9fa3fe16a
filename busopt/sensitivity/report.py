"""``sensitivity.md`` and the self-contained ``report.html`` from the ``sensitivity.json`` content.

The report is a list of :class:`Section` records rendered twice (Markdown with the figures linked,
HTML with them embedded as base64 ``data:`` URIs, so that the page stands alone wherever it is
moved). Further analyses (global indices, post-optimal sensitivities) add their own sections:
``report_sections(data) + [Section(...)]``.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field

__all__ = ["Section", "report_sections", "global_sections", "post_optimal_sections", "to_markdown", "to_html",
           "FIGURES"]

#: The figures of the report and their captions.
FIGURES = {
    "tornado.png": "One-at-a-time swings by re-simulation (bars) and the linear prediction of the exact "
                   "derivatives (markers)",
    "elasticity_vs_speed.png": "Elasticity d ln y / d ln p of each criterion against speed, for the parameters "
                               "that matter most",
    "sobol.png": "First-order (S1) and total (ST) Sobol indices with their bootstrap confidence intervals",
}


@dataclass
class Section:
    """A heading and its blocks: ``("p", text)``, ``("table", header, rows)``, ``("img", file, caption)``."""

    title: str
    blocks: list = field(default_factory=list)


def _g(x, digits: int = 4) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def report_sections(data: dict) -> list:
    """The sections of the local analysis, the answer first."""
    out = [Section("Answer", [("p", data["answer"])])]
    rows = []
    for name, ranked in data["ranking"].items():
        cells = [f"{r['parameter']} ({r['elasticity']:+.3g} at {r['speed']:g} m/s)" for r in ranked[:3]]
        rows.append([name] + cells + ["-"] * (3 - len(cells)))
    out.append(Section("Most influential parameters", [
        ("p", "Largest |elasticity| over every scenario and the speed sweep; the sign is that of the elasticity."),
        ("table", ["criterion", "first", "second", "third"], rows)]))
    params = [p["name"] for p in data["parameters"]]
    rows = [[r["road"], f"{r['speed']:g}", f"{r['output']}:{r['quantity']}", _g(r["value"])]
            + [_g(r["elasticities"].get(p), 3) for p in params] + ["yes" if r["tie"] else ""] for r in data["local"]]
    out.append(Section("Elasticities at each scenario", [
        ("p", "d ln y / d ln p, exact (CVODES forward sensitivities); raw derivatives dy/dp [SI] are in "
              "`sensitivity.json`. *tie*: two peaks within the tie tolerance, the derivative is one-sided."),
        ("table", ["road", "v [m/s]", "criterion", "value [SI]"] + params + ["tie"], rows)]))
    out.append(Section("Tornado", [("img", "tornado.png", FIGURES["tornado.png"]), ("p", _tornado_note(data))]))
    out.append(Section("Elasticity against speed", [("img", "elasticity_vs_speed.png",
                                                      FIGURES["elasticity_vs_speed.png"])]))
    if data["speed_limit"]:
        rows = []
        for rec in data["speed_limit"]:
            top = sorted((rec["elasticities"] or {}).items(), key=lambda kv: -abs(kv[1]))[:3]
            rows.append([rec["road"], _g(rec.get("recommended_limit_refined", rec["recommended_limit"])),
                         rec["limited_by"], ", ".join(f"{k} ({v:+.3g})" for k, v in top) or "-", rec["note"] or ""])
        out.append(Section("Speed limit", [
            ("p", "dv*/dp = -(dC/dp)/(dC/dv) at the limit v* (implicit function theorem); elasticities in brackets."),
            ("table", ["road", "limit [m/s]", "limited by", "most influential", "note"], rows)]))
    out.append(Section("Notes", [("p", note) for note in data["notes"]]))
    return out


def global_sections(section: dict) -> list:
    """The sections of the global analysis (``sensitivity.json``'s ``global``)."""
    names = section["parameters"]
    at = "speed sampled" if section["speed"] is None else f"at {section['speed']:g} m/s"
    ranges = ", ".join(f"{r['name']} [{r['low']:.4g}, {r['high']:.4g}] {r['distribution']}" for r in section["ranges"])
    if "S1" not in section:  # Morris
        rows = [[o] + [_g(section["mu_star"][o][n], 3) for n in names] for o in section["outputs"]]
        return [Section("Global screening (Morris)", [
            ("p", f"Mean absolute elementary effect mu* per criterion and parameter ({at}; {ranges}); "
                  f"{section['evaluations']} crossings in {section['seconds']:.1f} s."),
            ("table", ["criterion"] + names, rows)])]
    rows = [[o] + [f"{section['S1'][o][n]:.2f} / {section['ST'][o][n]:.2f} +- {section['ST_conf'][o][n]:.2f}"
                   for n in names] for o in section["outputs"]]
    blocks = [("p", f"Variance-based indices S1 / ST (+- the ST interval) per criterion and parameter ({at}; "
                    f"{ranges}); N = {section['n']}, {section['evaluations']} crossings in {section['seconds']:.1f} s."),
              ("table", ["criterion"] + names, rows), ("img", "sobol.png", FIGURES["sobol.png"])]
    blocks += [("p", f"Warning: {w}") for w in section["warnings"]]
    return [Section("Global sensitivity (Sobol)", blocks)]


def post_optimal_sections(section: dict) -> list:
    """The sections of the post-optimal analysis (``sensitivity.json``'s ``post_optimal``)."""
    outputs = list(section["elasticities"])
    rows = []
    for p in section["parameters"]:
        rng = next((r for r in section["ranges"] if r.get("parameter") == p["name"]), {})
        span = f"[{_g(rng.get('low'))}, {_g(rng.get('high'))}]" if rng else "-"
        rows.append([p["name"], _g(p["value"])] + [_g(section["elasticities"][o][p["name"]], 3) for o in outputs] + [span])
    return [Section("Post-optimal sensitivity of the design", [
        ("p", "Elasticities d ln x* / d ln p of the optimum of the [optimize] problem, from its KKT system; each "
              "holds while the active set does (the last column: the parameter range over which it does, "
              "linearised). Raw derivatives are in `sensitivity.json`."),
        ("table", ["parameter", "value"] + outputs + ["active set holds for"], rows)]
        + [("p", f"Warning: {w}") for w in section["warnings"]])]


def _tornado_note(data: dict) -> str:
    """The swing, and how far the re-simulation departs from the linear prediction, measured against
    the widest bar of the same chart (a criterion at a scenario): against a bar's own span a
    parameter with almost no effect read as an 800 % departure."""
    chart = lambda b: (b["road"], b["speed"], b["output"], b["quantity"])  # noqa: E731
    widest = {}
    for b in data["tornado"]:
        widest[chart(b)] = max(widest.get(chart(b), 1e-300), abs(b["value_high"] - b["value_low"]))
    worst = max((max(abs(b["value_high"] - b["linear_high"]), abs(b["value_low"] - b["linear_low"])) / widest[chart(b)]
                 for b in data["tornado"]), default=0.0)
    return (f"Swing: +-{data['settings']['swing']:.0%} of each parameter (or its configured range). The largest "
            f"departure of the re-simulation from the linear prediction is {worst:.1%} of the widest swing of "
            "its criterion: where it is large, a peak changed place or the criterion is not monotone over the swing.")


def to_markdown(title: str, sections) -> str:
    lines = [f"# {title}", ""]
    for s in sections:
        lines += [f"## {s.title}", ""]
        for block in s.blocks:
            if block[0] == "p":
                lines += [block[1], ""]
            elif block[0] == "table":
                lines.append("| " + " | ".join(block[1]) + " |")
                lines.append("|" + "|".join("---" for _ in block[1]) + "|")
                lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in block[2]]
                lines.append("")
            elif block[0] == "img":
                lines += [f"![{block[2]}]({block[1]})", ""]
    return "\n".join(lines).rstrip() + "\n"


def to_html(title: str, sections, images: dict) -> str:
    """One self-contained page; ``images`` maps each figure's file name to its PNG bytes."""
    body = [f"<h1>{html.escape(title)}</h1>"]
    for s in sections:
        body.append(f"<h2>{html.escape(s.title)}</h2>")
        for block in s.blocks:
            if block[0] == "p":
                body.append(f"<p>{html.escape(block[1])}</p>")
            elif block[0] == "table":
                head = "".join(f"<th>{html.escape(str(h))}</th>" for h in block[1])
                rows = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
                               for row in block[2])
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
            elif block[0] == "img":
                uri = "data:image/png;base64," + base64.b64encode(images[block[1]]).decode("ascii")
                body.append(f'<figure><img src="{uri}" alt="{html.escape(block[2], quote=True)}">'
                            f"<figcaption>{html.escape(block[2])}</figcaption></figure>")
    style = ("body{font-family:system-ui,sans-serif;max-width:80em;margin:2em auto;padding:0 1em;line-height:1.45}"
             "table{border-collapse:collapse;margin:1em 0;font-size:0.85em}"
             "th,td{border:1px solid #bbb;padding:0.2em 0.5em;text-align:right}th{background:#f0f0f0}"
             "img{max-width:100%}figcaption{font-style:italic;font-size:0.9em}")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{style}</style>\n</head>\n<body>\n"
            + "\n".join(body) + "\n</body>\n</html>\n")
