"""The cutoff study (docs/method.md §6) from its records: network A at Fock cutoffs 3..11 x N
seeds.

The packaged study ``cutoff-study`` trains, for every cutoff ``D``, the 2-mode, 1-layer hybrid
network (120 parameters) over the seeds as one ensemble, with its own a_max from the
trace-threshold search (§5); its runs are ordinary records. Here, per run: the maximum validation
accuracy over epochs, the minimum state trace seen during training (truncation diagnostic),
a_max, and the largest trained CV-layer squeezing ``r_max = max |r|`` in decibels,
``10 log10(e^{2 r_max}) = 20 r_max / ln 10 ~ 8.69 r_max`` dB (the authors'
``get_squeezing_in_dB.py``). The encoding squeezing is bounded by a_max and reported through it.
:func:`study_rows` and :func:`summarize` turn records into table rows (no I/O here except the
files the writers are asked for; matplotlib is imported lazily).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_CUTOFFS = tuple(range(3, 12))
DB_PER_NEPER = 20.0 / math.log(10.0)  # 10 log10(e^{2r}) = DB_PER_NEPER * r


def squeezing_db(r: float) -> float:
    """``10 log10(e^{2|r|})`` dB."""
    return DB_PER_NEPER * abs(float(r))


def max_squeezing(record: dict[str, Any]) -> float:
    """``max |r|`` over the trained CV-layer squeezing amplitudes of a hybrid record."""
    return float(np.max(np.abs(np.asarray(record["params"]["cv"]["r"], np.float64))))


def study_rows(records: Sequence[dict]) -> list[dict]:
    """One row per run: cutoff, seed, a_max, max/final validation accuracy, minimum trace,
    trained ``max |r|`` and its squeezing in dB, wall time."""
    rows = []
    for r in records:
        rmax = max_squeezing(r)
        rows.append({
            "cutoff": int(r["spec"]["cutoff"]), "seed": int(r["seed"]), "a_max": r["a_max"],
            "a_max_db": squeezing_db(r["a_max"]),
            "max_val_acc": r["max_val_acc"], "final_val_acc": r["final_val_acc"],
            "min_trace": r["min_trace"], "max_r": rmax, "max_squeezing_db": squeezing_db(rmax),
            "epochs": r["train_config"]["epochs"], "wall_time_s": r["wall_time_s"],
            "run_id": r["run_id"],
        })
    return sorted(rows, key=lambda x: (x["cutoff"], x["seed"]))


SUMMARY_FIELDS = ("max_val_acc", "final_val_acc", "min_trace", "max_r", "max_squeezing_db")


def summarize(rows: Sequence[dict]) -> list[dict]:
    """Per cutoff: runs, a_max, and mean / sd (``ddof=1``) / min / max of each of
    :data:`SUMMARY_FIELDS`."""
    out = []
    for c in sorted({r["cutoff"] for r in rows}):
        sel = [r for r in rows if r["cutoff"] == c]
        row: dict[str, Any] = {"cutoff": c, "runs": len(sel), "a_max": sel[0]["a_max"],
                               "a_max_db": sel[0]["a_max_db"]}
        for f in SUMMARY_FIELDS:
            v = np.array([r[f] for r in sel], np.float64)
            row[f"{f}_mean"] = float(v.mean())
            row[f"{f}_sd"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
            row[f"{f}_min"], row[f"{f}_max"] = float(v.min()), float(v.max())
        out.append(row)
    return out


def format_summary(summary: Sequence[dict]) -> str:
    """Markdown table of :func:`summarize`."""
    lines = ["| cutoff | runs | a_max | max val acc | best | min trace (worst run) | max r | "
             "max squeezing (dB) |", "|" + "---|" * 8]
    for s in summary:
        lines.append(
            f"| {s['cutoff']} | {s['runs']} | {s['a_max']:.4f} | "
            f"{s['max_val_acc_mean']:.3f} ± {s['max_val_acc_sd']:.3f} | "
            f"{s['max_val_acc_max']:.3f} | {s['min_trace_min']:.4f} | "
            f"{s['max_r_mean']:.3f} ± {s['max_r_sd']:.3f} | "
            f"{s['max_squeezing_db_mean']:.2f} ± {s['max_squeezing_db_sd']:.2f} |")
    return "\n".join(lines)


def cutoff_figure(rows: Sequence[dict], path_stem: str | Path) -> list[Path]:
    """Four panels against the cutoff: maximum validation accuracy (runs and mean ± sd),
    minimum trace, a_max, and trained maximum squeezing in dB (PNG and SVG)."""
    from hybridcv.analysis.style import KIND_COLORS
    from hybridcv.analysis.training_figures import _plt, save

    plt = _plt()
    summary = summarize(rows)
    c_all = np.array([r["cutoff"] for r in rows])
    cs = np.array([s["cutoff"] for s in summary])
    color = KIND_COLORS["hybrid"]
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.4), sharex=True)
    panels = [("max_val_acc", "max validation accuracy"), ("min_trace", "minimum trace"),
              ("a_max", "a_max"), ("max_squeezing_db", "trained max squeezing (dB)")]
    rng = np.random.default_rng(0)
    for ax, (field, title) in zip(axes.flat, panels, strict=True):
        vals = np.array([r[field] for r in rows], np.float64)
        ax.scatter(c_all + rng.uniform(-0.12, 0.12, len(c_all)), vals, s=12, color=color,
                   alpha=0.5, lw=0, label="runs")
        if field == "a_max":
            ax.plot(cs, [s["a_max"] for s in summary], color=color, marker="o")
        else:
            m = np.array([s[f"{field}_mean"] for s in summary])
            sd = np.array([s[f"{field}_sd"] for s in summary])
            ax.errorbar(cs, m, yerr=sd, color=color, marker="o", capsize=3, label="mean ± sd")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].axhline(0.72, color="k", lw=0.8, ls=":", label="SVM 0.72")
    axes[0, 0].legend(fontsize=7)
    axes[0, 1].axhline(0.99, color="k", lw=0.8, ls=":")
    for ax in axes[1]:
        ax.set_xlabel("Fock cutoff D")
        ax.set_xticks(cs)
    n_seeds = max(s["runs"] for s in summary)
    epochs = rows[0]["epochs"]
    fig.suptitle(f"Cutoff study: hybrid M=2 L=1 (120 p), {n_seeds} seeds x {epochs} epochs",
                 fontsize=10)
    fig.tight_layout()
    return save(fig, path_stem)
