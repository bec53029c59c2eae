"""``hybridcv train``: train N seeds of one network as one compiled ensemble; write records.

A thin front end over the study engine: the network, its seeds and settings become a one-size
study (:func:`hybridcv.sweep.study.single_network_study`) run into ``--out``, so a repeated or
interrupted command resumes, and ``--workers``/``--slurm`` distribute it.
"""

from __future__ import annotations

import argparse

from hybridcv.cli.common import (
    add_beyond_args,
    add_epoch_arg,
    add_executor_args,
    add_network_args,
    add_train_args,
    check_epoch_kept,
    config_from_args,
    diverged_outcome,
    options_from_args,
    run_study_args,
    seeds_from_args,
    spec_from_args,
    study_records,
)

HELP = """\
Train --seeds seeds of one hybrid or classical network on the paper's dataset (8 features,
4 classes, 700/300 split) as ONE vmapped, jit-compiled program, and write one JSON record per
run into OUT/runs/ (spec, seed, per-epoch metrics, parameters, minimum trace, wall time, device,
versions), plus accuracy curves and output-activation figures. OUT is a study folder: running
the command again skips the runs already there ('hybridcv sweep status OUT' shows them).

examples:
  hybridcv train --kind hybrid --modes 2 --layers 1 --cutoff 11 --seeds 10 --epochs 200 --out runs/A
  hybridcv train --kind classical --modes 2 --layers 1 --seeds 10 --out runs/B
  hybridcv train --modes 2 --layers 1 --cutoff 11 --loss 0.9 --shots 100 --out runs/A-lossy
  hybridcv train --modes 2 --layers 1 --train-noise-bits 6 --out runs/A-noise-aware
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="train an ensemble of seeds of one network",
                              description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_network_args(p)
    add_train_args(p)
    add_beyond_args(p)
    p.add_argument("--out", required=True, help="output folder (created; must be writable)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    add_epoch_arg(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_executor_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybridcv.fock.conventions import x64_for
    from hybridcv.sweep.executors import check_output_dir
    from hybridcv.sweep.study import single_network_study

    spec = spec_from_args(args)
    config = config_from_args(args)
    check_epoch_kept(args.epoch, config)
    seeds = seeds_from_args(args)
    options = options_from_args(args).for_kind(spec.kind)
    out = check_output_dir(args.out)  # created by the run, after every check of its plan
    study = single_network_study(spec, config, seeds, out, options)
    with x64_for(getattr(spec, "dtype", "complex64")):
        result = run_study_args(study, args, progress=not args.quiet,
                                force="same-name")
        if not result.ok:
            return 1
        records = study_records(study)
        if records is None:
            return 0
        records, code = diverged_outcome(records)
        if code is not None:
            return code
        print_summary(records)
        if not args.no_figures:
            from hybridcv.analysis.training_figures import label

            paths = write_run_figures([(label(records[0]), records)], out, args.epoch)
            print(f"figures: {', '.join(str(p) for p in paths if p.suffix == '.png')}")
    return 0


def print_summary(records: list[dict]) -> None:
    import numpy as np

    best = np.array([r["max_val_acc"] for r in records])
    final = np.array([r["final_val_acc"] for r in records])
    r0 = records[0]
    print(f"{r0['spec']['kind']} network, {r0['n_params']} parameters, {len(records)} seeds, "
          f"{r0['train_config']['epochs']} epochs, {r0['ensemble_wall_time_s']:.1f} s")
    if r0.get("a_max") is not None:
        print(f"a_max = {r0['a_max']:.4f}; minimum trace seen = "
              f"{min(r['min_trace'] for r in records):.4f}")
    print(f"max validation accuracy {best.mean():.3f} ± {best.std():.3f} "
          f"(final {final.mean():.3f} ± {final.std():.3f})")


def write_run_figures(groups: list[tuple[str, list[dict]]], out, epoch: int | None = None
                      ) -> list:
    """Accuracy curves and untrained/trained activation panels for each group's median run
    (:func:`hybridcv.analysis.network_figures.fig2`); the trained panels show the network after
    ``epoch`` (a checkpoint; default the last), as the paper's Fig. 2c/d show epoch 195."""
    from hybridcv.analysis.network_figures import fig2

    return fig2(groups, out, epoch)
