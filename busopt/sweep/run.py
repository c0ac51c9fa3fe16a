"""A sweep from its rows to its store: chunks, the engine, progress and the final summary."""

from __future__ import annotations

import queue
import sys
import threading
import time
from dataclasses import dataclass

from .engine import SweepProblem
from .spec import ArrayRows, Rows
from .store import Store, chunk_name

__all__ = ["SweepSummary", "sweep_config", "run_sweep", "Progress", "as_rows"]

#: Seconds between two progress lines (the first chunk and the last are always told).
PROGRESS_EVERY = 1.0
#: Chunks waiting for the store's writer thread before the sweep waits for it (a SIGKILL loses at
#: most these, and --resume computes them again).
WRITE_QUEUE = 8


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
    crossings_per_second : float or None
        Crossings evaluated in this run (rows x roads) per second of wall time; None for a sweep of
        speed limits or optimisations (a row is a search of many crossings: ``rows_per_second``).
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
    crossings_per_second: float | None
    engine: str
    task_seconds: float = 0.0
    task_cpu_seconds: float = 0.0

    @property
    def rows_per_second(self) -> float:
        """Rows stored in this run per second of wall time."""
        return (self.rows - self.skipped) / max(self.seconds, 1e-9)

    def rate(self) -> str:
        """The run's rate for people: crossings/s, or rows/s for a sweep of searches."""
        if self.crossings_per_second is None:
            return f"{self.rows_per_second:.2f} rows/s"
        return f"{self.crossings_per_second:.0f} crossings/s"

    def to_dict(self) -> dict:
        return {"rows": self.rows, "failed": self.failed, "skipped_stored_rows": self.skipped, "chunks": self.chunks,
                "seconds": self.seconds, "crossings_per_second": self.crossings_per_second,
                "rows_per_second": self.rows_per_second, "engine": self.engine,
                "task_seconds": self.task_seconds, "task_cpu_seconds": self.task_cpu_seconds,
                "units": {"seconds": "s", "crossings_per_second": "1/s", "rows_per_second": "1/s", "task_seconds": "s",
                          "task_cpu_seconds": "s"}}


def as_rows(columns, rows) -> Rows:
    """``rows`` as a :class:`~busopt.sweep.spec.Rows` (an array ``(N, D)`` is wrapped)."""
    return rows if isinstance(rows, Rows) else ArrayRows(columns, rows)


def sweep_config(problem: SweepProblem, columns: tuple, rows, chunk: int) -> dict:
    """The manifest's config: the problem, the columns and outputs, the rows' count and SHA-256
    (computed a block at a time), the chunk."""
    rows = as_rows(columns, rows)
    return {**problem.describe(), "columns": list(columns), "outputs": list(problem.outputs()),
            "rows": int(rows.count), "chunk": int(chunk), "rows_sha256": rows.sha256()}


def _todo(store: Store, rows: Rows, chunk: int) -> tuple[list, int]:
    """The first row of every chunk not stored yet, and the rows already stored (one pass over
    the rows: only the chunks' names and numbers are kept)."""
    stored, todo, skipped = store.stored(), [], 0
    for first, block in rows.blocks(chunk):
        if chunk_name(store.digest, first, block) in stored:
            skipped += block.shape[0]
        else:
            todo.append(first)
    return todo, skipped


