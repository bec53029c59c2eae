"""A study report: the statistics tables (CSV + markdown), the figures, and one report.html.

:func:`write_report` takes the run table (``hybridcv sweep collect``) and writes into a folder:

* ``tables.md`` -- every table of report.html in Markdown (to paste into a document);
* ``stats.csv`` / ``stats.md`` -- :func:`hybridcv.analysis.stats.size_stats` per (kind, params),
  pooled over cutoffs as the paper's Fig. 3 (its 120-parameter violin mixes cutoffs);
  ``stats_per_cutoff.csv`` -- the same split by the hybrid's cutoff;
* ``overall.csv`` and ``tests.csv`` -- per kind over all sizes, and the hybrid-vs-classical tests
  (Fisher exact on the well-trained shares, Welch on the well-trained accuracies);
* ``matched.csv`` / ``matched_per_cutoff.csv`` -- hybrid vs the classical net of the same M, L,
  with both tests, pooled and per cutoff;
* ``fig1d`` (with its inset), ``fig3a`` (with networks A and B marked), ``fig3b``, ``fig3c`` as
  PNG and SVG;
* ``report.html`` -- self-contained (figures embedded as base64 PNG): human column names, blank
  empty cells, p-values, the paper's numbers beside the study's, any extra
  :class:`~hybridcv.analysis.report_sections.Section` (compare and noise results) and a "how this
  was made" footer.
"""

from __future__ import annotations

import base64
import html
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from hybridcv.analysis.report_sections import Section, footer_html, report_provenance
from hybridcv.analysis.report_tables import (
    P_SIGNIFICANT,
    html_table,
    match_display,
    matched_display,
    md_table,
    num,
    overall_display,
    pct,
    sizes_display,
    tests_display,
)
from hybridcv.analysis.stats import (
    PER_CUTOFF,
    POOLED,
    compare_matched,
    kind_tests,
    match_table,
    overall_stats,
    size_stats,
    stats_markdown,
)
from hybridcv.analysis.study_figures import all_figures
from hybridcv.io import atomic_output, write_text_atomic

__all__ = ["PAPER", "study_tables", "tables_markdown", "write_report"]

#: The paper's headline numbers (docs/method.md §9), shown beside the study's.
PAPER = {
    "share_well_trained": {"hybrid": 0.959, "classical": 0.763},
    "network_a": "hybrid 120 params: 0.85 ± 0.01 (later 0.85 ± 0.03); 6.9 % below 0.72, "
                 "none failed",
    "network_b": "classical 124 params: 0.79 ± 0.03; 50 % below 0.72, 4.2 % failed",
    "match": "the 120-parameter hybrid (0.85) is matched only by the 235-parameter classical "
             "net (0.86 ± 0.04); hybrid mean above classical at every size <= 316 params",
}

CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222}table{border-collapse:collapse;font-size:13px;margin:.5em 0 1.5em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}td{white-space:nowrap}
.wide{overflow-x:auto}th{background:#f3f3f3;text-align:center}td:first-child{text-align:left}
caption{text-align:left;font-size:13px;color:#555;padding:2px 0}td.sig{font-weight:600}
img{max-width:100%}figure{margin:1.5em 0}figcaption{font-size:13px;color:#555}
code{background:#f3f3f3;padding:0 3px}.note{color:#555;font-size:13px}
footer{margin-top:3em;border-top:1px solid #ccc}"""

CAPTIONS = {
    "fig1d": "Fig. 1d - parameter count against modes for L = 1, 3, 5 (hybrid solid, "
             "classical dashed); inset: the input, CV and output layers of the two-mode hybrid "
             "against L.",
    "fig3a": "Fig. 3a - max validation accuracy of the 120-parameter hybrid (points coloured by "
             "cutoff) and the 124-parameter classical net; dashed: the 0.72 linear-SVM "
             "threshold; bands: poorly trained and failed (<= 0.30); black: well-trained "
             "mean ± sd; white lines: networks A and B (the runs of Fig. 2).",
    "fig3b": "Fig. 3b - share of nets at or below 0.72 per size: poorly trained (solid) and "
             "failed (hatched); a 0 in a kind's colour: no net of that size at or below 0.72.",
    "fig3c": "Fig. 3c - every size, a violin per parameter count (hybrid and classical in their "
             "own slots); lines: each kind's well-trained mean ± sd.",
}

#: the script marks the figures the browser decoded (read by the headless-browser check)
_DECODE_MARK = ("<script>window.addEventListener('load',()=>{const i=[...document.images];"
                "document.body.dataset.figures=i.length;document.body.dataset.decoded="
                "i.filter(x=>x.complete&&x.naturalWidth>0).length;});</script>")


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return (f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(alt)}</figcaption></figure>")


def _section_html(sec: Section) -> list[str]:
    parts = [f'<h2 id="{html.escape(sec.key)}">{html.escape(sec.title)}</h2>']
    if sec.source:
        parts.append(f'<p class="note">from {html.escape(sec.source)}</p>')
    parts += [f'<p class="note">{html.escape(n)}</p>' for n in sec.notes]
    parts += [html_table(df, cap) for cap, df in sec.tables]
    parts += [_img(p, cap) for p, cap in sec.figures if Path(p).suffix == ".png"]
    return parts


def study_tables(table: Any, metric: str = "max_val_acc") -> dict[str, Any]:
    """Every statistics table of a report, computed from the run table (no figures, no files):
    ``stats`` / ``stats_per_cutoff`` (:func:`~hybridcv.analysis.stats.size_stats`, pooled over
    cutoffs and per cutoff; ``None`` without cutoffs), ``overall``, ``tests``, ``matched`` /
    ``matched_per_cutoff``, ``matches`` (``[(caption, display table)]``: every classical size
    against the 120-parameter hybrid, pooled and at cutoff 11) and ``cutoffs`` (the hybrids')."""
    import pandas as pd

    df = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
    n_cut = sorted(int(c) for c in df.loc[df["kind"] == "hybrid", "cutoff"].dropna().unique()) \
        if "cutoff" in df.columns else []
    has_cutoffs = bool(n_cut)
    matches = []  # the paper's third claim: which classical nets match the 120-param hybrid
    for cut in (None, *([11] if 11 in n_cut and len(n_cut) > 1 else [])):
        mt = match_table(df, 120, cut, metric)
        if len(mt):
            h = mt.iloc[0]
            where = "pooled over its cutoffs" if cut is None else f"at cutoff {cut}"
            matches.append((f"Every classical size against the 120-parameter hybrid, {where} "
                            f"({int(h['hybrid_runs'])} runs, {pct(h['hybrid_share'])} well "
                            f"trained, well-trained mean {num(h['hybrid_mean'])}); paper: "
                            "matched only by the 235-parameter net", match_display(mt)))
    return {"stats": size_stats(df, metric, by=POOLED),
            "stats_per_cutoff": size_stats(df, metric, by=PER_CUTOFF) if has_cutoffs else None,
            "overall": overall_stats(df, metric), "tests": kind_tests(df, metric),
            "matched": compare_matched(df, metric),
            "matched_per_cutoff": (compare_matched(df, metric, per_cutoff=True)
                                   if has_cutoffs else None),
            "matches": matches, "cutoffs": n_cut}


def tables_markdown(tables: Mapping[str, Any], title: str = "hybridcv study") -> str:
    """``tables.md``: the tables of :func:`study_tables` as Markdown, each under its caption."""
    per_cutoff, n_cut = tables["stats_per_cutoff"], tables["cutoffs"]
    matched, matched_c = tables["matched"], tables["matched_per_cutoff"]
    md = [(c, d) for c, d in (
        ("All sizes, per kind", overall_display(tables["overall"], PAPER["share_well_trained"])),
        ("Hybrid against classical, every size pooled", tests_display(tables["tests"])),
        ("Hybrid against its matched classical net (same M, L), pooled over the hybrid's "
         "cutoffs", matched_display(matched) if len(matched) else None),
        ("Hybrid against its matched classical net, per cutoff",
         matched_display(matched_c) if matched_c is not None and len(n_cut) > 1 else None),
        *tables["matches"],
        ("Per parameter count, pooled over cutoffs", sizes_display(tables["stats"])),
        ("Per parameter count, the hybrids per cutoff",
         sizes_display(per_cutoff[per_cutoff["kind"] == "hybrid"])
         if per_cutoff is not None and len(n_cut) > 1 else None)) if d is not None]
    return f"# {title}\n\n" + "\n\n".join(md_table(d, c) for c, d in md) + "\n"


def write_report(table: Any, out_dir: str | os.PathLike, title: str = "hybridcv study",
                 metric: str = "max_val_acc", context: dict[str, Any] | None = None,
                 sections: Sequence[Section] = (), provenance: Mapping[str, Any] | None = None,
                 data_provenance: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Write the tables, figures and ``report.html`` for ``table`` into ``out_dir``.

    ``context`` (optional) adds lines to the report header (study name, folder, status);
    ``sections`` are added after the study's own (compare and noise results);
    ``provenance`` is the report's own (default :func:`report_provenance`) and
    ``data_provenance`` the runs' (a bundle's header) for the footer.
    Returns ``{"html": path, "stats": DataFrame, "files": [paths], "figures": {...}, ...}``.
    """
    import pandas as pd

    df = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = study_tables(df, metric)
    stats, per_cutoff, overall, tests = (st["stats"], st["stats_per_cutoff"], st["overall"],
                                         st["tests"])
    matched, matched_c, n_cut = st["matched"], st["matched_per_cutoff"], st["cutoffs"]
    tables = {"stats.csv": stats, "overall.csv": overall, "tests.csv": pd.DataFrame([tests]),
              "matched.csv": matched}
    if per_cutoff is not None:
        tables["stats_per_cutoff.csv"] = per_cutoff
        tables["matched_per_cutoff.csv"] = matched_c
    files = []
    for name, t in tables.items():
        with atomic_output(out / name) as tmp:
            t.to_csv(tmp, index=False)
        files.append(out / name)
    write_text_atomic(out / "stats.md", stats_markdown(stats))
    files.append(out / "stats.md")
    figures = all_figures(df, out, metric)
    for f in figures.values():
        files += f["paths"]

    judged = ("maximum validation accuracy over epochs 1..N (A14)" if metric == "max_val_acc"
              else "final validation accuracy" if metric == "final_val_acc"
              else html.escape(metric))
    parts = [f"<h1>{html.escape(title)}</h1>",
             f'<p class="note">{len(df)} runs; each network judged by its {judged}'
             "; well trained: more than 216 of 300 validation samples right (above 0.72, the "
             "linear SVM), failed: 90 or fewer (0.30, A12). p-values are two-sided; the Holm "
             "columns are adjusted over the sizes of their table, the others are not; * marks "
             f"p &lt; {P_SIGNIFICANT}. Pooled over cutoffs, a hybrid seed's runs are one unit in "
             "the CMH and seed-mean tests (they start from the same weights). Confidence "
             "intervals: 95 % percentile bootstrap of the well-trained mean.</p>"]
    for k, v in (context or {}).items():
        parts.append(f'<p class="note">{html.escape(str(k))}: {html.escape(str(v))}</p>')
    parts += ["<h2>All sizes, per kind</h2>",
              html_table(overall_display(overall, PAPER["share_well_trained"])),
              html_table(tests_display(tests), "Hybrid against classical, every size pooled"),
              f'<p class="note">Paper: {html.escape(PAPER["network_a"])}; '
              f'{html.escape(PAPER["network_b"])}; {html.escape(PAPER["match"])}.</p>']
    if len(matched):
        parts += ["<h2>Hybrid against its matched classical net (same M, L)</h2>",
                  html_table(matched_display(matched),
                             "Pooled over the hybrid's cutoffs (as the paper's Fig. 3)")]
        if matched_c is not None and len(n_cut) > 1:
            parts.append(html_table(matched_display(matched_c),
                                    "Per cutoff (each cutoff's hybrids against the same "
                                    "classical runs)"))
    parts += ["<h2>Per parameter count</h2>",
              html_table(sizes_display(stats), "Pooled over cutoffs (the paper's Fig. 3: its "
                                               "120-parameter violin mixes cutoffs)")]
    if per_cutoff is not None and len(n_cut) > 1:
        hyb = per_cutoff[per_cutoff["kind"] == "hybrid"]
        parts.append(html_table(sizes_display(hyb),
                                f"Per cutoff: the hybrids at cutoffs {', '.join(map(str, n_cut))}"
                                " (a classical net has none: its rows are those above)"))
    elif n_cut:
        parts.append(f'<p class="note">Every hybrid run is at cutoff {n_cut[0]}: the per-cutoff '
                     "table (stats_per_cutoff.csv) equals the pooled one.</p>")
    matches = st["matches"]
    if matches:
        parts.append("<h2>Which classical nets match the 120-parameter hybrid</h2>")
        parts += [html_table(d, c) for c, d in matches]
    write_text_atomic(out / "tables.md", tables_markdown(st, title))
    files.append(out / "tables.md")
    parts.append("<h2>Figures</h2>")
    for key, f in figures.items():
        parts.append(_img(f["paths"][0], CAPTIONS.get(key, key)))
    for sec in sections:
        parts += _section_html(sec)
    parts.append(footer_html(provenance or report_provenance(), data_provenance))
    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{CSS}</style>{_DECODE_MARK}</head><body>"
            + "\n".join(parts) + "</body></html>\n")
    html_path = out / "report.html"
    write_text_atomic(html_path, page)
    files.append(html_path)
    return {"html": html_path, "stats": stats, "stats_per_cutoff": per_cutoff,
            "overall": overall, "tests": tests, "matched": matched,
            "matched_per_cutoff": matched_c, "files": files, "figures": figures,
            "sections": [s.key for s in sections]}
