"""What every command shares: progress and warning lines on stderr, the config, the output folder."""

from __future__ import annotations

import sys

from ..bus import ParameterError
from ..config import load_config
from ..outputs import default_output_path, output_folder

__all__ = ["progress", "print_warnings", "load", "load_one_road", "write_outputs"]


def progress(message: str) -> None:
    """One progress line on stderr (the API's ``progress`` callback)."""
    print(message, file=sys.stderr, flush=True)


def print_warnings(warnings) -> None:
    """One stderr line per range warning (JSON-ready dicts), each distinct message once.

    The road's warnings hold at every speed and come with every run; printing them once is enough.
    """
    for message in dict.fromkeys(w["message"] for w in warnings):
        print(f"busopt: warning: {message}", file=sys.stderr, flush=True)


def load(args, defaults=None):
    """The command's config: its file (if any) with the command's ``defaults`` for the sections it
    lacks (:func:`busopt.config.load_config`) and the ``--set`` overrides merged in."""
    return load_config(args.config, overrides=args.overrides, defaults=defaults)


def load_one_road(args, command: str, defaults=None):
    """The config of a command that runs on a single road."""
    cfg = load(args, defaults)
    if len(cfg.routes) > 1:
        raise ParameterError(f"{command} takes one road: use [road], not [[roads]]")
    return cfg


def write_outputs(args, command: str, compute, write):
    """``compute()`` a result and ``write(result, folder)`` it into the output folder (all of it, or
    nothing); returns the folder and the result."""
    out = args.out or default_output_path(command)
    with output_folder(out) as staging:
        result = compute()
        write(result, staging)
    progress(f"wrote {out}")
    return out, result
