"""Shared CLI pieces: the network, training, run-option and executor flags, running a
command's study (every training command is a study: resumable, distributable, with every run
option), and the one vocabulary of outputs every command speaks:

``--output/-o``  where a command writes its files; every command that writes files has a
                 default (shown in its ``--help``), so none requires it. ``--out`` is kept as a
                 hidden alias of the same flag (:func:`add_output_arg`).
``--json``       the command's result as one JSON object on stdout (strict JSON: an undefined
                 number is ``null``), nothing else on stdout (:func:`add_result_args`,
                 :func:`emit`).
``--quiet/-q``   nothing on stdout and no progress or notes on stderr: only warnings and errors.
progress         a bar when stderr is a terminal, plain periodic lines when it is redirected
                 (:mod:`hybridcv.sweep.progress`), nothing with ``-q``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


# ---- the output vocabulary -------------------------------------------------------------------
def add_output_arg(p: argparse.ArgumentParser | Any, help: str, *, default: Any = None,
                   metavar: str = "DIR", required: bool = False) -> None:
    """``--output/-o`` (``dest="output"``) with ``--out`` as a hidden alias of it, so command
    lines written before the flags were unified keep working. ``help`` names the default."""
    p.add_argument("--output", "-o", dest="output", metavar=metavar, default=default,
                   required=required, help=help)
    p.add_argument("--out", dest="output", metavar=metavar, default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)


def add_result_args(p: argparse.ArgumentParser,
                    json_help: str = "print the result as one JSON object on stdout "
                                     "(nothing else goes to stdout)",
                    quiet_help: str = "print nothing but warnings and errors (no result, no "
                                      "progress, no notes)") -> None:
    """``--json`` and ``--quiet/-q`` (one or the other) of a command that prints a result."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--json", action="store_true", help=json_help)
    g.add_argument("--quiet", "-q", action="store_true", help=quiet_help)


def is_quiet(args: argparse.Namespace) -> bool:
    """Whether ``--quiet`` was given."""
    return bool(getattr(args, "quiet", False))


def wants_json(args: argparse.Namespace) -> bool:
    """Whether ``--json`` was given."""
    return bool(getattr(args, "json", False))


def emit(args: argparse.Namespace, text: str | None, data: Any, what: str = "the result"
         ) -> None:
    """Print a command's result: ``data`` as strict JSON with ``--json`` (NaN and inf as
    ``null``), nothing with ``--quiet``, else ``text`` (when not ``None``)."""
    if is_quiet(args):
        return
    if wants_json(args):
        from hybridcv.io import dumps_json, json_safe

        print(dumps_json(json_safe(data), indent=2, what=what))
    elif text is not None:
        print(text)


def say(args: argparse.Namespace, text: str) -> None:
    """A line of the human-readable result on stdout: not with ``--json`` (the JSON object is
    the whole of stdout) nor with ``--quiet``."""
    if not (is_quiet(args) or wants_json(args)):
        print(text)


def note(args: argparse.Namespace, text: str) -> None:
    """An informational line on stderr (what a command is about to do, what it skipped); not
    with ``--quiet``."""
    if not is_quiet(args):
        print(text, file=sys.stderr)


def progress_of(args: argparse.Namespace) -> bool | None:
    """The progress form of a command (:func:`hybridcv.sweep.progress.progress_mode`): nothing
    with ``--quiet``, else a bar on a terminal and plain lines when stderr is redirected."""
    return False if is_quiet(args) else None


