"""``hybridcv noise``: ENOB robustness of trained networks (docs/method.md §8, Fig. 4).

Loads the run records of a run or study folder; :mod:`hybridcv.noise.select` picks one trained
network per kind (hybrid, classical) and plans the curves, each evaluated over an ENOB grid x
noise draws (:func:`hybridcv.noise.robustness_curve`); this command writes the table, a JSON
summary of the near-ideal bits and the figures (Fig. 4a, and Fig. 4b with ``--per-gate``). JAX,
matplotlib and tqdm are imported inside :func:`run`.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

NAME = "noise"
#: kept in step with :data:`hybridcv.noise.select.SELECTIONS` / ``RANK_KEYS`` (the parser is
#: built without importing JAX)
SELECTIONS = ("median", "best")
RANK_KEYS = ("final_train_acc", "final_val_acc", "max_val_acc")
CURVES_CSV = "noise_curves.csv"
DRAWS_CSV = "noise_draws.csv"
SUMMARY_JSON = "noise_summary.json"

DESCRIPTION = """\
Noise robustness in effective number of bits (ENOB, paper Eq. 2): every weight of a trained
network gets independent Gaussian noise of std sigma = R / (2^ENOB - 1), R its range (dense
kernels and biases 2; phases, angles and Kerr k 2 pi; amplitudes r, a the largest |r|, |a| of the
trained network), and the whole training and validation sets are evaluated, for each ENOB of a
grid and a number of noise draws. "Near ideal" is the smallest ENOB from which the mean
accuracy stays within 10% of the noise-free accuracy (interpolated)."""

EPILOG = f"""\
which network:
  One record per kind (hybrid, classical) present in the folder, among the runs of one network
  spec (filter with --modes/--layers/--cutoff when the folder holds several). --select median
  (default for Fig. 4a) takes the run whose --rank-by value is the median (the lower middle one
  for an even count), --select best (default for --per-gate, Fig. 4b) the largest. --rank-by
  defaults to final_train_acc, the authors' choice (docs/method.md §8, A11).

