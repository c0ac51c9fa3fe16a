"""The comfort criterion a seat must meet (``metric <= limit``), its metrics and its named limits.

Metrics (ISO 2631-1:1997 clause numbers; the formulas are in :mod:`busopt.comfort`):

=================  ==============================================  ===========  ======================
metric             what                                            unit         for
=================  ==============================================  ===========  ======================
``peak``           max |a| (the paper's)                           m/s^2        long wavy sections
``peak_weighted``  max |a_w|, Wk-weighted                          m/s^2        hump design (0.5 g)
``mtvv``           max 1 s running r.m.s. of a_w (6.3.1)           m/s^2        single shocks
``vdv``            (passes int a_w^4 dt)^(1/4) (6.3.2)             m/s^1.75     shocks, daily doses
``weighted_rms``   a_w over the exposure (6.1)                     m/s^2        long roads
=================  ==============================================  ===========  ======================

``weighted_rms`` averages over the *exposure*, from the start of the road until the rear wheel
leaves its last feature (``T = (road length + L) / v``, the flat ``run.tail`` left out), so it does
not depend on the tail; over a single hump it still says little (ISO 2631-1 6.3.3 asks for MTVV or
VDV when the crest factor is high). The other four count the tail and do not depend on it once the
motion has died out there. A limit is a number in the metric's unit, ``"N g"`` (N times :data:`G`) for the
acceleration metrics, or the name of an ISO 2631-1 Annex C.2.3 band (its upper end, :data:`NAMED_LIMITS`)
for the Wk-weighted acceleration metrics.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass

from .bus import ParameterError
from .validation import check_keys, choice, number, whole

__all__ = ["COMFORT_BANDS", "G", "METRIC_FIELD", "NAMED_LIMITS", "ComfortCriterion"]

#: ISO 2631-1:1997 Annex C.2.3, "likely reactions" to the overall weighted r.m.s. a_w [m/s^2].
#: The standard's bands overlap: (lower, upper, label).
COMFORT_BANDS = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)
#: Standard gravity [m/s^2]: ``limit = "0.5 g"`` is 4.903 m/s^2 (hump-design practice: the Belgian
#: CRR designs sinusoidal humps for a V85 of 30 km/h at a 0.5 g peak vertical acceleration).
G = 9.80665
#: A band's name as a limit: the band's upper end [m/s^2] (``"a little uncomfortable"``: 0.63).
NAMED_LIMITS = {name: upper for _, upper, name in COMFORT_BANDS if math.isfinite(upper)}
#: Criterion metric -> its key in :func:`busopt.comfort.comfort_metrics` / ``summary.json``.
METRIC_FIELD = {"peak": "peak_acceleration", "peak_weighted": "peak_weighted_acceleration", "mtvv": "mtvv",
                "vdv": "vdv", "weighted_rms": "weighted_rms"}
#: How :meth:`ComfortCriterion.describe` names each metric.
_METRIC_NAME = {"peak": "peak |a|", "weighted_rms": "ISO 2631-1 a_w", "vdv": "VDV",
                "peak_weighted": "peak |a_w|", "mtvv": "MTVV"}
#: The metrics a band name may bound (the bands are of Wk-weighted accelerations).
_BANDED = ("peak_weighted", "mtvv", "weighted_rms")


def _limit_value(metric: str, limit) -> float:
    """A limit given as text (``"0.5 g"``, a band name) as its number [m/s^2]."""
    text = limit.strip()
    if text.endswith("g") and metric != "vdv":
        with contextlib.suppress(ValueError):  # not a number of g: a band name, or an error below
            return float(text[:-1]) * G
    if text in NAMED_LIMITS and metric in _BANDED:
        return NAMED_LIMITS[text]
    forms = ["a number"] + (["'N g'"] if metric != "vdv" else [])
    if metric in _BANDED:
        forms.append("one of " + ", ".join(f"'{n}'" for n in NAMED_LIMITS))
    allowed = forms[0] if len(forms) == 1 else ", ".join(forms[:-1]) + " or " + forms[-1]
    raise ParameterError(f"comfort.limit = {limit!r} is not a limit of metric = {metric!r}; give {allowed}")


@dataclass(frozen=True)
class ComfortCriterion:
    """The comfort limit a seat must meet: ``metric <= limit``.

    Parameters
    ----------
    metric : {"peak", "peak_weighted", "mtvv", "vdv", "weighted_rms"}
        See the module's table. ``peak`` (default) is strict: over a single hump it leaves walking
        pace.
    limit : float or str
        The threshold, > 0, in the unit of the metric (default the paper's 0.5 m/s^2); or ``"N g"``
        (N x 9.80665 m/s^2, not for ``vdv``); or, for ``peak_weighted``, ``mtvv`` and
        ``weighted_rms``, an ISO 2631-1 Annex C band name (its upper end: ``"a little
        uncomfortable"`` is 0.63 m/s^2). Stored as the number.
    passes : int
        Crossings a day (``vdv`` only, default 1): the criterion is the daily dose
        ``VDV_day = (passes VDV^4)^(1/4)`` (ISO 2631-1 6.3.2: doses add as fourth powers).
    """

    metric: str = "peak"
    limit: float = 0.5
    passes: int = 1

    def __post_init__(self):
        choice("comfort", "metric", self.metric, METRIC_FIELD)
        value = _limit_value(self.metric, self.limit) if isinstance(self.limit, str) else self.limit
        number("comfort", "limit", value, self.unit)
        if value <= 0:
            raise ParameterError(f"comfort.limit = {value!r} must be > 0 ({self.unit})")
        object.__setattr__(self, "limit", float(value))
        whole("comfort", "passes", self.passes, 1)
        if self.passes != 1 and self.metric != "vdv":
            raise ParameterError(f"comfort.passes = {self.passes!r} applies to metric = 'vdv' only "
                                 f"(a daily dose), not {self.metric!r}")

    @classmethod
    def from_table(cls, table: dict) -> "ComfortCriterion":
        """The criterion of a ``[comfort]`` TOML table; unknown keys are errors."""
        if not isinstance(table, dict):
            raise ParameterError(f"[comfort] must be a table with keys limit, metric, passes, got {table!r}")
        allowed = {f.name for f in dataclasses.fields(cls)}
        check_keys("comfort", table, allowed)
        return cls(**table)

    @property
    def unit(self) -> str:
        return "m/s^1.75" if self.metric == "vdv" else "m/s^2"

    @property
    def field(self) -> str:
        """The key of the metric in :func:`busopt.comfort.comfort_metrics` / ``summary.json``."""
        return METRIC_FIELD[self.metric]

    @property
    def dose_factor(self) -> float:
        """What one crossing's metric is multiplied by to give the criterion: ``passes^(1/4)``
        for ``vdv`` (the daily dose of identical passes), else 1."""
        return float(self.passes) ** 0.25 if self.metric == "vdv" else 1.0

    def meets(self, value) -> bool | None:
        """Whether one crossing's metric ``value`` (times :attr:`dose_factor`) is within the limit."""
        return None if value is None else bool(value * self.dose_factor <= self.limit)

    def describe(self) -> str:
        per = f" ({self.passes} passes a day)" if self.metric == "vdv" and self.passes != 1 else ""
        return f"{_METRIC_NAME[self.metric]}{per} <= {self.limit:g} {self.unit}"

    def to_dict(self) -> dict:
        return {"metric": self.metric, "field": self.field, "limit": self.limit, "unit": self.unit,
                "passes": self.passes, "text": self.describe()}
