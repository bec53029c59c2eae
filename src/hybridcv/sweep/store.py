"""The results store: one small JSON record per finished run, written atomically.

A run's id is a stable content hash of what determines its result: the network spec, the
training config, the seed and any extra options (loss, shots, noise-aware training). Records live
in ``<study>/runs/<run_id>.json``; a record is written to a temporary file in the same folder and
renamed into place, so a killed process never leaves a half-written record and a finished run is
never lost or duplicated.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

RUNS_DIR = "runs"


def canonical_json(obj: Any) -> str:
    """Deterministic JSON (sorted keys, no spaces; floats via repr) for hashing."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def run_id(spec: Mapping[str, Any], train_config: Mapping[str, Any], seed: int,
           options: Mapping[str, Any] | None = None) -> str:
    """Stable 16-hex-digit id of a run (sha256 of its canonical description)."""
    payload = {"spec": dict(spec), "train_config": dict(train_config), "seed": int(seed)}
    if options:
        payload["options"] = dict(options)
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()[:16]


def record_run_id(record: Mapping[str, Any]) -> str:
    return run_id(record["spec"], record["train_config"], record["seed"],
                  record.get("options"))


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


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON to ``path`` via a temporary file and ``os.replace`` (atomic on POSIX)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_record(study_dir: str | os.PathLike, record: dict[str, Any]) -> Path:
    """Store one finished run's record under its run id; returns the file path."""
    rid = record.get("run_id") or record_run_id(record)
    record["run_id"] = rid
    path = Path(study_dir) / RUNS_DIR / f"{rid}.json"
    write_json_atomic(path, record)
    return path


def has_record(study_dir: str | os.PathLike, rid: str) -> bool:
    return (Path(study_dir) / RUNS_DIR / f"{rid}.json").exists()


def iter_records(study_dir: str | os.PathLike) -> Iterator[dict[str, Any]]:
    """Every finished record of a study folder (or of a single run folder), sorted by run id."""
    base = Path(study_dir)
    folder = base / RUNS_DIR if (base / RUNS_DIR).is_dir() else base
    for p in sorted(folder.glob("*.json")):
        if p.name.startswith(".tmp-"):
            continue
        with open(p) as f:
            rec = json.load(f)
        if isinstance(rec, dict) and "metrics" in rec and "spec" in rec:
            yield rec


def load_records(study_dir: str | os.PathLike) -> list[dict[str, Any]]:
    """All records of a folder; ``FileNotFoundError``/``ValueError`` naming it if there are none."""
    base = Path(study_dir)
    if not base.exists():
        raise FileNotFoundError(f"no such folder: {str(base)!r}")
    records = list(iter_records(base))
    if not records:
        raise ValueError(f"{str(base)!r} holds no trained run records ({RUNS_DIR}/*.json)")
    return records
