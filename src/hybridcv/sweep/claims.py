"""Per-task claims: several writers on one study folder share its tasks instead of training each
one twice.

Before a worker trains a task it creates ``<study>/claims/<task_id>.json`` (its PID, host, the
process's start time and the time) with an atomic ``link``: exactly one writer gets it. Another
writer that finds a live claim skips the task (and says so: the task is *left to* the holder);
while it trains, the holder refreshes its claim (the file's mtime, every :data:`REFRESH_S`
seconds, from a thread) and removes it when the task is done or fails (:func:`held`).

A claim is **stale**, and is broken by the next writer, when its holder cannot be running. On
the same host the process itself is asked: the claim is stale when its PID is gone, or is now
another process's (a PID reused after a restart: the start time, Linux's ``/proc/<pid>/stat``
field 22 with the boot id, differs), and live however long ago it was refreshed (a writer paused
with SIGSTOP, or swapped out, is not taken over while it exists). On another host, and for the
claims of writers that recorded no start time, a claim not refreshed for :data:`STALE_AFTER_S`
seconds is stale (a killed SLURM job). So a ``kill -9`` never blocks a study for long, and two
``sweep run`` (or ``--shard i/N``) processes on one folder train every run exactly once. (A Dask
task retried on another host right after its worker was lost may find the dead worker's claim
still fresh: it is left, and the next run of the command, :data:`STALE_AFTER_S` later, trains
it.)
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hybridcv.io import read_input_text

CLAIMS_DIR = "claims"
#: a claim not refreshed for this long is stale whatever its host
STALE_AFTER_S = 300.0
#: how often a holder's thread refreshes its claim
REFRESH_S = 20.0


def claim_path(study_dir: str | os.PathLike, task_id: str) -> Path:
    return Path(study_dir) / CLAIMS_DIR / f"{task_id}.json"


def start_time(pid: int) -> str | None:
    """``"<boot id>:<start>"`` of a live process: the boot id of this machine and the process's
    start in clock ticks after boot (``/proc/<pid>/stat``, field 22), which together name one
    process for good (a PID is reused, the pair is not); ``None`` where ``/proc`` is absent or
    the process is gone."""
    try:
        stat = Path(f"/proc/{int(pid)}/stat").read_text()
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
        return f"{boot}:{stat.rsplit(')', 1)[1].split()[19]}"
    except (OSError, IndexError, ValueError, OverflowError):
        return None


def _me() -> dict[str, Any]:
    me: dict[str, Any] = {"pid": os.getpid(), "host": socket.gethostname()}
    start = start_time(os.getpid())
    if start is not None:
        me["start"] = start
    return me


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    except (OSError, ValueError, OverflowError):
        return False
    return True


def describe(info: dict[str, Any]) -> str:
    """``"pid 123 on host h"``."""
    return f"pid {info.get('pid', '?')} on host {info.get('host', '?')}"


def _read(path: Path) -> dict[str, Any] | None:
    try:
        info = json.loads(read_input_text(path, limit=1 << 16))
        info["mtime"] = path.stat().st_mtime
        return info if isinstance(info, dict) else {}
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}  # half-written by a dead writer, or foreign: judged by its age


def is_stale(info: dict[str, Any], now: float | None = None) -> bool:
    """True when the holder of a claim cannot be working on it any more."""
    now = time.time() if now is None else now
    if info.get("host") == socket.gethostname():
        pid = info.get("pid")
        if not (isinstance(pid, int) and _pid_alive(pid)):
            return True
        start = info.get("start")
        now_start = start_time(pid) if isinstance(start, str) else None
        if now_start is not None:
            return now_start != start  # the same process: live however long it pauses
    try:
        return now - float(info.get("mtime", 0.0)) > STALE_AFTER_S
    except (TypeError, ValueError):
        return True


def holder(study_dir: str | os.PathLike, task_id: str) -> dict[str, Any] | None:
    """The live claim on a task by *another* writer (``{"pid", "host", "time", ...}``), or
    ``None`` (no claim, a stale one, or this process's own)."""
    info = _read(claim_path(study_dir, task_id))
    if info is None or is_stale(info):
        return None
    if info.get("pid") == os.getpid() and info.get("host") == _me()["host"]:
        return None
    return info


def acquire(study_dir: str | os.PathLike, task_id: str) -> tuple[bool, dict[str, Any] | None]:
    """Claim a task: ``(True, None)`` when this process holds it now, ``(False, holder)`` when
    another live writer does. A stale claim is moved aside and taken over."""
    path = claim_path(study_dir, task_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    mine = {**_me(), "time": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    tmp = path.with_name(f".tmp-{task_id}-{os.getpid()}-{time.monotonic_ns()}")
    tmp.write_text(json.dumps(mine), encoding="utf-8")
    try:
        for _ in range(3):
            try:
                os.link(tmp, path)  # atomic: fails if the claim exists
                return True, None
            except FileExistsError:
                pass
            info = _read(path)
            if info is None:
                continue  # released meanwhile: try again
            if info.get("pid") == os.getpid() and info.get("host") == mine["host"]:
                return True, None
            if not is_stale(info):
                return False, info
            # break the stale claim: move it aside, then check it was the one judged stale
            aside = path.with_name(f".stale-{task_id}-{os.getpid()}-{time.monotonic_ns()}")
            try:
                os.replace(path, aside)
            except FileNotFoundError:
                continue
            moved = _read(aside) or {}
            if moved.get("pid") != info.get("pid") or moved.get("host") != info.get("host"):
                try:  # another writer's fresh claim: give it back
                    os.link(aside, path)
                except FileExistsError:
                    pass
            aside.unlink(missing_ok=True)
        info = _read(path) or {}
        return False, info
    finally:
        tmp.unlink(missing_ok=True)


def refresh(study_dir: str | os.PathLike, task_id: str) -> None:
    """Mark this process's claim as alive (its mtime); cosmetic errors are ignored."""
    try:
        os.utime(claim_path(study_dir, task_id))
    except OSError:
        pass


def release(study_dir: str | os.PathLike, task_id: str) -> None:
    """Remove this process's claim on a task (never another writer's)."""
    path = claim_path(study_dir, task_id)
    info = _read(path)
    if info is not None and info.get("pid") == os.getpid() and info.get("host") == _me()["host"]:
        path.unlink(missing_ok=True)
        try:
            path.parent.rmdir()  # only when no other claim is left
        except OSError:
            pass


@contextlib.contextmanager
def held(study_dir: str | os.PathLike, task_id: str
         ) -> Iterator[tuple[bool, dict[str, Any] | None]]:
    """``with held(dir, task) as (mine, holder):`` claim the task for the block (refreshed by a
    daemon thread, released at the end); ``mine`` False (and nothing held) when another live
    writer holds it."""
    mine, info = acquire(study_dir, task_id)
    if not mine:
        yield False, info
        return
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(REFRESH_S):
            refresh(study_dir, task_id)

    thread = threading.Thread(target=beat, name=f"hybridcv-claim-{task_id}", daemon=True)
    thread.start()
    try:
        yield True, None
    finally:
        stop.set()
        thread.join(timeout=1.0)
        release(study_dir, task_id)
