"""``hybridcv claims``: the paper's claims judged on two studies, the text protocol's and the
code protocol's, side by side (:func:`hybridcv.analysis.claims.claims_page`): the Markdown that
docs/results.md quotes."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hybridcv.cli.common import add_result_args, emit, is_quiet
from hybridcv.io import write_text_atomic

HELP = """\
Judge the paper's claims (networks A and B, the share of well-trained networks, the lead at
every size up to 316 parameters, the 235-parameter match, the state's trace) on two studies:
one trained under the paper-text protocol and one under paper-code (docs/method.md §12), each a
bundle or a study folder. Prints Markdown: per claim the paper's number, both studies' rows,
their 95 % intervals and tests (docs/method.md §13) and a verdict for each.

examples:
  hybridcv claims                                     # the shipped studies
  hybridcv claims studies/paper studies/paper-code -o claims.md
  hybridcv claims --into docs/results.md              # rewrite the page's claims block
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("claims", help="the paper's claims judged under both protocols",
                              description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("text", nargs="?", default="data/studies/paper.jsonl.gz",
                   help="the paper-text study (default data/studies/paper.jsonl.gz)")
    p.add_argument("code", nargs="?", default="data/studies/paper-code.jsonl.gz",
                   help="the paper-code study (default data/studies/paper-code.jsonl.gz)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("-o", "--output", metavar="FILE", help="write the Markdown to FILE")
    out.add_argument("--into", metavar="PAGE", help="replace the claims block of the Markdown "
                     "page PAGE (between its <!-- hybridcv claims: begin/end --> markers)")
    add_result_args(p, json_help="print both studies' judged numbers as one JSON object "
                                 "({text, code}) instead of the Markdown")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybridcv.analysis.claims import claims_block, judge_bundle, render, with_claims_block

    for name in ("text", "code"):
        path = Path(getattr(args, name))
        if not path.exists():
            raise ValueError(f"{name} study {str(path)!r} does not exist")
    target = None
    if args.into:
        target = Path(args.into)
        if not target.is_file():
            raise ValueError(f"--into {args.into!r} is not a file")
        claims_block(target.read_text(encoding="utf-8"))  # refuse before the minute of work
    judged = {"text": judge_bundle(args.text), "code": judge_bundle(args.code)}
    page = render(judged["text"], judged["code"])
    if target is not None:
        write_text_atomic(target, with_claims_block(target.read_text(encoding="utf-8"), page))
        if not is_quiet(args):
            print(f"hybridcv: claims block of {target} rewritten", file=sys.stderr)
    elif args.output:
        write_text_atomic(args.output, page + "\n")
        if not is_quiet(args):
            print(f"hybridcv: claims -> {args.output}", file=sys.stderr)
    emit(args, None if (target or args.output) else page, judged, what="the judged claims")
    return 0
