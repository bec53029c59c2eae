"""Files and folders: atomic JSON writes, checked reads, writable output folders, and the
hybridcv cache directory (``$HYBRIDCV_CACHE_DIR``, default ``~/.cache/hybridcv``).

Everything hybridcv writes to disk goes through here. A JSON file is written to a temporary file
in its folder and renamed into place, so a killed process never leaves a half-written file. A
reader names the file it could not read. Writes to the cache directory are logged (logger
``hybridcv``, level INFO; the CLI shows them on stderr), so nothing lands in a user's home
silently.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

CACHE_ENV = "HYBRIDCV_CACHE_DIR"
log = logging.getLogger("hybridcv")


def cache_dir() -> Path:
    """``$HYBRIDCV_CACHE_DIR``, or ``~/.cache/hybridcv`` when it is unset or empty."""
    return Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "hybridcv")


def ensure_writable_dir(path: str | os.PathLike) -> Path:
    """Create ``path`` (and parents) and check it is writable; ``OSError`` naming it if not."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"cannot create output folder {str(p)!r}: {exc.strerror or exc}") from exc
    if not p.is_dir() or not os.access(p, os.W_OK):
        raise OSError(f"output folder {str(p)!r} is not a writable directory")
    return p


def write_json_atomic(path: str | os.PathLike, obj: Any, indent: int | None = None) -> Path:
    """Write ``obj`` as JSON to ``path`` via a temporary file and ``os.replace`` (atomic on
    POSIX); creates the folder. Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f, indent=indent, sort_keys=indent is not None)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read_json(path: str | os.PathLike) -> Any:
    """Parse a JSON file; ``ValueError`` naming the file when it is not valid JSON."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not valid JSON: {exc}") from None


def read_cache_table(name: str) -> dict[str, Any]:
    """The JSON table ``<cache dir>/<name>`` (``{}`` when absent or unreadable)."""
    path = cache_dir() / name
    try:
        table = read_json(path)
    except (OSError, ValueError):
        return {}
    return table if isinstance(table, dict) else {}


def write_cache_entry(name: str, key: str, value: Any) -> Path | None:
    """Add ``key: value`` to the cache table ``<cache dir>/<name>`` (atomically) and log it.

    An unwritable cache only costs a recomputation later: the failure is logged as a warning and
    ``None`` returned."""
    path = cache_dir() / name
    table = read_cache_table(name)
    table[key] = value
    try:
        write_json_atomic(path, table, indent=1)
    except OSError as exc:
        log.warning("could not write the cache %s (%s); set %s to a writable folder",
                    path, exc.strerror or exc, CACHE_ENV)
        return None
    log.info("cached %s = %r in %s (set %s to move the cache)", key, value, path, CACHE_ENV)
    return path
