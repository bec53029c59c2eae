"""The error types of hybridcv that are not Python's own (light to import: the CLI catches them)."""

from __future__ import annotations


class MissingDependencyError(RuntimeError):
    """An optional dependency (Dask, dask-jobqueue, pyarrow) is not installed; the message says
    which extra installs it."""
