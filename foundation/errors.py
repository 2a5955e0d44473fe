"""The package's own errors: each names the file or value at fault and what is allowed.

Launchers catch :class:`HiqarlError` and print its message as one line.
"""
from __future__ import annotations


class HiqarlError(Exception):
    """Base of every error hiqarl raises on bad input or damaged files."""


class ConfigError(HiqarlError, ValueError):
    """A configuration key or value that is not allowed."""


class CheckpointError(HiqarlError, RuntimeError):
    """A checkpoint or saved agent that is missing, corrupt or belongs to another run."""


class StoredRunsError(HiqarlError, ValueError):
    """A results folder that cannot be read as one experiment."""


class RunLockedError(HiqarlError, RuntimeError):
    """A run folder another process is writing."""


class DivergenceError(HiqarlError, RuntimeError):
    """A training whose losses, parameters or observations stopped being finite numbers."""


class RepositoryNotFound(HiqarlError, FileNotFoundError):
    """The shipped artefacts or results a command reads live in a clone of the repository, and
    none was found."""