# ---- networks and training -------------------------------------------------------------------
def add_network_args(p: argparse.ArgumentParser, kind: bool = True) -> None:
    """``--kind --modes --layers --cutoff --a-max --encoding-order`` and related options."""
    if kind:
        p.add_argument("--kind", default="hybrid", help="hybrid (default) or classical")
    p.add_argument("--modes", type=int, default=2, help="qumodes M (default 2)")
    p.add_argument("--layers", type=int, default=1, help="CV layers L (default 1)")
    p.add_argument("--cutoff", type=int, default=11,
                   help="per-mode Fock cutoff D >= 2 for hybrid nets (default 11)")
    p.add_argument("--a-max", type=float, default=None,
                   help="encoding amplitude bound; default: the cached trace-threshold search")
    p.add_argument("--encoding-order", default="SDK", choices=["SDK", "DSK"],
                   help="encoding gate order per mode (default SDK: Methods and code)")
    p.add_argument("--amplitude-init", default=None, choices=["uniform", "constant"],
                   help="CV amplitude init: uniform on [0, a_max] or constant a_max (default: "
                        "the protocol's; paper-text uniform, paper-code constant)")
    p.add_argument("--classical-input", default=None, choices=["relu", "linear"],
                   help="activation after the classical input layer (default: the protocol's; "
                        "paper-text relu, paper-code linear)")
    p.add_argument("--dtype", default="complex64", choices=["complex64", "complex128"],
                   help="complex dtype of the hybrid's Fock states (default complex64; "
                        "complex128 trains with 64-bit JAX)")


