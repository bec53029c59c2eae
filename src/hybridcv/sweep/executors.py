"""Executors: run a study's tasks in-process, on Dask, on SLURM, or one shard i/N of them.

Every executor runs the same :func:`hybridcv.sweep.worker.run_task` on the same tasks (one size x
a chunk of seeds, trained as one vmapped ensemble), and every worker writes its records itself,
atomically, into the study folder. So:

* running a study again skips finished runs; a task trains only its missing seeds;
* a study killed at any moment (even ``SIGKILL``) resumes with no run lost or duplicated;
* shards of a plain job array (``--shard i/N``) and Dask workers all write into one store.

Executors (:func:`run_study`):

``local``     (default) tasks one after another in this process, cheapest first (so the first
              hours of a long study already cover most of its networks);
``dask``      a Dask cluster: ``workers=N`` starts a ``LocalCluster`` (N processes, one thread
              each), ``scheduler="tcp://host:port"`` or ``scheduler_file=F`` joins one;
``slurm``     a ``dask_jobqueue.SLURMCluster`` of ``workers`` jobs (:class:`SlurmOptions`).

Progress over runs (with ETA) goes to stderr for every executor
(:class:`~hybridcv.sweep.progress.ProgressBar`: a bar on a terminal, plain lines in a log).
``<study>/study.json`` is the manifest (the study definition and its tasks and run ids), read
by ``sweep status``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hybridcv.io import ensure_writable_dir, read_json, remove_stale_temps, write_json_atomic
from hybridcv.records import DAMAGED_DIR, RUNS_DIR, record_state
from hybridcv.sweep import claims, dask_executor
from hybridcv.sweep.dask_executor import MissingDependencyError, SlurmOptions
from hybridcv.sweep.progress import ProgressBar, SweepResult
from hybridcv.sweep.study import Study, Task
from hybridcv.sweep.study_file import study_from_dict
from hybridcv.sweep.worker import (
    TO_TRAIN,
    clear_file,
    enable_compile_cache,
    error_path,
    run_task,
    task_payload,
)

__all__ = [
    "EXECUTORS",
    "MANIFEST",
    "MissingDependencyError",
    "SlurmOptions",
    "StudyPlan",
    "SweepResult",
    "check_manifest",
    "check_output_dir",
    "parse_shard",
    "plan_study",
    "read_manifest",
    "run_study",
    "shard_tasks",
    "write_manifest",
]

MANIFEST = "study.json"
MANIFEST_FORMAT = "hybridcv-study"
MANIFEST_VERSION = 1
EXECUTORS = ("local", "dask", "slurm")


# ---- planning ---------------------------------------------------------------------------------
def parse_shard(text: str) -> tuple[int, int]:
    """``"i/N"`` -> ``(i, N)`` with ``0 <= i < N``; ``ValueError`` naming the value otherwise."""
    try:
        a, b = str(text).split("/")
        i, n = int(a), int(b)
    except ValueError:
        raise ValueError(f"--shard expects i/N with integers 0 <= i < N, got {text!r}") from None
    if n < 1 or not 0 <= i < n:
        raise ValueError(f"--shard {text}: the index i must be in 0..N-1 = 0..{n - 1}, with N >= 1")
    return i, n


def shard_tasks(tasks: list[Task], index: int, count: int) -> list[Task]:
    """The deterministic slice ``index`` of ``count`` of ``tasks``.

    Tasks are dealt longest-first to the shard with the least estimated work so far (ties to the
    lowest shard), which balances shards while depending only on the study, never on what is
    already done -- so shards started at different times agree. Returned in study order.
    """
    if count < 1 or not 0 <= index < count:
        raise ValueError(f"shard index must be in 0..{count - 1}, got {index}")
    load = [0.0] * count
    mine: set[int] = set()
    for pos in sorted(range(len(tasks)), key=lambda k: (-tasks[k].cost, k)):
        s = min(range(count), key=lambda j: (load[j], j))
        load[s] += tasks[pos].cost
        if s == index:
            mine.add(pos)
    return [t for k, t in enumerate(tasks) if k in mine]


def manifest_dict(study: Study) -> dict[str, Any]:
    from hybridcv import __version__

    return {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION,
            "hybridcv_version": __version__, "study": study.to_dict(),
            "n_runs": study.n_runs, "tasks": [t.to_dict() for t in study.tasks()]}


def check_manifest(study: Study, study_dir: str | os.PathLike,
                   force: bool | str = False) -> bool:
    """Whether :func:`write_manifest` would write ``study``'s manifest into ``study_dir``
    (``False``: the folder's manifest is kept), or the ``ValueError`` it would raise for a folder
    holding another definition; writes nothing (``--dry-run`` calls it)."""
    if force not in (True, False, "same-name"):
        raise ValueError(f"force must be True, False or 'same-name', got {force!r}")
    path = Path(study_dir) / MANIFEST
    if not path.exists():
        return True
    try:
        old = study_from_dict(read_json(path)["study"])
    except (OSError, ValueError, KeyError, TypeError):
        old = None
    if old is not None and old.definition() == study.definition():
        return False
    if old is not None and force == "same-name" and old.name != study.name:
        return False
    if old is not None and not force:
        raise ValueError(
            f"{str(path)!r} holds a different definition of study {old.name!r} "
            f"({old.n_runs} runs); use another --output folder, or --force to replace the "
            f"manifest (its records stay)")
    return True


def write_manifest(study: Study, study_dir: str | os.PathLike,
                   force: bool | str = False) -> Path:
    """Write ``<study_dir>/study.json`` (unless an identical definition is already there).

    A folder holding a *different* study definition is refused (``ValueError``) unless ``force``:
    ``True`` replaces that manifest; ``"same-name"`` (the CLI's one-job commands) replaces it
    only when it is a study of the same name, and otherwise leaves it and writes nothing, so
    ``hybridcv train -o`` into a study folder adds runs without hiding the study. Records are
    keyed by run id, so mixing them is safe; only ``sweep status`` would mislead.
    """
    path = Path(study_dir) / MANIFEST
    if not check_manifest(study, study_dir, force):
        return path
    d = manifest_dict(study)
    d["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    write_json_atomic(path, d)
    return path


def read_manifest(study_dir: str | os.PathLike) -> Study:
    """The study of a study folder, from its ``study.json``."""
    path = Path(study_dir) / MANIFEST
    if not Path(study_dir).is_dir():
        raise FileNotFoundError(f"no such study folder: {str(study_dir)!r}")
    if not path.is_file():
        raise FileNotFoundError(f"{str(study_dir)!r} has no {MANIFEST}; it is not a study folder "
                                f"(run 'hybridcv sweep run STUDY.toml --output {study_dir}')")
    d = read_json(path)
    if not isinstance(d, dict) or d.get("format") != MANIFEST_FORMAT:
        raise ValueError(f"{str(path)!r} is not a hybridcv study manifest")
    return study_from_dict(d["study"], source=str(path)).with_output(study_dir)


# ---- the plan: every check of a run, nothing written ------------------------------------------
@dataclass
class StudyPlan:
    """What :func:`run_study` would do (:func:`plan_study`): the tasks of this shard, for each
    one with runs to train how many, the damaged records it would move aside and retrain, the
    records it cannot read (a newer version: left alone) and the tasks another writer holds."""

    study_dir: Path
    tasks: list[Task]
    todo: list[tuple[Task, int]] = field(default_factory=list)
    damaged: list[str] = field(default_factory=list)
    unreadable: list[str] = field(default_factory=list)
    held: dict[str, str] = field(default_factory=dict)  # task id -> holder

    @property
    def planned(self) -> int:
        return sum(len(t.seeds) for t in self.tasks)

    @property
    def n_missing(self) -> int:
        return sum(n for _, n in self.todo)

    def notes(self) -> list[str]:
        """Lines worth telling before the run (damaged, unreadable, held by another writer)."""
        lines = []
        if self.damaged:
            lines.append(f"{len(self.damaged)} damaged record(s) in {RUNS_DIR}/ will be moved "
                         f"to {DAMAGED_DIR}/ and trained again: {', '.join(self.damaged[:5])}"
                         f"{' ...' if len(self.damaged) > 5 else ''}")
        if self.unreadable:
            lines.append(f"{len(self.unreadable)} record(s) this hybridcv cannot read (a newer "
                         f"record_version?) are left alone: {', '.join(self.unreadable[:5])}")
        if self.held:
            holders = sorted(set(self.held.values()))
            lines.append(f"another writer is training {len(self.held)} of these tasks "
                         f"({'; '.join(holders)}); this one takes the others")
        return lines


def check_output_dir(path: str | os.PathLike) -> Path:
    """``path`` as a folder that exists or can be created, without creating it; ``ValueError``
    naming it otherwise (a file on the way, a folder that is not writable)."""
    p = Path(path)
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ValueError(f"output folder {str(p)!r}: {str(probe)!r} is a file, not a folder")
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"output folder {str(p)!r}: {str(probe)!r} is not writable")
    return p


def plan_study(study: Study, study_dir: str | os.PathLike | None = None, *,
               executor: str = "local", shard: tuple[int, int] | None = None,
               force: bool | str = False) -> StudyPlan:
    """Every check :func:`run_study` applies, writing nothing: the executor (and its extra),
    the output folder, the folder's manifest (another definition is refused unless ``force``),
    the sanity bounds of every run left to train (:meth:`hybridcv.train.description.Run.
    check_sane`), the memory each task's ensemble needs
    (:func:`hybridcv.train.guard.check_training`), and the state of every record (missing,
    damaged, unreadable) and claim."""
    from hybridcv.train.guard import check_training

    if executor not in EXECUTORS:
        raise ValueError(f"executor {executor!r} not in {list(EXECUTORS)}")
    if executor != "local":  # fail before touching anything when the extra is missing
        (dask_executor.import_jobqueue if executor == "slurm" else
         dask_executor.import_distributed)()
    out = check_output_dir(study_dir if study_dir is not None else study.output)
    check_manifest(study, out, force=force)
    tasks = study.tasks()
    if shard is not None:
        tasks = shard_tasks(tasks, *shard)
    plan = StudyPlan(out, tasks)
    has_runs = (out / RUNS_DIR).is_dir()
    checked: set[tuple[str, int]] = set()
    for t in tasks:
        states = ([record_state(out, r) for r in t.run_ids] if has_runs
                  else ["missing"] * len(t.run_ids))
        plan.damaged += [r for r, st in zip(t.run_ids, states, strict=True) if st == "damaged"]
        plan.unreadable += [r for r, st in zip(t.run_ids, states, strict=True)
                            if st == "unreadable"]
        n = sum(st in TO_TRAIN for st in states)
        if not n:
            continue
        plan.todo.append((t, n))
        if (t.label, n) not in checked:
            checked.add((t.label, n))
            try:
                t.run.check_sane()
            except ValueError as exc:
                raise ValueError(f"size {t.label}: {exc}") from None
            check_training(t.run, n, what=f"size {t.label} ({n} seeds in one ensemble)")
        info = claims.holder(out, t.task_id)
        if info is not None:
            plan.held[t.task_id] = claims.describe(info)
    return plan


# ---- running ----------------------------------------------------------------------------------
def _run_local(todo: list[tuple[Task, dict, int]], bar: ProgressBar, result: SweepResult,
               study_dir: Path) -> None:
    order = sorted(range(len(todo)), key=lambda k: (todo[k][0].cost, k))
    for task, payload, n_missing in (todo[k] for k in order):
        base = bar.value

        def step(done: float, detail: str = "", base: float = base) -> None:
            bar.set(base + done, detail)

        try:
            out = run_task(payload, progress=step)
        except Exception as exc:  # a failed task must not stop the study
            result.failed.append((task.task_id, f"{type(exc).__name__}: {exc}"))
            bar.note(f"hybridcv: task {task.task_id} failed: {type(exc).__name__}: {exc} "
                     f"(see {error_path(study_dir, task.task_id)})")
            continue
        result.add(out, n_missing)
        if out.get("left_to"):
            bar.note(f"hybridcv: task {task.task_id} is being trained by another writer "
                     f"({out['left_to']}); left to it")
            continue
        bar.done(base + n_missing, task.task_id)


def run_study(study: Study, study_dir: str | os.PathLike | None = None, *,
              executor: str = "local", workers: int | None = None,
              scheduler: str | None = None, scheduler_file: str | None = None,
              slurm: SlurmOptions | None = None, shard: tuple[int, int] | None = None,
              progress: bool | str | None = None, compile_cache: str | os.PathLike | None = None,
              force: bool | str = False,
              on_plan: Callable[[StudyPlan], None] | None = None) -> SweepResult:
    """Run (or resume) ``study`` into ``study_dir`` (default ``study.output``).

    ``shard=(i, N)`` restricts it to :func:`shard_tasks`. ``progress``: the form of the
    progress on stderr (:func:`~hybridcv.sweep.progress.progress_mode`): ``None`` a bar on a
    terminal and plain lines when stderr is redirected, ``True`` always a bar, ``"lines"``
    always lines, ``False`` nothing. ``compile_cache``: a folder for JAX's persistent compilation
    cache on every worker (None: off). ``force``: what to do with a folder's manifest of
    another definition (:func:`write_manifest`). ``on_plan(plan)`` (a :class:`StudyPlan`) is
    called once the plan is known, before any training. Every check of :func:`plan_study` runs
    before anything is written. Returns a :class:`SweepResult`; failed tasks
    are listed there (and in ``<study>/errors/``) instead of raising.
    """
    t0 = time.perf_counter()
    plan = plan_study(study, study_dir, executor=executor, shard=shard, force=force)
    out_dir = ensure_writable_dir(plan.study_dir)
    write_manifest(study, out_dir, force=force)
    for folder in (out_dir, out_dir / RUNS_DIR, out_dir / claims.CLAIMS_DIR):
        remove_stale_temps(folder)  # the temporary files of writes that were killed
    todo: list[tuple[Task, dict, int]] = []
    planned = plan.planned
    for t, n in plan.todo:
        if not claims.holder(out_dir, t.task_id):
            clear_file(error_path(out_dir, t.task_id))
        todo.append((t, task_payload(t, study, out_dir, compile_cache,
                                     progress_files=executor != "local"), n))
    n_missing = plan.n_missing
    result = SweepResult(out_dir, planned, planned - n_missing - len(plan.unreadable),
                         unreadable=len(plan.unreadable))
    if on_plan is not None:
        on_plan(plan)
    if not todo:
        result.wall_time_s = time.perf_counter() - t0
        return result
    desc = study.name if shard is None else f"{study.name} [shard {shard[0]}/{shard[1]}]"
    bar = ProgressBar(planned, planned - n_missing, progress, desc)
    try:
        if executor == "local":
            if compile_cache is not None:
                enable_compile_cache(compile_cache)
            _run_local(todo, bar, result, out_dir)
        else:
            dask_executor.run_on_dask(todo, bar, result, out_dir, executor=executor,
                                      workers=workers, scheduler=scheduler,
                                      scheduler_file=scheduler_file, slurm=slurm)
    finally:
        bar.close()
    result.wall_time_s = time.perf_counter() - t0
    return result

