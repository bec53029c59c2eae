"""Files and folders: atomic JSON writes, checked reads, writable output folders, the
hybridcv cache directory (``$HYBRIDCV_CACHE_DIR``, default ``~/.cache/hybridcv``), and the
memory this machine has available.

Everything hybridcv writes to disk goes through here. Every file (JSON, CSV, Parquet, npz,
PNG/SVG, HTML, Markdown, records bundles) is written by :func:`atomic_output`: to a unique
temporary file in its folder, fsynced, given the permissions the umask asks for, then renamed
into place, so a killed process or a full disk never leaves a half-written file nor truncates
the one it replaces; the temporary files a killed write leaves are removed by the next run
(:func:`remove_stale_temps`). JSON
is strict: a non-finite number (NaN, inf) is never written (``allow_nan=False``; a value that
may be undefined is written as ``null``, :func:`json_safe`). A reader names the file it could
not read. Writes to the cache directory are logged (logger ``hybridcv``, level INFO; the CLI
shows them on stderr), so nothing lands in a user's home silently.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

CACHE_ENV = "HYBRIDCV_CACHE_DIR"
#: caps the memory hybridcv may plan for, in bytes or with a unit (``8G``, ``512M``); ``off``
#: turns the size guard off (:mod:`hybridcv.fock.memory`); anything else (``0`` included) is an
#: error naming the value
MEMORY_ENV = "HYBRIDCV_MEMORY_LIMIT"
log = logging.getLogger("hybridcv")


def env_int(name: str, default: int) -> int:
    """The integer ``>= 0`` in ``$name`` (``default`` when unset or empty); ``ValueError`` naming
    the variable and its value otherwise. The one reader of hybridcv's integer settings
    (``HYBRIDCV_NATIVE_THREADS``, ``HYBRIDCV_NATIVE_TAPE_MB``)."""
    raw = os.environ.get(name, "").strip()
    if not raw:
        return default
    try:
        value = int(raw)
    except ValueError:
        raise ValueError(f"${name} must be an integer, got {raw[:40]!r}") from None
    if value < 0:
        raise ValueError(f"${name} must be >= 0, got {value}")
    return value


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


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, inf; numpy scalars included) replaced by
    ``None``, so it can be written as strict JSON; containers are copied, numpy scalars become
    Python numbers."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "item") and getattr(obj, "ndim", None) == 0:  # numpy / JAX scalars
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps_json(obj: Any, indent: int | None = None, sort_keys: bool = False,
               what: str = "the output") -> str:
    """Strict JSON text of ``obj``: ``ValueError`` naming ``what`` if it holds NaN or inf."""
    try:
        return json.dumps(obj, indent=indent, sort_keys=sort_keys, allow_nan=False)
    except ValueError as exc:
        raise ValueError(f"refusing to write a non-finite number (NaN or inf) into {what}: "
                         f"{exc}") from None


#: the prefix of every temporary file :func:`atomic_output` writes
TEMP_PREFIX = ".tmp-"
#: a temporary file older than this is a killed write's, removed by :func:`remove_stale_temps`
STALE_TEMP_S = 3600.0
_UMASK: int | None = None


def _umask() -> int:
    """The process umask (read once: ``os.umask`` can only be read by setting it)."""
    global _UMASK
    if _UMASK is None:
        _UMASK = os.umask(0o022)
        os.umask(_UMASK)
    return _UMASK


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """``with atomic_output(path) as tmp:`` write the file ``tmp`` (any writer: a file name ends
    like ``path``'s, so ``np.savez``, ``savefig`` and pandas see the same suffix); on a clean
    exit it is fsynced, given mode ``0o666 & ~umask`` (so a shared folder's group can read it)
    and renamed onto ``path`` (atomic on POSIX); on an error it is removed and ``path`` is left
    as it was. Creates the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=TEMP_PREFIX, suffix=f"-{path.name}")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (:func:`atomic_output`); returns the path."""
    path = Path(path)
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def remove_stale_temps(folder: str | os.PathLike, older_than_s: float = STALE_TEMP_S) -> int:
    """Remove the temporary files (``.tmp-*``) that killed writes left in ``folder``, those not
    touched for ``older_than_s`` seconds (a live write's are seconds old); returns how many."""
    now, n = time.time(), 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for e in entries:
        try:
            if (e.name.startswith(TEMP_PREFIX) and e.is_file(follow_symlinks=False)
                    and now - e.stat(follow_symlinks=False).st_mtime > older_than_s):
                os.unlink(e.path)
                n += 1
        except OSError:
            pass
    return n


def write_csv_rows(path: str | os.PathLike, rows: list[dict[str, Any]]) -> Path:
    """``rows`` (dicts) as CSV, atomically, the columns in their first-seen order; returns the
    path."""
    import csv

    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    path = Path(path)
    with atomic_output(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    return path


def write_json_atomic(path: str | os.PathLike, obj: Any, indent: int | None = None) -> Path:
    """Write ``obj`` as strict JSON to ``path`` atomically (:func:`atomic_output`); creates the
    folder. Returns the path. A non-finite number is a ``ValueError`` naming the file, and
    nothing is written."""
    path = Path(path)
    text = dumps_json(obj, indent=indent, sort_keys=indent is not None, what=str(path))
    return write_text_atomic(path, text)


#: the largest input file hybridcv reads (a record, a bundle once decompressed, a circuit, a
#: study file, a manifest): far above any it writes, and below what would exhaust the memory
MAX_INPUT_BYTES = 1 << 30


def read_input_bytes(path: str | os.PathLike, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of the input file ``path``. Only a regular file is read (a symlink is
    followed): a FIFO, a device (``/dev/zero``) or a folder is a ``ValueError`` naming it, found
    without blocking (opened non-blocking, then ``fstat``), and so is a file over ``limit``
    bytes. ``OSError`` (missing, unreadable) passes through."""
    import stat

    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a folder"
                    if stat.S_ISDIR(st.st_mode) else "a device or socket")
            raise ValueError(f"{str(path)!r} is {kind}, not a regular file")
        if st.st_size > limit:
            raise ValueError(f"{str(path)!r} is {st.st_size} bytes, over the {limit}-byte "
                             "limit of an input file")
        return f.read(limit + 1)


def read_input_text(path: str | os.PathLike, limit: int = MAX_INPUT_BYTES) -> str:
    """:func:`read_input_bytes` decoded as UTF-8; ``ValueError`` naming the file and the byte
    when it is not UTF-8 text."""
    try:
        return read_input_bytes(path, limit).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not UTF-8 text ({exc.reason} at byte "
                         f"{exc.start})") from None


def read_json(path: str | os.PathLike) -> Any:
    """Parse a JSON file (a regular file only: :func:`read_input_bytes`); ``ValueError``
    naming the file when it is not valid JSON."""
    path = Path(path)
    try:
        return json.loads(read_input_bytes(path).decode("utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not valid JSON: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not valid JSON: not UTF-8 text ({exc.reason} at "
                         f"byte {exc.start})") from None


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


# ---- memory ----------------------------------------------------------------------------------
_UNITS = {"": 1, "B": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40, "P": 2**50}
#: the one value of ``$HYBRIDCV_MEMORY_LIMIT`` that turns the guard off (any case)
MEMORY_OFF = "off"


def parse_bytes(text: str) -> int:
    """``"8G"``, ``"512MB"``, ``"1.5GiB"``, ``"1000000"`` -> bytes (binary units, K to P), at
    least one byte; ``ValueError`` naming the text otherwise: garbage, a negative, zero,
    ``nan`` or ``inf`` (``0`` does not mean "no limit": :data:`MEMORY_OFF` does)."""
    shown = str(text)[:40]
    t = str(text).strip().upper().removesuffix("IB").removesuffix("B")
    unit = t[-1:] if t[-1:] in _UNITS and not t[-1:].isdigit() else ""
    try:
        value = float(t[:-1] if unit else t)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value * _UNITS[unit] >= 1):
        why = ("0 bytes would refuse everything; 'off' turns the guard off"
               if math.isfinite(value) and value == 0 else "expected a size such as 8G, 512M or "
               "a number of bytes (or 'off')")
        raise ValueError(f"${MEMORY_ENV}={shown!r}: {why}")
    return int(value * _UNITS[unit])


def available_memory() -> tuple[int | None, str]:
    """``(bytes, where from)``: the memory a new computation may use on this machine.

    ``$HYBRIDCV_MEMORY_LIMIT`` when set (``off``, in any case: no limit, ``(None, ...)``; a value
    :func:`parse_bytes` refuses -- garbage, negative, zero, ``nan``, ``inf`` -- is a
    ``ValueError`` naming it), else ``MemAvailable`` of ``/proc/meminfo`` (Linux), else
    ``sysconf`` available pages, else ``(None, "unknown")``: where the memory cannot be read,
    nothing is refused for it."""
    env = os.environ.get(MEMORY_ENV, "").strip()
    if env:
        if env.lower() == MEMORY_OFF:
            return None, f"${MEMORY_ENV}=off"
        return parse_bytes(env), f"${MEMORY_ENV}"
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024, "MemAvailable in /proc/meminfo"
    except (OSError, ValueError, IndexError):
        pass
    try:
        return (os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"),
                "available physical pages")
    except (AttributeError, OSError, ValueError):
        return None, "unknown"
