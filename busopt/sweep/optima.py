"""An optimisation sweep: each row is one :func:`busopt.optimize.optimize` of its bus and roads.

A row sets Bus fields (the springs and dampers it sets are the start design), road fields or
names, as any sweep row; its outputs are :data:`busopt.sweep.spec.OPTIMUM_OUTPUTS`: the objective
(its unit: m/s^2 for ``peak``, m/s for ``max-speed-limit``, ...) and the design found [N/m, N s/m],
one optimum over every road and speed of the config (``[optimize]``). An optimisation that does
not succeed is stored as ``failed`` with its message and the best point it found (the objective
NaN when it has none); an IPOPT or CVODES error as ``failed``, every output NaN.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import interrupt
from ..comfort import ComfortCriterion
from ..optimize import OptimizeSettings, optimize
from .engine import ROW_ERRORS, row_error
from .limits import row_bus

__all__ = ["Optimisation"]


@dataclass(frozen=True)
class Optimisation:
    """What a row of an optimisation sweep computes.

    Attributes
    ----------
    names : tuple of str
        The outputs asked for, of :data:`busopt.sweep.spec.OPTIMUM_OUTPUTS`.
    settings : OptimizeSettings
        The ``[optimize]`` section (with ``[speed_limit]`` inside it).
    criterion : ComfortCriterion
        The ``[comfort]`` criterion.
    seats : tuple of float or None
        The ``[seats]`` positions [m behind the front axle] (None: the bus's default seats).
    speeds : tuple of float
        ``run.speeds`` [m/s] (``[optimize] speeds`` overrides them).
    """

    names: tuple
    settings: OptimizeSettings
    criterion: ComfortCriterion
    seats: tuple | None
    speeds: tuple

    def outputs(self, routes) -> tuple:
        """The outputs' labels: one optimum over every road, so no road prefix."""
        return tuple(self.names)

    def describe(self) -> dict:
        return {"outputs": list(self.names), "optimize": repr(self.settings), "criterion": self.criterion.describe(),
                "seats": None if self.seats is None else list(self.seats), "speeds": list(self.speeds)}

    def evaluate(self, problem, X: np.ndarray) -> tuple[np.ndarray, list]:
        """Values ``(n, K)`` and error texts ('' where the optimum was found) of rows ``X`` of one
        road and bus (``problem``: a :class:`busopt.sweep.engine.SweepProblem` variant)."""
        values, errors = np.full((X.shape[0], len(self.names)), np.nan), [""] * X.shape[0]
        for i, row in enumerate(X):
            try:
                bus = row_bus(problem.bus, problem.parameters, row)
                result = optimize(bus, problem.routes, self.speeds, self.settings, model=problem.model,
                                  tail=problem.tail, options=problem.options, criterion=self.criterion, seats=self.seats)
            except ROW_ERRORS as err:
                interrupt.check()
                errors[i] = row_error(err)
                continue
            found = {f"optimum.{f.name}": getattr(result, f.name) for f in dataclasses.fields(result)}
            values[i] = [np.nan if found[name] is None else float(found[name]) for name in self.names]
            errors[i] = "" if result.success else result.message
        return values, errors
