"""A sweep from its rows to its store: chunks, the engine, progress and the final summary."""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass

import numpy as np

from .engine import SweepProblem, sampler
from .store import Store, chunk_name

__all__ = ["SweepSummary", "sweep_config", "run_sweep"]

#: Seconds between two progress lines (the first chunk and the last are always told).
PROGRESS_EVERY = 1.0


@dataclass(frozen=True)
class SweepSummary:
    """The outcome of :func:`run_sweep`.

    Attributes
    ----------
    rows, failed, skipped : int
        Rows of the sweep, rows stored as failed (in this run), rows found stored (``resume``).
    chunks : int
    seconds : float
        Wall time of this run [s].
    crossings_per_second : float
        Crossings evaluated in this run (rows x roads) per second of wall time.
    engine : str
    task_seconds, task_cpu_seconds : float
        The tasks' own wall time and their processes' CPU time, summed over the workers [s]
        (against ``seconds x workers``: how busy the engine kept them).
    """

    rows: int
    failed: int
    skipped: int
    chunks: int
    seconds: float
    crossings_per_second: float
    engine: str
    task_seconds: float = 0.0
    task_cpu_seconds: float = 0.0

    def to_dict(self) -> dict:
        return {"rows": self.rows, "failed": self.failed, "skipped_stored_rows": self.skipped, "chunks": self.chunks,
                "seconds": self.seconds, "crossings_per_second": self.crossings_per_second, "engine": self.engine,
                "task_seconds": self.task_seconds, "task_cpu_seconds": self.task_cpu_seconds,
                "units": {"seconds": "s", "crossings_per_second": "1/s", "task_seconds": "s", "task_cpu_seconds": "s"}}


def sweep_config(problem: SweepProblem, columns: tuple, X: np.ndarray, chunk: int) -> dict:
    """The manifest's config: the problem, the columns and outputs, the rows' count and SHA-256, the chunk."""
    return {**problem.describe(), "columns": list(columns), "outputs": list(sampler(problem).outputs),
            "rows": int(X.shape[0]), "chunk": int(chunk),
            "rows_sha256": hashlib.sha256(np.ascontiguousarray(X, dtype=np.float64).tobytes()).hexdigest()}


def _tasks(store: Store, X: np.ndarray, chunk: int) -> tuple[list, dict, int]:
    """The chunks not stored yet ``(first_row, rows)``, their names, and the rows already stored."""
    stored, todo, names, skipped = store.stored(), [], {}, 0
    for first in range(0, X.shape[0], chunk):
        rows = X[first : first + chunk]
        name = chunk_name(store.digest, first, rows)
        if name in stored:
            skipped += rows.shape[0]
        else:
            todo.append((first, rows))
            names[first] = name
    return todo, names, skipped


def run_sweep(problem: SweepProblem, X: np.ndarray, store: Store, engine, *, chunk: int, progress=None) -> SweepSummary:
    """Evaluate every row of ``X (N, D)`` not yet in ``store`` on ``engine``, storing each chunk as it
    ends; ``progress(str)`` is told rows done, failures, rate and ETA (every :data:`PROGRESS_EVERY` s)."""
    progress = progress or (lambda message: None)
    outputs, roads = sampler(problem).outputs, len(problem.routes)
    todo, names, skipped = _tasks(store, X, chunk)
    store.begin()
    started, told, done, failed, busy, cpu = time.perf_counter(), 0.0, 0, 0, 0.0, 0.0
    if skipped:
        progress(f"sweep: {skipped} of {X.shape[0]} rows already stored, {X.shape[0] - skipped} to go")
    for count, (first, result) in enumerate(engine.map(problem, todo), start=1):
        rows = X[first : first + chunk]
        store.write_chunk(names[first], first, problem.parameters, rows, outputs, result.values, result.errors)
        done += rows.shape[0]
        failed += sum(1 for e in result.errors if e)
        busy, cpu = busy + result.seconds, cpu + result.cpu
        now = time.perf_counter() - started
        if count == 1 or count == len(todo) or now - told >= PROGRESS_EVERY:
            told, rate = now, done / max(now, 1e-9)
            eta = (X.shape[0] - skipped - done) / max(rate, 1e-9)
            progress(f"sweep: {skipped + done}/{X.shape[0]} rows stored ({failed} failed), "
                     f"{rate * roads:.0f} crossings/s, ETA {eta:.0f} s")
    seconds = time.perf_counter() - started
    summary = SweepSummary(int(X.shape[0]), failed, skipped, len(todo), seconds, done * roads / max(seconds, 1e-9),
                           engine.name, busy, cpu)
    store.write_summary(summary.to_dict())
    return summary
