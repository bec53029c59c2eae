"""``hybridcv export`` / ``hybridcv import``: a trained hybrid run to Strawberry Fields Blackbird
or PennyLane weight arrays, and back."""

from __future__ import annotations

import argparse

from hybridcv.cli.common import (
    add_output_arg,
    add_result_args,
    add_run_selection_args,
    emit,
    selected_hybrid,
)
from hybridcv.io import read_json

EXPORT_HELP = """\
Write the quantum part of one trained hybrid run as a Strawberry Fields Blackbird program
(circuit.xbb: the encoding as free parameters {enc<m>_<key>}; with --sample also
circuit_sample<i>.xbb with the encoding of that input filled in) or as PennyLane
CVNeuralNetLayers weight arrays (cv_layers.npz, PennyLane's names and shapes; with --sample
also encoding_sample<i>.npz), plus the classical layers (classical.npz), manifest.json (spec,
a_max, encoding order and scale, run id) and README.txt (how to run it there).

SOURCE is a run record (.json), a folder of records (runs/*.json), a study folder or a records
bundle (.jsonl.gz); pick one run with --run-id, or --seed with --modes/--layers/--cutoff, when
it holds several. The files go into --output (default ./export-RUN_ID-FORMAT).

examples:
  hybridcv export runs/A --seed 0 --format blackbird --sample 0 -o export/A0
  hybridcv export data/studies/paper.jsonl.gz --modes 2 --layers 1 --cutoff 11 --seed 0 \
      --format blackbird -o export/A0
  hybridcv export runs/A/runs/3f2a9c0d1e2b4a5c.json --format pennylane -o export/A0-pl
  hybridcv import export/A0                   # reload it and score the validation set
"""

IMPORT_HELP = """\
Load an export folder written by "hybridcv export" (either format), rebuild the network and
report its accuracy on the paper's validation set; if the export holds a sample, check that the
rebuilt network reproduces the stored probabilities for it exactly.

Exit status 0 when everything loads (and the sample matches), 1 if the sample's probabilities
differ, 2 for bad input.

example:
  hybridcv import export/A0 [--json]
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("export", help="export a trained hybrid run (Blackbird, PennyLane)",
                              description=EXPORT_HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", metavar="SOURCE",
                   help="record .json, run folder, study folder or records bundle (.jsonl.gz)")
    p.add_argument("--format", required=True, choices=["blackbird", "pennylane"],
                   help="blackbird (a Strawberry Fields program) or pennylane "
                        "(CVNeuralNetLayers weight arrays)")
    add_output_arg(p, "output folder, created (default ./export-RUN_ID-FORMAT)")
    add_run_selection_args(p)
    p.add_argument("--sample", type=int, default=None,
                   help="also write the circuit with the encoding of this input sample")
    p.add_argument("--split", default="val", choices=["val", "train"],
                   help="split that --sample indexes (default val: 300 samples)")
    p.add_argument("--measure", action="store_true",
                   help="Blackbird: write MeasureHomodyne(phi=0.0) statements, not comments")
    add_result_args(p, json_help="print the run, the format and the files written as JSON")
    p.set_defaults(func=run_export)

    q = subparsers.add_parser("import", help="reload an export folder and check it",
                              description=IMPORT_HELP,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    q.add_argument("folder", metavar="FOLDER", help="a folder written by hybridcv export")
    add_result_args(q, json_help="print a JSON summary (format, run id, spec, validation "
                                 "accuracy, sample check)",
                    quiet_help="print nothing: the exit code says whether the sample matched")
    q.set_defaults(func=run_import)


def run_export(args: argparse.Namespace) -> int:
    from hybridcv.export import export_record
    from hybridcv.fock.conventions import x64_for

    record = selected_hybrid(args)
    out = args.output or default_output(record, args.format)
    with x64_for(record["spec"].get("dtype", "complex64")):
        files = export_record(record, args.format, out, sample=args.sample,
                              split=args.split, measure=args.measure,
                              which="initial_params" if args.initial else "params")
    text = "\n".join([f"exported run {record.get('run_id')} (seed {record.get('seed')}) as "
                      f"{args.format}:", *(f"  {f}" for f in files)])
    emit(args, text, {"run_id": record.get("run_id"), "seed": record.get("seed"),
                      "format": args.format, "output": str(out),
                      "files": [str(f) for f in files]}, what="the export result")
    return 0


def default_output(record: dict, fmt: str) -> str:
    """``export-<run_id>-<format>``: where ``export`` writes without ``--output`` (in the
    working directory: the run id is checked to be one, so it never names another folder)."""
    from hybridcv.records import check_run_id

    rid = record.get("run_id")
    return f"export-{'run' if rid is None else check_run_id(rid, 'the record')}-{fmt}"


def run_import(args: argparse.Namespace) -> int:
    from pathlib import Path

    from hybridcv.fock.conventions import x64_for

    manifest = Path(args.folder) / "manifest.json"
    dtype = "complex64"
    try:
        spec = read_json(manifest).get("spec", {})
        dtype = spec.get("dtype", dtype) if spec.get("dtype") in ("complex64",
                                                                  "complex128") else dtype
    except (OSError, ValueError, AttributeError):
        pass  # load_exported names what is wrong
    with x64_for(dtype):
        return _import(args)


def _import(args: argparse.Namespace) -> int:
    import numpy as np

    from hybridcv.data import load_dataset
    from hybridcv.export import load_exported
    from hybridcv.export.bundle import real_dtype

    net = load_exported(args.folder)
    rdt = real_dtype(net.spec)
    split = net.manifest.get("data_split", "integer")  # the run's own data (issue 22)
    ds = load_dataset(split if split in ("integer", "onehot") else "integer")
    probs = net.predict(ds.x_val)
    summary = {"folder": str(args.folder), "format": net.manifest["format"],
               "run_id": net.manifest.get("run_id"), "spec": net.spec.to_dict(),
               "val_acc": float(np.mean(np.argmax(probs, -1) == ds.y_val))}
    smp = net.manifest.get("sample")
    if smp is not None:
        p = net.predict(np.asarray(smp["x"])[None, :])[0]
        stored = np.asarray(smp["probs"], rdt)
        summary["sample"] = {"index": smp["index"], "split": smp["split"],
                             "probs_match": bool(np.array_equal(p, stored)),
                             "max_abs_diff": float(np.max(np.abs(p - stored)))}
    lines = [f"{summary['format']} export of run {summary['run_id']}: "
             f"{net.spec.modes} mode(s), {net.spec.layers} layer(s), cutoff {net.spec.cutoff}; "
             f"validation accuracy {summary['val_acc']:.3f}"]
    if "sample" in summary:
        s = summary["sample"]
        lines.append(f"sample {s['index']} ({s['split']}): probabilities "
                     f"{'reproduced exactly' if s['probs_match'] else 'DIFFER'} "
                     f"(max |diff| {s['max_abs_diff']:.2e})")
    emit(args, "\n".join(lines), summary, what="the import summary")
    if "sample" in summary and not summary["sample"]["probs_match"]:
        return 1
    return 0
