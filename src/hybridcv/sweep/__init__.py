"""Studies: frozen study specs with stable run ids, the one training driver (a task: one size x a
chunk of seeds as one ensemble), executors (in-process, Dask, SLURM, shards), and a study
folder's status and table of runs.

Modules: ``study`` (sizes, tasks, runs, one network as a study), ``study_file`` (the TOML
schema, validation, packaged studies, adapting them to the CLI's settings), ``worker``
(the driver that trains a task and writes its records), ``executors`` (running a study's tasks,
the manifest), ``dask_executor`` (Dask and SLURM), ``progress`` (the progress bar and tally),
``results`` (status and the run table).
"""

from hybridcv.sweep.executors import (
    EXECUTORS,
    MissingDependencyError,
    SlurmOptions,
    parse_shard,
    read_manifest,
    run_study,
    shard_tasks,
    write_manifest,
)
from hybridcv.sweep.progress import SweepResult
from hybridcv.sweep.results import collect_table, study_status, write_table
from hybridcv.sweep.study import Run, Size, Study, Task, single_network_study
from hybridcv.sweep.study_file import configure, load_study, packaged_studies, study_from_dict
from hybridcv.sweep.worker import default_compile_cache, run_task, train_task

__all__ = [
    "EXECUTORS", "MissingDependencyError", "Run", "Size", "SlurmOptions", "Study", "SweepResult",
    "Task", "collect_table", "configure", "default_compile_cache", "load_study",
    "packaged_studies", "parse_shard", "read_manifest", "run_study", "run_task", "shard_tasks",
    "single_network_study", "study_from_dict", "study_status", "train_task", "write_manifest",
    "write_table",
]
