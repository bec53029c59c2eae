"""Run records: the schema and its version, run ids, parameter trees as JSON lists, reading and
writing records, and a record back to its network.

A record is a plain JSON dict, one per trained network (one spec and one seed), written by
:func:`hybridcv.train.run.train_records` and stored as ``<folder>/runs/<run_id>.json``::

    record_version  2 (this module reads 1 and 2)
    run_id          16 hex digits: sha256 of the canonical (spec, train_config, seed, options)
    spec            the network spec (``spec.to_dict()``)
    train_config    the training settings (``TrainConfig.to_dict()``)
    seed            the run's seed
    options         the run options that differ from the paper's ideal network (loss,
                    detector_efficiency, shots, train_noise_bits); ``{}`` for a plain run
    a_max, n_params, metrics (per epoch, index 0 = untrained), max_val_acc, argmax_val_epoch,
    final_val_acc, final_train_acc, min_trace, initial_params, params, ensemble_size,
    ensemble_wall_time_s, wall_time_s, device, versions; study and task_id when a study made it

**Versions.** Version 2 (issue 12) always carries ``options`` and a parameter count that honours
the spec's ``n_in``/``n_out``. Version-1 records (no ``options`` key for a plain run, and an
``n_params`` that ignored non-default widths) are upgraded on reading by :func:`upgrade`; their
run ids are unchanged, so existing study folders resume and report as before.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from collections.abc import Iterator, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from hybridcv.io import read_json, write_json_atomic
from hybridcv.models.spec import Spec, spec_from_dict

RECORD_VERSION = 2
READABLE_VERSIONS = (1, 2)
RUNS_DIR = "runs"
#: keys every record has (any version); reading a file without them is an error naming it
REQUIRED_KEYS = ("spec", "metrics")
#: libraries whose versions a record keeps
VERSIONED_PACKAGES = ("hybridcv", "jax", "jaxlib", "optax", "numpy", "scikit-learn")


# ---- ids -------------------------------------------------------------------------------------
def canonical_json(obj: Any) -> str:
    """Deterministic JSON (sorted keys, no spaces; floats via repr) for hashing."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def run_id(spec: Mapping[str, Any], train_config: Mapping[str, Any], seed: int,
           options: Mapping[str, Any] | None = None) -> str:
    """Stable 16-hex-digit id of a run: the first 64 bits of the sha256 of its canonical
    ``{"spec", "train_config", "seed"[, "options"]}`` (options only when not empty, so a plain
    run's id is the same in every record version)."""
    payload = {"spec": dict(spec), "train_config": dict(train_config), "seed": int(seed)}
    if options:
        payload["options"] = dict(options)
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()[:16]


def record_run_id(record: Mapping[str, Any]) -> str:
    """The run id a record's contents imply."""
    return run_id(record["spec"], record["train_config"], record["seed"],
                  record.get("options"))


# ---- parameter trees -------------------------------------------------------------------------
def tree_to_lists(tree: Any) -> Any:
    """Parameter pytree (dicts, lists, arrays) -> nested lists of floats (JSON); dict keys in
    sorted order, as JAX flattens them."""
    if isinstance(tree, Mapping):
        return {k: tree_to_lists(tree[k]) for k in sorted(tree)}
    if isinstance(tree, list | tuple):
        return [tree_to_lists(v) for v in tree]
    return np.asarray(tree).tolist()


def tree_from_lists(tree: Any, dtype: Any = np.float32) -> Any:
    """Nested lists (from a record) -> parameter pytree of numpy arrays of ``dtype``."""
    if isinstance(tree, dict):
        return {k: tree_from_lists(v, dtype) for k, v in tree.items()}
    if isinstance(tree, list) and tree and isinstance(tree[0], dict):
        return [tree_from_lists(v, dtype) for v in tree]
    return np.asarray(tree, dtype=dtype)


# ---- the record's environment ----------------------------------------------------------------
def versions() -> dict[str, str]:
    """Python's and the installed libraries' versions."""
    out = {"python": platform.python_version()}
    for pkg in VERSIONED_PACKAGES:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def device_name() -> str:
    """``platform:device kind`` of JAX's default device, e.g. ``cpu:cpu``."""
    import jax

    d = jax.devices()[0]
    return f"{d.platform}:{getattr(d, 'device_kind', d.platform)}"


# ---- versions --------------------------------------------------------------------------------
def record_version(record: Mapping[str, Any]) -> int:
    """The record's format version (records written before versioning count as 1)."""
    return int(record.get("record_version", 1))


def upgrade(record: Mapping[str, Any], where: str = "record") -> dict[str, Any]:
    """The record in the current schema (a new dict; ``record_version`` keeps the version it
    was written with). Version 1 -> 2: ``options`` becomes ``{}`` when absent, and ``n_params``
    is recomputed from the spec (version 1 ignored ``n_in``/``n_out``). ``ValueError`` naming
    ``where`` for a record without the required keys or of an unknown (newer) version."""
    if not isinstance(record, Mapping):
        raise ValueError(f"{where}: a run record is a JSON object, got {type(record).__name__}")
    missing = [k for k in REQUIRED_KEYS if k not in record]
    if missing:
        raise ValueError(f"{where}: not a run record (missing {', '.join(missing)})")
    version = record_version(record)
    if version not in READABLE_VERSIONS:
        raise ValueError(f"{where}: record_version {version} is not readable by this hybridcv "
                         f"(it reads {', '.join(map(str, READABLE_VERSIONS))}); upgrade hybridcv")
    out = dict(record)
    if version == 1:
        out.setdefault("options", {})
        try:
            out["n_params"] = spec_from_dict(out["spec"]).n_params
        except (TypeError, ValueError, KeyError) as exc:
            raise ValueError(f"{where}: invalid spec {out['spec']!r}: {exc}") from None
    return out


