"""What the commands (launchers/) share: their argument parser (:class:`CommandParser`), the
parser of a command over an experiment's stored runs, the ``--methods`` and ``--jobs`` arguments
with their checks, and how a refused input ends a command (one ``error:`` line on stderr, exit
status 2)."""
from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path
from typing import Callable, NoReturn

from foundation.errors import ConfigError, HiqarlError
from foundation.paths import RUNS_DIR
from hiqarl.methods import METHODS


class CommandParser(argparse.ArgumentParser):
    """The argument parser of every command (``description``: its docstring, shown as written
    by ``--help``). Bad arguments (an unknown option, a value of the wrong type or outside its
    choices, an option without its value, a required option missing) end the command with one
    ``error:`` line on stderr and exit status 2, as every other refused input does, instead of
    argparse's usage block: the line names the argument and what it takes (its help), and for an
    unknown option the command's options."""

    def __init__(self, description: str | None = None, **kwargs) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(description=description, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {message}{self._allowed(message)}\n")

    def _allowed(self, message: str) -> str:
        """What the arguments an argparse ``message`` names take (their help), or the command's
        options for an unknown one."""
        if message.startswith("unrecognized arguments:"):
            options = [a.option_strings[-1] for a in self._actions
                       if a.option_strings and a.help is not argparse.SUPPRESS]
            positional = [(a.metavar or a.dest) + (f" ({a.help})" if a.help else "")
                          for a in self._actions if not a.option_strings]
            return (f"; the options of {self.prog} are {', '.join(options)}"
                    + (f", and {', '.join(positional)}" if positional else "")
                    + f"; {self.prog} --help describes them")
        if message.startswith("the following arguments are required: "):
            names = message.split(": ", 1)[1].split(", ")
        elif message.startswith("argument "):
            names = [message.removeprefix("argument ").split(": ", 1)[0]]
        else:
            return ""
        helps = [self._described(a) for name in names for a in self._actions
                 if a.help and name in ("/".join(a.option_strings), a.metavar, a.dest)]
        helps = [h for h in helps if h.split(": ", 1)[1] not in message]
        return f" ({'; '.join(helps)})" if helps else ""

    def _described(self, action: argparse.Action) -> str:
        """``NAME: its help`` (the name alone without help)."""
        name = "/".join(action.option_strings) or action.metavar or action.dest
        return f"{name}: {self._get_formatter()._expand_help(action)}" if action.help else name


def experiment_parser(description: str | None, methods: bool = True) -> argparse.ArgumentParser:
    """A command's parser (``description``: its docstring) with ``--experiment`` (default
    quick), ``--runs-dir`` and, with ``methods``, :func:`add_methods`."""
    parser = CommandParser(description)
    parser.add_argument("--experiment", default="quick")
    parser.add_argument("--runs-dir", type=Path, default=RUNS_DIR)
    if methods:
        add_methods(parser)
    return parser


def experiment_arguments(description: str | None, argv: list[str] | None
                         ) -> tuple[Path, str, Path]:
    """The table and plot commands' line: the experiment's folder, its name and the output
    folder (``--output-dir``; default the experiment's folder itself, where its tables and
    figures sit beside its run folders)."""
    parser = experiment_parser(description, methods=False)
    parser.add_argument("--output-dir", type=Path, default=None)
    args = parser.parse_args(argv)
    group = args.runs_dir / args.experiment
    return group, args.experiment, args.output_dir or group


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


def train_in_folder(trainer, folder: Path, quiet: bool, command: list[str]):
    """``trainer.train``'s summary; where the run folder cannot be written (a read-only or full
    disk, a folder that vanished) one ``error: ...`` line and ``None``, the launcher's exit 2."""
    try:
        return trainer.train(quiet=quiet, command=command)
    except HiqarlError:
        raise
    except OSError as err:
        print(f"error: cannot write the run folder {folder}: {err}", file=sys.stderr)
        return None
