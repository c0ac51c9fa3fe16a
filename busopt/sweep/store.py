"""The results store of a sweep: a folder of Parquet chunks and a manifest, safe to kill at any time.

Layout of ``DIR``::

    manifest.json          config (bus, roads' hash, parameters, outputs, rows' hash), busopt version
    chunks/NAME.parquet    one per task: row, parameters, outputs, status, error
    summary.json           written when every chunk is stored (rows, failures, wall time, rate)

A chunk's NAME is a SHA-256 of the config's hash and its rows (their float64 bytes), so a resumed
sweep recognises what is stored whatever the order the tasks finished in. Every file is written to
a hidden temporary beside its target, then renamed (atomic on POSIX): a kill at any moment leaves
whole chunks or none, never a partial one; a left-over temporary is ignored and removed on resume.
pyarrow is imported only here (the ``cluster`` extra).
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
from pathlib import Path

import numpy as np

from .. import __version__
from ..bus import ParameterError
from .engine import require

__all__ = ["Store", "chunk_name", "config_hash", "load", "STATUS_OK", "STATUS_FAILED"]

STATUS_OK, STATUS_FAILED = "ok", "failed"
MANIFEST, SUMMARY, CHUNKS = "manifest.json", "summary.json", "chunks"


def config_hash(config: dict) -> str:
    """SHA-256 of the config's canonical JSON (sorted keys)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


def chunk_name(config_digest: str, first_row: int, X: np.ndarray) -> str:
    """The file stem of the chunk of rows ``X`` (row numbers from ``first_row``): 32 hex digits of
    SHA-256(config hash, first row, shape, rows), so two chunks of equal rows never share a name."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    digest = hashlib.sha256(config_digest.encode() + repr((first_row, X.shape)).encode() + X.tobytes())
    return digest.hexdigest()[:32]


def _atomic_write(path: Path, write) -> None:
    """``write(tmp)`` a hidden temporary beside ``path``, flush it to disk, rename it to ``path``."""
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        write(tmp)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


class Store:
    """A sweep's folder: checked on opening, written only by :meth:`begin` and after.

    Parameters
    ----------
    path : str or Path
    config : dict
        JSON-ready description of the sweep (its hash names the chunks and guards ``resume``).
    resume : bool
        Continue the store at ``path`` (it must come from the same config); without it ``path``
        must not exist or be empty (busopt never writes over earlier results).
    """

    def __init__(self, path, config: dict, resume: bool = False):
        self.path, self.config, self.digest = Path(path), config, config_hash(config)
        self.pyarrow = require("pyarrow")
        require("pyarrow.parquet")
        self._check(resume)

    def _check(self, resume: bool) -> None:
        path = self.path
        if path.exists() and not path.is_dir():
            raise ParameterError(f"sweep store {str(path)!r} is a file, not a folder; choose another --out")
        empty = not path.exists() or not any(path.iterdir())
        if empty:
            return
        manifest = path / MANIFEST
        if not resume:
            raise ParameterError(f"sweep store {str(path)!r} already exists; add --resume to continue it "
                                 "or choose another --out")
        if not manifest.is_file():
            raise ParameterError(f"{str(path)!r} is not a sweep store (no {MANIFEST}); choose another --out")
        try:
            stored = json.loads(manifest.read_text())
        except (OSError, ValueError) as err:
            raise ParameterError(f"sweep store {str(path)!r}: {MANIFEST} cannot be read ({err})") from None
        if stored.get("config_sha256") != self.digest:
            raise ParameterError(f"sweep store {str(path)!r} was made from a different config "
                                 f"(config_sha256 {str(stored.get('config_sha256'))[:12]}..., this run "
                                 f"{self.digest[:12]}...); resume it with its own config or choose another --out")

    def begin(self) -> None:
        """Create the folder and its manifest (kept if present); drop temporaries a kill left."""
        chunks = self.path / CHUNKS
        chunks.mkdir(parents=True, exist_ok=True)
        for tmp in chunks.glob(".*.tmp"):
            tmp.unlink()
        if not (self.path / MANIFEST).is_file():
            manifest = {"busopt_version": __version__, "config_sha256": self.digest, "config": self.config}
            _atomic_write(self.path / MANIFEST, lambda tmp: tmp.write_text(json.dumps(manifest, indent=2) + "\n"))

    def stored(self) -> set:
        """The names of the chunks already stored."""
        folder = self.path / CHUNKS
        return {p.stem for p in folder.glob("*.parquet")} if folder.is_dir() else set()

    def write_chunk(self, name: str, first_row: int, parameters, X, outputs, values, errors, labels=None) -> None:
        """Store one chunk: rows ``first_row ...``, parameter columns ``X``, output ``values``, errors;
        a column in ``labels`` (``{column: names}``) holds indices, stored as their names."""
        pa, labels = self.pyarrow, labels or {}
        n = X.shape[0]
        columns = {"row": pa.array(np.arange(first_row, first_row + n, dtype=np.int64))}
        columns.update({p: pa.array([labels[p][int(i)] for i in X[:, j]], pa.string()) if p in labels
                        else pa.array(X[:, j]) for j, p in enumerate(parameters)})
        columns.update({o: pa.array(values[:, k]) for k, o in enumerate(outputs)})
        columns["status"] = pa.array([STATUS_FAILED if e else STATUS_OK for e in errors], pa.string())
        columns["error"] = pa.array(list(errors), pa.string())
        table = pa.table(columns)
        parquet = require("pyarrow.parquet")
        _atomic_write(self.path / CHUNKS / f"{name}.parquet", lambda tmp: parquet.write_table(table, tmp))

    def write_summary(self, summary: dict) -> None:
        """``summary.json``: the sweep is complete."""
        _atomic_write(self.path / SUMMARY, lambda tmp: tmp.write_text(json.dumps(summary, indent=2) + "\n"))


def load(path, *, as_table: bool = False):
    """Every stored row of the sweep at ``path``, sorted by ``row``: a pandas DataFrame (or a
    pyarrow Table with ``as_table``). A sweep still running or killed gives the rows stored so far."""
    path = Path(path)
    if not (path / MANIFEST).is_file():
        raise ParameterError(f"{str(path)!r} is not a sweep store (no {MANIFEST})")
    pa, parquet = require("pyarrow"), require("pyarrow.parquet")
    files = sorted((path / CHUNKS).glob("*.parquet"))
    if not files:
        config = json.loads((path / MANIFEST).read_text())["config"]
        named = config.get("choices", {})
        names = ["row", *config["columns"], *config["outputs"], "status", "error"]
        types = ([pa.int64()] + [pa.string() if c in named else pa.float64() for c in config["columns"]]
                 + [pa.float64()] * len(config["outputs"]) + [pa.string(), pa.string()])
        table = pa.table({n: pa.array([], t) for n, t in zip(names, types)})
    else:
        table = pa.concat_tables([parquet.read_table(f) for f in files])
        table = table.sort_by("row")
    return table if as_table else table.to_pandas()
