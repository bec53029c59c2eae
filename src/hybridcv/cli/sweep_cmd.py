"""``hybridcv sweep``: run a study (many sizes x seeds), show its status, collect its table.

A thin wrapper around :mod:`hybridcv.sweep` (study files, executors, results). Nothing heavy is
imported at top level.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from hybridcv.cli.common import (
    add_beyond_args,
    add_executor_args,
    beyond_settings,
    executor_of,
    options_from_args,
    run_study_args,
    slurm_of,
)

NAME = "sweep"

DESCRIPTION = """\
Run a study -- every network size of a grid, several seeds each -- and keep its results in a
study folder: one small JSON record per finished run (runs/<run_id>.json, written atomically),
a manifest (study.json) and, for failed tasks, errors/<task>.json. Running a study again skips
finished runs, so an interrupted study (Ctrl-C, a lost job, even kill -9) resumes where it
stopped, with no run lost or duplicated."""

EPILOG = """\
study files (TOML; the packaged ones can be named: paper, paper-subset, question-316, smoke,
compare, cutoff-study):
  name = "mystudy"               # default: the file name
  output = "studies/mystudy"     # relative to the working directory; --output overrides
  chunk_size = 10                # seeds per task: one task = one size x a chunk of seeds,
                                 # trained as one vmapped ensemble
  [train]                        # epochs, batch_size, learning_rate, l1, adam_eps, gradient
  epochs = 200
  [beyond]                       # loss, detector_efficiency, shots, train_noise_bits
  [[group]]                      # a grid: modes x layers (x cutoffs), repeatable
  kind = "hybrid"                # or "classical" (no cutoffs)
  modes = [2, 3]
  layers = [1, 2, 3]
  cutoffs = [5, 8, 11]
  seeds = 10                     # seeds 0..9, or an explicit list [0, 5, 7]
  # optional spec keys: hybrid a_max, encoding_order, amplitude_init, legacy_block_scaling,
  # dtype; classical input_activation

executors (all write into the same study folder, which workers must see):
  (default)                 in this process, one task after another
  --workers N               a Dask LocalCluster of N processes, one thread each
  --scheduler tcp://H:P     an existing Dask cluster (or --scheduler-file F)
  --slurm                   SLURM jobs through dask-jobqueue: --workers jobs, each with
                            --cores, --memory, --gpus, --walltime, on --queue / --account
  --shard i/N               only the i-th of N deterministic slices (0 <= i < N), for plain
                            job arrays; combine with any executor

examples:
  hybridcv sweep run smoke --output /tmp/smoke         # 6 tiny networks, ~30 s
  hybridcv sweep run paper --dry-run                   # what the paper's study would train
  hybridcv sweep run paper --workers 2
  hybridcv sweep run paper --slurm --workers 20 --queue gpu --gpus 1 --print-job-script
  sbatch --array=0-9 --wrap 'hybridcv sweep run paper --shard $SLURM_ARRAY_TASK_ID/10'
  hybridcv sweep status studies/paper
  hybridcv sweep collect studies/paper                 # results.parquet + results.csv

