"""A speed-limit sweep: each row is one limit search of :func:`busopt.speed_limit.speed_limits`.

A row sets Bus fields (and road fields or names, as any sweep row); its outputs are, per road,
:data:`busopt.sweep.spec.LIMIT_OUTPUTS`: the recommended limit [m/s] and the criterion at ``v_min``,
under the ``[speed_limit]`` criterion (its metric and limit, else ``[comfort]``'s) over the run's
seats. A search that finds no limit (``v_min`` already uncomfortable on some road) is stored as
``failed`` with the search's message, its recommended limit NaN and its criterion at ``v_min``
kept; a search CVODES fails on is ``failed`` with CVODES' message, every output NaN.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import interrupt
from ..bus import Bus, ParameterError
from ..comfort import ComfortCriterion
from ..speed_limit import road_names, speed_limits
from ..speed_limit_settings import SpeedLimitSettings
from .engine import ROW_ERRORS, row_error

__all__ = ["LimitSearch", "row_bus", "check_columns"]

_WHEELBASE_PAIR = ("cg_to_front_axle", "cg_to_rear_axle")


@dataclass(frozen=True)
class LimitSearch:
    """What a row of a speed-limit sweep computes.

    Attributes
    ----------
    names : tuple of str
        The outputs asked for, of :data:`busopt.sweep.spec.LIMIT_OUTPUTS`.
    settings : SpeedLimitSettings
        The ``[speed_limit]`` section: range [m/s], scan step, tolerance, its own criterion.
    criterion : ComfortCriterion
        The ``[comfort]`` criterion (what ``settings`` does not set).
    seats : tuple of float
        [m behind the front axle] the criterion's maximum is over, unless ``settings.seats``.
    """

    names: tuple
    settings: SpeedLimitSettings
    criterion: ComfortCriterion
    seats: tuple

    def outputs(self, routes) -> tuple:
        """Each output's label: ``recommended_limit`` (``ROAD:recommended_limit`` with several roads)."""
        prefix = len(routes) > 1
        return tuple((f"{road}:" if prefix else "") + name for road in road_names(routes) for name in self.names)

    def describe(self) -> dict:
        return {"outputs": list(self.names), "speed_limit": dataclasses.asdict(self.settings),
                "criterion": self.settings.criterion(self.criterion).describe(), "seats": list(self.seats)}

    def evaluate(self, problem, X: np.ndarray) -> tuple[np.ndarray, list]:
        """Values ``(n, K)`` and error texts ('' where found) of rows ``X`` of one road and bus
        (``problem``: a :class:`busopt.sweep.engine.SweepProblem` variant, columns Bus fields)."""
        values = np.full((X.shape[0], len(self.outputs(problem.routes))), np.nan)
        errors = [""] * X.shape[0]
        for i, row in enumerate(X):
            try:
                bus = row_bus(problem.bus, problem.parameters, row)
                result = speed_limits(bus, problem.routes, self.settings, model=problem.model, tail=problem.tail,
                                      options=problem.options, criterion=self.criterion, seats=self.seats)
            except ROW_ERRORS as err:
                interrupt.check()
                errors[i] = row_error(err)
                continue
            values[i] = [_value(road, name) for road in result.roads for name in self.names]
            errors[i] = "" if result.success else result.message
        return values, errors


def _value(road, name: str) -> float:
    value = getattr(road, name)
    return np.nan if value is None else float(value)


def check_columns(parameters) -> None:
    """One-line ParameterError for columns a search row cannot set (both CG distances)."""
    if all(name in parameters for name in _WHEELBASE_PAIR):
        raise ParameterError("sweep: vary cg_to_front_axle or cg_to_rear_axle, not both (the wheelbase is fixed; "
                             "the other follows)")


def row_bus(bus: Bus, parameters, row) -> Bus:
    """``bus`` with the row's Bus fields (validated again); a CG distance moves the other one with
    the wheelbase fixed, as :meth:`busopt.sensitivity.samples.CrossingSampler.columns` does."""
    fields = {name: float(value) for name, value in zip(parameters, row)}
    for name in _WHEELBASE_PAIR:
        if name in fields:
            fields[_WHEELBASE_PAIR[1 - _WHEELBASE_PAIR.index(name)]] = bus.wheelbase - fields[name]
    return bus.replace(**fields)
