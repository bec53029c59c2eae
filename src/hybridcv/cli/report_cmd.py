"""``hybridcv report``: statistics, figures and a self-contained HTML report of a study folder.

A thin wrapper: :func:`hybridcv.sweep.results.collect_table` then
:func:`hybridcv.analysis.report.write_report`. Nothing heavy is imported at top level.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hybridcv.cli.common import add_epoch_arg, add_output_arg, add_result_args, emit
from hybridcv.io import read_json

NAME = "report"

DESCRIPTION = """\
Summarise a study folder (see 'hybridcv sweep'): per parameter count and kind, the number of
runs, the shares of well-trained (max validation accuracy > 0.72, the linear-SVM threshold),
poorly trained (0.30 < acc <= 0.72) and failed (<= 0.30) networks, and the mean ± sd of the
well-trained nets' accuracy with a 95 % bootstrap interval, per cutoff and pooled over cutoffs
(as the paper's Fig. 3); hybrid against classical with Welch's t-test (well-trained accuracies)
and Fisher's exact test (well-trained shares); the paper's Fig. 1d and Fig. 3a-c; and one
self-contained report.html holding all of it beside the paper's numbers, with the results of
'hybridcv compare' and 'hybridcv noise' when the folder holds them."""

EPILOG = """\
output (in --output, default DIR/report):
  stats.csv, stats.md      the statistics per (kind, parameter count), pooled over cutoffs
  stats_per_cutoff.csv     the same per (kind, parameter count, cutoff)
  overall.csv, tests.csv   per kind over all sizes; Fisher and Welch, hybrid vs classical
  matched.csv, matched_per_cutoff.csv  hybrid vs the classical net of the same M, L (tests too)
  fig1d / fig3a / fig3b / fig3c  .png and .svg
  report.html              everything above, figures embedded

Fig. 2 of networks A and B (accuracy curves, output activations with the inset of 2a) is drawn
from the study's own runs when it holds both (the exemplary runs Fig. 3a marks; network A at
cutoff 11, or the largest cutoff present); --epoch N draws the trained panels at a checkpoint,
--no-fig2 skips it (it needs JAX and takes a few seconds).

included when present (DIR/compare.json and its figures; the folder 'hybridcv noise' writes by
default, DIR/noise or for a bundle ./NAME-noise, or --noise DIR):
  the A-vs-B table of 'hybridcv compare' with Fig. 2a-e, the near-ideal bits of
  'hybridcv noise' with Fig. 4a/4b, and the ENOB distribution of 'hybridcv noise
  --distribution'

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
    add_output_arg(p, "report folder (default DIR/report; for a bundle NAME.jsonl.gz, "
                      "./NAME-report)", metavar="OUT")
    p.add_argument("--metric", choices=("max_val_acc", "final_val_acc"), default=None,
                   help="the accuracy judged per run (default: the statistic of the runs' "
                        "protocol; both packaged protocols: the maximum over epochs 1..N, as "
                        "the paper's Fig. 3)")
    p.add_argument("--title", help="report title (default: from the study's name)")
    p.add_argument("--noise", metavar="NOISE_DIR", action="append", default=None,
                   help="a folder written by 'hybridcv noise' to include (repeatable; default: "
                        "noise's own default, DIR/noise or ./NAME-noise, when it exists)")
    p.add_argument("--no-fig2", action="store_true",
                   help="do not draw Fig. 2 of networks A and B from the runs")
    add_epoch_arg(p)
    p.add_argument("--compare", metavar="COMPARE_DIR", default=None,
                   help="a folder written by 'hybridcv compare' to include (default: DIR when "
                        "it holds compare.json)")
    add_result_args(p, json_help="print the statistics per parameter count and the files "
                                 "written as JSON")
    p.set_defaults(func=run)
    return p


