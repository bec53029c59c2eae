"""Bundles: every record of a study in one compact gzipped JSON-lines file."""

from __future__ import annotations

import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hybridcv.io import MAX_INPUT_BYTES, atomic_output, read_input_bytes
from hybridcv.records.ids import record_run_id
from hybridcv.records.schema import RecordError, upgrade

BUNDLE_SUFFIX = ".jsonl.gz"
BUNDLE_FORMAT = "hybridcv-records"


def is_bundle(path: str | os.PathLike) -> bool:
    """True for a records bundle file (``*.jsonl.gz``)."""
    return str(path).endswith(BUNDLE_SUFFIX)


def _compact(obj: Any) -> Any:
    """Floats to 9 significant digits (every float32 value round-trips exactly; float64 values
    such as wall times keep 9 digits), recursively."""
    if isinstance(obj, float):
        return float(f"{obj:.9g}") if np.isfinite(obj) else obj
    if isinstance(obj, Mapping):
        return {k: _compact(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_compact(v) for v in obj]
    return obj


def write_bundle(path: str | os.PathLike, records: list[Mapping[str, Any]],
                 header: Mapping[str, Any] | None = None) -> Path:
    """Write ``records`` as one gzip-compressed JSON-lines file (``*.jsonl.gz``), atomically:
    a header line ``{"format": "hybridcv-records", "bundle_version": 1, "n_records": N, ...}``
    (``header`` adds provenance: the study manifest, the command, the machine, the date), then
    one record per line, sorted by run id, floats to 9 significant digits. ``hybridcv report``,
    ``noise`` and ``export`` read it like a study folder."""
    import gzip

    path = Path(path)
    if not is_bundle(path):
        raise ValueError(f"a records bundle is named *{BUNDLE_SUFFIX}, got {str(path)!r}")
    head = {"format": BUNDLE_FORMAT, "bundle_version": 1, "n_records": len(records),
            **dict(header or {})}
    with atomic_output(path) as tmp, gzip.open(tmp, "wt", encoding="utf-8",
                                               compresslevel=9) as f:
        f.write(json.dumps(head, sort_keys=True) + "\n")
        for rec in sorted(records, key=lambda r: str(r.get("run_id", ""))):
            f.write(json.dumps(_compact(dict(rec)), sort_keys=True, allow_nan=False) + "\n")
    return path


def read_bundle(path: str | os.PathLike) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(header, records)`` of a bundle; ``ValueError`` naming the file and line when a line is
    not a record (records are upgraded as when read from a folder)."""
    import gzip

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such records bundle: {str(path)!r}")
    packed = read_input_bytes(path)  # a regular file only, of a bounded size
    try:
        with gzip.GzipFile(fileobj=io.BytesIO(packed)) as f:
            text = f.read(MAX_INPUT_BYTES + 1)
    except (OSError, EOFError) as exc:
        raise ValueError(f"{str(path)!r} is not a readable gzip file: {exc}") from None
    if len(text) > MAX_INPUT_BYTES:
        raise ValueError(f"{str(path)!r} decompresses to over {MAX_INPUT_BYTES} bytes, the "
                         "limit of an input file")
    try:
        lines = text.decode("utf-8").splitlines()
    except UnicodeDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not UTF-8 text once decompressed ({exc.reason} at "
                         f"byte {exc.start})") from None
    if not lines:
        raise ValueError(f"{str(path)!r} is empty")
    try:
        head = json.loads(lines[0])
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} line 1 is not valid JSON: {exc}") from None
    if not isinstance(head, dict) or head.get("format") != BUNDLE_FORMAT:
        raise ValueError(f"{str(path)!r} is not a hybridcv records bundle (no header line)")
    if head.get("n_records", len(lines) - 1) != len(lines) - 1:
        raise ValueError(f"{str(path)!r}: the header says {head['n_records']} records, the file "
                         f"holds {len(lines) - 1} (truncated?)")
    records = []
    seen: dict[str, int] = {}
    for i, line in enumerate(lines[1:], start=2):
        where = f"{path}:{i}"
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise RecordError(where, f"damaged record: not valid JSON ({exc})") from None
        rec = upgrade(rec, where=where)
        rid = rec.get("run_id")
        if rid is not None and all(k in rec for k in ("train_config", "seed")):
            implied = record_run_id(rec)
            if implied != rid:
                raise RecordError(where, f"damaged record: it says run {rid}, its contents are "
                                         f"run {implied}")
        if rid is not None:
            if rid in seen:
                raise RecordError(where, f"damaged bundle: run {rid} is in it twice (lines "
                                         f"{seen[rid]} and {i})")
            seen[rid] = i
        records.append(rec)
    return head, records


