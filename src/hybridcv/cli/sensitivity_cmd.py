"""``hybridcv sensitivity``: variant runs against the baseline runs of the same size, with the
shares, the well-trained means, Fisher's and Welch's tests
(:mod:`hybridcv.analysis.sensitivity`)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from hybridcv.cli.common import add_output_arg, add_result_args, emit
from hybridcv.io import read_json

HELP = """\
Compare the runs of one or more VARIANT folders (study folders, record files or bundles) with
the BASELINE runs of the same size (kind, modes, layers, cutoff): per variant and size, the
share well trained (> 0.72) on each side with Fisher's exact test, the well-trained mean ± sd
with Welch's t-test, and whether the variant moves the well-trained mean toward the paper's
value (0.85 for network A, 0.79 for network B). A variant is named by its study (its
study.json) or else by its folder.

examples:
  for s in constant-init l1 amax linear-input; do
    hybridcv sweep run sensitivity-$s --output studies/sensitivity-$s; done
  hybridcv sensitivity data/studies/paper.jsonl.gz studies/sensitivity-*
  hybridcv sensitivity hybridcv-compare studies/sensitivity-l1 --json
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sensitivity", help="variant runs vs baseline runs of each size",
                              description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("baseline", metavar="BASELINE", help="the baseline runs (folder or bundle)")
    p.add_argument("variants", metavar="VARIANT", nargs="+",
                   help="the variant runs, one folder or bundle each")
    add_output_arg(p, "also write DIR/sensitivity.md and DIR/sensitivity.json (default: "
                      "print only; this command's result is the table)")
    add_result_args(p, json_help="print the rows as JSON",
                    quiet_help="print nothing (with --output: only the files are written)")
    p.set_defaults(func=run)


def variant_name(source: str) -> str:
    """The study name in ``source``'s study.json, else the file or folder name."""
    path = Path(source)
    manifest = path / "study.json"
    if manifest.is_file():
        try:
            name = read_json(manifest).get("name")
            if isinstance(name, str) and name:
                return name
        except (OSError, ValueError):
            pass
    return path.name.removesuffix(".jsonl.gz").removesuffix(".json")


def _strict(x):
    return None if isinstance(x, float) and math.isnan(x) else x


def run(args: argparse.Namespace) -> int:
    from hybridcv.analysis.sensitivity import sensitivity_markdown, sensitivity_rows
    from hybridcv.records import load_records

    names = [variant_name(v) for v in args.variants]
    if len(set(names)) != len(names):
        raise ValueError(f"two variants share a name ({', '.join(names)}); give each its own "
                         "folder")
    baseline = load_records(args.baseline)
    variants = {n: load_records(v) for n, v in zip(names, args.variants, strict=True)}
    rows = sensitivity_rows(baseline, variants)
    table = sensitivity_markdown(rows)
    clean = [{k: _strict(v) for k, v in r.items()} for r in rows]
    if args.output:
        from hybridcv.io import ensure_writable_dir, write_json_atomic, write_text_atomic

        out = ensure_writable_dir(args.output)
        write_text_atomic(out / "sensitivity.md", table + "\n")
        write_json_atomic(out / "sensitivity.json",
                          {"baseline": str(args.baseline), "variants": dict(zip(
                              names, args.variants, strict=True)), "rows": clean}, indent=1)
    emit(args, table, clean, what="the sensitivity rows")
    return 0
