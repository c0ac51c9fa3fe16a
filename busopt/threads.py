"""The threads of busopt's batch evaluations: how many, and how a thread-mapped call shares them.

Only CasADi's ``map(n, "thread", k)`` runs crossings in parallel (the PyPI wheel has no OpenMP); a
map hands each of its ``k`` threads one contiguous block of its ``n`` elements, and an element's
result does not depend on the thread that computes it.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["THREADS", "MAP_THREAD_LIMIT", "thread_order", "map_threads", "mapped", "limit_map_threads"]

#: Threads of the batch evaluations (``Function.map(n, "thread", THREADS)``), and the threads a
#: batch's stacks are cut for (:func:`busopt.stack.plan`).
THREADS = max(1, min(os.cpu_count() or 1, 8))
#: At most this many threads in any of busopt's CasADi thread maps (None: as many as each asks).
#: A sweep's Dask worker is one core of a cluster and sets 1 (:func:`busopt.sweep.engine.run_task`);
#: its batches are still cut into stacks for :data:`THREADS` threads, so its rows are bit for bit
#: those of the in-process engine.
MAP_THREAD_LIMIT: int | None = None
_MAPPED_BUILDERS: list = []


def thread_order(n: int) -> np.ndarray:
    """The column order that balances a ``map(n, "thread", THREADS)`` call.

    The mapped function hands each thread one contiguous block of columns, and the cost of a
    crossing follows its inputs (a slow crossing takes more steps): a sorted batch of speeds would
    give one thread nearly all the work. Dealing the columns out in turn gives every thread its
    share of the range (measured: 77 sorted speeds in 76 ms, dealt out in 65 ms, serial 130 ms).
    """
    threads = min(THREADS, max(n, 1))
    return np.concatenate([np.arange(t, n, threads) for t in range(threads)])


def map_threads(n: int, threads: int) -> int:
    """Threads of a CasADi ``map`` of ``n`` elements asked to run on ``threads``
    (:data:`MAP_THREAD_LIMIT` applied)."""
    return max(1, min(n, threads, MAP_THREAD_LIMIT or threads))


def mapped(builder):
    """Register the ``functools.lru_cache`` ``builder`` of thread-mapped functions: its cache is
    dropped when :func:`limit_map_threads` changes the limit (its maps hold their thread count)."""
    _MAPPED_BUILDERS.append(builder)
    return builder


def limit_map_threads(limit: int | None) -> None:
    """Build every later CasADi map on at most ``limit`` threads (None: as many as asked)."""
    global MAP_THREAD_LIMIT
    if limit != MAP_THREAD_LIMIT:
        MAP_THREAD_LIMIT = limit
        for builder in _MAPPED_BUILDERS:
            builder.cache_clear()
