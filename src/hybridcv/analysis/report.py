"""A study report: the statistics table (CSV + markdown), the figures, and one report.html.

:func:`write_report` takes the run table (``hybridcv sweep collect``) and writes into a folder:

* ``stats.csv`` / ``stats.md`` -- :func:`hybridcv.analysis.stats.size_stats` per (kind, params);
* ``overall.csv`` and ``matched.csv`` -- per kind over all sizes, and hybrid vs matched classical;
* ``fig1d``, ``fig3a``, ``fig3b``, ``fig3c`` as PNG and SVG;
* ``report.html`` -- self-contained (figures embedded as base64 PNG), with the paper's numbers
  (docs/method.md §9) beside the study's.
"""

from __future__ import annotations

import base64
import html
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from hybridcv.analysis.stats import compare_matched, overall_stats, size_stats, stats_markdown
from hybridcv.analysis.study_figures import all_figures

__all__ = ["PAPER", "write_report"]

#: The paper's headline numbers (docs/method.md §9), shown beside the study's.
PAPER = {
    "share_well_trained": {"hybrid": 0.959, "classical": 0.763},
    "network_a": "hybrid 120 params: 0.85 ± 0.01 (later 0.85 ± 0.03); 6.9 % below 0.72, "
                 "none failed",
    "network_b": "classical 124 params: 0.79 ± 0.03; 50 % below 0.72, 4.2 % failed",
    "match": "the 120-parameter hybrid (0.85) is matched only by the 235-parameter classical "
             "net (0.86 ± 0.04); hybrid mean above classical at every size <= 316 params",
}


def _pct(v: float) -> str:
    return "" if v is None or np.isnan(v) else f"{100 * v:.1f} %"


def _num(v: float) -> str:
    return "" if v is None or np.isnan(v) else f"{v:.3f}"


def _html_table(df: Any, pct_cols: tuple[str, ...] = (), num_cols: tuple[str, ...] = ()) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    rows = []
    for r in df.to_dict("records"):
        cells = []
        for c in df.columns:
            v = r[c]
            text = _pct(v) if c in pct_cols else _num(v) if c in num_cols else str(v)
            cells.append(f"<td>{html.escape(text)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">' \
           f"<figcaption>{html.escape(alt)}</figcaption></figure>"


CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222}table{border-collapse:collapse;font-size:13px;margin:1em 0}th,td{border:1px solid #ccc;
padding:3px 7px;text-align:right}th{background:#f3f3f3}img{max-width:100%}figure{margin:1.5em 0}
figcaption{font-size:13px;color:#555}code{background:#f3f3f3;padding:0 3px}.note{color:#555;
font-size:13px}"""

CAPTIONS = {
    "fig1d": "Fig. 1d - parameter count against modes for L = 1, 3, 5 (hybrid solid, "
             "classical dashed).",
    "fig3a": "Fig. 3a - max validation accuracy of the 120-parameter hybrid (points coloured by "
             "cutoff) and the 124-parameter classical net; dashed: the 0.72 linear-SVM "
             "threshold; bands: poorly trained and failed (<= 0.30); black: well-trained "
             "mean ± sd.",
    "fig3b": "Fig. 3b - share of nets at or below 0.72 per size: poorly trained (solid) and "
             "failed (hatched).",
    "fig3c": "Fig. 3c - every size; lines: each kind's well-trained mean ± sd.",
}


def write_report(table: Any, out_dir: str | os.PathLike, title: str = "hybridcv study",
                 metric: str = "max_val_acc", context: dict[str, Any] | None = None
                 ) -> dict[str, Any]:
    """Write the tables, figures and ``report.html`` for ``table`` into ``out_dir``.

    ``context`` (optional) adds lines to the report header (study name, folder, status).
    Returns ``{"html": path, "stats": DataFrame, "files": [paths], "figures": {...}}``.
    """
    import pandas as pd

    df = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stats = size_stats(df, metric)
    overall = overall_stats(df, metric)
    matched = compare_matched(df, metric)
    files = [out / "stats.csv", out / "stats.md", out / "overall.csv", out / "matched.csv"]
    stats.to_csv(files[0], index=False)
    files[1].write_text(stats_markdown(stats), encoding="utf-8")
    overall.to_csv(files[2], index=False)
    matched.to_csv(files[3], index=False)
    figures = all_figures(df, out, metric)
    for f in figures.values():
        files += f["paths"]

    pct = ("share_well_trained", "share_poorly_trained", "share_failed", "hybrid_share",
           "classical_share")
    num = ("mean_well", "sd_well", "hybrid_mean", "classical_mean")
    ov = overall.copy()
    ov["paper_share_well_trained"] = ov["kind"].map(PAPER["share_well_trained"])
    parts = [f"<h1>{html.escape(title)}</h1>",
             f'<p class="note">{len(df)} runs; statistic: <code>{html.escape(metric)}</code> '
             f"(max over epochs, A14); well trained &gt; 0.72, failed &le; 0.30 (A12). "
             f"Written {time.strftime('%Y-%m-%d %H:%M')}.</p>"]
    for k, v in (context or {}).items():
        parts.append(f'<p class="note">{html.escape(str(k))}: {html.escape(str(v))}</p>')
    parts += ["<h2>All sizes, per kind</h2>", _html_table(ov, pct + ("paper_share_well_trained",),
                                                          num),
              f'<p class="note">Paper: {html.escape(PAPER["network_a"])}; '
              f'{html.escape(PAPER["network_b"])}; {html.escape(PAPER["match"])}.</p>']
    if len(matched):
        parts += ["<h2>Hybrid vs its matched classical net (same M, L)</h2>",
                  _html_table(matched, pct, num)]
    parts += ["<h2>Per parameter count</h2>", _html_table(stats, pct, num), "<h2>Figures</h2>"]
    for key, f in figures.items():
        parts.append(_img(f["paths"][0], CAPTIONS.get(key, key)))
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")
    html_path = out / "report.html"
    html_path.write_text(page, encoding="utf-8")
    files.append(html_path)
    return {"html": html_path, "stats": stats, "overall": overall, "matched": matched,
            "files": files, "figures": figures}
