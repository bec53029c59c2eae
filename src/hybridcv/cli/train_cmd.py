"""``hybridcv train``: train N seeds of one network as one compiled ensemble; write records."""

from __future__ import annotations

import argparse

from hybridcv.cli.common import (
    EpochBar,
    add_beyond_args,
    add_network_args,
    add_train_args,
    beyond_from_args,
    config_from_args,
    enable_x64_if,
    seeds_from_args,
    spec_from_args,
)

HELP = """\
Train --seeds seeds of one hybrid or classical network on the paper's dataset (8 features,
4 classes, 700/300 split) as ONE vmapped, jit-compiled program, and write one JSON record per
run into OUT/runs/ (spec, seed, per-epoch metrics, parameters, minimum trace, wall time, device,
versions), plus accuracy curves and output-activation figures.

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
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybridcv.sweep.store import ensure_writable_dir

    spec = spec_from_args(args)
    config = config_from_args(args)
    seeds = seeds_from_args(args)
    out = ensure_writable_dir(args.out)
    enable_x64_if(getattr(spec, "dtype", "complex64"))
    extra, _ = beyond_from_args(args, spec)
    records = train_and_store(spec, config, seeds, out, quiet=args.quiet,
                              desc=f"{spec.kind} M={spec.modes} L={spec.layers}", **extra)
    print_summary(records)
    if not args.no_figures:
        from hybridcv.analysis.training_figures import label

        paths = write_run_figures([(label(records[0]), records)], out)
        print(f"figures: {', '.join(str(p) for p in paths if p.suffix == '.png')}")
    return 0


def train_and_store(spec, config, seeds, out, quiet=False, desc="train", **kwargs) -> list[dict]:
    """Train, write every record atomically into ``out/runs``, return the records."""
    from hybridcv.sweep.store import write_record
    from hybridcv.train.run import train_records

    bar = EpochBar(config.epochs, desc, disable=quiet)
    try:
        records = train_records(spec, config, seeds, progress=bar, **kwargs)
    finally:
        bar.close()
    for r in records:
        write_record(out, r)
    return records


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


def write_run_figures(groups: list[tuple[str, list[dict]]], out) -> list:
    """Accuracy curves and untrained/trained activation panels for each group's median run."""
    from pathlib import Path

    from hybridcv.analysis.training_figures import accuracy_curves, activation_panels
    from hybridcv.data import load_dataset
    from hybridcv.train.predict import predict_probs

    ds = load_dataset()
    chosen = [(name, runs, exemplary_run(runs)) for name, runs in groups]
    paths = accuracy_curves(chosen, Path(out) / "accuracy_curves")
    panels = []
    for which, tag in (("initial_params", "untrained"), ("params", "trained")):
        for name, _, rec in chosen:
            panels.append((f"{name}, {tag} (seed {rec['seed']})",
                           predict_probs(rec, ds.x_val, which), ds.y_val))
    paths += activation_panels(panels, Path(out) / "activations", ncols=len(chosen))
    return paths


def exemplary_run(runs: list[dict]) -> dict:
    """The run with the median maximum validation accuracy (upper median for even counts)."""
    order = sorted(runs, key=lambda r: (r["max_val_acc"], r["seed"]))
    return order[len(order) // 2]
