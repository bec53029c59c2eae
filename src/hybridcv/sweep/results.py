"""A study folder's state (done / pending / failed per size) and its table of runs.

``status`` compares the manifest (``study.json``: every task and run id) with the records in
``runs/`` and the error files in ``errors/``. ``collect`` turns the records into one table, a row
per run, with the spec columns and the summary statistics (max validation accuracy over epochs is
the paper's violin statistic, A14; the final one is logged beside it).
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from hybridcv.io import atomic_output, read_json
from hybridcv.outcomes import DEFAULT_N_VAL
from hybridcv.records import (
    DAMAGED_DIR,
    RUNS_DIR,
    RecordError,
    is_bundle,
    iter_records,
    read_record,
    readable_device,
    record_path,
    record_status,
)
from hybridcv.sweep import claims
from hybridcv.sweep.executors import MANIFEST, read_manifest
from hybridcv.sweep.study import Study
from hybridcv.sweep.worker import ERRORS_DIR, error_path

__all__ = ["TABLE_COLUMNS", "SizeStatus", "StudyStatus", "collect_table", "records_table",
           "study_status", "write_table"]

#: Columns of the run table, in order.
TABLE_COLUMNS = (
    "kind", "modes", "layers", "cutoff", "n_params", "seed", "max_val_acc", "final_val_acc",
    "final_train_acc", "argmax_val_epoch", "min_trace", "a_max", "epochs", "wall_time_s",
    "ensemble_size", "device", "run_id", "status", "n_val", "protocol", "kernel",
)


@dataclass
class SizeStatus:
    size: str
    kind: str
    n_params: int
    runs: int = 0
    done: int = 0
    failed: int = 0
    #: of the done runs: those whose record says status "diverged"
    diverged: int = 0
    #: runs whose record is damaged (not counted done: ``sweep run`` moves it aside, retrains)
    damaged: int = 0
    #: runs whose record this hybridcv cannot read (a newer record_version; left alone)
    unreadable: int = 0

    @property
    def pending(self) -> int:
        return self.runs - self.done - self.failed - self.damaged - self.unreadable


@dataclass
class StudyStatus:
    name: str
    study_dir: str
    sizes: list[SizeStatus] = field(default_factory=list)
    errors: dict[str, str] = field(default_factory=dict)  # task id -> error line
    other_records: int = 0  # records in runs/ that the study does not define
    damaged_files: list[str] = field(default_factory=list)  # with the reason
    running: dict[str, str] = field(default_factory=dict)  # task id -> claim holder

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
    def diverged(self) -> int:
        return sum(s.diverged for s in self.sizes)

    @property
    def damaged(self) -> int:
        return sum(s.damaged for s in self.sizes)

    @property
    def unreadable(self) -> int:
        return sum(s.unreadable for s in self.sizes)

    @property
    def pending(self) -> int:
        return self.runs - self.done - self.failed - self.damaged - self.unreadable

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "study_dir": self.study_dir, "runs": self.runs,
                "done": self.done, "pending": self.pending, "failed": self.failed,
                "diverged": self.diverged, "damaged": self.damaged,
                "unreadable": self.unreadable, "damaged_files": self.damaged_files,
                "running": self.running,
                "other_records": self.other_records, "errors": self.errors,
                "sizes": [{**asdict(s), "pending": s.pending} for s in self.sizes]}

    def format(self) -> str:
        head = (f"study {self.name!r} in {self.study_dir}: {self.runs} runs, {self.done} done, "
                f"{self.pending} pending, {self.failed} failed")
        extra = [(k, getattr(self, k)) for k in ("diverged", "damaged", "unreadable")]
        head += "".join(f", {v} {k}" for k, v in extra if v)
        cols = [k for k, v in extra if v]
        lines = [head, f"{'size':<24}{'params':>7}{'runs':>6}{'done':>6}{'pending':>9}"
                       f"{'failed':>8}" + "".join(f"{k:>11}" for k in cols)]
        for s in self.sizes:
            lines.append(f"{s.size:<24}{s.n_params:>7}{s.runs:>6}{s.done:>6}{s.pending:>9}"
                         f"{s.failed:>8}" + "".join(f"{getattr(s, k):>11}" for k in cols))
        if self.damaged_files:
            lines.append(f"damaged records (not counted done; 'hybridcv sweep run' moves them to "
                         f"{DAMAGED_DIR}/ and trains them again):")
            lines += [f"  {p}" for p in self.damaged_files[:20]]
            if len(self.damaged_files) > 20:
                lines.append(f"  ... and {len(self.damaged_files) - 20} more")
        if self.unreadable:
            lines.append(f"{self.unreadable} record(s) of a record_version this hybridcv cannot "
                         "read (upgrade hybridcv); left alone")
        if self.running:
            lines.append("tasks claimed by a running writer:")
            lines += [f"  {tid}: {who}" for tid, who in sorted(self.running.items())]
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

    A run is *done* when it has a valid record (of those, *diverged* when the record says so),
    *damaged* when its record file cannot be used (named in ``damaged_files``: not JSON, not a
    record, contents of another run), *unreadable* when its record is of a newer version,
    *failed* when it has none and its task left an error file (the task raised, or its worker
    was lost), and *pending* otherwise. ``running`` lists the tasks a live writer has claimed.
    """
    base = Path(study_dir)
    study = read_manifest(base)
    have = _record_ids(base)
    states: dict[str, str] = {}
    why: dict[str, str] = {}
    for rid in have:
        try:
            states[rid] = record_status(read_record(record_path(base, rid), run_id=rid))
        except RecordError as exc:
            states[rid] = "damaged" if exc.kind == "damaged" else "unreadable"
            why[rid] = exc.reason
    st = StudyStatus(study.name, str(base))
    by_size: dict[str, SizeStatus] = {}
    for e in study.entries:
        by_size[e.label] = SizeStatus(e.label, e.kind, e.n_params)
        st.sizes.append(by_size[e.label])
    wanted: set[str] = set()
    for task in study.tasks():
        ss = by_size[task.label]
        wanted.update(task.run_ids)
        task_states = [states.get(r, "missing") for r in task.run_ids]
        done = sum(x in ("ok", "diverged") for x in task_states)
        ss.runs += len(task.run_ids)
        ss.done += done
        ss.diverged += task_states.count("diverged")
        ss.damaged += task_states.count("damaged")
        ss.unreadable += task_states.count("unreadable")
        for r, x in zip(task.run_ids, task_states, strict=True):
            if x == "damaged":
                st.damaged_files.append(f"{RUNS_DIR}/{r}.json: {why[r]}")
        info = claims.holder(base, task.task_id)
        if info is not None:
            st.running[task.task_id] = claims.describe(info)
        epath = error_path(base, task.task_id)
        missing = task_states.count("missing")
        if missing and epath.is_file():
            ss.failed += missing
            try:
                st.errors[task.task_id] = read_json(epath).get("error", "?")
            except (OSError, ValueError):
                st.errors[task.task_id] = f"unreadable {ERRORS_DIR}/{epath.name}"
    st.other_records = len(have - wanted)
    st.damaged_files.sort()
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
        "device": readable_device(rec.get("device")), "run_id": rec["run_id"],
        "status": record_status(rec), "n_val": rec.get("n_val", DEFAULT_N_VAL),
        "protocol": (rec.get("protocol") or {}).get("name"), "kernel": rec.get("kernel"),
    }