def add_protocol_arg(p: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--protocol NAME``: the packaged protocol (or a protocol TOML file) whose settings are
    the defaults of the network and training flags (:mod:`hybridcv.protocol`)."""
    p.add_argument("--protocol", default=default, metavar="NAME",
                   help="paper-text (the paper's text; the default) or paper-code (the authors' "
                        "code behind the figures: lr 5e-3, L2 0.1, block scaling, constant "
                        "init, linear classical input, one-hot split; docs/method.md §12), or a "
                        "protocol TOML file; explicit flags win over it")


def protocol_of(args: argparse.Namespace):
    """The :class:`~hybridcv.protocol.Protocol` of ``--protocol`` (the default one without)."""
    from hybridcv.protocol import load_protocol

    name = getattr(args, "protocol", None)
    try:
        return load_protocol(name)
    except ValueError as exc:
        raise ValueError(f"--protocol: {exc}") from None


def add_train_args(p: argparse.ArgumentParser, epochs: int = 200, seeds: int = 10) -> None:
    """``--protocol --seeds --first-seed --epochs --lr --batch-size --l1 --l2 --split
    --gradient --checkpoint-epochs``."""
    add_protocol_arg(p)
    p.add_argument("--seeds", type=int, default=seeds, help=f"number of seeds (default {seeds})")
    p.add_argument("--first-seed", type=int, default=0,
                   help="seeds are FIRST..FIRST+N-1 (default 0)")
    p.add_argument("--epochs", type=int, default=epochs, help=f"epochs (default {epochs})")
    p.add_argument("--lr", type=float, default=None,
                   help="Adam learning rate (default: the protocol's; paper-text 1e-3, "
                        "paper-code 5e-3)")
    p.add_argument("--batch-size", type=int, default=32,
                   help="minibatch size (default 32)")
    p.add_argument("--l1", type=float, default=None,
                   help="L1 weight on CV-layer r and a (default: the protocol's; paper-text "
                        "0.01, paper-code 0)")
    p.add_argument("--l2", type=float, default=None,
                   help="L2 weight on CV-layer r and a (default: the protocol's; paper-text 0, "
                        "paper-code 0.1)")
    p.add_argument("--split", default=None, choices=["integer", "onehot"],
                   help="stratification of the 700/300 split: on the integer labels or the "
                        "one-hot rows (default: the protocol's; paper-text integer, paper-code "
                        "onehot)")
    p.add_argument("--gradient", default="autodiff", choices=["autodiff", "parameter_shift"],
                   help="quantum-layer gradient: autodiff (default) or parameter_shift (the "
                        "hardware-compatible shift rules; much slower in simulation; hybrid "
                        "networks only: beside them a classical one trains by backprop)")
    p.add_argument("--checkpoint-epochs", default="", metavar="LIST",
                   help="also keep the parameters after these epochs in each record, e.g. "
                        "'1,195' ('last' = --epochs; 0 and the last are always kept); "
                        "noise, export and wigner take them with --epoch")


def add_run_selection_args(p: argparse.ArgumentParser) -> None:
    """``--run-id --seed --modes --layers --cutoff --initial --epoch``: one hybrid run of a
    source and the parameters to take from it (``export``, ``wigner``; :func:`selected_hybrid`)."""
    p.add_argument("--run-id", default=None, help="the run with this id (16 hex digits)")
    p.add_argument("--seed", type=int, default=None, help="the run with this seed")
    p.add_argument("--modes", type=int, help="pick among the runs with M qumodes")
    p.add_argument("--layers", type=int, help="pick among the runs with L CV layers")
    p.add_argument("--cutoff", type=int, help="pick among the runs with this Fock cutoff")
    p.add_argument("--initial", action="store_true",
                   help="the untrained (initial) parameters instead of the final ones")
    add_epoch_arg(p)


def selected_hybrid(args: argparse.Namespace) -> dict:
    """The hybrid record of ``args.source`` that :func:`add_run_selection_args`' flags pick,
    its ``params`` those of ``--epoch`` (:func:`hybridcv.records.record_at_epoch`)."""
    from hybridcv.records import record_at_epoch, records_or_file, select_hybrid

    if args.initial and args.epoch is not None:
        raise ValueError("--initial and --epoch: give one (--initial is --epoch 0)")
    record = select_hybrid(records_or_file(args.source), str(args.source), run_id=args.run_id,
                           seed=args.seed, modes=args.modes, layers=args.layers,
                           cutoff=args.cutoff)
    return record_at_epoch(record, args.epoch)


def add_epoch_arg(p: argparse.ArgumentParser) -> None:
    """``--epoch N``: use a record's parameters after epoch N (a checkpoint)."""
    p.add_argument("--epoch", type=int, default=None, metavar="N",
                   help="the network's parameters after epoch N (0 = untrained; other than 0 "
                        "and the last, the run needs --checkpoint-epochs N; default: the last)")


def check_epoch_kept(epoch: int | None, config: Any) -> None:
    """A training command's ``--epoch`` must be one its records will hold (0, the last, or one
    of ``--checkpoint-epochs``): checked before anything trains."""
    if epoch is not None and epoch not in {0, config.epochs, *config.checkpoint_epochs}:
        raise ValueError(f"--epoch {epoch}: the records will hold epochs "
                         f"{sorted({0, config.epochs, *config.checkpoint_epochs})}; add "
                         f"--checkpoint-epochs {epoch}")


def spec_from_args(args: argparse.Namespace, kind: str | None = None):
    """The network of the flags, under ``--protocol`` (a flag given wins over it)."""
    from hybridcv.models.spec import check_sane, make_spec

    kind = kind or args.kind
    protocol = protocol_of(args)
    if kind == "hybrid":
        base = protocol.spec_options("hybrid")
        init = args.amplitude_init or base["amplitude_init"]
        spec = make_spec("hybrid", modes=args.modes, layers=args.layers, cutoff=args.cutoff,
                         a_max=args.a_max, encoding_order=args.encoding_order,
                         amplitude_init=init, dtype=args.dtype,
                         legacy_block_scaling=base["legacy_block_scaling"])
    elif kind == "classical":
        spec = make_spec("classical", modes=args.modes, layers=args.layers,
                         input_activation=args.classical_input
                         or protocol.spec_options("classical")["input_activation"])
    else:
        raise ValueError(f"unknown kind {kind!r}; allowed: hybrid, classical")
    check_sane(spec)  # a network that cannot be meant is refused before anything starts
    return spec


def train_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The ``TrainConfig`` settings that :func:`add_train_args`' flags give (a study's
    ``[train]`` table): the flags set, ``None`` for those left to the protocol."""
    def number(v: Any) -> float | None:
        return None if v is None else float(v)

    settings = {"epochs": args.epochs, "batch_size": args.batch_size,
                "learning_rate": number(getattr(args, "lr", None)),
                "l1": number(getattr(args, "l1", None)), "l2": number(getattr(args, "l2", None)),
                "split": getattr(args, "split", None),
                "gradient": getattr(args, "gradient", "autodiff")}
    if getattr(args, "checkpoint_epochs", ""):
        from hybridcv.fock.validate import check_positive_int
        from hybridcv.train.config import parse_epochs

        check_positive_int("epochs", args.epochs)
        settings["checkpoint_epochs"] = list(parse_epochs(args.checkpoint_epochs, args.epochs))
    return settings


def config_from_args(args: argparse.Namespace):
    """The :class:`~hybridcv.train.config.TrainConfig` of the flags under ``--protocol`` (a flag
    given wins over it), keeping the checkpoints of the protocol's Fig. 2 epochs too, with the
    noise-aware bits of ``--train-noise-bits``."""
    from hybridcv.fock.validate import check_positive_int
    from hybridcv.train.config import TrainConfig

    protocol = protocol_of(args)
    given = {k: v for k, v in train_settings(args).items() if v is not None}
    check_positive_int("epochs", given["epochs"])
    given["checkpoint_epochs"] = tuple(sorted(
        {*given.get("checkpoint_epochs", ()), *protocol.checkpoint_epochs(given["epochs"])}))
    beyond = beyond_from_args(args)
    config = TrainConfig(**{**protocol.train_settings(), **given},
                         train_noise_bits=beyond.get("train_noise_bits"))
    config.check_sane()
    return config


def run_from_args(args: argparse.Namespace, kind: str | None = None):
    """The one :class:`~hybridcv.train.description.Run` of a training command's flags: the
    network (:func:`spec_from_args`), its physics (``--loss --detector-efficiency --shots``),
    its training (:func:`config_from_args`), ``--protocol`` and ``--kernel``."""
    from hybridcv.models.physics import Physics
    from hybridcv.train.description import Run

    spec = spec_from_args(args, kind)
    physics = Physics.from_record(beyond_from_args(args))
    return Run(spec, config_from_args(args), physics.for_kind(spec.kind), protocol_of(args),
               getattr(args, "kernel", None))


def seeds_from_args(args: argparse.Namespace) -> list[int]:
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    if args.first_seed < 0:
        raise ValueError(f"--first-seed must be >= 0, got {args.first_seed}")
    return list(range(args.first_seed, args.first_seed + args.seeds))


# ---- run options -----------------------------------------------------------------------------
def add_beyond_args(p: argparse.ArgumentParser) -> None:
    """``--loss --detector-efficiency --shots --train-noise-bits`` (beyond the paper)."""
    g = p.add_argument_group("beyond the paper: loss, shot noise, noise-aware training")
    g.add_argument("--loss", type=float, default=None, metavar="ETA",
                   help="photon-loss transmissivity in [0, 1] after each CV layer (hybrid only; "
                        "default: lossless)")
    g.add_argument("--detector-efficiency", type=float, default=None, metavar="ETA",
                   help="homodyne detection efficiency in [0, 1] (loss before detection; "
                        "hybrid only; default 1)")
    g.add_argument("--shots", type=int, default=None, metavar="N",
                   help="finite-shot homodyne readout: mean of N samples per mode "
                        "(straight-through gradient; hybrid only; default: exact <x>)")
    g.add_argument("--train-noise-bits", type=float, default=None, metavar="B",
                   help="noise-aware training: fresh Gaussian weight noise at B effective bits "
                        "(paper Eq. 2 ranges) on every step")


#: the beyond-the-paper flags, by their record key (a study's ``[beyond]`` table)
BEYOND_FLAGS = {"loss": "--loss", "detector_efficiency": "--detector-efficiency",
                "shots": "--shots", "train_noise_bits": "--train-noise-bits"}


def beyond_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The :func:`add_beyond_args` flags under their record keys (``None``: not given)."""
    return {k: getattr(args, k, None) for k in BEYOND_FLAGS}