# ---- files -----------------------------------------------------------------------------------
def record_path(folder: str | os.PathLike, rid: str) -> Path:
    return Path(folder) / RUNS_DIR / f"{rid}.json"


def has_record(folder: str | os.PathLike, rid: str) -> bool:
    return record_path(folder, rid).exists()


def write_record(folder: str | os.PathLike, record: dict[str, Any]) -> Path:
    """Store one finished run's record under its run id, atomically; returns the file path."""
    rid = record.get("run_id") or record_run_id(record)
    record["run_id"] = rid
    return write_json_atomic(record_path(folder, rid), record)


def read_record(path: str | os.PathLike) -> dict[str, Any]:
    """One record file, upgraded to the current schema; ``ValueError`` naming the file."""
    return upgrade(read_json(path), where=str(path))


def _record_files(folder: Path) -> list[Path]:
    base = folder / RUNS_DIR if (folder / RUNS_DIR).is_dir() else folder
    return [p for p in sorted(base.glob("*.json")) if not p.name.startswith(".tmp-")]


# ---- bundles: every record of a study in one compact file ------------------------------------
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
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{path.name}")
    with gzip.open(tmp, "wt", encoding="utf-8", compresslevel=9) as f:
        f.write(json.dumps(head, sort_keys=True) + "\n")
        for rec in sorted(records, key=lambda r: str(r.get("run_id", ""))):
            f.write(json.dumps(_compact(dict(rec)), sort_keys=True, allow_nan=False) + "\n")
    os.replace(tmp, path)
    return path


def read_bundle(path: str | os.PathLike) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(header, records)`` of a bundle; ``ValueError`` naming the file and line when a line is
    not a record (records are upgraded as when read from a folder)."""
    import gzip

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such records bundle: {str(path)!r}")
    try:
        with gzip.open(path, "rt", encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, EOFError) as exc:
        raise ValueError(f"{str(path)!r} is not a readable gzip file: {exc}") from None
    if not lines:
        raise ValueError(f"{str(path)!r} is empty")
    try:
        head = json.loads(lines[0])
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} line 1 is not valid JSON: {exc}") from None
    if not isinstance(head, dict) or head.get("format") != BUNDLE_FORMAT:
        raise ValueError(f"{str(path)!r} is not a hybridcv records bundle (no header line)")
    records = []
    for i, line in enumerate(lines[1:], start=2):
        where = f"{path}:{i}"
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where} is not valid JSON: {exc}") from None
        records.append(upgrade(rec, where=where))
    if head.get("n_records", len(records)) != len(records):
        raise ValueError(f"{str(path)!r}: the header says {head['n_records']} records, the file "
                         f"holds {len(records)} (truncated?)")
    return head, records


def iter_records(folder: str | os.PathLike) -> Iterator[dict[str, Any]]:
    """Every record of a study or run folder (``<folder>/runs/*.json``, else ``<folder>/*.json``),
    sorted by file name, upgraded; JSON files that are not records (a manifest) are skipped. A
    records bundle (``*.jsonl.gz``, :func:`write_bundle`) gives its records."""
    if is_bundle(folder):
        yield from read_bundle(folder)[1]
        return
    for p in _record_files(Path(folder)):
        rec = read_json(p)
        if isinstance(rec, dict) and "metrics" in rec and "spec" in rec:
            yield upgrade(rec, where=str(p))


def load_records(folder: str | os.PathLike) -> list[dict[str, Any]]:
    """All records of a folder or a bundle; ``FileNotFoundError``/``ValueError`` naming it if
    there are none."""
    base = Path(folder)
    if not base.exists():
        raise FileNotFoundError(f"no such folder: {str(base)!r}")
    records = list(iter_records(base))
    if not records:
        raise ValueError(f"{str(base)!r} holds no trained run records ({RUNS_DIR}/*.json)")
    return records


def records_or_file(source: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a folder or bundle (:func:`load_records`) or the one record of a ``.json``
    file."""
    path = Path(source)
    return [read_record(path)] if path.is_file() and not is_bundle(path) else load_records(path)


# ---- record -> network -----------------------------------------------------------------------
class Network(NamedTuple):
    """A trained (or untrained) network rebuilt from a record."""

    spec: Spec
    params: Any
    a_max: float | None


def real_dtype_of(spec: Spec) -> np.dtype:
    """The real parameter dtype of a spec: float64 for complex128 hybrids, else float32."""
    return np.dtype(np.float64 if getattr(spec, "dtype", "complex64") == "complex128"
                    else np.float32)


def record_network(record: Mapping[str, Any], which: str = "params") -> Network:
    """``(spec, params, a_max)`` of a record: the final (``"params"``) or untrained
    (``"initial_params"``) parameters as numpy arrays of the spec's real dtype, and the a_max
    the run used (the record's, else the spec's; ``None`` for a classical network)."""
    if which not in ("params", "initial_params"):
        raise ValueError(f"which must be 'params' or 'initial_params', got {which!r}")
    if which not in record:
        raise ValueError(f"record {record.get('run_id', '?')} has no {which!r}")
    spec = spec_from_dict(record["spec"])
    a_max = record.get("a_max")
    if a_max is None:
        a_max = getattr(spec, "a_max", None)
    return Network(spec, tree_from_lists(record[which], real_dtype_of(spec)),
                   None if a_max is None else float(a_max))
