"""The error types of hybridcv that are not Python's own (light to import: the CLI catches them)."""

from __future__ import annotations


class MissingDependencyError(RuntimeError):
    """An optional dependency (Dask, dask-jobqueue, pyarrow) is not installed; the message says
    which extra installs it."""


class NonFiniteError(ValueError):
    """A computation on finite inputs produced NaN or inf (an overflow): the message names the
    step (the op of a circuit) where it first happened. A ``ValueError``: the CLI prints one line
    and exits 2."""
