"""``hybridcv compare``: the paper's A-vs-B comparison, the project's main job.

Network A: hybrid, M = 2, L = 1, cutoff 11 (120 parameters). Network B: the parameter-matched
classical net 8 -> 10 -> 2 -> 4 (124 parameters). Both are trained over N seeds (default 10) for
200 epochs; the table gives each network's maximum validation accuracy (mean ± sd over all
seeds, and over the well-trained ones), the share above the 0.72 SVM threshold and the share
failed (<= 0.30), beside the recomputed linear-SVM baseline.
"""

from __future__ import annotations

import argparse

from hybridcv.cli.common import add_beyond_args, beyond_from_args, enable_x64_if

HELP = """\
Train network A (hybrid, 2 modes, 1 CV layer, cutoff 11, 120 parameters) and network B
(classical 8-10-2-4, 124 parameters) over --seeds seeds each, print the comparison table and
write records, table (compare.md, compare.json) and figures (accuracy curves, output
activations) into --out. About 2 minutes on a 2-core laptop CPU.

examples:
  hybridcv compare                           # 10 seeds x 200 epochs each, into ./hybridcv-compare
  hybridcv compare --seeds 3 --epochs 50 --out /tmp/quick
  hybridcv compare --loss 0.8 --shots 100 --train-noise-bits 6 --out /tmp/lossy

--loss, --detector-efficiency and --shots act on network A only (B has no photons);
--train-noise-bits trains both networks noise-aware.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("compare", help="network A (hybrid) vs B (classical): main job",
                              description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=200)
    p.add_argument("--cutoff", type=int, default=11, help="network A's cutoff (default 11)")
    p.add_argument("--a-max", type=float, default=None,
                   help="network A's a_max (default: trace-threshold search)")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--l1", type=float, default=0.01)
    add_beyond_args(p)
    p.add_argument("--out", default="hybridcv-compare", help="output folder")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=run)


def summarize(records: list[dict]) -> dict:
    """Statistics of one network's runs (max validation accuracy over epochs, paper-spec A14)."""
    import numpy as np

    from hybridcv.data import FAILED_THRESHOLD, WELL_TRAINED_THRESHOLD

    acc = np.array([r["max_val_acc"] for r in records])
    well = acc[acc > WELL_TRAINED_THRESHOLD]
    return {
        "n_params": records[0]["n_params"],
        "runs": len(acc),
        "max_val_acc_mean": float(acc.mean()),
        "max_val_acc_sd": float(acc.std(ddof=1)) if len(acc) > 1 else 0.0,
        "well_trained_mean": float(well.mean()) if len(well) else None,
        "well_trained_sd": float(well.std(ddof=1)) if len(well) > 1 else None,
        "share_above_threshold": float((acc > WELL_TRAINED_THRESHOLD).mean()),
        "share_below_threshold": float((acc <= WELL_TRAINED_THRESHOLD).mean()),
        "share_failed": float((acc <= FAILED_THRESHOLD).mean()),
        "best_max_val_acc": float(acc.max()),
        "wall_time_s": records[0]["ensemble_wall_time_s"],
    }


def format_table(rows: dict[str, dict], svm: dict) -> str:
    def pm(m, s):
        return "—" if m is None else f"{m:.3f} ± {s:.3f}" if s is not None else f"{m:.3f}"

    head = ("| network | params | runs | max val acc (all) | well-trained (> 0.72) | "
            "share > 0.72 | share failed | best | time |")
    lines = [head, "|" + "---|" * 9]
    for name, s in rows.items():
        lines.append(
            f"| {name} | {s['n_params']} | {s['runs']} | "
            f"{pm(s['max_val_acc_mean'], s['max_val_acc_sd'])} | "
            f"{pm(s['well_trained_mean'], s['well_trained_sd'])} | "
            f"{100 * s['share_above_threshold']:.0f} % | {100 * s['share_failed']:.0f} % | "
            f"{s['best_max_val_acc']:.3f} | {s['wall_time_s']:.0f} s |")
    lines.append(f"| linear SVM (C=1, recomputed) | — | 1 | {svm['val_accuracy']:.3f} | — | — | "
                 f"— | — | — |")
    lines.append("")
    lines.append("Threshold for 'well trained': 0.72 (the paper's SVM score; recomputed here: "
                 f"{svm['val_accuracy']:.3f} validation, {svm['train_accuracy']:.3f} train).")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from hybridcv.cli.train_cmd import train_and_store, write_run_figures
    from hybridcv.data import svm_baseline
    from hybridcv.models.spec import ClassicalSpec, HybridSpec
    from hybridcv.sweep.store import ensure_writable_dir, write_json_atomic
    from hybridcv.train.loop import TrainConfig

    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    spec_a = HybridSpec(2, 1, args.cutoff, a_max=args.a_max)
    spec_b = ClassicalSpec(2, 1)
    config = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, learning_rate=args.lr,
                         l1=args.l1)
    out = ensure_writable_dir(args.out)
    enable_x64_if(spec_a.dtype)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    extra_a, _ = beyond_from_args(args, spec_a)
    extra_b, _ = beyond_from_args(args, spec_b)
    rec_a = train_and_store(spec_a, config, seeds, out, args.quiet, desc="A hybrid 120p",
                            **extra_a)
    rec_b = train_and_store(spec_b, config, seeds, out, args.quiet, desc="B classical 124p",
                            **extra_b)
    rows = {f"A: hybrid M=2 L=1 D={args.cutoff}": summarize(rec_a),
            "B: classical 8-10-2-4": summarize(rec_b)}
    svm = svm_baseline()
    table = format_table(rows, svm)
    print(table)
    print(f"network A: a_max = {rec_a[0]['a_max']:.4f}, minimum trace seen "
          f"{min(r['min_trace'] for r in rec_a):.4f}")
    (out / "compare.md").write_text(table + "\n")
    write_json_atomic(out / "compare.json", {"networks": rows, "svm": svm,
                                             "epochs": args.epochs, "seeds": seeds})
    if not args.no_figures:
        paths = write_run_figures([("A hybrid", rec_a), ("B classical", rec_b)], out)
        print(f"figures: {', '.join(str(p) for p in paths if p.suffix == '.png')}")
    print(f"records: {out / 'runs'}")
    return 0
