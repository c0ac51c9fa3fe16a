"""The batches of crossings :meth:`busopt.batch.Crossing.evaluate` computed last, remembered.

A hump table scans the same speeds of the same bus and hump once per criterion (peak and the
filtered comfort metrics read the same rows at the same scan tolerance), and the filtered metrics
scan the faster speeds on the plain scan's grid (:func:`busopt.finer_grids.filter_groups`): a
repeat, or a batch whose columns a remembered one holds, is a copy of those columns. Each crossing
is integrated on its own (a stack's members never interact), so a column is the same in any batch,
up to the stack's tolerance.
"""

from __future__ import annotations

import collections
import threading

import numpy as np

__all__ = ["RECENT_BATCHES", "RECENT_BYTES", "forget_batches", "recall", "remember"]

#: At most :data:`RECENT_BATCHES` batches of at most :data:`RECENT_BYTES` each (the rows asked
#: for): a hump's criteria make ~6 scan batches and 2-4 root-finding pairs each, and two hump
#: workers interleave theirs (8 evicted the peak scan before the filtered metrics read it, measured).
RECENT_BATCHES, RECENT_BYTES = 48, 8_000_000
#: ``key -> (rows, road, buses, speeds)`` by everything a batch depends on (model, phase structure,
#: tolerances, rows, road vector: ``road``; then the buses and speeds), oldest first.
_RECENT: collections.OrderedDict = collections.OrderedDict()
_LOCK = threading.Lock()


def forget_batches() -> None:
    """Drop the remembered batches (benchmarks time a scan afresh)."""
    with _LOCK:
        _RECENT.clear()


def _key(road: tuple, buses: np.ndarray, speeds: np.ndarray) -> tuple:
    return road + (buses.shape, buses.tobytes(), speeds.tobytes())


def recall(road: tuple, buses: np.ndarray, speeds: np.ndarray, cut: bool = False):
    """The remembered rows ``(row, crossing, sample)`` of the batch ``(buses (n_parameters, n),
    speeds (n,))`` on the crossing ``road`` (everything :meth:`busopt.batch.Crossing.evaluate` keys a
    batch by but its columns), or, with ``cut``, cut from a remembered batch holding every one of its
    columns; None when no batch holds them. Only ``cut`` makes a result depend on what was computed
    before (its columns then carry that batch's stacks, within the stack's tolerance): a sweep's
    rows must not (they are equal bit for bit on every engine)."""
    key = _key(road, buses, speeds)
    with _LOCK:
        if key in _RECENT:
            _RECENT.move_to_end(key)
            return _RECENT[key][0].copy()
        for rows, other, B, V in reversed(_RECENT.values() if cut else ()):
            if other != road or B.shape[0] != buses.shape[0]:
                continue
            where = {(v, B[:, k].tobytes()): k for k, v in enumerate(V)}
            columns = [where.get((v, buses[:, k].tobytes())) for k, v in enumerate(speeds)]
            if None not in columns:
                return rows[:, columns]
    return None


def remember(road: tuple, buses: np.ndarray, speeds: np.ndarray, rows: np.ndarray) -> None:
    """Keep the batch's ``rows`` (a copy), evicting the oldest beyond :data:`RECENT_BATCHES`."""
    if rows.nbytes > RECENT_BYTES or not RECENT_BATCHES:
        return
    with _LOCK:
        _RECENT[_key(road, buses, speeds)] = (rows.copy(), road, buses.copy(), speeds.copy())
        while len(_RECENT) > RECENT_BATCHES:
            _RECENT.popitem(last=False)
