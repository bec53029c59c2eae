"""The record store: ``<folder>/runs/<run_id>.json``, written atomically, read and
validated, damaged files named and moved aside."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hybridcv.io import read_input_bytes, read_json, write_json_atomic
from hybridcv.records.bundle import BUNDLE_SUFFIX, is_bundle, read_bundle
from hybridcv.records.ids import check_run_id, record_run_id
from hybridcv.records.schema import RecordError, record_status, upgrade

RUNS_DIR = "runs"


def record_path(folder: str | os.PathLike, rid: str) -> Path:
    """``<folder>/runs/<rid>.json``; ``ValueError`` for anything but a run id
    (:func:`check_run_id`), so no run id can name a file outside ``<folder>/runs/``."""
    return Path(folder) / RUNS_DIR / f"{check_run_id(rid)}.json"


def has_record(folder: str | os.PathLike, rid: str) -> bool:
    """True when ``<folder>/runs/<rid>.json`` exists (readable or not: see
    :func:`record_state`)."""
    return record_path(folder, rid).exists()


#: where :func:`move_aside` keeps damaged records (``<folder>/damaged/``)
DAMAGED_DIR = "damaged"


def record_state(folder: str | os.PathLike, rid: str) -> str:
    """What ``<folder>/runs/<rid>.json`` holds: ``"missing"``, ``"ok"``, ``"diverged"``,
    ``"damaged"`` (not a valid record of that run: retrain it) or ``"unreadable"`` (a
    record_version this build does not read, or a file it may not open: leave it)."""
    path = record_path(folder, rid)
    if not path.exists():
        return "missing"
    try:
        return record_status(read_record(path, run_id=rid))
    except RecordError as exc:
        return "damaged" if exc.kind == "damaged" else "unreadable"


def move_aside(folder: str | os.PathLike, rid: str) -> Path | None:
    """Move a damaged ``runs/<rid>.json`` to ``<folder>/damaged/<rid>.<time>.json`` (kept, never
    deleted) so the run can be trained again; returns the new path (``None`` if it was gone)."""
    import time

    src = record_path(folder, rid)
    dest_dir = Path(folder) / DAMAGED_DIR
    dest_dir.mkdir(parents=True, exist_ok=True)
    dest = dest_dir / f"{rid}.{time.strftime('%Y%m%dT%H%M%S')}.{os.getpid()}.json"
    try:
        os.replace(src, dest)
    except FileNotFoundError:
        return None
    return dest


def write_record(folder: str | os.PathLike, record: dict[str, Any]) -> Path:
    """Store one finished run's record under its run id, atomically; returns the file path.
    ``ValueError`` for a record whose ``run_id`` is not a run id or not the one its contents
    hash to (a record from a bundle or another machine never names its own path)."""
    hashed = all(k in record for k in ("spec", "train_config", "seed"))
    implied = record_run_id(record) if hashed else None
    rid = implied if record.get("run_id") is None else record["run_id"]
    if rid is None:
        raise RecordError(str(folder), "damaged record: no run_id and no train_config to hash")
    path = record_path(folder, rid)
    if implied is not None and rid != implied:
        raise RecordError(str(path), f"damaged record: its contents are run {implied}, not "
                                     f"{rid}")
    record["run_id"] = rid
    upgrade(record, where=str(path))  # never write a record a reader would refuse
    return write_json_atomic(path, record)


def read_record(path: str | os.PathLike, run_id: str | None = None) -> dict[str, Any]:
    """One record file, validated and upgraded to the current schema; :class:`RecordError`
    naming the file. ``run_id``: the id the file must hold (its name in a ``runs/`` folder):
    a record whose contents hash to another id is damaged."""
    path = Path(path)
    try:
        raw = json.loads(read_input_bytes(path).decode("utf-8"))
    except json.JSONDecodeError as exc:
        raise RecordError(str(path), f"damaged record: not valid JSON ({exc})") from None
    except UnicodeDecodeError as exc:
        raise RecordError(str(path), f"damaged record: not valid JSON (not UTF-8 text at byte "
                                     f"{exc.start})") from None
    except OSError as exc:
        raise RecordError(str(path), f"cannot read: {exc.strerror or exc}",
                          kind="unreadable") from None
    except ValueError as exc:  # a FIFO, a device, a file over the size limit: left alone
        raise RecordError(str(path), f"cannot read: {exc}", kind="unreadable") from None
    rec = upgrade(raw, where=str(path))
    if run_id is not None:
        stored = rec.get("run_id", run_id)
        if stored != run_id:
            raise RecordError(str(path), f"damaged record: it says run {stored}, not {run_id}")
        if all(k in rec for k in ("spec", "train_config", "seed")):  # what the id hashes
            try:
                implied = record_run_id(rec)
            except (KeyError, TypeError, ValueError) as exc:
                raise RecordError(str(path), f"damaged record: no run id ({exc})") from None
            if implied != run_id:
                raise RecordError(str(path), f"damaged record: its contents are run {implied}, "
                                             f"not {run_id}")
    return rec


def _record_files(folder: Path) -> tuple[list[Path], bool]:
    """The JSON files of a folder's records and whether they are a ``runs/`` folder (where every
    file must be a record named by its run id)."""
    runs = folder / RUNS_DIR
    base = runs if runs.is_dir() else folder
    files = [p for p in sorted(base.glob("*.json")) if not p.name.startswith(".tmp-")]
    return files, base == runs or folder.name == RUNS_DIR


def iter_records(folder: str | os.PathLike) -> Iterator[dict[str, Any]]:
    """Every record of a study or run folder (``<folder>/runs/*.json``, else ``<folder>/*.json``),
    sorted by file name, validated and upgraded; :class:`RecordError` naming the first file that
    is damaged or of a newer version. In a folder of loose JSON files (no ``runs/``), files
    that are not records (a manifest) are skipped. A records bundle (``*.jsonl.gz``,
    :func:`write_bundle`) gives its records."""
    if is_bundle(folder):
        yield from read_bundle(folder)[1]
        return
    files, is_runs = _record_files(Path(folder))
    for p in files:
        if not is_runs:
            try:
                raw = read_json(p)
            except ValueError:
                raw = None
            if isinstance(raw, dict) and "metrics" not in raw and "spec" not in raw:
                continue  # a manifest, a summary: not a record
        try:
            rec = read_record(p, run_id=p.stem if is_runs else None)
        except RecordError as exc:
            raise RecordError(exc.where, exc.reason + heal_hint(folder, exc), exc.kind) from None
        yield rec


def load_records(folder: str | os.PathLike) -> list[dict[str, Any]]:
    """All records of a folder or a bundle; ``FileNotFoundError``/``ValueError`` naming it if
    there are none, :class:`RecordError` naming a damaged file (the message says how to heal
    it)."""
    base = Path(folder)
    if not base.exists():
        raise FileNotFoundError(f"no such folder: {str(base)!r}")
    if not base.is_dir() and not is_bundle(base):
        raise NotADirectoryError(f"{str(base)!r} is not a folder or a records bundle "
                                 f"(*{BUNDLE_SUFFIX})")
    records = list(iter_records(base))
    if not records:
        raise ValueError(f"{str(base)!r} holds no trained run records ({RUNS_DIR}/*.json)")
    return records


def heal_hint(folder: str | os.PathLike, exc: RecordError) -> str:
    """How to heal a damaged record of ``folder`` (empty for a newer version)."""
    if exc.kind != "damaged" or is_bundle(folder):
        return ""
    if (Path(folder) / "study.json").is_file():
        return (f"; 'hybridcv sweep run {folder}' moves it aside and trains the run again (or "
                "remove the file)")
    return "; remove or replace the file"


def records_or_file(source: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a folder or bundle (:func:`load_records`) or the one record of a ``.json``
    file."""
    path = Path(source)
    return [read_record(path)] if path.is_file() and not is_bundle(path) else load_records(path)