exit status: 0 success, 1 some tasks failed (see 'sweep status'), 2 bad input,
130 interrupted (finished runs are kept)."""


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` subparser (``run``, ``status``, ``collect``, ``restore``) and set
    ``func=run``."""
    p = subparsers.add_parser(
        NAME, help="run a study of many networks, show its status, collect its table",
        description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="sweep_command", metavar="ACTION", required=True)

    r = sub.add_parser("run", help="run or resume a study",
                       description="Run or resume a study (see 'hybridcv sweep --help').",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("study", metavar="STUDY",
                   help="study TOML file, or the name of a packaged study (paper, paper-subset, "
                        "question-316, smoke)")
    r.add_argument("--output", "-o", metavar="DIR",
                   help="study folder (default: the file's 'output')")
    add_beyond_args(r)  # the same flags as train/compare; they override [beyond]
    add_executor_args(r, compile_cache=True)
    o = r.add_argument_group("other")
    o.add_argument("--dry-run", action="store_true",
                   help="print the study and the tasks that would run, train nothing")
    o.add_argument("--force", action="store_true",
                   help="replace the manifest of a folder holding another study definition")
    bar = o.add_mutually_exclusive_group()
    bar.add_argument("--progress", action="store_true",
                     help="always draw the progress bar (default: only on a terminal)")
    bar.add_argument("--no-progress", action="store_true", help="no progress bar")
    o.add_argument("--print-job-script", action="store_true",
                   help="with --slurm: print the job script and exit without submitting anything")
    r.set_defaults(func=run)

    st = sub.add_parser("status", help="done / pending / failed runs per size",
                        description="Show done / pending / failed runs per size of a study "
                                    "folder. Failed: the task raised (errors/<task>.json); a "
                                    "rerun retries it.")
    st.add_argument("dir", metavar="DIR", help="study folder (or a study file: its output)")
    st.add_argument("--json", action="store_true", help="print JSON instead of a table")
    st.set_defaults(func=run)

    c = sub.add_parser("collect", help="write the table of all runs (Parquet and CSV), or "
                                       "every record in one file",
                       description="Write one table of every run in a study folder, a row per "
                                   "run: kind, modes, layers, cutoff, n_params, seed, "
                                   "max_val_acc (over epochs), final_val_acc, final_train_acc, "
                                   "min_trace, wall_time_s, run_id and more. --format records "
                                   "writes every full record instead (metrics per epoch, initial "
                                   "and final parameters, a_max, trace, timings, versions) into "
                                   "one compact PREFIX.jsonl.gz with the study's manifest, which "
                                   "report, noise and export read like the folder.")
    c.add_argument("dir", metavar="DIR", help="study folder")
    c.add_argument("--output", "-o", metavar="PREFIX",
                   help="write PREFIX.parquet / PREFIX.csv / PREFIX.jsonl.gz (default "
                        "DIR/results)")
    c.add_argument("--format", default=None, metavar="LIST",
                   help="comma-separated: parquet, csv, records (default parquet,csv; CSV only, "
                        "with a note, where pyarrow is not installed)")
    c.set_defaults(func=run)

    rs = sub.add_parser("restore", help="write a records bundle back into a study folder",
                        description="Write every record of a bundle (from 'sweep collect "
                                    "--format records') into a study folder, with the study's "
                                    "manifest, so that 'sweep run' resumes the study where the "
                                    "bundle stopped. Records already in the folder are kept.")
    rs.add_argument("bundle", metavar="BUNDLE", help="records bundle (*.jsonl.gz)")
    rs.add_argument("--output", "-o", metavar="DIR", required=True, help="study folder")
    rs.set_defaults(func=run)
    return p


def _study_dir(arg: str) -> Path:
    p = Path(arg)
    if p.is_dir() or "/" in arg or not arg:
        return p
    from hybridcv.sweep.study_file import load_study

    try:
        return load_study(arg).output
    except FileNotFoundError:
        return p


def run_run(args: argparse.Namespace) -> int:
    from hybridcv.sweep.executors import parse_shard, shard_tasks
    from hybridcv.sweep.study_file import load_study
    from hybridcv.sweep.worker import missing

    study = load_study(args.study)
    if args.output:
        study = study.with_output(args.output)
    options_from_args(args)  # checks the flags, naming them
    study = study.with_beyond(**beyond_settings(args))
    shard = parse_shard(args.shard) if args.shard else None
    executor = executor_of(args)
    slurm = slurm_of(args)
    if args.print_job_script:
        if executor != "slurm":
            raise ValueError("--print-job-script needs --slurm")
        from hybridcv.sweep.dask_executor import slurm_job_script

        print(slurm_job_script(slurm, Path(study.output).resolve() / "slurm-logs"))
        return 0
    if args.dry_run:
        print(study.summary())
        tasks = study.tasks() if shard is None else shard_tasks(study.tasks(), *shard)
        out = Path(study.output)
        n_missing = 0
        print(f"tasks{'' if shard is None else f' of shard {args.shard}'}: {len(tasks)}")
        for t in tasks:
            m = len(missing(out, t)) if out.is_dir() else len(t.seeds)
            n_missing += m
            print(f"  {t.task_id:<30} {len(t.seeds):>3} runs, {m:>3} to train")
        print(f"{n_missing} runs to train with the {executor} executor")
        return 0
    progress = False if args.no_progress else True if args.progress else None
    return 0 if run_study_args(study, args, progress=progress, force=args.force).ok else 1


def run_status(args: argparse.Namespace) -> int:
    from hybridcv.sweep.results import study_status

    st = study_status(_study_dir(args.dir))
    print(json.dumps(st.to_dict(), indent=2) if args.json else st.format())
    return 0


def run_collect(args: argparse.Namespace) -> int:
    from hybridcv.sweep.results import collect_table, write_records_bundle, write_table

    if args.format is None:
        try:
            import pyarrow  # noqa: F401

            args.format = "parquet,csv"
        except ImportError:
            print("hybridcv: pyarrow is not installed (install hybridcv[parquet]); writing CSV "
                  "only", file=sys.stderr)
            args.format = "csv"
    formats = tuple(f.strip() for f in args.format.split(",") if f.strip())
    bad = [f for f in formats if f not in ("parquet", "csv", "records")]
    if bad or not formats:
        raise ValueError(f"--format {args.format!r}: allowed values are parquet, csv, records")
    base = _study_dir(args.dir)
    prefix = Path(args.output) if args.output else base / "results"
    paths: list[Path] = []
    tables = tuple(f for f in formats if f != "records")
    n = None
    if tables:
        df = collect_table(base)
        paths += write_table(df, prefix, tables)
        n = len(df)
    if "records" in formats:
        bundle, n = write_records_bundle(base, prefix, command=args.command_line)
        paths.append(bundle)
    print(f"{n} runs -> {', '.join(map(str, paths))}")
    return 0


def run_restore(args: argparse.Namespace) -> int:
    from hybridcv.sweep.results import restore_records_bundle

    written, present = restore_records_bundle(args.bundle, args.output)
    print(f"{written} records restored into {args.output} ({present} were already there)")
    return 0


ACTIONS = {"run": run_run, "status": run_status, "collect": run_collect,
           "restore": run_restore}


def run(args: argparse.Namespace) -> int:
    """Execute ``hybridcv sweep ACTION``; returns the exit code."""
    return ACTIONS[args.sweep_command](args)
