"""Large sweeps: many rows of bus parameters and speeds, on threads or a Dask cluster, into a
resumable Parquet store (``busopt sweep``).

- :mod:`~busopt.sweep.spec`: the ``[sweep]`` section (grids, samples, outputs) and its rows.
- :mod:`~busopt.sweep.engine`: what a row computes (:class:`SweepProblem`), chunks evaluated in
  process, on a LocalCluster or on an existing scheduler; failed rows recorded.
- :mod:`~busopt.sweep.limits`: a speed-limit search per row (``recommended_limit`` outputs).
- :mod:`~busopt.sweep.store`: one Parquet file per chunk, written atomically; the manifest.
- :mod:`~busopt.sweep.run`: :func:`run_sweep`, progress and the summary.

``load(DIR)`` reads a store back as a pandas DataFrame (``as_table=True``: a pyarrow Table).
Dask and pyarrow are the optional extra ``busopt[cluster]``; nothing here imports them until used.
"""

from .engine import SweepProblem, evaluate_chunk, open_engine
from .run import SweepSummary, run_sweep, sweep_config
from .spec import SweepSpec, sweep_rows
from .store import Store, load

__all__ = ["load", "SweepSpec", "sweep_rows", "SweepProblem", "evaluate_chunk", "open_engine", "Store",
           "SweepSummary", "run_sweep", "sweep_config"]
