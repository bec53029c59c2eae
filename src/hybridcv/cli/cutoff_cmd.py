"""``hybridcv cutoff-study``: network A at Fock cutoffs 3..11 x N seeds (paper-spec §6)."""

from __future__ import annotations

import argparse

HELP = """\
Train network A (hybrid, 2 modes, 1 CV layer, 120 parameters) at every Fock cutoff of --cutoffs
over --seeds seeds (one compiled ensemble per cutoff, each with its own a_max from the
trace-threshold search), and write into --out:

  cutoff_study.csv          one row per run: cutoff, seed, a_max, max/final validation accuracy,
                            minimum trace, trained max |r| and its squeezing 10 log10(e^{2r}) dB
  cutoff_summary.csv / .md  per cutoff: mean ± sd (and min/max) of those columns
  cutoff_study.png / .svg   the four quantities against the cutoff
  runs/<run_id>.json        the ordinary training records (reusable by 'hybridcv report')

The paper attributes the loss of the hybrid advantage above 316 parameters to the cutoff of 5 it
could afford for large networks (SI); this study measures how network A depends on the cutoff.

examples:
  hybridcv cutoff-study                                   # cutoffs 3..11, 3 seeds, 200 epochs
  hybridcv cutoff-study --cutoffs 3,5,8 --seeds 2 --epochs 50 --out /tmp/cutoffs
  hybridcv cutoff-study --cutoffs 4-9 --out runs/cutoffs
"""


def parse_cutoffs(text: str) -> list[int]:
    """``"3-11"`` (inclusive range), ``"3,5,8"`` or a mix (``"3-5,8"``); each cutoff >= 2."""
    out: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                lo, hi = (int(v) for v in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                out += list(range(lo, hi + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise ValueError(f"--cutoffs: cannot read {part!r}; use e.g. 3-11 or 3,5,8") from None
    if not out:
        raise ValueError(f"--cutoffs: no cutoff in {text!r}")
    bad = [c for c in out if c < 2]
    if bad:
        raise ValueError(f"--cutoffs: cutoff {bad[0]} is < 2 (allowed: 2 or more)")
    return sorted(set(out))


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("cutoff-study", help="network A's accuracy, trace, a_max and "
                              "squeezing against the Fock cutoff", description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cutoffs", default="3-11", help="cutoffs, e.g. 3-11 or 3,5,8 (default 3-11)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per cutoff (default 3)")
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--epochs", type=int, default=200, help="epochs (default 200)")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--l1", type=float, default=0.01)
    p.add_argument("--out", default="hybridcv-cutoff-study", help="output folder")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from tqdm import tqdm

    from hybridcv.analysis.cutoff_study import (
        cutoff_figure,
        format_summary,
        run_cutoff_study,
        study_rows,
        summarize,
        write_csv,
    )
    from hybridcv.sweep.store import ensure_writable_dir, write_record
    from hybridcv.train.loop import TrainConfig

    cutoffs = parse_cutoffs(args.cutoffs)
    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    if args.first_seed < 0:
        raise ValueError(f"--first-seed must be >= 0, got {args.first_seed}")
    config = TrainConfig(epochs=args.epochs, batch_size=args.batch_size, learning_rate=args.lr,
                         l1=args.l1)
    out = ensure_writable_dir(args.out)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    bar = tqdm(total=len(cutoffs) * args.epochs, desc="cutoff study", unit="epoch",
               file=sys.stderr, disable=args.quiet, dynamic_ncols=True)

    def progress(c, ep, m):
        bar.update(1)
        bar.set_postfix(cutoff=c, val=f"{float(m.val_acc.mean()):.3f}")

    def store(c, recs):
        for r in recs:
            write_record(out, r)

    try:
        records = run_cutoff_study(cutoffs, seeds, config, progress=progress, on_records=store)
    finally:
        bar.close()
    rows = study_rows(records)
    summary = summarize(rows)
    write_csv(rows, out / "cutoff_study.csv")
    write_csv(summary, out / "cutoff_summary.csv")
    table = format_summary(summary)
    (out / "cutoff_summary.md").write_text(table + "\n")
    print(table)
    if not args.no_figures:
        paths = cutoff_figure(rows, out / "cutoff_study")
        print(f"figure: {', '.join(str(p) for p in paths)}")
    print(f"table: {out / 'cutoff_study.csv'}; records: {out / 'runs'}")
    return 0