def _sections(base: Path, args: argparse.Namespace) -> list[Any]:
    """The compare and noise results found for the report (see the epilog)."""

    from hybridcv.analysis.noise_analysis import (
        DISTRIBUTION_FIG,
        DISTRIBUTION_JSON,
        SUMMARY_JSON,
        default_output,
    )
    from hybridcv.analysis.report_sections import (
        compare_section,
        enob_distribution_section,
        noise_section,
    )

    def read(path: Path) -> Any:
        try:
            return read_json(path)
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot read {str(path)!r}: {exc}") from None

    out = []
    cmp_dir = Path(args.compare) if args.compare else (base if base.is_dir() else None)
    if cmp_dir is not None and (cmp_dir / "compare.json").is_file():
        figs = [cmp_dir / f"{stem}.png" for stem in ("accuracy_curves", "activations")]
        out.append(compare_section(read(cmp_dir / "compare.json"),
                                   [f for f in figs if f.is_file()], str(cmp_dir)))
    elif args.compare:
        raise ValueError(f"--compare {args.compare!r} holds no compare.json")
    default = default_output(base)
    noise_dirs = [Path(d) for d in args.noise] if args.noise else (
        [default] if default.is_dir() else [])
    for d in noise_dirs:
        found = False
        if (d / SUMMARY_JSON).is_file():
            figs = [d / f"{stem}.png" for stem in ("fig4a_enob", "fig4b_enob_per_gate")]
            out.append(noise_section(read(d / SUMMARY_JSON), [f for f in figs if f.is_file()],
                                     str(d)))
            found = True
        if (d / DISTRIBUTION_JSON).is_file():
            dist = read(d / DISTRIBUTION_JSON)
            fig = d / f"{DISTRIBUTION_FIG}.png"
            out.append(enob_distribution_section(dist.get("summary", []),
                                                 [fig] if fig.is_file() else [],
                                                 dist.get("settings"), str(d)))
            found = True
        if not found and args.noise:
            raise ValueError(f"--noise {str(d)!r} holds neither {SUMMARY_JSON} nor "
                             f"{DISTRIBUTION_JSON}")
    return out


def _networks(records: list[dict], out: Path, epoch: int | None) -> list[Any]:
    """Fig. 2 of networks A and B from the runs, as a report section (none without both)."""
    from hybridcv.analysis.network_figures import fig2, networks_ab
    from hybridcv.analysis.report_sections import networks_section

    groups = networks_ab(records)
    if not groups:
        return []
    paths = fig2(groups, out, epoch)
    return [networks_section(groups, [p for p in paths if p.suffix == ".png"], epoch)]


def _data_provenance(base: Path, head: dict[str, Any] | None, records: list[dict]
                     ) -> dict[str, Any]:
    """The runs' provenance: a bundle's header, or the first record's device and versions."""
    if head is not None:
        return {k: head.get(k) for k in ("command", "source", "created", "machine", "versions")}
    for rec in records[:1]:
        return {"source": str(base), "device": rec.get("device"),
                "versions": rec.get("versions") or {}}
    return {}


def report_metric(records: list[dict], metric: str | None) -> str:
    """The run statistic a report judges: ``metric`` when given, else the one the records'
    protocol names (``max`` -> ``max_val_acc``, ``final`` -> ``final_val_acc``; ``max`` when
    they name several)."""
    if metric is not None:
        return metric
    named = {(r.get("protocol") or {}).get("statistic", "max") for r in records}
    return "final_val_acc" if named == {"final"} else "max_val_acc"


def run(args: argparse.Namespace) -> int:
    """Execute ``hybridcv report``; returns the exit code."""
    from hybridcv.analysis.report import write_report
    from hybridcv.analysis.report_sections import report_provenance
    from hybridcv.records import BUNDLE_SUFFIX, is_bundle, load_records, read_bundle
    from hybridcv.sweep.results import records_table, study_status

    base = Path(args.dir)
    head = None
    if is_bundle(base):  # read once: header and records
        head, records = read_bundle(base)
        if not records:
            raise ValueError(f"{str(base)!r} holds no run records")
    else:
        records = load_records(base)
    table = records_table(records)
    metric = report_metric(records, args.metric)
    context: dict[str, Any] = {"folder": str(base)}
    name = base.resolve().name
    if head is not None:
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
    sections = _sections(base, args)
    if not args.no_fig2 and not any(sec.key == "compare" for sec in sections):
        sections[:0] = _networks(records, out, args.epoch)
    protocols = sorted({str((r.get("protocol") or {}).get("name")) for r in records})
    context["protocol"] = ", ".join(protocols)
    res = write_report(table, out, title=args.title or f"hybridcv study {name!r}",
                       metric=metric, context=context, sections=sections,
                       provenance=report_provenance(getattr(args, "command_line", None)),
                       data_provenance=_data_provenance(base, head, records))
    from hybridcv.analysis.stats import stats_markdown

    extra = f"; included: {', '.join(res['sections'])}" if res["sections"] else ""
    # the study table: per parameter count, cutoffs pooled
    text = (stats_markdown(res["stats"]) + f"\n{len(table)} runs -> {res['html']} (+ "
            f"{len(res['files']) - 1} files in {out}{extra})")
    emit(args, text, {"runs": len(table), "output": str(out), "html": str(res["html"]),
                      "files": [str(f) for f in res["files"]], "sections": res["sections"],
                      "stats": _records(res["stats"])}, what="the report summary")
    return 0


def _records(stats: Any) -> Any:
    """A statistics table (a DataFrame, or rows already) as a list of row dicts."""
    to_dict = getattr(stats, "to_dict", None)
    return to_dict(orient="records") if callable(to_dict) else stats
