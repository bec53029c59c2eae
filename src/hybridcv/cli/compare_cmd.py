"""``hybridcv compare``: the paper's A-vs-B comparison, the project's main job.

Network A: hybrid, M = 2, L = 1, cutoff 11 (120 parameters). Network B: the parameter-matched
classical net 8 -> 10 -> 2 -> 4 (124 parameters). Both are trained over N seeds (default 10) for
200 epochs — the packaged study ``compare`` (``hybridcv/configs/compare.toml``) with the
command's settings, run by the study engine (resumable, ``--workers``/``--slurm``); the table
(:mod:`hybridcv.analysis.compare`) gives each network's maximum validation accuracy (mean ± sd
over all seeds, and over the well-trained ones), the share above the 0.72 SVM threshold and the
share failed (<= 0.30), beside the recomputed linear-SVM baseline.
"""

from __future__ import annotations

import argparse
import sys

from hybridcv.cli.common import (
    EXIT_DIVERGED,
    add_beyond_args,
    add_epoch_arg,
    add_executor_args,
    add_output_arg,
    add_result_args,
    add_train_args,
    beyond_from_args,
    check_epoch_kept,
    config_from_args,
    diverged_outcome,
    emit,
    progress_of,
    protocol_of,
    run_study_args,
    seeds_from_args,
    study_records,
    train_settings,
)
from hybridcv.paper_networks import NETWORK_A, NETWORK_B, label

HELP = """\
Train network A (hybrid, 2 modes, 1 CV layer, cutoff 11, 120 parameters) and network B
(classical 8-10-2-4, 124 parameters) over --seeds seeds each, print the comparison table and
write records, table (compare.md, compare.json) and figures (accuracy curves, output
activations) into --output (default ./hybridcv-compare). About 2 minutes on a 2-core laptop
CPU. The output is a study folder: running the command again skips the runs already there.
--json prints compare.json's content (and the files written) instead of the table.

examples:
  hybridcv compare                           # 10 seeds x 200 epochs each, into ./hybridcv-compare
  hybridcv compare --seeds 3 --epochs 50 -o /tmp/quick
  hybridcv compare --loss 0.8 --shots 100 --train-noise-bits 6 -o /tmp/lossy
  hybridcv compare --workers 2                # the two networks on a Dask LocalCluster
  hybridcv compare --protocol paper-code   # A vs B as the authors' code trained them

--loss, --detector-efficiency and --shots act on network A only (B has no photons);
--train-noise-bits trains both networks noise-aware; --gradient parameter_shift trains A's
quantum layer with shift rules (B has none).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("compare", help="network A (hybrid) vs B (classical): main job",
                              description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_train_args(p)
    p.add_argument("--cutoff", type=int, default=NETWORK_A["cutoff"],
                   help=f"network A's cutoff (default {NETWORK_A['cutoff']})")
    p.add_argument("--a-max", type=float, default=None,
                   help="network A's a_max (default: trace-threshold search)")
    p.add_argument("--amplitude-init", default=None, choices=["uniform", "constant"],
                   help="network A's CV amplitude init (default: the protocol's)")
    p.add_argument("--classical-input", default=None, choices=["relu", "linear"],
                   help="network B's input-layer activation (default: the protocol's)")
    add_beyond_args(p)
    add_output_arg(p, "output (study) folder (default ./hybridcv-compare)",
                   default="hybridcv-compare")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the figures (accuracy curves, output activations)")
    add_epoch_arg(p)
    add_result_args(p)
    add_executor_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybridcv.analysis.compare import format_table, network_summary
    from hybridcv.data import svm_baseline
    from hybridcv.io import json_safe, write_json_atomic, write_text_atomic
    from hybridcv.sweep.executors import check_output_dir
    from hybridcv.sweep.study_file import configure

    seeds = seeds_from_args(args)
    protocol = protocol_of(args)
    config = config_from_args(args)
    check_epoch_kept(args.epoch, config)
    beyond = beyond_from_args(args)
    out = check_output_dir(args.output)  # created by the run, after every check of its plan
    study = configure("compare", packaged_only=True, output=out, seeds=seeds,
                      protocol=args.protocol,
                      train={**train_settings(args),
                             "checkpoint_epochs": list(config.checkpoint_epochs)},
                      hybrid={"cutoffs": [args.cutoff], "a_max": args.a_max,
                              "amplitude_init": args.amplitude_init},
                      classical={"input_activation": args.classical_input},
                      beyond=beyond).with_kernel(args.kernel)
    result = run_study_args(study, args, progress=progress_of(args), force="same-name")
    if not result.ok:
        return 1
    records = study_records(study, args)
    if records is None:  # another shard has the rest
        emit(args, None, {"output": str(out), "complete": False, "study": result.to_dict()})
        return 0
    records, code = diverged_outcome(records)
    if code is not None:
        return code
    if {r["spec"]["kind"] for r in records} != {"hybrid", "classical"}:
        print("hybridcv: error: every run of one of the two networks diverged; no comparison",
              file=sys.stderr)
        return EXIT_DIVERGED
    rec_a = [r for r in records if r["spec"]["kind"] == "hybrid"]
    rec_b = [r for r in records if r["spec"]["kind"] == "classical"]
    rows = {label(NETWORK_A, args.cutoff): network_summary(rec_a),
            label(NETWORK_B): network_summary(rec_b)}
    svm = svm_baseline(config.split)
    table = format_table(rows, svm)
    a_max, min_trace = rec_a[0]["a_max"], min(r["min_trace"] for r in rec_a)
    summary = json_safe({"networks": rows, "svm": svm, "epochs": args.epochs, "seeds": seeds,
                         "protocol": protocol.name})
    write_text_atomic(out / "compare.md", table + "\n")
    write_json_atomic(out / "compare.json", summary)
    figures = []
    if not args.no_figures:
        from hybridcv.analysis.network_figures import fig2

        paths = fig2([("A hybrid", rec_a), ("B classical", rec_b)], out, args.epoch)
        figures = [str(p) for p in paths if p.suffix == ".png"]
    lines = [table, f"protocol: {protocol.name}",
             f"network A: a_max = {a_max:.4f}, minimum trace seen {min_trace:.4g}"]
    if figures:
        lines.append(f"figures: {', '.join(figures)}")
    lines.append(f"records: {out / 'runs'}")
    emit(args, "\n".join(lines),
         {**summary, "a_max": a_max, "min_trace": min_trace, "output": str(out),
          "table": str(out / "compare.md"), "json": str(out / "compare.json"),
          "figures": figures, "records": str(out / "runs"), "study": result.to_dict()},
         what="the compare result")
    return 0
