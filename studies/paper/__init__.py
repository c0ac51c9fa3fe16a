"""The paper study: reproduce the seed paper and audit its conclusions (``busopt study paper``).

Use :func:`run_paper_study`; ``python -m busopt_studies.paper --out DIR [--fast]`` runs it standalone.
This module only describes the study and imports :mod:`.study` on first use: ``busopt`` reads
``SUMMARY`` and ``DESCRIPTION`` for its help on every start, and must not pay for CasADi builds
and matplotlib then.
"""

from __future__ import annotations

__all__ = ["DESCRIPTION", "SUMMARY", "run", "run_paper_study"]

#: One line for ``busopt study --help``.
SUMMARY = "reproduce the seed paper (axle loads, Tables 3-6) and audit its conclusions"

#: The text of ``busopt study paper --help``.
DESCRIPTION = """\
Reproduce the seed paper section by section and audit its conclusions.

Static axle loads (section 2, Fig. 2); the unstated s and k estimated from the
printed peak Tables 3-5 (closed forms and the ODE) and the tables side by side;
the resonance claim; the Table 6 stiffness groups; and an audit of each
conclusion (a stiffness grid and busopt's IPOPT design). Writes into --out:
  report.md, report.html  the report, figures linked relatively
  tables.json             every number of the report, with the paper's printed
                          values it is compared with
  *.csv, *.png            one CSV per table, one PNG per figure
--fast uses coarse grids: the same pipeline in seconds, numbers indicative
only. Without it the full study takes minutes."""


def run(out_folder, fast: bool = False, progress=None) -> dict:
    """Run the study into ``out_folder``: the entry point ``busopt study paper`` calls.

    See :func:`busopt_studies.paper.study.run_paper_study` for the parameters and the result.
    """
    from .study import run_paper_study

    return run_paper_study(out_folder, fast=fast, progress=progress)


def __getattr__(name: str):
    # ``from busopt_studies.paper import run_paper_study`` keeps working, imported only when asked for.
    if name == "run_paper_study":
        from .study import run_paper_study

        return run_paper_study
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
