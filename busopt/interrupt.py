"""Ctrl-C (SIGINT) and SIGTERM stop every command promptly, even inside CasADi.

CasADi polls Python for pending signals inside its long calls (CVODES right-hand sides, IPOPT
iterations) and turns the ``KeyboardInterrupt`` it meets there into a *failed evaluation*: the
exception never reaches Python, IPOPT reports a failed solve (``error_on_fail`` is off), and a run
would carry on as if nothing had happened. So the handler installed by :func:`handling` first
*records* the signal, then raises ``KeyboardInterrupt``; :func:`check`, called after every CasADi
evaluation and solve (and asked by IPOPT's iteration callback), raises it again wherever it was
swallowed. Worker threads never see signals: they call :func:`check` (or :func:`requested`) too,
and the exception they raise reaches the main thread through their futures.

Once a signal has arrived, ``sys.stderr`` is a sink: CasADi's dump of the evaluation it saw fail
and the progress lines of threads still winding down are dropped, and the command line prints one
line on the real stderr (:func:`report`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

__all__ = ["handling", "check", "requested", "received", "deferred", "exit_status", "report"]

#: The signals a command stops on, and their names in the message.
SIGNALS = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}

_state = {"received": None, "deferred": 0, "stderr": None}
_lock = threading.Lock()


def _handler(signum, frame):
    first = _state["received"] is None
    if first:
        _state["received"] = signum
        _silence()
    if _state["deferred"]:
        return  # a cleanup is running: it must finish; the signal is raised when it ends
    raise KeyboardInterrupt


def _silence() -> None:
    """Send everything later written to ``sys.stderr`` (CasADi's messages, threads' progress) to
    the null device; the real stream is kept for :func:`report`."""
    if _state["stderr"] is None:
        _state["stderr"] = sys.stderr
    sys.stderr = open(os.devnull, "w")


@contextlib.contextmanager
def handling():
    """Install the SIGINT and SIGTERM handlers for the duration of a command (main thread only).

    On exit the previous handlers and ``sys.stderr`` are restored and the record is cleared, so
    that a caller running several commands in one process starts each afresh.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, _handler) for sig in SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if _state["stderr"] is not None:
            sys.stderr.close()
            sys.stderr = _state["stderr"]
        _state.update(received=None, deferred=0, stderr=None)


def received() -> int | None:
    """The signal that asked the command to stop, or None."""
    return _state["received"]


def requested() -> bool:
    """Whether a stop was asked for (any thread may ask; IPOPT's iteration callback does)."""
    return _state["received"] is not None


def check() -> None:
    """Raise ``KeyboardInterrupt`` when a stop was asked for (after a CasADi call swallowed it)."""
    if _state["received"] is not None and not _state["deferred"]:
        raise KeyboardInterrupt


@contextlib.contextmanager
def deferred():
    """A block a signal must not cut short (removing a staging folder, the final rename): the
    signal is recorded and raised as ``KeyboardInterrupt`` when the block ends."""
    with _lock:
        _state["deferred"] += 1
    try:
        yield
    finally:
        with _lock:
            _state["deferred"] -= 1
    check()


def exit_status(signum: int | None) -> int:
    """The shell's status of a command stopped by ``signum``: 128 + its number (SIGINT 130,
    SIGTERM 143); a ``KeyboardInterrupt`` without a recorded signal counts as SIGINT."""
    return 128 + int(signum if signum is not None else signal.SIGINT)


def report(message: str) -> None:
    """Write one line on the real stderr (the one in use before the signal silenced it)."""
    stream = _state["stderr"] or sys.stderr
    print(message, file=stream, flush=True)