class Progress:
    """Rows stored, failures, rate and ETA on stderr (``roads``: crossings a row, 0 for a sweep of
    searches, whose rate is told in rows/s): a live bar (tqdm) on a terminal, else a line
    every :data:`PROGRESS_EVERY` s through ``lines`` (logs stay readable; the first and last chunk
    are always told)."""

    def __init__(self, total: int, skipped: int, roads: int, chunks: int, lines=None, live: bool = False,
                 stream=None):
        self.total, self.skipped, self.roads, self.chunks = total, skipped, roads, chunks
        self.lines, self.done, self.failed, self.count = lines or (lambda message: None), 0, 0, 0
        self.started, self.told, self.bar = time.perf_counter(), 0.0, None
        if live:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=skipped, unit="row", file=stream or sys.stderr, dynamic_ncols=True,
                            desc="sweep", smoothing=0.1)
        if skipped:
            self.lines(f"sweep: {skipped} of {total} rows already stored, {total - skipped} to go")

    def update(self, rows: int, failed: int) -> None:
        self.done, self.failed, self.count = self.done + rows, self.failed + failed, self.count + 1
        now = time.perf_counter() - self.started
        if self.bar is not None:
            self.bar.set_postfix_str(f"{self.failed} failed", refresh=False)
            self.bar.update(rows)
        elif self.count == 1 or self.count == self.chunks or now - self.told >= PROGRESS_EVERY:
            self.told, rate = now, self.done / max(now, 1e-9)
            eta = (self.total - self.skipped - self.done) / max(rate, 1e-9)
            shown = f"{rate * self.roads:.0f} crossings/s" if self.roads else f"{rate:.2f} rows/s"
            self.lines(f"sweep: {self.skipped + self.done}/{self.total} rows stored ({self.failed} failed), "
                       f"{shown}, ETA {eta:.0f} s")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class ChunkWriter:
    """The store's writes on a thread of their own: a chunk's write waits ~30 ms for its fsync,
    which in the loop that hands out the tasks would cap the client at ~30 chunks/s (at 2 workers
    no change was measured: their own waits between tasks dominate; it matters as workers are
    added). ``written(rows, failed)`` is called after each write (the progress counts rows on disk). :meth:`close` writes what is queued (a Ctrl-C keeps every
    chunk computed) and raises the first error a write met (every later write is skipped)."""

    def __init__(self, store: Store, written=lambda rows, failed: None):
        self.store, self.written, self.error = store, written, None
        self.queue: queue.Queue = queue.Queue(maxsize=WRITE_QUEUE)
        self.thread = threading.Thread(target=self._run, name="busopt-sweep-writer", daemon=True)
        self.thread.start()

    def write(self, name, first_row, parameters, X, outputs, values, errors, labels=None) -> None:
        """Queue one :meth:`Store.write_chunk` (waits while :data:`WRITE_QUEUE` are queued)."""
        if self.error is not None:
            raise self.error
        self.queue.put((name, first_row, parameters, X, outputs, values, errors, labels))

    def _run(self) -> None:
        while (chunk := self.queue.get()) is not None:
            if self.error is None:
                try:
                    self.store.write_chunk(*chunk)
                    errors = chunk[6]  # write_chunk's errors, '' where a row is ok
                    self.written(len(errors), sum(1 for e in errors if e))
                except BaseException as err:  # raised again in the sweep's thread
                    self.error = err

    def close(self) -> None:
        self.queue.put(None)
        self.thread.join()
        if self.error is not None:
            raise self.error


def run_sweep(problem: SweepProblem, rows, store: Store, engine, *, chunk: int, progress=None,
              live: bool = False) -> SweepSummary:
    """Evaluate every row of ``rows`` (a :class:`~busopt.sweep.spec.Rows` or an array ``(N, D)``)
    not yet in ``store`` on ``engine``, storing each chunk as it ends; the rows are made a chunk at
    a time. ``progress(str)`` is told rows done, failures, rate and ETA (``live``: a tqdm bar on
    stderr instead)."""
    rows = as_rows(problem.parameters, rows)
    outputs = problem.outputs()
    roads = len(problem.routes) if problem.search is None else 0  # crossings a row (a search: many)
    todo, skipped = _todo(store, rows, chunk)
    store.begin()
    shown = Progress(rows.count, skipped, roads, len(todo), progress, live)
    started, busy, cpu = time.perf_counter(), 0.0, 0.0
    tasks = ((first, rows.block(first, min(first + chunk, rows.count))) for first in todo)
    writer = ChunkWriter(store, shown.update)
    try:
        for first, result in engine.map(problem, tasks):
            block = rows.block(first, min(first + chunk, rows.count))
            writer.write(chunk_name(store.digest, first, block), first, problem.parameters, block, outputs,
                         result.values, result.errors, {c: names for c, names, _ in problem.choices})
            busy, cpu = busy + result.seconds, cpu + result.cpu
    finally:
        try:
            writer.close()
        finally:
            shown.close()
    seconds = time.perf_counter() - started
    summary = SweepSummary(int(rows.count), shown.failed, skipped, len(todo), seconds,
                           shown.done * roads / max(seconds, 1e-9) if roads else None, engine.name, busy, cpu)
    store.write_summary(summary.to_dict())
    return summary
