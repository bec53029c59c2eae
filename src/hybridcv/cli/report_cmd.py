"""``hybridcv report``: statistics, figures and a self-contained HTML report of a study folder.

A thin wrapper: :func:`hybridcv.sweep.results.collect_table` then
:func:`hybridcv.analysis.report.write_report`. Nothing heavy is imported at top level.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

NAME = "report"

DESCRIPTION = """\
Summarise a study folder (see 'hybridcv sweep'): per parameter count and kind, the number of
runs, the shares of well-trained (max validation accuracy > 0.72, the linear-SVM threshold),
poorly trained (0.30 < acc <= 0.72) and failed (<= 0.30) networks, and the mean ± sd of the
well-trained nets' accuracy; the paper's Fig. 1d and Fig. 3a-c; and one self-contained
report.html holding all of it beside the paper's numbers."""

EPILOG = """\
output (in --output, default DIR/report):
  stats.csv, stats.md      the statistics per (kind, parameter count)
  overall.csv              the same per kind over all sizes
  matched.csv              hybrid vs the classical net of the same M, L
  fig1d / fig3a / fig3b / fig3c  .png and .svg
  report.html              everything above, figures embedded

examples:
  hybridcv sweep run smoke --output /tmp/smoke && hybridcv report /tmp/smoke
  hybridcv report studies/paper --metric final_val_acc --output /tmp/final-acc

exit status: 0 success, 2 bad input (no such folder, no records yet)."""


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``report`` subparser and set ``func=run``."""
    p = subparsers.add_parser(NAME, help="statistics, figures and report.html of a study",
                              description=DESCRIPTION, epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir", metavar="DIR", help="study folder (holding runs/*.json), or a records "
                                             "bundle (*.jsonl.gz, from 'sweep collect --format "
                                             "records')")
    p.add_argument("--output", "-o", metavar="OUT",
                   help="report folder (default DIR/report; for a bundle NAME.jsonl.gz, "
                        "./NAME-report)")
    p.add_argument("--metric", choices=("max_val_acc", "final_val_acc"), default="max_val_acc",
                   help="the accuracy judged per run (default: max over epochs, as the paper)")
    p.add_argument("--title", help="report title (default: from the study's name)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Execute ``hybridcv report``; returns the exit code."""
    from hybridcv.analysis.report import write_report
    from hybridcv.records import BUNDLE_SUFFIX, is_bundle, read_bundle
    from hybridcv.sweep.results import collect_table, study_status

    base = Path(args.dir)
    table = collect_table(base)
    context: dict[str, Any] = {"folder": str(base)}
    name = base.resolve().name
    if is_bundle(base):
        head = read_bundle(base)[0]
        name = head.get("manifest", {}).get("study", {}).get("name", name)
        context["status"] = (f"{head['n_records']} records from {head.get('source', '?')}, "
                             f"collected {head.get('created', '?')}")
    else:
        try:
            st = study_status(base)
            name = st.name
            context["status"] = (f"{st.done} of {st.runs} runs done, {st.pending} pending, "
                                 f"{st.failed} failed")
        except (FileNotFoundError, ValueError):
            pass
    if args.output:
        out = Path(args.output)
    elif is_bundle(base):
        out = Path(base.name.removesuffix(BUNDLE_SUFFIX) + "-report")
    else:
        out = base / "report"
    res = write_report(table, out, title=args.title or f"hybridcv study {name!r}",
                       metric=args.metric, context=context)
    print(f"{len(table)} runs -> {res['html']} (+ {len(res['files']) - 1} files in {out})")
    return 0