groups:
  all (every weight; default), displacement (a, phi_a), squeezing (r, phi_r), kerr (k),
  interferometer (theta_1, theta_2, phi_1, phi_2, varphi_1, varphi_2), dense (dense kernels and
  biases). The groups not chosen get --other-bits (32 = the paper's "effectively noiseless").
  Gate groups apply to hybrids only (a classical network is skipped for them). --per-gate adds
  the four gate groups for the hybrid (Fig. 4b).

outputs (in --out, default RUN_OR_STUDY_DIR/noise):
  {CURVES_CSV}    kind, group, bits, mean and SD of validation and training accuracy, ...
  {DRAWS_CSV}     the same per noise draw
  {SUMMARY_JSON}  near-ideal bits per curve (val and train) with their spread, the paper's values
  fig4a_enob.png/.svg, fig4b_enob_per_gate.png/.svg

examples:
  hybridcv noise studies/net_a                      # Fig. 4a, median runs, 20 ENOB x 10 draws
  hybridcv noise studies/net_a --per-gate           # also Fig. 4b (best hybrid, per gate group)
  hybridcv noise studies/all --modes 2 --layers 1 --group squeezing --draws 20

exit status: 0 success, 2 bad input (bits <= 0, unknown group, no trained record)."""


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``noise`` subparser and set ``func=run``."""
    p = subparsers.add_parser(
        NAME,
        help="noise robustness (ENOB) of trained networks: table, near-ideal bits, Fig. 4",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("folder", metavar="RUN_OR_STUDY_DIR",
                   help="folder with run records (<dir>/runs/*.json or <dir>/*.json)")
    p.add_argument("--group", default="all", metavar="GROUP",
                   help="parameters that get noise: all, displacement, squeezing, kerr, "
                   "interferometer, dense (default: all)")
    p.add_argument("--per-gate", action="store_true",
                   help="also compute the four gate groups for the hybrid (Fig. 4b)")
    p.add_argument("--draws", type=int, default=10, metavar="N",
                   help="noise draws per ENOB value (default: 10)")
    p.add_argument("--bits-min", type=float, default=0.5, metavar="E",
                   help="smallest ENOB of the grid (default: 0.5)")
    p.add_argument("--bits-max", type=float, default=10.0, metavar="E",
                   help="largest ENOB of the grid (default: 10)")
    p.add_argument("--bits-step", type=float, default=0.5, metavar="E",
                   help="ENOB grid step (default: 0.5)")
    p.add_argument("--other-bits", type=float, default=32.0, metavar="E",
                   help="ENOB of the parameters outside the group (default: 32; inf = none)")
    p.add_argument("--select", choices=SELECTIONS, default=None,
                   help="which run: median (default for Fig. 4a) or best (default for "
                   "--per-gate)")
    p.add_argument("--rank-by", choices=RANK_KEYS, default="final_train_acc",
                   help="record value that ranks the runs (default: final_train_acc)")
    p.add_argument("--modes", type=int, metavar="M", help="only runs with this many modes")
    p.add_argument("--layers", type=int, metavar="L", help="only runs with this many layers")
    p.add_argument("--cutoff", type=int, metavar="D", help="only hybrid runs with this cutoff")
    p.add_argument("--independent-draws", action="store_true",
                   help="fresh noise at every ENOB (default: each draw keeps its direction and "
                   "only its scale changes with ENOB; same statistics per ENOB)")
    p.add_argument("--bits-chunk", type=int, default=None, metavar="N",
                   help="evaluate N ENOB values at a time to bound memory (default: as many "
                   "as keep a batch's Fock states under 2^27 amplitudes; all for network A)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default: 0)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: RUN_OR_STUDY_DIR/noise)")
    p.add_argument("--no-figures", action="store_true", help="write the tables only")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    return p


# ---- the command ---------------------------------------------------------------------------
def _write_csv(path: Path, rows: list[dict]) -> None:
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def run(args: argparse.Namespace) -> int:
    """Execute ``hybridcv noise``; returns the exit code."""
    from hybridcv.noise import GROUPS, bits_grid, check_bits  # light: checks before any work

    if args.group not in GROUPS:
        raise ValueError(f"unknown noise group {args.group!r}; allowed: {', '.join(GROUPS)}")
    if args.draws < 1:
        raise ValueError(f"--draws must be >= 1, got {args.draws}")
    bits = bits_grid(args.bits_min, args.bits_max, args.bits_step)
    check_bits(args.other_bits, "--other-bits")
    if args.bits_chunk is not None and args.bits_chunk < 1:
        raise ValueError(f"--bits-chunk must be >= 1, got {args.bits_chunk}")

    from hybridcv.io import ensure_writable_dir
    from hybridcv.noise.select import plan_curves, select_record, trained_records
    from hybridcv.records import load_records

    by_kind = trained_records(load_records(args.folder), args.modes, args.layers, args.cutoff)
    jobs, notes = plan_curves(by_kind, args.group, args.per_gate, args.select)
    if not jobs:
        raise ValueError(f"nothing to compute: {'; '.join(notes)}")
    out_dir = ensure_writable_dir(args.out or Path(args.folder) / "noise")
    for n in notes:
        print(f"hybridcv noise: {n}", file=sys.stderr)

    import jax
    from tqdm import tqdm

    from hybridcv.noise.select import curve_of
    from hybridcv.train.run import paper_data

    data = paper_data()
    key = jax.random.PRNGKey(args.seed)
    curves, entries = {"4a": [], "4b": []}, []
    bar = tqdm(jobs, desc="noise", unit="curve", file=sys.stderr, disable=args.quiet)
    for job in bar:
        bar.set_postfix_str(f"{job.kind}/{job.group}")
        rec = select_record(by_kind[job.kind], job.selection, args.rank_by)
        curve, entry = curve_of(job, rec, data, key, bits, args.draws, args.other_bits,
                                common_noise=not args.independent_draws,
                                bits_chunk=args.bits_chunk or "auto", rank_by=args.rank_by)
        curves[job.figure].append(curve)
        entries.append(entry)
    bar.close()
    written = _write_outputs(args, out_dir, bits, curves, entries)
    for e in entries:
        ni = e["near_ideal"]["val"]
        spread = "" if ni["sd"] is None else f" (sd {ni['sd']:.2f} over draws)"
        value = "not reached" if ni["bits"] is None else f"{ni['bits']:.2f} bits{spread}"
        paper = e["paper_near_ideal_bits"]
        print(f"Fig. {e['figure']} {e['kind']:9s} {e['group']:14s} clean val "
              f"{e['clean_val_acc']:.3f}  near ideal (val): {value}"
              + (f"  [paper {paper}]" if paper is not None else ""))
    for p in written:
        print(f"wrote {p}")
    return 0


def _write_outputs(args: argparse.Namespace, out_dir: Path, bits: Any,
                   curves: dict[str, list], entries: list[dict]) -> list[Path]:
    """The tables, the JSON summary and (unless ``--no-figures``) Fig. 4a/4b."""
    all_curves = curves["4a"] + curves["4b"]
    _write_csv(out_dir / CURVES_CSV, [row for c in all_curves for row in c.rows()])
    _write_csv(out_dir / DRAWS_CSV, [
        {"figure": c.meta["figure"], "kind": c.kind, "group": c.group,
         "run_id": c.meta["run_id"], "bits": float(b), "draw": d,
         "val_acc": float(c.val_acc[i, d]), "train_acc": float(c.train_acc[i, d])}
        for c in all_curves for i, b in enumerate(c.bits) for d in range(c.draws)])
    summary = {
        "folder": str(args.folder),
        "settings": {"bits": [float(b) for b in bits], "draws": args.draws,
                     "other_bits": args.other_bits, "seed": args.seed,
                     "common_noise": not args.independent_draws, "rank_by": args.rank_by,
                     "near_ideal_fraction": 0.9},
        "curves": entries,
    }
    (out_dir / SUMMARY_JSON).write_text(json.dumps(summary, indent=2) + "\n")
    written = [out_dir / CURVES_CSV, out_dir / DRAWS_CSV, out_dir / SUMMARY_JSON]
    if not args.no_figures:
        from hybridcv.analysis.noise_figures import plot_fig4a, plot_fig4b

        if curves["4a"]:
            written += plot_fig4a(curves["4a"], out_dir)
        if curves["4b"]:
            written += plot_fig4b(curves["4b"], out_dir)
    return written
