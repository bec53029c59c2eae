"""Training-outcome statistics over a table of runs (docs/method.md §9, A12, A14).

Each network is judged by its **maximum validation accuracy over the epochs** (the statistic of the
paper's Fig. 3 violins, A14; pass ``metric="final_val_acc"`` for the final one):

* well trained:    ``acc > 0.72``            (the linear-SVM threshold, §7, A15)
* poorly trained:  ``0.30 < acc <= 0.72``
* failed:          ``acc <= 0.30``           (A12; chance is 0.25)
* diverged:        no accuracy at all: training met a non-finite loss or parameter (the record's
                   status ``diverged``, its accuracy ``null``/NaN); counted apart, never as
                   failed, and in the shares' denominator (every run counts)

Per (kind, parameter count) -- the paper's x axis, which pools a size's cutoffs -- the table gives
the number of runs, the three shares, and the mean and standard deviation of the *well-trained*
nets' accuracy with its 95 % percentile-bootstrap confidence interval
(:func:`hybridcv.analysis.significance.bootstrap_ci`). The standard deviation is the sample one
(``ddof=1``); it and the interval are NaN for fewer than two well-trained nets, and the mean is
NaN when there are none.

Comparisons (:func:`compare_matched`, :func:`kind_tests`) carry Welch's t-test on the
well-trained accuracies and Fisher's exact test on the well-trained shares
(:mod:`hybridcv.analysis.significance` states their assumptions).

Pooling: the paper's x axis is the parameter count, and its violins pool a size's cutoffs (the
120-parameter violin is coloured by cutoff). ``size_stats(table, by=POOLED)`` is that table;
``by=PER_CUTOFF`` splits each hybrid size by cutoff (a classical net has none: its cutoff cell is
empty).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hybridcv.analysis.significance import bootstrap_ci, fisher_test, welch_test
from hybridcv.data import FAILED_THRESHOLD, WELL_TRAINED_THRESHOLD

__all__ = [
    "PER_CUTOFF",
    "POOLED",
    "match_table",
    "STATS_COLUMNS",
    "classify",
    "compare_matched",
    "kind_tests",
    "outcome_summary",
    "overall_stats",
    "size_stats",
    "stats_markdown",
]

STATS_COLUMNS = (
    "kind", "n_params", "sizes", "runs", "well_trained", "poorly_trained", "failed",
    "share_well_trained", "share_poorly_trained", "share_failed", "mean_well", "sd_well",
    "ci_low_well", "ci_high_well", "diverged", "share_diverged",
)
#: group keys of the paper's pooled per-size table, and of the per-cutoff one
POOLED = ("kind", "n_params")
PER_CUTOFF = ("kind", "n_params", "cutoff")


def classify(acc: Any, well: float = WELL_TRAINED_THRESHOLD,
             failed: float = FAILED_THRESHOLD) -> np.ndarray:
    """``"well"`` / ``"poor"`` / ``"failed"`` for each accuracy, ``"diverged"`` where it is
    missing (NaN or None: a diverged run); array of str."""
    a = np.asarray([np.nan if v is None else v for v in np.ravel(acc)], dtype=float)
    return np.where(np.isnan(a), "diverged",
                    np.where(a > well, "well", np.where(a > failed, "poor", "failed")))


def outcome_summary(acc: np.ndarray, well: float = WELL_TRAINED_THRESHOLD,
                    failed: float = FAILED_THRESHOLD) -> dict[str, Any]:
    """Runs, the counts and shares of well / poorly trained / failed / diverged networks, and
    the mean, sample SD (``ddof=1``) and 95 % bootstrap interval of the mean of the well-trained
    accuracies (NaN where undefined). A missing accuracy (NaN, None) is a diverged run."""
    acc = np.asarray([np.nan if v is None else v for v in np.ravel(acc)], dtype=float)
    cls = classify(acc, well, failed)
    n = len(acc)
    good = acc[cls == "well"]
    lo, hi = bootstrap_ci(good) if len(good) > 1 else (float("nan"), float("nan"))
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
        "ci_low_well": lo,
        "ci_high_well": hi,
        "diverged": int((cls == "diverged").sum()),
        "share_diverged": float((cls == "diverged").mean()) if n else float("nan"),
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


def _tests(h: np.ndarray, c: np.ndarray, well: float) -> dict[str, Any]:
    """Welch on the well-trained accuracies and Fisher on the well-trained shares of two sets."""
    hw, cw = h[h > well], c[c > well]
    wt = welch_test(hw, cw)
    fe = fisher_test(len(hw), len(h), len(cw), len(c))
    return {"welch_t": wt.t, "welch_df": wt.df, "welch_p": wt.p,
            "fisher_odds_ratio": fe.odds_ratio, "fisher_p": fe.p}


def compare_matched(table: Any, metric: str = "max_val_acc",
                    well: float = WELL_TRAINED_THRESHOLD, per_cutoff: bool = False) -> Any:
    """Hybrid vs its parameter-matched classical net, per (modes, layers) present for both kinds
    (pooled over the hybrid's cutoffs), or per (modes, layers, cutoff) with ``per_cutoff`` (each
    cutoff's hybrids against the same classical runs).

    Columns: modes, layers, [cutoff,] hybrid_params, classical_params, hybrid_runs,
    classical_runs, hybrid_mean, classical_mean (of the well-trained nets), hybrid_share,
    classical_share (well-trained), hybrid_ahead (mean; None when either kind has no
    well-trained net), welch_t / welch_df / welch_p (Welch's t-test, hybrid minus classical, on
    the well-trained accuracies) and fisher_odds_ratio / fisher_p (Fisher's exact test on the
    well-trained shares).
    """
    import pandas as pd

    df = pd.DataFrame(table) if not isinstance(table, pd.DataFrame) else table
    rows = []
    for (m, l), g in df.groupby(["modes", "layers"], sort=True):
        h_all, c = g[g["kind"] == "hybrid"], g[g["kind"] == "classical"]
        if not len(h_all) or not len(c):
            continue
        if per_cutoff:
            parts = [(int(k), h) for k, h in h_all.groupby("cutoff", sort=True)]
        else:
            parts = [(None, h_all)]
        ca = c[metric].to_numpy(float)
        cs = outcome_summary(ca, well, FAILED_THRESHOLD)
        for cutoff, h in parts:
            ha = h[metric].to_numpy(float)
            hs = outcome_summary(ha, well, FAILED_THRESHOLD)
            row: dict[str, Any] = {"modes": int(m), "layers": int(l)}
            if per_cutoff:
                row["cutoff"] = cutoff
            row.update({
                "hybrid_params": int(h["n_params"].iloc[0]),
                "classical_params": int(c["n_params"].iloc[0]),
                "hybrid_runs": len(ha), "classical_runs": len(ca),
                "hybrid_mean": hs["mean_well"], "classical_mean": cs["mean_well"],
                "hybrid_share": hs["share_well_trained"],
                "classical_share": cs["share_well_trained"],
                "hybrid_ahead": (None if np.isnan(hs["mean_well"]) or np.isnan(cs["mean_well"])
                                 else bool(hs["mean_well"] > cs["mean_well"])),
                **_tests(ha, ca, well)})
            rows.append(row)
    return pd.DataFrame(rows)


def match_table(table: Any, hybrid_params: int = 120, cutoff: int | None = None,
                metric: str = "max_val_acc", well: float = WELL_TRAINED_THRESHOLD) -> Any:
    """The hybrid of ``hybrid_params`` parameters (at ``cutoff``, or pooled over its cutoffs)
    against every classical size: the paper's claim that the 120-parameter hybrid's well-trained
    accuracy is matched only by the 235-parameter classical net.

    One row per classical parameter count, ascending: runs, well-trained share and mean,
    ``classical_minus_hybrid`` (of the well-trained means), ``reaches`` (the classical mean at
    least the hybrid's) and Welch's t-test (classical minus hybrid) and Fisher's exact test as in
    :func:`compare_matched`. Empty when the table has no such hybrid."""
    import pandas as pd

    df = pd.DataFrame(table) if not isinstance(table, pd.DataFrame) else table
    h = df[(df["kind"] == "hybrid") & (df["n_params"] == hybrid_params)]
    if cutoff is not None:
        h = h[h["cutoff"] == cutoff]
    if not len(h):
        return pd.DataFrame()
    ha = h[metric].to_numpy(float)
    hs = outcome_summary(ha, well, FAILED_THRESHOLD)
    rows = []
    for n, c in df[df["kind"] == "classical"].groupby("n_params", sort=True):
        ca = c[metric].to_numpy(float)
        cs = outcome_summary(ca, well, FAILED_THRESHOLD)
        diff = cs["mean_well"] - hs["mean_well"]
        rows.append({"classical_params": int(n),
                     "sizes": " ".join(sorted({_size_label(int(m), int(l)) for m, l in
                                               zip(c["modes"], c["layers"], strict=True)})),
                     "classical_runs": len(ca), "classical_share": cs["share_well_trained"],
                     "classical_mean": cs["mean_well"], "hybrid_runs": len(ha),
                     "hybrid_share": hs["share_well_trained"], "hybrid_mean": hs["mean_well"],
                     "classical_minus_hybrid": diff,
                     "reaches": None if np.isnan(diff) else bool(diff >= 0),
                     **{k: v for k, v in _tests(ca, ha, well).items()}})
    return pd.DataFrame(rows)


def kind_tests(table: Any, metric: str = "max_val_acc",
               well: float = WELL_TRAINED_THRESHOLD) -> dict[str, Any]:
    """Hybrid against classical over every size (the paper's pooled claim, 95.9 % vs 76.3 %):
    runs, well-trained counts and shares, Fisher's exact test on the shares and Welch's t-test on
    the well-trained accuracies (hybrid minus classical)."""
    import pandas as pd

    df = pd.DataFrame(table) if not isinstance(table, pd.DataFrame) else table
    h = df.loc[df["kind"] == "hybrid", metric].to_numpy(float)
    c = df.loc[df["kind"] == "classical", metric].to_numpy(float)
    out: dict[str, Any] = {"hybrid_runs": len(h), "classical_runs": len(c),
                           "hybrid_well": int((h > well).sum()),
                           "classical_well": int((c > well).sum()),
                           "hybrid_share": float((h > well).mean()) if len(h) else float("nan"),
                           "classical_share": (float((c > well).mean()) if len(c)
                                               else float("nan"))}
    out.update(_tests(h, c, well))
    return out


def stats_markdown(stats: Any) -> str:
    """A GitHub-flavoured markdown table of :func:`size_stats` with the report's columns
    (:func:`hybridcv.analysis.report_tables.sizes_display`: shares in %, mean ± sd, the 95 %
    interval; blank where a value does not exist; a diverged column when any run diverged)."""
    from hybridcv.analysis.report_tables import sizes_display

    shown = sizes_display(stats)
    head = list(shown.columns)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in shown.itertuples(index=False):
        lines.append("| " + " | ".join(str(v) for v in r) + " |")
    return "\n".join(lines) + "\n"
