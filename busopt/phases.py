"""Planning a crossing: where its phases begin and end, and how finely each is sampled.

A crossing runs from the moment the front wheel meets the first road feature (``x = route.start``,
bus at rest in static equilibrium) until the rear wheel has left the last one, plus a flat *tail*.
It is split into *phases* at every ``x`` where a wheel enters or leaves a road segment, so that
the road input is smooth inside each phase and CVODES never steps across a kink; the state is
carried across phase boundaries. For the paper's section these are its road conditions I (front
wheel on the section), II (both), III (rear only), then ``tail``; a section shorter than the
wheelbase gives ``between`` (neither wheel on it) instead of II. With several features the
conditions carry the feature's number and the flat road between features ``k`` and ``k + 1`` is
``gap k-k+1``; every label is one contiguous stretch of road (:func:`plan_phases`).

:class:`SolverOptions` is the accuracy of a crossing: the integrator tolerances and the output grid.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from .bus import ParameterError
from .footprint import footprint_route
from .road import FLAT, Route, Segment, as_route

__all__ = [
    "SOLVER_RANGES",
    "SolverOptions",
    "Phase",
    "plan_phases",
    "check_crossing_size",
    "crossing_inputs",
    "exposure_phases",
    "sample_grid",
    "MAX_SAMPLES_PER_CROSSING",
]

#: Most output samples one crossing may have. A sample of the weighted crossing holds 82 numbers
#: in CasADi (its 50 states, 18 outputs, 14 integrals) and the result, the summary, the CSV and the
#: figures hold about as many again: ``busopt simulate`` peaked at 2.8 GB and took 105 s for one
#: speed at 1,000,000 samples (200,000: 0.7 GB, 45 s), measured. Beyond it CVODES' output grid
#: does not fit in memory (``tail = 1e7`` m: 2e8 samples, ``std::bad_alloc`` after 41 s).
MAX_SAMPLES_PER_CROSSING = 1_000_000


#: Allowed range (low, high, unit) of every numeric :class:`SolverOptions` field.
SOLVER_RANGES = {
    "reltol": (1e-14, 1e-3, ""),
    "abstol": (1e-16, 1e-5, ""),  # in the states' units, m and m/s
    "sample_spacing": (1e-3, math.inf, "m"),  # a long spacing leaves min_samples per phase
    "min_samples": (3, 100_000, ""),
}


@dataclass(frozen=True)
class SolverOptions:
    """Integrator and output-grid settings, each checked against :data:`SOLVER_RANGES`.

    Parameters
    ----------
    reltol, abstol : float
        CVODES relative and absolute tolerances (absolute in the state's units, m and m/s).
        reltol in [1e-14, 1e-3], abstol in [1e-16, 1e-5]: outside them the results are wrong
        without any warning (paper bus, 8 m/s, front-axle peak 2.425 m/s^2 at the defaults:
        reltol 1e-3 gives 2.445 (+0.8 %), 1e-2 gives 2.546; abstol 1e-5 gives 2.438 (+0.5 %),
        1e-3 gives 2.140), or below the floor of double precision.
    sample_spacing : float
        Largest distance between output samples [m] of front-wheel travel, at least 0.001 m
        (1 mm already takes 7x the time of the default). No upper limit: the peaks are refined
        between samples (1 m moved them by 2e-5 relative) and ``min_samples`` still holds.
    min_samples : int
        Fewest output samples per phase (end points included), in [3, 100 000].
    method : {"adams", "bdf"}
        CVODES multistep method of the unweighted crossing: Adams (default) suits the smooth,
        lightly damped bus dynamics and takes about half the time of BDF at the same tolerance.
        The weighted (comfort) crossing always uses BDF: the 100 Hz pole pair of Wk
        (time constant 2.25 ms) limits Adams to steps of a few ms by stability, and Adams took
        1.3-2.1x the time of BDF on the weighted crossing (paper section, 4 and 8 m/s, measured).
    """

    reltol: float = 1e-10
    abstol: float = 1e-12
    sample_spacing: float = 0.05
    min_samples: int = 41
    method: str = "adams"

    def __post_init__(self):
        for name, (low, high, unit) in SOLVER_RANGES.items():
            value = getattr(self, name)
            whole = name == "min_samples"
            kind = (int,) if whole else (int, float)
            if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value):
                what = "a whole number" if whole else f"a number{' in ' + unit if unit else ''}"
                raise ParameterError(f"run.{name} must be {what}, got {value!r}")
            if not low <= value <= high:
                raise ParameterError(
                    f"run.{name} = {value!r}{' ' + unit if unit else ''} is outside the allowed range [{low:g}, {high:g}]"
                )
        if self.method not in ("adams", "bdf"):
            raise ParameterError(f"run.method = {self.method!r}; allowed values are adams, bdf")

    def loosened(self, reltol: float) -> "SolverOptions":
        """These options with ``reltol`` and ``abstol = reltol / 100`` at least as loose as given
        (a run whose own tolerances are looser keeps them); the output grid is unchanged."""
        return dataclasses.replace(self, reltol=max(self.reltol, reltol), abstol=max(self.abstol, reltol * 1e-2))

    @property
    def integrator_key(self) -> tuple:
        """What the compiled integrators depend on (the output grid aside)."""
        return (self.reltol, self.abstol, self.method)

    @property
    def weighted_integrator_key(self) -> tuple:
        """The same for the weighted crossing (always BDF, see ``method``)."""
        return (self.reltol, self.abstol, "bdf")


@dataclass(frozen=True)
class Phase:
    """A stretch of the crossing ``[x_start, x_end]`` [m] with smooth road under both wheels."""

    label: str
    x_start: float
    x_end: float
    front: Segment | None
    rear: Segment | None
    n_samples: int


def _feature_condition(x_mid: float, extent: tuple[float, float], wheelbase: float) -> str | None:
    """The paper's road condition of one feature at a phase midpoint, or None if not involved."""
    start, end = extent
    front_on = start < x_mid < end
    rear_on = start < x_mid - wheelbase < end
    if front_on and rear_on:
        return "II"
    if front_on:
        return "I"
    if rear_on:
        return "III"
    if end <= x_mid and x_mid - wheelbase <= start:
        return "between"
    return None


def plan_phases(route: Route, wheelbase: float, tail: float, options: SolverOptions = SolverOptions(),
                contact_length: float = 0.0) -> list[Phase]:
    """Split a crossing into phases at every segment boundary under either wheel.

    With a tyre ``contact_length`` l > 0 [m] the wheels run on the road averaged over their
    footprint (:func:`busopt.footprint.footprint_route`): each feature begins ``l/2`` earlier and
    ends ``l/2`` later, and every raw segment boundary becomes two, ``l`` apart; the crossing then
    starts where the front footprint's leading edge meets the first feature. ``l = 0``: the raw road.

    Labels are the paper's road conditions (``I``, ``II``, ``III``, ``between``) of the feature
    involved, and ``tail`` after the rear wheel has left the last feature. With several features
    each condition is prefixed by the feature's number (``1:III+2:I``), and flat road with no
    feature under or between the wheels, after feature ``k`` and before ``k + 1``, is ``gap k-k+1``
    (``gap 1-2``). Every label denotes one contiguous stretch ``[x_a, x_b]`` of the crossing (one
    or more consecutive phases): feature ``k`` is involved on ``[start_k, end_k + L]`` and each of
    its conditions on one interval of it, so the set where a label holds is an intersection of
    intervals; only "no feature involved" has several pieces, and those are told apart by number.
    """
    if not (math.isfinite(tail) and tail >= 0):
        raise ParameterError(f"run.tail = {tail!r} m must be >= 0")
    route = footprint_route(as_route(route), contact_length)
    segments = route.segments()
    end = route.end + wheelbase + tail
    cuts = {route.start, end}
    for seg in segments:
        for edge in (seg.start, seg.end):
            cuts.update((edge, edge + wheelbase))
    cuts = sorted(c for c in cuts if route.start <= c <= end)
    # Merge cuts closer than a micrometre (coincident edges up to rounding).
    merged = [cuts[0]]
    for c in cuts[1:]:
        if c - merged[-1] > 1e-9:
            merged.append(c)
    extents = route.feature_extents()
    several = len(extents) > 1
    phases = []
    for x0, x1 in zip(merged, merged[1:]):
        mid = 0.5 * (x0 + x1)
        conditions = []
        for number, extent in enumerate(extents, start=1):
            cond = _feature_condition(mid, extent, wheelbase)
            if cond is not None:
                conditions.append(f"{number}:{cond}" if several else cond)
        if conditions:
            label = "+".join(conditions)
        elif x0 >= route.end + wheelbase - 1e-9:
            label = "tail"
        else:
            # Every feature that starts before this gap has been left by both wheels.
            behind = sum(1 for start, _ in extents if start < mid)
            label = f"gap {behind}-{behind + 1}"
        n = max(options.min_samples, math.ceil((x1 - x0) / options.sample_spacing) + 1)
        phases.append(Phase(label, x0, x1, route.segment_at(mid), route.segment_at(mid - wheelbase), n))
    check_crossing_size(phases, route, tail, options)
    return phases


def check_crossing_size(phases: list[Phase], route: Route, tail: float, options: SolverOptions) -> None:
    """Refuse, before anything is built, a crossing of more than :data:`MAX_SAMPLES_PER_CROSSING`
    output samples (one line naming the keys that set the number)."""
    n = sum(p.n_samples for p in phases)
    if n <= MAX_SAMPLES_PER_CROSSING:
        return
    length = phases[-1].x_end - phases[0].x_start
    raise ParameterError(
        f"a crossing of {length:.4g} m (road {route.end - route.start:.4g} m + wheelbase + run.tail = {tail:g} m) "
        f"at run.sample_spacing = {options.sample_spacing:g} m (run.min_samples = {options.min_samples} per phase) "
        f"has {n:.3g} output samples; at most {MAX_SAMPLES_PER_CROSSING:,} fit (about 3 GB): "
        "shorten run.tail or raise run.sample_spacing"
    )


def _phase_tail_vector(phase: Phase) -> list[float]:
    """The road part of a phase's parameter vector: x0, x1, then start and theta per wheel."""
    vec = [phase.x_start, phase.x_end]
    for seg in (phase.front, phase.rear):
        vec += [0.0] if seg is None else [seg.start, *seg.theta]
    return vec


def _shape(seg: Segment | None):
    return FLAT if seg is None else seg.shape


def exposure_phases(phases: list[Phase]) -> int:
    """How many phases make up the exposure: every phase but the flat ``tail``, from the start of
    the road until the rear wheel has left the last feature (the r.m.s. comfort values are
    averaged over it, so that they do not depend on ``run.tail``)."""
    return sum(1 for p in phases if p.label != "tail")


def crossing_inputs(phases: list[Phase]) -> tuple[tuple, np.ndarray]:
    """The cache key and road vector of a planned crossing."""
    structure = tuple((_shape(p.front), _shape(p.rear), p.n_samples) for p in phases)
    road = np.concatenate([_phase_tail_vector(p) for p in phases])
    return structure, road


@functools.lru_cache(maxsize=64)
def sample_grid(phases: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read-only ``x``, phase label and phase index of every sample, shared by all speeds."""
    x = np.concatenate([np.linspace(x0, x1, n) for _, x0, x1, n in phases])
    label = np.concatenate([np.full(n, name) for name, _, _, n in phases])
    index = np.concatenate([np.full(n, k) for k, (_, _, _, n) in enumerate(phases)])
    for array in (x, label, index):
        array.setflags(write=False)
    return x, label, index
