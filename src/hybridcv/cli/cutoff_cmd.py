"""``hybridcv cutoff-study``: network A at Fock cutoffs 3..11 x N seeds (docs/method.md §6).

A thin front end: the packaged study ``cutoff-study`` with the command's cutoffs, seeds,
training settings and run options, run by the study engine (resumable, ``--workers``/
``--slurm``); the tables and the figure come from its records
(:mod:`hybridcv.analysis.cutoff_study`).
"""

from __future__ import annotations

import argparse

from hybridcv.cli.common import (
    add_beyond_args,
    add_executor_args,
    add_output_arg,
    add_result_args,
    add_train_args,
    beyond_from_args,
    diverged_outcome,
    emit,
    progress_of,
    run_study_args,
    seeds_from_args,
    study_records,
    train_settings,
)

HELP = """\
Train network A (hybrid, 2 modes, 1 CV layer, 120 parameters) at every Fock cutoff of --cutoffs
over --seeds seeds (one compiled ensemble per cutoff, each with its own a_max from the
trace-threshold search), and write into --output (default ./hybridcv-cutoff-study):

  cutoff_study.csv          one row per run: cutoff, seed, a_max, max/final validation accuracy,
                            minimum trace, trained max |r| and its squeezing 10 log10(e^{2r}) dB
  cutoff_summary.csv / .md  per cutoff: mean ± sd (and min/max) of those columns
  cutoff_study.png / .svg   the four quantities against the cutoff
  runs/<run_id>.json        the ordinary training records (reusable by 'hybridcv report');
                            the output is a study folder: running the command again skips
                            them

The paper attributes the loss of the hybrid advantage above 316 parameters to the cutoff of 5 it
could afford for large networks (SI); this study measures how network A depends on the cutoff.

examples:
  hybridcv cutoff-study                                   # cutoffs 3..11, 3 seeds, 200 epochs
  hybridcv cutoff-study --cutoffs 3,5,8 --seeds 2 --epochs 50 -o /tmp/cutoffs
  hybridcv cutoff-study --cutoffs 4-9 -o runs/cutoffs --workers 2
  hybridcv cutoff-study --cutoffs 5,8,11 --loss 0.9 -o runs/cutoffs-lossy
  hybridcv cutoff-study --cutoffs 3,5 --seeds 2 --epochs 20 --json   # the summary as JSON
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
    add_train_args(p, seeds=3)
    add_beyond_args(p)
    add_output_arg(p, "output (study) folder (default ./hybridcv-cutoff-study)",
                   default="hybridcv-cutoff-study")
    p.add_argument("--no-figures", action="store_true",
                   help="skip the figure (cutoff_study.png/.svg)")
    add_result_args(p)
    add_executor_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybridcv.analysis.cutoff_study import (
        cutoff_figure,
        format_summary,
        study_rows,
        summarize,
    )
    from hybridcv.io import write_csv_rows, write_text_atomic
    from hybridcv.sweep.executors import check_output_dir
    from hybridcv.sweep.study_file import configure

    cutoffs = parse_cutoffs(args.cutoffs)
    seeds = seeds_from_args(args)
    beyond = beyond_from_args(args)
    out = check_output_dir(args.output)  # created by the run, after every check of its plan
    study = configure("cutoff-study", packaged_only=True, output=out, seeds=seeds,
                      train=train_settings(args),
                      hybrid={"cutoffs": cutoffs}, beyond=beyond).with_kernel(args.kernel)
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
    rows = study_rows(records)
    summary = summarize(rows)
    write_csv_rows(out / "cutoff_study.csv", rows)
    write_csv_rows(out / "cutoff_summary.csv", summary)
    table = format_summary(summary)
    write_text_atomic(out / "cutoff_summary.md", table + "\n")
    figures = []
    if not args.no_figures:
        figures = [str(p) for p in cutoff_figure(rows, out / "cutoff_study")]
    lines = [table] + ([f"figure: {', '.join(figures)}"] if figures else [])
    lines.append(f"table: {out / 'cutoff_study.csv'}; records: {out / 'runs'}")
    emit(args, "\n".join(lines),
         {"cutoffs": cutoffs, "seeds": seeds, "summary": summary, "output": str(out),
          "table": str(out / "cutoff_study.csv"), "summary_table": str(out / "cutoff_summary.csv"),
          "figures": figures, "records": str(out / "runs"), "study": result.to_dict()},
         what="the cutoff-study result")
    return 0
