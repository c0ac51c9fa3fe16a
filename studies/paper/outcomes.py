"""Outcomes of the paper's claims in one case: the crossings a case needs and what each claim says on them.

A *case* is one road, model and bus variant with the Table 6 groups simulated at some of the paper's
speeds (``{"model", "groups": {group: {str(v): crossing}}}``); :func:`case_outcomes` gives each
claim's outcome (:data:`busopt_studies.paper.audit.OUTCOMES`, or None where the case cannot judge it)
with the numbers that decide it.
"""

from __future__ import annotations

import numpy as np

from .compute import bus_of
from .models import damped, simulate_model, simulated_peaks
from .settings import StudySettings

__all__ = ["case_outcomes", "case_speeds", "crossing", "groups_outcome", "trend"]


def crossing(model, bus, k_front, k_rear, road, v, damping, settings) -> dict:
    """Peaks of one whole crossing (the study's tail) with springs ``k_front``, ``k_rear`` [N/m].

    ``damping``: None (undamped), a fixed ``(c_front, c_rear)`` [N s/m], or ``("zeta", ζ)`` (a damping
    ratio at these springs). Returns the front, rear and worst absolute-acceleration peaks [m/s²], the
    worst net displacement [cm] and the worst condition II peak [m/s²].
    """
    b = bus_of(bus, k_front, k_rear)
    if damping is None:
        dampers = (0.0, 0.0)
    elif damping[0] == "zeta":
        d = damped(b, damping[1])
        dampers = (d.c_front, d.c_rear)
    else:
        dampers = damping
    res = simulate_model(model, b, road, v, dampers=dampers, tail=settings.tail, options=settings.options)
    pk = simulated_peaks(res, road, windows=("II", "all"))
    a = pk["all"]
    return {"front": a["absacc_front"], "rear": a["absacc_rear"], "worst": max(a["absacc_front"], a["absacc_rear"]),
            "worst_net_cm": max(a["net_front_cm"], a["net_rear_cm"]),
            "II_worst": max(pk["II"]["absacc_front"], pk["II"]["absacc_rear"])}


def case_speeds(group: str, speeds: list, v6: float, near: list = ()) -> list:
    """The speeds [m/s] a case simulates a group at: the medium group at the paper's four (and
    ``near``, the speeds beside the Table 6 one), the low and high groups only at the Table 6 speed and
    ``near`` (the claims compare the groups there alone)."""
    return list(speeds) + list(near) if group == "medium" else [v6] + list(near)


def trend(values: list[float], tol: float) -> str:
    """``holds`` if no later value falls more than ``tol`` below an earlier one, ``fails`` if every
    step falls, else ``depends``."""
    v = np.asarray(values)
    rising = all(v[j] >= v[i] * (1 - tol) for i in range(len(v)) for j in range(i + 1, len(v)))
    return "holds" if rising else ("fails" if np.all(np.diff(v) < 0) else "depends")


def groups_outcome(J: dict, tol: float, want: str, best: bool) -> tuple[str, float]:
    """Whether group ``want`` is the best (``best``) or the worst of ``J`` (``{group: peak}``), and the
    spread worst/best − 1; ``tie`` when the spread is within ``tol``."""
    lo, hi = min(J, key=J.get), max(J, key=J.get)
    spread = J[hi] / J[lo] - 1.0
    if spread <= tol:
        return "tie", spread
    return ("holds" if (lo if best else hi) == want else "fails"), spread


def case_outcomes(case: dict, settings: StudySettings, pv: dict) -> dict:
    """Outcome and numbers of every claim in one case."""
    tol = settings.tolerance
    speeds = [str(v) for v in pv["speeds"]["values"]]
    med = case["groups"]["medium"]
    ratios = [med[v]["rear"] / med[v]["front"] for v in speeds]
    c1 = "holds" if min(ratios) > 1 else ("fails" if max(ratios) < 1 else "depends")
    worst = [med[v]["worst"] for v in speeds]
    nets = [med[v]["worst_net_cm"] for v in speeds]
    damped_case = case["model"] == "halfcar_damped"
    # Undamped whole-crossing peaks depend on the exit phase (jagged): C2 is judged on the
    # envelope for Eq. 11 (its own rows) and on damped cases, not on raw undamped peaks.
    c2 = trend(worst, tol) if damped_case else None
    spread_speed = max(max(worst) / min(worst), max(nets) / min(nets))
    c2s = ("holds" if spread_speed <= settings.similar_factor else "fails") if damped_case else None
    ii = [med[v]["II_worst"] for v in speeds]
    res = "holds" if float(speeds[int(np.argmax(ii))]) == pv["resonance_claim"]["v"] else "fails"
    out = {"c1": (c1, {"ratio_min": min(ratios), "ratio_max": max(ratios)}),
           "c2": (c2, {"worst": worst, "smallest_step": min(b / a for a, b in zip(worst, worst[1:]))}), "c2_similar": (c2s, {"max_over_min": spread_speed}),
           "resonance": (res, {"largest_II_speed": float(speeds[int(np.argmax(ii))])})}
    J6 = {g: d[str(pv["table6"]["v"])]["worst"] for g, d in case["groups"].items()}
    o3, sp = groups_outcome(J6, tol, "high", True)
    o3l, _ = groups_outcome(J6, tol, "low", False)
    out["c3"] = (o3, {"J": J6, "spread": sp})
    out["c3_low"] = (o3l, {"J": J6, "spread": sp})
    return out