def beyond_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The beyond-the-paper flags given, validated (the physics and noise-aware training's
    bits), under their record keys; a bad value is a ``ValueError``/``TypeError`` naming the
    flag."""
    from hybridcv.models.physics import Physics
    from hybridcv.train.config import TrainConfig

    given = {k: v for k, v in beyond_settings(args).items() if v is not None}
    try:
        physics = Physics.from_record(given)
        if "train_noise_bits" in given:
            TrainConfig(train_noise_bits=given["train_noise_bits"])
    except (TypeError, ValueError) as exc:
        text = str(exc)
        for key, flag in {"transmissivity": "--loss", **BEYOND_FLAGS}.items():
            if text.startswith(key + " "):
                text = flag + text[len(key):]
        raise type(exc)(text) from None
    out = physics.to_record()
    if "train_noise_bits" in given:
        out["train_noise_bits"] = float(given["train_noise_bits"])
    return out


# ---- running a study -------------------------------------------------------------------------
def add_executor_args(p: argparse.ArgumentParser, compile_cache: bool = False) -> None:
    """Where a command's study runs: in this process (default), on Dask, on SLURM or as one
    shard of a job array, and whether JAX's persistent compilation cache is used: by default
    with ``compile_cache`` (``--no-compile-cache`` turns it off; ``sweep run``, whose sizes train
    in several chunks), else only with ``--compile-cache`` (the one-ensemble-per-size commands)."""
    g = p.add_argument_group("executors (every command's training is a resumable study)")
    g.add_argument("--workers", "-w", type=int, metavar="N",
                   help="Dask LocalCluster of N worker processes (with --slurm: N jobs)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="join a running Dask scheduler (tcp://host:port)")
    g.add_argument("--scheduler-file", metavar="FILE",
                   help="join the Dask scheduler described by FILE")
    g.add_argument("--shard", metavar="i/N",
                   help="run only the i-th (0-based) of N deterministic slices of the tasks")
    if compile_cache:
        g.add_argument("--no-compile-cache", dest="compile_cache", action="store_false",
                       help="do not use JAX's persistent compilation cache "
                            "(default: under $HYBRIDCV_CACHE_DIR or ~/.cache/hybridcv)")
    else:
        g.add_argument("--compile-cache", dest="compile_cache", action="store_true",
                       help="use JAX's persistent compilation cache (under $HYBRIDCV_CACHE_DIR "
                            "or ~/.cache/hybridcv), so a rerun compiles nothing")
    s = p.add_argument_group("SLURM (dask-jobqueue)")
    s.add_argument("--slurm", action="store_true", help="run the workers as SLURM jobs")
    s.add_argument("--queue", metavar="PARTITION", help="SLURM partition")
    s.add_argument("--account", metavar="ACCOUNT", help="SLURM account")
    s.add_argument("--walltime", default="04:00:00", metavar="HH:MM:SS",
                   help="per job (default 04:00:00)")
    s.add_argument("--memory", default="8GB", metavar="MEM", help="per job (default 8GB)")
    s.add_argument("--cores", type=int, default=1, metavar="N",
                   help="CPUs per job (default 1; each job runs one task at a time)")
    s.add_argument("--gpus", type=int, default=0, metavar="N", help="GPUs per job (--gres)")
    s.add_argument("--job-prologue", action="append", default=[], metavar="CMD",
                   help="shell line run before the worker, e.g. 'module load cuda' (repeatable)")
    s.add_argument("--job-extra", action="append", default=[], metavar="OPT",
                   help="extra #SBATCH option, e.g. --constraint=v100 (repeatable)")


def executor_of(args: argparse.Namespace) -> str:
    """``local``, ``dask`` or ``slurm`` from the executor flags."""
    if args.slurm:
        if args.scheduler or args.scheduler_file:
            raise ValueError("--slurm starts its own scheduler; drop --scheduler/--scheduler-file")
        return "slurm"
    if args.workers is not None or args.scheduler or args.scheduler_file:
        return "dask"
    return "local"


def slurm_of(args: argparse.Namespace):
    """The :class:`~hybridcv.sweep.dask_executor.SlurmOptions` of the SLURM flags (checked)."""
    from hybridcv.sweep.dask_executor import SlurmOptions

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    for name, low in (("cores", 1), ("gpus", 0)):
        v = getattr(args, name)
        if v < low:
            raise ValueError(f"--{name} must be >= {low}, got {v}")
    return SlurmOptions(queue=args.queue, account=args.account, walltime=args.walltime,
                        memory=args.memory, cores=args.cores, gpus=args.gpus,
                        prologue=tuple(args.job_prologue), extra=tuple(args.job_extra))


def run_study_args(study: Any, args: argparse.Namespace, progress: bool | str | None,
                   force: bool | str = False) -> Any:
    """Run (or resume) ``study`` into its output folder with the executor flags; the plan and
    the outcome go to stderr (not with ``--quiet``; failed tasks always), the progress in the
    form ``progress`` asks (:func:`hybridcv.sweep.progress.progress_mode`). Returns the
    :class:`~hybridcv.sweep.progress.SweepResult`."""
    from hybridcv.sweep.executors import parse_shard, run_study
    from hybridcv.sweep.worker import default_compile_cache

    executor = executor_of(args)
    slurm = slurm_of(args)
    shard = parse_shard(args.shard) if args.shard else None
    compile_cache = default_compile_cache() if args.compile_cache else None

    def on_plan(plan: Any) -> None:
        note(args, f"hybridcv: study {study.name!r} -> {study.output}: {plan.n_missing} runs "
                   f"to train in {len(plan.todo)} tasks ({executor} executor)")
        for line in plan.notes():
            note(args, f"hybridcv: {line}")

    result = run_study(study, study.output, executor=executor, workers=args.workers,
                       scheduler=args.scheduler, scheduler_file=args.scheduler_file,
                       slurm=slurm, shard=shard, progress=progress,
                       compile_cache=compile_cache, force=force, on_plan=on_plan)
    note(args, f"hybridcv: {format_result(result)}")
    for tid, msg in result.failed:
        print(f"  failed: {tid}: {msg}", file=sys.stderr)
    for path in result.moved_aside:
        note(args, f"  damaged record moved aside (kept): {path}")
    if result.failed:
        print(f"hybridcv: see 'hybridcv sweep status {study.output}'; run again to retry",
              file=sys.stderr)
    return result


def format_result(result: Any) -> str:
    """One line: what a study run did (trained, diverged, already done, left to another writer,
    failed)."""
    parts = [f"{result.trained} runs trained"
             + (f" ({result.diverged} diverged)" if result.diverged else ""),
             f"{result.already_done} already done"]
    if result.unreadable:
        parts.append(f"{result.unreadable} unreadable (left alone)")
    if result.left:
        holders = "; ".join(sorted({h for _, h, _ in result.left}))
        parts.append(f"{sum(n for *_, n in result.left)} runs in {len(result.left)} tasks left "
                     f"to another writer ({holders})")
    parts.append(f"{len(result.failed)} tasks failed")
    return ", ".join(parts) + f", {result.wall_time_s:.1f} s"


def diverged_outcome(records: list[dict], what: str = "runs") -> tuple[list[dict], int | None]:
    """``(records that trained, exit code or None)``: with every record diverged a message on
    stderr and :data:`~hybridcv.cli.app.EXIT_DIVERGED`; with some, a warning naming them."""
    from hybridcv.records import is_diverged

    ok = [r for r in records if not is_diverged(r)]
    bad = [r for r in records if is_diverged(r)]
    if bad:
        seeds = ", ".join(f"seed {r['seed']} (epoch {r.get('diverged_epoch')})" for r in bad[:8])
        more = " ..." if len(bad) > 8 else ""
        if not ok:
            print(f"hybridcv: error: every one of the {len(bad)} {what} diverged (a non-finite "
                  f"loss or parameter: {seeds}{more}); the records say status 'diverged'. Lower "
                  "--lr or --a-max", file=sys.stderr)
            return ok, EXIT_DIVERGED
        print(f"hybridcv: warning: {len(bad)} of {len(records)} {what} diverged ({seeds}{more});"
              " they are recorded with status 'diverged' and left out of the summary",
              file=sys.stderr)
    return ok, None


#: exit code of a command whose every training run diverged (:func:`diverged_outcome`)
EXIT_DIVERGED = 3


def study_records(study: Any, args: argparse.Namespace | None = None) -> list[dict] | None:
    """The records of ``study``'s runs, in study order (sizes as listed, seeds in order), or
    ``None`` (with a note on stderr, not with ``args.quiet``) while some are missing, as after
    one shard of several."""
    from hybridcv.records import has_record, read_record, record_path

    out = Path(study.output)
    runs = study.runs()
    have = [r for r in runs if has_record(out, r.run_id)]
    if len(have) < len(runs):
        if args is None or not is_quiet(args):
            print(f"hybridcv: {len(have)} of {len(runs)} runs are in {out}; the summary waits "
                  "for the rest (run the other shards, or the command again)", file=sys.stderr)
        return None
    return [read_record(record_path(out, r.run_id), run_id=r.run_id) for r in runs]
