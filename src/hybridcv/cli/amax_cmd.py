"""``hybridcv amax``: the a_max trace-threshold search (docs/method.md §5), cached on disk."""

from __future__ import annotations

import argparse

from hybridcv.cli.common import add_result_args, is_quiet

HELP = """\
Find a_max, the largest displacement/squeezing amplitude for which an (M, L, cutoff) hybrid
network keeps the trace of its truncated state >= THRESHOLD on 100 consecutive random circuits
(the authors' brute-force search). Deterministic for a seed; cached in
$HYBRIDCV_CACHE_DIR/amax.json (default ~/.cache/hybridcv).

example:
  hybridcv amax --modes 2 --layers 1 --cutoff 11      # about 0.394
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("amax", help="find a_max for a hybrid network size",
                              description=HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--modes", type=int, default=2, help="qumodes M (default 2)")
    p.add_argument("--layers", type=int, default=1, help="CV layers L (default 1)")
    p.add_argument("--cutoff", type=int, default=11, help="per-mode Fock cutoff D >= 2 "
                                                          "(default 11)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random circuits of the search (default 0)")
    p.add_argument("--threshold", type=float, default=0.99,
                   help="the trace every circuit must keep, in (0, 1) (default 0.99)")
    p.add_argument("--encoding-order", default="SDK", choices=["SDK", "DSK"],
                   help="encoding gate order per mode (default SDK)")
    p.add_argument("--no-cache", action="store_true", help="recompute, do not read/write cache")
    add_result_args(p, json_help="print the result as JSON (the default: this command's "
                                 "output is one JSON object; accepted for a uniform vocabulary)",
                    quiet_help="print nothing (the search still fills the cache)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from hybridcv.io import dumps_json, json_safe
    from hybridcv.models.amax import find_a_max, initial_guess

    if not 0.0 < args.threshold < 1.0:
        raise ValueError(f"--threshold must be in (0, 1), got {args.threshold}")
    if args.cutoff < 2:
        raise ValueError(f"--cutoff must be >= 2, got {args.cutoff}")
    a = find_a_max(args.modes, args.layers, args.cutoff, threshold=args.threshold,
                   seed=args.seed, encoding_order=args.encoding_order, cache=not args.no_cache)
    result = {"modes": args.modes, "layers": args.layers, "cutoff": args.cutoff,
              "seed": args.seed, "threshold": args.threshold,
              "initial_guess": initial_guess(args.cutoff, args.threshold), "a_max": a}
    if not is_quiet(args):
        print(dumps_json(json_safe(result), what="the a_max result"))  # one line, as before
    return 0
