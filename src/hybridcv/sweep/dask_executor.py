"""Dask executors: a LocalCluster, an existing scheduler, or SLURM jobs via dask-jobqueue.

Dask and dask-jobqueue are optional (``pip install hybridcv[dask]`` / ``hybridcv[slurm]``) and
imported here only, lazily. Each task is submitted as one Dask task running
:func:`hybridcv.sweep.worker.run_task` (most expensive first), and the worker writes its records
into the study folder itself -- so the folder must be visible to every worker (a shared file system
on a cluster). The client only watches: it draws the progress bar from the tasks' progress files
and records which tasks failed.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import uuid
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hybridcv.errors import MissingDependencyError
from hybridcv.sweep.progress import ProgressBar, SweepResult
from hybridcv.sweep.study import Task
from hybridcv.sweep.worker import note_failure, read_progress, run_task

POLL_S = 0.5
__all__ = ["MissingDependencyError", "SlurmOptions", "dask_client", "import_distributed",
           "import_jobqueue", "make_slurm_cluster", "run_on_dask", "slurm_job_script"]


@dataclass(frozen=True)
class SlurmOptions:
    """A SLURM job per Dask worker (dask-jobqueue ``SLURMCluster``); one task at a time each.

    ``cores`` CPUs and ``memory`` are reserved per job; ``gpus`` adds ``--gres=gpu:N``;
    ``prologue`` lines run before the worker starts (``module load ...``, ``source venv``);
    ``extra`` are further ``#SBATCH`` options (``--constraint=...``).
    """

    queue: str | None = None
    account: str | None = None
    walltime: str = "04:00:00"
    memory: str = "8GB"
    cores: int = 1
    gpus: int = 0
    prologue: tuple[str, ...] = ()
    extra: tuple[str, ...] = ()
    python: str = field(default_factory=lambda: sys.executable)


def import_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise MissingDependencyError(
            f"the Dask executors need dask.distributed ({exc.name or exc} is missing): "
            "install hybridcv[dask]") from None
    return distributed


def import_jobqueue() -> Any:
    import_distributed()
    try:
        import dask_jobqueue
    except ImportError as exc:
        raise MissingDependencyError(
            f"the SLURM executor needs dask-jobqueue ({exc.name or exc} is missing): "
            "install hybridcv[slurm]") from None
    return dask_jobqueue


def make_slurm_cluster(slurm: SlurmOptions, log_dir: Path | None = None) -> Any:
    """A ``SLURMCluster`` whose jobs each run one single-threaded worker (one task at a time)
    with ``slurm.cores`` CPUs, ``slurm.memory`` and ``slurm.gpus`` GPUs reserved."""
    dask_jobqueue = import_jobqueue()
    directives = list(slurm.extra)
    if slurm.gpus:
        directives.append(f"--gres=gpu:{slurm.gpus}")
    kw: dict[str, Any] = dict(
        cores=1, processes=1, job_cpu=slurm.cores, memory=slurm.memory,
        walltime=slurm.walltime, job_extra_directives=directives,
        job_script_prologue=list(slurm.prologue), python=slurm.python,
        job_name="hybridcv", silence_logs="error",
    )
    if slurm.queue:
        kw["queue"] = slurm.queue
    if slurm.account:
        kw["account"] = slurm.account
    if log_dir is not None:
        kw["log_directory"] = str(log_dir)
    return dask_jobqueue.SLURMCluster(**kw)


def slurm_job_script(slurm: SlurmOptions, log_dir: Path | None = None) -> str:
    """The job script ``--slurm`` would submit (nothing is submitted)."""
    cluster = make_slurm_cluster(slurm, log_dir)
    try:
        return cluster.job_script()
    finally:
        cluster.close()


@contextlib.contextmanager
def dask_client(executor: str, workers: int | None, scheduler: str | None,
                scheduler_file: str | None, slurm: SlurmOptions | None,
                log_dir: Path | None) -> Iterator[Any]:
    """A connected ``distributed.Client`` (and the cluster it started, closed on exit)."""
    distributed = import_distributed()
    cluster = None
    if executor == "slurm":
        cluster = make_slurm_cluster(slurm or SlurmOptions(), log_dir)
        cluster.scale(jobs=workers or 1)
        client = distributed.Client(cluster)
    elif scheduler or scheduler_file:
        if scheduler and scheduler_file:
            raise ValueError("give either --scheduler or --scheduler-file, not both")
        if scheduler_file and not Path(scheduler_file).is_file():
            raise FileNotFoundError(f"scheduler file {scheduler_file!r} not found")
        try:
            client = (distributed.Client(scheduler_file=scheduler_file, timeout="30s")
                      if scheduler_file else distributed.Client(scheduler, timeout="30s"))
        except (OSError, TimeoutError) as exc:
            raise OSError(f"cannot reach the Dask scheduler at "
                          f"{scheduler or scheduler_file!r}: {exc}") from None
    else:
        n = workers or 1
        if n < 1:
            raise ValueError(f"--workers must be >= 1, got {n}")
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                           dashboard_address=None,
                                           silence_logs=logging.ERROR)
        client = distributed.Client(cluster)
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()


def run_on_dask(todo: list[tuple[Task, dict, int]], bar: ProgressBar, result: SweepResult,
                study_dir: Path, *, executor: str, workers: int | None,
                scheduler: str | None, scheduler_file: str | None,
                slurm: SlurmOptions | None) -> None:
    """Submit every task to a Dask cluster and wait, updating ``bar`` and ``result``."""
    distributed = import_distributed()
    base = bar.value
    with dask_client(executor, workers, scheduler, scheduler_file, slurm,
                     study_dir / "slurm-logs") as client:
        token = uuid.uuid4().hex[:8]
        order = sorted(range(len(todo)), key=lambda k: (-todo[k][0].cost, k))
        futures: dict[Any, tuple[Task, dict, int]] = {}
        for rank, k in enumerate(order):
            task, payload, n = todo[k]
            fut = client.submit(run_task, payload, key=f"hybridcv-{task.task_id}-{token}",
                                pure=False, priority=len(order) - rank, retries=0)
            futures[fut] = todo[k]
        pending = set(futures)
        finished = 0.0
        try:
            while pending:
                try:
                    done = distributed.wait(pending, timeout=POLL_S,
                                            return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    done = set()
                finished_now = []
                for fut in done:
                    pending.discard(fut)
                    task, payload, n = futures[fut]
                    if fut.status == "finished":
                        result.add(fut.result(), n)
                        finished_now.append(task.task_id)
                    else:
                        exc = fut.exception()
                        note_failure(study_dir, task, payload, exc)
                        result.failed.append((task.task_id, f"{type(exc).__name__}: {exc}"))
                        bar.note(f"hybridcv: task {task.task_id} failed: "
                                 f"{type(exc).__name__}: {exc}")
                    finished += n
                running = sum(min(read_progress(study_dir, futures[f][0].task_id),
                                  futures[f][2]) for f in pending)
                for task_id in finished_now:
                    bar.done(base + finished + running, task_id)
                bar.set(base + finished + running)
        except BaseException:
            client.cancel(list(pending))
            raise
