"""Training figures: accuracy curves (paper Fig. 2e) and output activations (Fig. 2a-d).

matplotlib is imported lazily with the Agg backend; every figure is written as PNG and SVG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

CLASS_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")
KIND_COLORS = {"hybrid": "#6a3d9a", "classical": "#e08214"}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save(fig, path_stem: str | Path) -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.svg``; returns both paths."""
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in ("png", "svg"):
        p = stem.with_suffix(f".{ext}")
        fig.savefig(p, dpi=150, bbox_inches="tight")
        out.append(p)
    _plt().close(fig)
    return out


def label(record: dict[str, Any]) -> str:
    s = record["spec"]
    if s["kind"] == "hybrid":
        return f"hybrid M={s['modes']} L={s['layers']} D={s['cutoff']} ({record['n_params']} p)"
    return f"classical M={s['modes']} L={s['layers']} ({record['n_params']} p)"


def accuracy_curves(groups: Sequence[tuple[str, Sequence[dict[str, Any]], dict[str, Any]]],
                    path_stem: str | Path) -> list[Path]:
    """Fig. 2e: per group (name, all runs, exemplary run) the exemplary run's training (solid)
    and validation (dashed) accuracy per epoch, over the ensemble's mean ± sd band."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for i, (name, runs, best) in enumerate(groups):
        color = KIND_COLORS.get(best["spec"]["kind"], f"C{i}")
        val = np.array([r["metrics"]["val_acc"] for r in runs])
        ep = np.arange(val.shape[1])
        ax.fill_between(ep, val.mean(0) - val.std(0), val.mean(0) + val.std(0), color=color,
                        alpha=0.12, lw=0)
        ax.plot(ep, best["metrics"]["train_acc"], color=color, lw=1.6,
                label=f"{name} train (seed {best['seed']})")
        ax.plot(ep, best["metrics"]["val_acc"], color=color, lw=1.6, ls="--",
                label=f"{name} validation")
    ax.axhline(0.72, color="k", lw=0.8, ls=":", label="SVM threshold 0.72")
    ax.set_xlabel("epoch")
    ax.set_ylabel("accuracy")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title("Training and validation accuracy (band: validation mean ± sd over seeds)",
                 fontsize=9)
    return save(fig, path_stem)


def activation_panels(panels: Sequence[tuple[str, np.ndarray, np.ndarray]],
                      path_stem: str | Path, ncols: int = 2) -> list[Path]:
    """Fig. 2a-d: for each panel (title, probs (N, 4), true labels (N,)) the maximum output
    activation of every validation sample, placed at its predicted class (jittered) and coloured
    by its true class."""
    plt = _plt()
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.3 * nrows), squeeze=False)
    rng = np.random.default_rng(0)
    for ax, (title, probs, y) in zip(axes.flat, panels, strict=False):
        pred = probs.argmax(1)
        jitter = rng.uniform(-0.3, 0.3, len(pred))
        colors = np.array(CLASS_COLORS)[y]
        ax.scatter(pred + 1 + jitter, probs.max(1), c=colors, s=8, alpha=0.7, lw=0)
        acc = float((pred == y).mean())
        ax.set_title(f"{title}\nvalidation accuracy {acc:.2f}", fontsize=9)
        ax.set_xticks([1, 2, 3, 4])
        ax.set_xlim(0.5, 4.5)
        ax.set_xlabel("predicted class")
        ax.set_ylabel("max output activation")
        ax.set_ylim(0, 1.02)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    handles = [plt.Line2D([], [], ls="", marker="o", color=c, label=f"true class {k + 1}")
               for k, c in enumerate(CLASS_COLORS)]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return save(fig, path_stem)