def collect_table(study_dir: str | os.PathLike) -> Any:
    """Every record of ``study_dir`` (a study folder or a records bundle) as a pandas DataFrame, a
    row per run (:data:`TABLE_COLUMNS`), sorted by kind, modes, layers, cutoff, seed.
    ``ValueError`` if there is no record."""

    base = Path(study_dir)
    if not (base.is_dir() or (is_bundle(base) and base.is_file())):
        raise FileNotFoundError(f"no such study folder or records bundle: {str(base)!r}")
    records = list(iter_records(base))
    if not records:
        raise ValueError(f"{str(base)!r} holds no run records yet ({RUNS_DIR}/*.json)")
    return records_table(records)


def records_table(records: list[dict[str, Any]]) -> Any:
    """The run table (:data:`TABLE_COLUMNS`, sorted as :func:`collect_table` sorts it) of
    records already read."""
    import pandas as pd

    rows = [_row(r) for r in records]
    df = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    for col in ("modes", "layers", "n_params", "seed", "epochs", "ensemble_size", "n_val"):
        df[col] = df[col].astype("int64")
    # a diverged run has no accuracy: missing values (empty in CSV), beside status "diverged"
    df["argmax_val_epoch"] = df["argmax_val_epoch"].astype("Int64")
    for col in ("max_val_acc", "final_val_acc", "final_train_acc", "min_trace"):
        df[col] = df[col].astype("float64")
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


