"""What the commands (launchers/) share: the parser of a command over an experiment's stored
runs, the ``--methods`` and ``--jobs`` arguments with their checks, and how a refused input ends
a command (one ``error:`` line on stderr, exit status 2)."""
from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path
from typing import Callable

from foundation.errors import ConfigError, HiqarlError
from foundation.paths import RUNS_DIR
from hiqarl.methods import METHODS


def experiment_parser(description: str | None, methods: bool = True) -> argparse.ArgumentParser:
    """A command's parser (``description``: its docstring) with ``--experiment`` (default
    quick), ``--runs-dir`` and, with ``methods``, :func:`add_methods`."""
    parser = argparse.ArgumentParser(description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--experiment", default="quick")
    parser.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    if methods:
        add_methods(parser)
    return parser


def add_methods(parser: argparse.ArgumentParser) -> None:
    """``--methods``: every method by default; checked by :func:`check_methods`."""
    parser.add_argument("--methods", nargs="+", default=list(METHODS),
                        help=f"any of {list(METHODS)} (default: all)")


def add_jobs(parser: argparse.ArgumentParser, default: int = 1,
             text: str = "protagonists handled in parallel processes") -> None:
    """``--jobs``: parallel worker processes; checked by :func:`check_jobs`."""
    parser.add_argument("--jobs", type=int, default=default, help=text)


def check_methods(methods: list[str]) -> None:
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        raise ConfigError(f"unknown method(s) {unknown}; allowed: {list(METHODS)}")


def check_jobs(jobs: int) -> None:
    if jobs < 1:
        raise ConfigError(f"--jobs {jobs} must be >= 1")


def reports_refusals(main: Callable[..., int | None]) -> Callable[..., int]:
    """``main`` returning 2 after one ``error: ...`` line where the package refuses its input
    or stored state (:class:`foundation.errors.HiqarlError`), instead of a traceback."""
    @functools.wraps(main)
    def wrapped(*args, **kwargs) -> int:
        try:
            return int(main(*args, **kwargs) or 0)
        except HiqarlError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
    return wrapped
