"""Finer output grids for the slow crossings of a batch's filtered comfort metrics.

:meth:`busopt.batch.Crossing.comfort` filters ``peak_weighted``, ``mtvv`` and ``vdv`` from the plain
crossings' samples, which lie on one grid in road position for every speed: at a low speed the
sample interval in time grows, and the Wk transient after a kink of the road (a slope step makes
a step of the acceleration; the transient lasts ~10 ms) falls between samples. A crossing whose
interval exceeds :data:`FILTER_DT` is therefore filtered on a copy of its road whose sample
spacing is halved until it does not (:func:`filter_groups`): octaves, so that a batch needs few
grids, each built once per road; a group of a single speed joins a neighbour on the finer of their
grids (:data:`MIN_GROUP`), so that it is stacked like the others.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

__all__ = ["FILTER_DT", "FILTERED_METRICS", "filter_groups", "grouped_comfort"]

#: Longest sample interval in time [s] of the filtered metrics. Measured (city bus, ``halfcar4``,
#: 75 mm round-top, 1-8 m/s, against 2.5 mm samples): at <= 20 ms within 0.12 % (peak |a_w|),
#: 0.02 % (MTVV), 0.04 % (VDV); at 50 ms 1.6 %, 0.3 %, 0.3 %; at 200 ms (the speed scan's 0.2 m at
#: 1 m/s) 26 %, 13 %, 23 % low, which misplaced limits near 2 m/s (the 75 mm 1:10 table's MTVV and
#: VDV limits of the empty city bus: 1.75 m/s, inadmissible; 1.714 / 1.734 m/s on these grids, the
#: edges by brute force on a 4 mm grid ~1.723 / ~1.736 m/s).
FILTER_DT = 0.02
#: The metrics :meth:`busopt.batch.Crossing.comfort` takes on the finer grids (by default filtered
#: from the plain crossings; the in-model weighted crossing shares the grids).
FILTERED_METRICS = ("peak_weighted", "mtvv", "vdv")


@functools.lru_cache(maxsize=64)
def _road_copy(cls, route, wheelbase: float, tail: float, model: str, options, name: str, contact_length: float):
    """The crossing ``cls(...)`` of one set of arguments (every caller's crossing of a road shares it)."""
    return cls(route, wheelbase, tail, model, options, name, contact_length)


#: Fewest crossings of a group on its own grid: a smaller group joins its finer neighbour, or
#: brings its coarser neighbour onto its own grid (a finer grid is never less accurate), so that
#: each group stacks (:func:`busopt.contact_stack.stack_small`: one crossing alone runs unstacked, 2-4x the
#: cost of a member of a stack of two, measured on the city bus at 1 m/s).
MIN_GROUP = 2


def _merged(halvings: np.ndarray) -> np.ndarray:
    """``halvings`` with every group of fewer than :data:`MIN_GROUP` crossings merged into a
    neighbour with more halvings (its own count raised to the neighbour's, or the neighbour's to
    its own)."""
    halvings = halvings.copy()
    while True:
        levels, counts = np.unique(halvings, return_counts=True)
        small = np.flatnonzero(counts < MIN_GROUP)
        if levels.size < 2 or not small.size:
            return halvings
        k = small[0]
        if k + 1 < levels.size:  # onto the finer neighbour's grid
            halvings[halvings == levels[k]] = levels[k + 1]
        else:  # the finest group is small: its coarser neighbour onto its grid
            halvings[halvings == levels[k - 1]] = levels[k]


def filter_groups(crossing, speeds: np.ndarray, build_lock):
    """``[(crossing, columns)]``: each of ``speeds`` [m/s] on ``crossing`` or on a copy of its road
    whose sample spacing is ``crossing``'s halved until the interval ``spacing / v`` is at most
    :data:`FILTER_DT`; None when every speed keeps ``crossing``'s grid. Copies are built under
    ``build_lock``."""
    spacing = crossing.options.sample_spacing
    halvings = _merged(np.maximum(0, np.ceil(np.log2(spacing / (speeds * FILTER_DT)) - 1e-9)).astype(int))
    if not halvings.any():
        return None
    groups = []
    for k in np.unique(halvings):
        target = crossing
        if k:
            options = dataclasses.replace(crossing.options, sample_spacing=spacing / 2.0**k)
            with build_lock:
                target = _road_copy(type(crossing), crossing.route, crossing.wheelbase, crossing.tail, crossing.model,
                                    options, crossing.name, crossing.contact_length)
        groups.append((target, np.flatnonzero(halvings == k)))
    return groups


def grouped_comfort(groups, buses: np.ndarray, speeds: np.ndarray, seats, metric: str, filtered: bool) -> np.ndarray:
    """``(seat, crossing)``: ``metric`` of each group of :func:`filter_groups` on its own grid
    (:meth:`busopt.batch.Crossing.comfort`, ``filtered`` or through the in-model weighted crossing,
    so that the two paths compare grid for grid), in the columns of ``speeds``."""
    out = np.empty((len(seats), speeds.size))
    for crossing, columns in groups:
        out[:, columns] = crossing.comfort(buses[:, columns], speeds[columns], seats, metric, filtered)
    return out