def restore_records_bundle(bundle: str | os.PathLike, study_dir: str | os.PathLike,
                           study: Study | None = None, force: bool = False
                           ) -> tuple[int, int, int]:
    """Write the records of a bundle back into a study folder (``runs/<run_id>.json``, and its
    manifest when the folder has none), so that ``sweep run`` resumes where the bundle's study
    stopped; records already in the folder are left alone (a damaged one is moved aside to
    ``damaged/`` and replaced).

    ``study`` (a :class:`~hybridcv.sweep.study.Study`): restore only the bundle's records that
    are runs of *that* study, under its manifest, so that a study sharing runs with the
    bundle's (records are keyed by run id) trains only the rest; a folder holding another
    study's definition is refused (``ValueError``, as by ``sweep run``) unless ``force``
    (the manifest is replaced; the folder's records stay). Returns ``(written,
    present, other)``: records written, already there, and not of ``study`` (left out)."""
    from hybridcv.records import move_aside, read_bundle, record_state, write_record
    from hybridcv.sweep.executors import write_manifest
    from hybridcv.sweep.study_file import study_from_dict

    head, records = read_bundle(bundle)
    out = Path(study_dir)
    if study is not None:
        write_manifest(study.with_output(out), out, force=force)
        wanted = {r.run_id for r in study.runs()}
        other = sum(rec["run_id"] not in wanted for rec in records)
        records = [rec for rec in records if rec["run_id"] in wanted]
    else:
        other = 0
        manifest = head.get("manifest")
        if manifest and not (out / MANIFEST).is_file():
            write_manifest(study_from_dict(manifest["study"]), out)
    written = present = 0
    for rec in records:
        state = record_state(out, rec["run_id"])
        if state not in ("missing", "damaged"):
            present += 1
            continue
        if state == "damaged":  # kept in damaged/, replaced by the bundle's copy
            move_aside(out, rec["run_id"])
        write_record(out, dict(rec))
        written += 1
    return written, present, other


def default_restore_dir(bundle: str | os.PathLike) -> Path:
    """Where ``sweep restore`` writes a bundle without ``--output``: for the bundle of a
    packaged study NAME that study's output (``studies/paper``: where ``sweep run NAME``
    resumes it), for another study ``studies/NAME`` (a study file's default output), and
    ``./STEM`` for a bundle ``STEM.jsonl.gz`` that carries no study manifest. (The output
    folder recorded in the manifest is a path on the machine that ran the study.)"""
    from hybridcv.records import BUNDLE_SUFFIX, read_bundle
    from hybridcv.sweep.study_file import is_study_name, load_study, packaged_studies

    head, _ = read_bundle(bundle)
    study = (head.get("manifest") or {}).get("study") or {}
    name = study.get("name")
    if isinstance(name, str) and name:
        if not is_study_name(name):  # a name from a file never names a path
            raise ValueError(f"{str(bundle)!r}: its manifest's study name {name[:80]!r} is not "
                             "a study name; pass --output")
        if name in packaged_studies():
            return Path(load_study(name).output)
        return Path("studies") / name
    return Path(Path(bundle).name.removesuffix(BUNDLE_SUFFIX))


def write_table(df: Any, prefix: str | os.PathLike, formats: tuple[str, ...] = ("parquet", "csv")
                ) -> list[Path]:
    """Write ``df`` as ``<prefix>.parquet`` and/or ``<prefix>.csv``; returns the paths.

    Parquet needs pyarrow, a dependency of hybridcv; an installation without it gets a
    one-line ``OSError`` saying so.
    """
    prefix = Path(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = prefix.with_name(prefix.name + f".{fmt}")
        if fmt == "csv":
            with atomic_output(path) as tmp:
                df.to_csv(tmp, index=False)
        elif fmt == "parquet":
            try:
                import pyarrow  # noqa: F401
            except ImportError:
                raise OSError("writing Parquet needs pyarrow, a dependency of hybridcv that "
                              "is missing here: pip install pyarrow (or pass --format csv)"
                              ) from None
            with atomic_output(path) as tmp:
                df.to_parquet(tmp, index=False)
        else:
            raise ValueError(f"table format {fmt!r} not in ['csv', 'parquet']")
        paths.append(path)
    return paths
