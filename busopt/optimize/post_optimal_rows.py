"""What the rows of the post-optimal NLP measure (:mod:`busopt.optimize.post_optimal`): a series'
signal and rate along a crossing, the closed-form rows of a load case, and each row in words.

The rows are the NLP's (:mod:`busopt.optimize.nlp`), written with the parameters as symbols:
the seat acceleration, the suspension deflection (body over wheel for ``halfcar4``), the dynamic
tyre load ``(demand - F0) / F0`` (two-sided, ``dynamic_tyre_load_max``) and the unloading
``(F0 - demand) / F0 <= 1`` (one-sided, ``no_lift_off``) from the unclipped contact demand; sag,
natural frequencies and the EU road-friendly frequency and damping (``road_friendly``,
:mod:`busopt.optimize.road_holding`) per load case.
"""

from __future__ import annotations

import numpy as np

from ..crossing import OUTPUT_ROW, model_output_row, suspension_deflection_rows, tyre_load_rows
from ..models.common import seat_mix
from .problem import frequencies, sags
from .road_holding import DAMPING_MIN, FREQUENCY_SQUARED_MAX, road_friendly_values

__all__ = ["series_signal", "static_rows", "row_label"]


def series_signal(problem, ser, Y) -> tuple:
    """``(value, rate)`` of a sampled series along a crossing's outputs ``Y`` (CasADi, one column
    per sample), as the NLP bounds it: the unloading is the tyre load turned over (one-sided)."""
    if ser.quantity[0] == "seat":
        w = ser.quantity[1] / problem.L
        return (seat_mix(Y[OUTPUT_ROW["ddz_front"], :], Y[OUTPUT_ROW["ddz_rear"], :], w),
                seat_mix(Y[OUTPUT_ROW["jerk_front"], :], Y[OUTPUT_ROW["jerk_rear"], :], w))
    row_of = {**OUTPUT_ROW, **model_output_row(problem.model)}  # halfcar4: body over wheel, as the NLP's

    def row(name):
        return Y[row_of[name], :]

    if ser.quantity[0] == "deflection":
        return suspension_deflection_rows(problem.model, row)(ser.quantity[1])
    value, rate = tyre_load_rows(row)(ser.quantity[1])
    return (-value, -rate) if ser.one_sided else (value, rate)


def static_rows(po, vec, load: int, c: list, rows: list) -> None:
    """Sag, natural-frequency and road-friendly rows of one load case (``c <= 0``, each scaled by
    its nominal bound) appended to ``c`` with their descriptions to ``rows``."""
    s, p = po.p.settings, po.p
    for key, pair, values in (("sag", s.sag_bounds, lambda: sags(vec, p.model)),
                              ("frequency", s.frequency_bounds, lambda: frequencies(p.model, vec))):
        if pair is None:
            continue
        lo, hi = po.parameter(f"{key}_min"), po.parameter(f"{key}_max")
        scale = pair[1] if key == "sag" else 1.0
        for index, value in enumerate(values()):
            c += [(value - hi) / scale, (lo - value) / scale]
            rows += [{"kind": key, "load": load, "index": index, "sense": sense} for sense in ("<=", ">=")]
    if s.road_friendly:  # the directive's limits are the law's numbers, not parameters
        rf = road_friendly_values(p.model_module, vec)
        for index in range(2):
            c += [rf["frequency_squared"][index] / FREQUENCY_SQUARED_MAX - 1, 1 - rf["damping"][index] / DAMPING_MIN]
            rows += [{"kind": kind, "load": load, "index": index, "sense": sense}
                     for kind, sense in (("rf-frequency", "<="), ("rf-damping", ">="))]


#: The words of each series kind in a row's label.
_KINDS = {"objective": "objective", "comfort": "comfort", "travel": "travel", "tyre-load": "dynamic tyre load",
          "lift-off": "no lift-off"}


def row_label(po, i: int) -> str:
    """What row ``i`` of the post-optimal NLP imposes, in words."""
    row, p = po.rows[i], po.p
    if "series" not in row:
        side = (("bounce", "pitch") if row["kind"] == "frequency" else ("front", "rear"))[row["index"]]
        bound = "max" if row["sense"] == "<=" else "min"
        suffix = f" ({p.load_names[row['load']]})" if len(p.load_vectors) > 1 else ""
        return f"{row['kind']} {side} {bound}{suffix}"
    ser = p.series[row["series"]]
    where = f"{p.scenario_label(ser.route, ser.scenario)}"
    kind, place = ser.quantity
    quantity = {"deflection": f"deflection {place}", "tyre_load": f"|F - F0| / F0 {place}",
                "unloading": f"(F0 - F) / F0 {place}"}.get(kind) or (
        f"{'|a|' if kind == 'seat' else p.metric} at seat@{place}")
    if row["position"] is None:
        return f"{_KINDS[ser.kind]}: {quantity}, {where}"
    x = np.interp(row["position"], np.arange(p.crossings[ser.route].x.size), p.crossings[ser.route].x)
    return f"{_KINDS[ser.kind]}: {quantity}, {where}, x = {x:.3f} m"
