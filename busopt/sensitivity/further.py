"""The analyses ``busopt sensitivity`` adds to the local one when the config asks for them.

- **Global** (``[sensitivity.ranges]`` given): Sobol first-order and total indices (``method =
  "sobol"``, base sample ``samples``, N (D + 2) crossings) or Morris screening (``method =
  "morris"``, ``samples`` trajectories, N (D + 1) crossings) of the default criteria over the ranges,
  batched through :class:`~busopt.sensitivity.samples.CrossingSampler`; with peak criteria also the
  DGSM indices from exact gradients (a cheap screening and an upper bound on ST). The ranges may
  name bus fields and ``speed``; without a range on ``speed`` the analysis runs at the first
  scenario speed (the report says which).
- **Post-optimal** (``[optimize]`` given): how the optimum of that design problem moves with its
  parameters, :func:`busopt.optimize.post_optimal.post_optimal`.

Each returns the JSON section (``global``, ``post_optimal``) that :class:`SensitivityResult`
carries in ``sections``.
"""

from __future__ import annotations

from ..bus import ParameterError
from ..optimize.design import OptimizeInputs
from ..optimize.post_optimal import post_optimal
from .global_analysis import dgsm_indices, morris_screening, sobol_indices
from .parameters import available_parameters
from .samples import CrossingSampler, default_criteria

__all__ = ["global_section", "post_optimal_section", "DGSM_SAMPLES"]

#: Rows of the DGSM screening (each one gradient, ~8 crossings' cost for peak criteria).
DGSM_SAMPLES = 128


def global_section(bus, routes, settings, *, speeds, model, tail, options, seats, criterion, progress=None,
                   engine=None) -> dict:
    """The ``global`` section: Sobol or Morris indices over ``settings.ranges`` (see the module).

    ``engine``: a :mod:`busopt.sweep.engine` engine (``InProcess``, a ``DaskEngine``) that evaluates
    the Sobol/Morris rows in chunks, as ``busopt sweep`` does; None, in this process in one batch.
    The DGSM gradients stay in this process.

    Raises
    ------
    ParameterError
        A range on a road field (the sampler varies the bus and the speed only).
    """
    speeds = tuple(settings.speeds or speeds)
    ranges = settings.checked_ranges(available_parameters(bus, routes[0], model, speeds[0]))
    roads = [r.name for r in ranges if r.name.startswith("road.")]
    if roads:
        raise ParameterError(f"sensitivity.ranges.{roads[0]}: the global analysis varies bus fields and speed only")
    names = tuple(r.name for r in ranges)
    bounds = tuple((r.low, r.high) for r in ranges)
    speed = None if "speed" in names else speeds[0]
    sampler = CrossingSampler(bus, list(routes), names, default_criteria(seats, criterion.metric), speed=speed,
                              model=model, tail=tail, options=options, progress=progress)
    evaluate = sampler.evaluate if engine is None else _on_engine(engine, sampler)
    if settings.method == "morris":
        result = morris_screening(evaluate, names, bounds, settings.samples, outputs=sampler.outputs,
                                  progress=progress).to_dict()
    else:
        result = sobol_indices(evaluate, names, bounds, settings.samples, outputs=sampler.outputs,
                               distributions=tuple(r.distribution for r in ranges), progress=progress).to_dict()
        if criterion.metric == "peak":  # gradients of the ISO metrics cost ~0.7 s a crossing
            result["dgsm"] = dgsm_indices(sampler.gradient, names, bounds, DGSM_SAMPLES, outputs=sampler.outputs,
                                          distributions=tuple(r.distribution for r in ranges)).to_dict()
    result["speed"] = speed
    result["ranges"] = [r.to_dict() for r in ranges]
    return result


def _on_engine(engine, sampler):
    """The sampler's rows evaluated in chunks on a :mod:`busopt.sweep` engine (``--workers``,
    ``--scheduler``): the same values as ``sampler.evaluate`` within the stacked tolerances."""
    from ..sweep.engine import SweepProblem, engine_evaluator  # the sweep package only when asked

    problem = SweepProblem(sampler.bus, tuple(c.route for c in sampler.crossing_list), sampler.parameters,
                           sampler.criteria, sampler.model, sampler.crossing_list[0].tail,
                           sampler.crossing_list[0].options, sampler.speed)
    return engine_evaluator(engine, problem)


def post_optimal_section(bus, routes, speeds, optimize_settings, *, model, tail, options, seats, criterion,
                         progress=None) -> dict:
    """The ``post_optimal`` section: derivatives of the ``[optimize]`` optimum (see the module)."""
    inputs = OptimizeInputs(bus, tuple(routes), tuple(speeds), seats, model, tail, options, criterion)
    return post_optimal(inputs, optimize_settings, progress=progress).to_dict()
