"""``python -m busopt_studies.paper --out DIR [--fast]``: the paper study without the busopt CLI."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .study import run_paper_study


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m busopt_studies.paper", description=__doc__)
    parser.add_argument("--out", required=True, type=Path, help="output folder (created; must be empty if it exists)")
    parser.add_argument("--fast", action="store_true", help="coarse grids: the same pipeline in seconds")
    args = parser.parse_args(argv)
    if args.out.exists() and any(args.out.iterdir()):
        print(f"busopt_studies.paper: error: {args.out} exists and is not empty", file=sys.stderr)
        return 2
    run_paper_study(args.out, fast=args.fast, progress=lambda m: print(m, file=sys.stderr, flush=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
