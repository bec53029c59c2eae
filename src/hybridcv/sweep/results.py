"""A study folder's state (done / pending / failed per size) and its table of runs.

``status`` compares the manifest (``study.json``: every task and run id) with the records in
``runs/`` and the error files in ``errors/``. ``collect`` turns the records into one table, a row
per run, with the spec columns and the summary statistics (max validation accuracy over epochs is
the paper's violin statistic, A14; the final one is logged beside it).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from hybridcv.io import read_json
from hybridcv.records import RUNS_DIR, is_bundle, iter_records
from hybridcv.sweep.executors import MANIFEST, read_manifest
from hybridcv.sweep.worker import ERRORS_DIR, error_path

__all__ = ["TABLE_COLUMNS", "SizeStatus", "StudyStatus", "collect_table", "study_status",
           "write_table"]

#: Columns of the run table, in order.
TABLE_COLUMNS = (
    "kind", "modes", "layers", "cutoff", "n_params", "seed", "max_val_acc", "final_val_acc",
    "final_train_acc", "argmax_val_epoch", "min_trace", "a_max", "epochs", "wall_time_s",
    "ensemble_size", "device", "run_id",
)


@dataclass
class SizeStatus:
    size: str
    kind: str
    n_params: int
    runs: int = 0
    done: int = 0
    failed: int = 0

    @property
    def pending(self) -> int:
        return self.runs - self.done - self.failed


@dataclass
class StudyStatus:
    name: str
    study_dir: str
    sizes: list[SizeStatus] = field(default_factory=list)
    errors: dict[str, str] = field(default_factory=dict)  # task id -> error line
    other_records: int = 0  # records in runs/ that the study does not define

    @property
    def runs(self) -> int:
        return sum(s.runs for s in self.sizes)

    @property
    def done(self) -> int:
        return sum(s.done for s in self.sizes)

    @property
    def failed(self) -> int:
        return sum(s.failed for s in self.sizes)

    @property
    def pending(self) -> int:
        return self.runs - self.done - self.failed

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "study_dir": self.study_dir, "runs": self.runs,
                "done": self.done, "pending": self.pending, "failed": self.failed,
                "other_records": self.other_records, "errors": self.errors,
                "sizes": [{**asdict(s), "pending": s.pending} for s in self.sizes]}

    def format(self) -> str:
        head = (f"study {self.name!r} in {self.study_dir}: {self.runs} runs, {self.done} done, "
                f"{self.pending} pending, {self.failed} failed")
        lines = [head, f"{'size':<24}{'params':>7}{'runs':>6}{'done':>6}{'pending':>9}"
                       f"{'failed':>8}"]
        for s in self.sizes:
            lines.append(f"{s.size:<24}{s.n_params:>7}{s.runs:>6}{s.done:>6}{s.pending:>9}"
                         f"{s.failed:>8}")
        if self.errors:
            lines.append("failed tasks (details in errors/<task>.json; rerun to retry):")
            lines += [f"  {tid}: {msg}" for tid, msg in sorted(self.errors.items())]
        if self.other_records:
            lines.append(f"({self.other_records} further record(s) in {RUNS_DIR}/ are not part "
                         f"of this study definition)")
        return "\n".join(lines)


def _record_ids(study_dir: Path) -> set[str]:
    folder = study_dir / RUNS_DIR
    if not folder.is_dir():
        return set()
    return {p.stem for p in folder.glob("*.json") if not p.name.startswith(".tmp-")}


def study_status(study_dir: str | os.PathLike) -> StudyStatus:
    """Done / pending / failed runs per size of the study in ``study_dir``.

    A run is *done* when its record exists, *failed* when it has none and its task left an error
    file (the task raised, or its worker was lost), and *pending* otherwise.
    """
    base = Path(study_dir)
    study = read_manifest(base)
    have = _record_ids(base)
    st = StudyStatus(study.name, str(base))
    by_size: dict[str, SizeStatus] = {}
    for s in study.sizes:
        by_size[s.label] = SizeStatus(s.label, s.kind, s.n_params)
        st.sizes.append(by_size[s.label])
    wanted: set[str] = set()
    for task in study.tasks():
        ss = by_size[task.size.label]
        wanted.update(task.run_ids)
        done = sum(r in have for r in task.run_ids)
        ss.runs += len(task.run_ids)
        ss.done += done
        epath = error_path(base, task.task_id)
        if done < len(task.run_ids) and epath.is_file():
            ss.failed += len(task.run_ids) - done
            try:
                st.errors[task.task_id] = json.loads(epath.read_text()).get("error", "?")
            except (OSError, ValueError):
                st.errors[task.task_id] = f"unreadable {ERRORS_DIR}/{epath.name}"
    st.other_records = len(have - wanted)
    return st


def _row(rec: dict[str, Any]) -> dict[str, Any]:
    spec, train = rec["spec"], rec.get("train_config", {})
    return {
        "kind": spec["kind"], "modes": spec["modes"], "layers": spec["layers"],
        "cutoff": spec.get("cutoff"), "n_params": rec.get("n_params"), "seed": rec["seed"],
        "max_val_acc": rec["max_val_acc"], "final_val_acc": rec["final_val_acc"],
        "final_train_acc": rec.get("final_train_acc"),
        "argmax_val_epoch": rec.get("argmax_val_epoch"), "min_trace": rec.get("min_trace"),
        "a_max": rec.get("a_max"), "epochs": train.get("epochs"),
        "wall_time_s": rec.get("wall_time_s"), "ensemble_size": rec.get("ensemble_size"),
        "device": rec.get("device"), "run_id": rec["run_id"],
    }


def collect_table(study_dir: str | os.PathLike) -> Any:
    """Every record of ``study_dir`` (a study folder or a records bundle) as a pandas DataFrame, a
    row per run (:data:`TABLE_COLUMNS`), sorted by kind, modes, layers, cutoff, seed.
    ``ValueError`` if there is no record."""
    import pandas as pd

    base = Path(study_dir)
    if not (base.is_dir() or (is_bundle(base) and base.is_file())):
        raise FileNotFoundError(f"no such study folder or records bundle: {str(base)!r}")
    rows = [_row(r) for r in iter_records(base)]
    if not rows:
        raise ValueError(f"{str(base)!r} holds no run records yet ({RUNS_DIR}/*.json)")
    df = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    for col in ("modes", "layers", "n_params", "seed", "argmax_val_epoch", "epochs",
                "ensemble_size"):
        df[col] = df[col].astype("int64")
    df["cutoff"] = df["cutoff"].astype("Int64")
    df["kind"] = pd.Categorical(df["kind"], categories=["hybrid", "classical"])
    df = df.sort_values(["kind", "modes", "layers", "cutoff", "seed", "run_id"],
                        na_position="first", kind="stable").reset_index(drop=True)
    df["kind"] = df["kind"].astype(str)
    return df


def write_records_bundle(study_dir: str | os.PathLike, prefix: str | os.PathLike,
                         command: str = "") -> tuple[Path, int]:
    """Every record of a study folder in one ``PREFIX.jsonl.gz`` (:func:`hybridcv.records.
    write_bundle`), with the folder's manifest and where, when and how it was made in the
    header; returns ``(path, number of records)``."""
    import platform
    import time

    from hybridcv.records import BUNDLE_SUFFIX, load_records, versions, write_bundle

    base = Path(study_dir)
    records = load_records(base)
    header: dict[str, Any] = {
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": command,
        "machine": {"node": platform.node(), "system": platform.platform(),
                    "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
        "versions": versions(), "source": str(base),
    }
    manifest = base / MANIFEST
    if manifest.is_file():
        header["manifest"] = read_json(manifest)
    path = Path(str(prefix) + BUNDLE_SUFFIX)
    return write_bundle(path, records, header), len(records)


def restore_records_bundle(bundle: str | os.PathLike, study_dir: str | os.PathLike
                           ) -> tuple[int, int]:
    """Write the records of a bundle back into a study folder (``runs/<run_id>.json``, and its
    manifest when the folder has none), so that ``sweep run`` resumes where the bundle's study
    stopped; records already in the folder are left alone. Returns ``(written, present)``."""
    from hybridcv.records import has_record, read_bundle, write_record
    from hybridcv.sweep.executors import write_manifest
    from hybridcv.sweep.study_file import study_from_dict

    head, records = read_bundle(bundle)
    out = Path(study_dir)
    manifest = head.get("manifest")
    if manifest and not (out / MANIFEST).is_file():
        write_manifest(study_from_dict(manifest["study"]), out)
    written = present = 0
    for rec in records:
        if has_record(out, rec["run_id"]):
            present += 1
            continue
        write_record(out, dict(rec))
        written += 1
    return written, present


def write_table(df: Any, prefix: str | os.PathLike, formats: tuple[str, ...] = ("parquet", "csv")
                ) -> list[Path]:
    """Write ``df`` as ``<prefix>.parquet`` and/or ``<prefix>.csv``; returns the paths.

    Parquet needs pyarrow (``hybridcv[parquet]``); without it a one-line ``OSError`` says so.
    """
    prefix = Path(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = prefix.with_name(prefix.name + f".{fmt}")
        if fmt == "csv":
            df.to_csv(path, index=False)
        elif fmt == "parquet":
            try:
                import pyarrow  # noqa: F401
            except ImportError:
                raise OSError("writing Parquet needs pyarrow: install hybridcv[parquet] "
                              "(or pass --format csv)") from None
            df.to_parquet(path, index=False)
        else:
            raise ValueError(f"table format {fmt!r} not in ['csv', 'parquet']")
        paths.append(path)
    return paths
