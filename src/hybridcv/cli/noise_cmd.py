"""``hybridcv noise``: ENOB robustness of trained networks (paper-spec §8, Fig. 4).

Loads the run records of a run or study folder, picks one trained network per kind (hybrid,
classical), evaluates it over an ENOB grid x noise draws (:func:`hybridcv.noise.robustness_curve`)
and writes a table, a JSON summary of the near-ideal bits and the figures (Fig. 4a, and Fig. 4b
with ``--per-gate``). JAX, matplotlib and tqdm are imported inside :func:`run`.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

NAME = "noise"
SELECTIONS = ("median", "best")
RANK_KEYS = ("final_train_acc", "final_val_acc", "max_val_acc")
CURVES_CSV = "noise_curves.csv"
DRAWS_CSV = "noise_draws.csv"
SUMMARY_JSON = "noise_summary.json"
#: The paper's near-ideal ENOB values [AX], for the summary.
PAPER_NEAR_IDEAL = {
    "hybrid/all": 6.3, "classical/all": 5.5,
    "hybrid/displacement": 5.0, "hybrid/squeezing": 3.5, "hybrid/kerr": 6.0,
    "hybrid/interferometer": 5.0,
}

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
  defaults to final_train_acc, the authors' choice (paper-spec §8, A11).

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


# ---- choosing the network ------------------------------------------------------------------
def _spec_label(spec: dict) -> str:
    if spec.get("kind") == "hybrid":
        return f"hybrid M{spec['modes']} L{spec['layers']} cutoff {spec['cutoff']}"
    return f"classical M{spec['modes']} L{spec['layers']}"


def trained_records(records: Sequence[dict], modes: int | None = None, layers: int | None = None,
                    cutoff: int | None = None) -> dict[str, list[dict]]:
    """Trained records (with ``params``) per kind, after the optional filters; ``ValueError`` if
    none is left or a kind holds more than one network spec."""
    out: dict[str, list[dict]] = {}
    for rec in records:
        spec = rec.get("spec", {})
        if not rec.get("params"):
            continue
        if modes is not None and spec.get("modes") != modes:
            continue
        if layers is not None and spec.get("layers") != layers:
            continue
        if cutoff is not None and spec.get("kind") == "hybrid" and spec.get("cutoff") != cutoff:
            continue
        out.setdefault(spec.get("kind", "?"), []).append(rec)
    if not out:
        flt = {k: v for k, v in (("modes", modes), ("layers", layers), ("cutoff", cutoff))
               if v is not None}
        extra = f" matching {flt}" if flt else ""
        raise ValueError(f"no trained run record (with parameters){extra} among the "
                         f"{len(records)} record(s)")
    for kind, recs in out.items():
        labels = sorted({_spec_label(r["spec"]) for r in recs})
        if len(labels) > 1:
            raise ValueError(f"the folder holds {len(labels)} {kind} networks ({'; '.join(labels)})"
                             "; choose one with --modes/--layers/--cutoff")
    return out


def select_record(records: Sequence[dict], how: str = "median",
                  rank_by: str = "final_train_acc") -> dict:
    """The median (lower middle for an even count) or best run by ``rank_by``; ties by run id."""
    if how not in SELECTIONS:
        raise ValueError(f"selection {how!r} not in {list(SELECTIONS)}")
    if rank_by not in RANK_KEYS:
        raise ValueError(f"rank_by {rank_by!r} not in {list(RANK_KEYS)}")
    if not records:
        raise ValueError("no records to choose from")
    ranked = sorted(records, key=lambda r: (float(r[rank_by]), str(r.get("run_id", ""))))
    if how == "best":
        top = float(ranked[-1][rank_by])
        return min((r for r in ranked if float(r[rank_by]) == top),
                   key=lambda r: str(r.get("run_id", "")))
    return ranked[(len(ranked) - 1) // 2]


# ---- the command ---------------------------------------------------------------------------
def _jobs(by_kind: dict[str, list[dict]], group: str, per_gate: bool,
          select: str | None) -> tuple[list[tuple[str, str, str, str]], list[str]]:
    """``(figure, kind, group, selection)`` per curve, and notes on skipped combinations."""
    from hybridcv.noise import GATE_GROUPS

    jobs, notes = [], []
    for kind in ("hybrid", "classical"):
        if kind not in by_kind:
            continue
        if kind == "classical" and group not in ("all", "dense"):
            notes.append(f"classical network skipped for group {group!r} (it has no gates)")
            continue
        jobs.append(("4a", kind, group, select or "median"))
    if per_gate:
        if "hybrid" not in by_kind:
            raise ValueError("--per-gate needs a trained hybrid record in the folder")
        jobs += [("4b", "hybrid", g, select or "best") for g in GATE_GROUPS]
    return jobs, notes


def _network(record: dict) -> tuple[Any, Any, float | None]:
    from hybridcv.models.spec import spec_from_dict
    from hybridcv.train.run import tree_from_lists

    spec = spec_from_dict(record["spec"])
    return spec, tree_from_lists(record["params"]), record.get("a_max")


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
    from hybridcv.noise import GROUPS, check_group  # light: validation before any work

    if args.group not in GROUPS:
        raise ValueError(f"unknown noise group {args.group!r}; allowed: {', '.join(GROUPS)}")
    if args.draws < 1:
        raise ValueError(f"--draws must be >= 1, got {args.draws}")
    from hybridcv.noise import bits_grid, check_bits

    bits = bits_grid(args.bits_min, args.bits_max, args.bits_step)
    check_bits(args.other_bits, "--other-bits")
    if args.bits_chunk is not None and args.bits_chunk < 1:
        raise ValueError(f"--bits-chunk must be >= 1, got {args.bits_chunk}")

    from hybridcv.sweep.store import ensure_writable_dir, load_records

    records = load_records(args.folder)
    by_kind = trained_records(records, args.modes, args.layers, args.cutoff)
    jobs, notes = _jobs(by_kind, args.group, args.per_gate, args.select)
    if not jobs:
        raise ValueError(f"nothing to compute: {'; '.join(notes)}")
    out_dir = ensure_writable_dir(args.out or Path(args.folder) / "noise")
    for n in notes:
        print(f"hybridcv noise: {n}", file=sys.stderr)

    import jax
    from tqdm import tqdm

    from hybridcv.noise import amplitude_range, robustness_curve
    from hybridcv.train.run import paper_data

    data = paper_data()
    base_key = jax.random.PRNGKey(args.seed)
    curves, entries = {"4a": [], "4b": []}, []
    bar = tqdm(jobs, desc="noise", unit="curve", file=sys.stderr, disable=args.quiet)
    for figure, kind, group, how in bar:
        bar.set_postfix_str(f"{kind}/{group}")
        rec = select_record(by_kind[kind], how, args.rank_by)
        spec, params, a_max = _network(rec)
        check_group(group, params)
        meta = {"figure": figure, "selection": how, "run_id": rec.get("run_id"),
                "seed": rec.get("seed"), "n_params": rec.get("n_params"),
                **({"options": rec["options"]} if rec.get("options") else {})}
        curve = robustness_curve(jax.random.fold_in(base_key, GROUPS.index(group)), spec,
                                 params, data, bits, args.draws, group, a_max, args.other_bits,
                                 common_noise=not args.independent_draws,
                                 bits_chunk=args.bits_chunk or "auto", meta=meta,
                                 options=rec.get("options"))
        curves[figure].append(curve)
        entries.append({
            **meta, "kind": kind, "group": group, "rank_by": args.rank_by,
            "rank_value": rec.get(args.rank_by), "spec": rec["spec"], "a_max": a_max,
            "amplitude_range": float(amplitude_range(params)),
            "clean_val_acc": curve.clean_val_acc, "clean_train_acc": curve.clean_train_acc,
            "near_ideal": {s: curve.near_ideal(s).to_dict() for s in ("val", "train")},
            "paper_near_ideal_bits": PAPER_NEAR_IDEAL.get(f"{kind}/{group}"),
        })
    bar.close()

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
