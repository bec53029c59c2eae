"""Training-outcome statistics over a table of runs (docs/method.md §9, A12, A14).

Each network is judged by its **maximum validation accuracy over the epochs** (the statistic of the
paper's Fig. 3 violins, A14; pass ``metric="final_val_acc"`` for the final one):

* well trained:    ``acc > 0.72``            (the linear-SVM threshold, §7, A15)
* poorly trained:  ``0.30 < acc <= 0.72``
* failed:          ``acc <= 0.30``           (A12; chance is 0.25)

Per (kind, parameter count) -- the paper's x axis, which pools a size's cutoffs -- the table gives
the number of runs, the three shares, and the mean and standard deviation of the *well-trained*
nets' accuracy. The standard deviation is the sample one (``ddof=1``); it is NaN for fewer than
two well-trained nets, and the mean is NaN when there are none.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hybridcv.data import FAILED_THRESHOLD, WELL_TRAINED_THRESHOLD

__all__ = [
    "STATS_COLUMNS",
    "classify",
    "compare_matched",
    "outcome_summary",
    "overall_stats",
    "size_stats",
    "stats_markdown",
]

STATS_COLUMNS = (
    "kind", "n_params", "sizes", "runs", "well_trained", "poorly_trained", "failed",
    "share_well_trained", "share_poorly_trained", "share_failed", "mean_well", "sd_well",
)


def classify(acc: Any, well: float = WELL_TRAINED_THRESHOLD,
             failed: float = FAILED_THRESHOLD) -> np.ndarray:
    """``"well"`` / ``"poor"`` / ``"failed"`` for each accuracy (array of str)."""
    a = np.asarray(acc, dtype=float)
    return np.where(a > well, "well", np.where(a > failed, "poor", "failed"))


def outcome_summary(acc: np.ndarray, well: float = WELL_TRAINED_THRESHOLD,
                    failed: float = FAILED_THRESHOLD) -> dict[str, Any]:
    """Runs, the counts and shares of well / poorly trained / failed networks, and the mean and
    sample SD (``ddof=1``) of the well-trained accuracies (NaN where undefined)."""
    cls = classify(acc, well, failed)
    n = len(acc)
    good = acc[cls == "well"]
    return {
        "runs": n,
        "well_trained": int((cls == "well").sum()),
        "poorly_trained": int((cls == "poor").sum()),
        "failed": int((cls == "failed").sum()),
        "share_well_trained": float((cls == "well").mean()) if n else float("nan"),
        "share_poorly_trained": float((cls == "poor").mean()) if n else float("nan"),
        "share_failed": float((cls == "failed").mean()) if n else float("nan"),
        "mean_well": float(good.mean()) if len(good) else float("nan"),
        "sd_well": float(good.std(ddof=1)) if len(good) > 1 else float("nan"),
    }


def _size_label(modes: int, layers: int) -> str:
    return f"M{modes}L{layers}"


def size_stats(table: Any, metric: str = "max_val_acc", by: Sequence[str] = ("kind", "n_params"),
               well: float = WELL_TRAINED_THRESHOLD, failed: float = FAILED_THRESHOLD) -> Any:
    """Statistics per group of ``by`` (default (kind, parameter count)) as a DataFrame.

    ``table``: a DataFrame (or list of dicts) with ``kind``, ``n_params``, ``modes``, ``layers``
    and the ``metric`` column -- the run table of ``hybridcv sweep collect``. Rows are sorted with
    hybrid first, then by the remaining keys. ``sizes`` lists the (modes, layers) behind a count.
    """
    import pandas as pd

    df = pd.DataFrame(table) if not isinstance(table, pd.DataFrame) else table
    if metric not in df.columns:
        raise ValueError(f"metric {metric!r} is not a column of the table; have {list(df.columns)}")
    rows = []
    for key, g in df.groupby(list(by), sort=False, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(by, key, strict=True))
        if "modes" in g and "layers" in g:
            pairs = sorted({(int(m), int(l)) for m, l in zip(g["modes"], g["layers"],
                                                             strict=True)})
            row["sizes"] = " ".join(_size_label(m, l) for m, l in pairs)
        row.update(outcome_summary(g[metric].to_numpy(dtype=float), well, failed))
        rows.append(row)
    cols = [c for c in STATS_COLUMNS if c not in ("kind", "n_params")]
    out = pd.DataFrame(rows, columns=[*by, *[c for c in cols if c not in by]])
    if "kind" in by:
        out["_k"] = out["kind"].map({"hybrid": 0, "classical": 1}).fillna(2)
        out = out.sort_values(["_k", *[b for b in by if b != "kind"]]).drop(columns="_k")
    else:
        out = out.sort_values(list(by))
    return out.reset_index(drop=True)


def overall_stats(table: Any, metric: str = "max_val_acc",
                  well: float = WELL_TRAINED_THRESHOLD, failed: float = FAILED_THRESHOLD) -> Any:
    """The same statistics per kind over all sizes (the paper's 95.9 % vs 76.3 %)."""
    import pandas as pd

    df = pd.DataFrame(table) if not isinstance(table, pd.DataFrame) else table
    rows = []
    for kind in ("hybrid", "classical"):
        g = df[df["kind"] == kind]
        if len(g):
            rows.append({"kind": kind, **outcome_summary(g[metric].to_numpy(dtype=float), well,
                                                  failed)})
    return pd.DataFrame(rows)


def compare_matched(table: Any, metric: str = "max_val_acc",
                    well: float = WELL_TRAINED_THRESHOLD) -> Any:
    """Hybrid vs its parameter-matched classical net, per (modes, layers) present for both kinds.

    Columns: modes, layers, hybrid_params, classical_params, hybrid_mean, classical_mean (of the
    well-trained nets), hybrid_share, classical_share (well-trained), hybrid_ahead (mean; None
    when either kind has no well-trained net).
    """
    import pandas as pd

    df = pd.DataFrame(table) if not isinstance(table, pd.DataFrame) else table
    rows = []
    for (m, l), g in df.groupby(["modes", "layers"], sort=True):
        h, c = g[g["kind"] == "hybrid"], g[g["kind"] == "classical"]
        if not len(h) or not len(c):
            continue
        hs = outcome_summary(h[metric].to_numpy(float), well, FAILED_THRESHOLD)
        cs = outcome_summary(c[metric].to_numpy(float), well, FAILED_THRESHOLD)
        rows.append({"modes": int(m), "layers": int(l),
                     "hybrid_params": int(h["n_params"].iloc[0]),
                     "classical_params": int(c["n_params"].iloc[0]),
                     "hybrid_mean": hs["mean_well"], "classical_mean": cs["mean_well"],
                     "hybrid_share": hs["share_well_trained"],
                     "classical_share": cs["share_well_trained"],
                     "hybrid_ahead": (None if np.isnan(hs["mean_well"]) or
                                      np.isnan(cs["mean_well"])
                                      else bool(hs["mean_well"] > cs["mean_well"]))})
    return pd.DataFrame(rows)


def _fmt(v: Any, pct: bool = False) -> str:
    if isinstance(v, float | np.floating):
        if np.isnan(v):
            return ""
        return f"{100 * v:.1f} %" if pct else f"{v:.3f}"
    return str(v)


def stats_markdown(stats: Any) -> str:
    """A GitHub-flavoured markdown table of :func:`size_stats` (shares in %, mean ± sd)."""
    head = ["kind", "params", "sizes", "runs", "well > 0.72", "poorly", "failed <= 0.30",
            "max val acc (well-trained) mean ± sd"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in stats.to_dict("records"):
        ms = "" if np.isnan(r["mean_well"]) else (
            f"{r['mean_well']:.3f}" + ("" if np.isnan(r["sd_well"]) else f" ± {r['sd_well']:.3f}"))
        lines.append("| " + " | ".join([
            str(r["kind"]), str(r["n_params"]), str(r.get("sizes", "")), str(r["runs"]),
            _fmt(r["share_well_trained"], True), _fmt(r["share_poorly_trained"], True),
            _fmt(r["share_failed"], True), ms]) + " |")
    return "\n".join(lines) + "\n"
