"""Training figures: accuracy curves (paper Fig. 2e) and output activations (Fig. 2a-d).

matplotlib is imported lazily with the Agg backend; every figure is written as PNG and SVG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hybridcv.analysis.style import CLASS_COLORS, KIND_COLORS, save_figure


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save(fig, path_stem: str | Path) -> list[Path]:
    """Write ``<stem>.png`` (150 dpi) and ``<stem>.svg``, cropped; close the figure; returns
    both paths."""
    out = save_figure(fig, path_stem, dpi=150, tight=True)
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


def inset_class(probs: np.ndarray) -> int:
    """The predicted class (0-based) of the sample with the largest maximum activation: the
    class the paper's Fig. 2a inset zooms into (its class 3)."""
    return int(probs.argmax(1)[probs.max(1).argmax()])


def _activation_inset(ax, probs: np.ndarray, y: np.ndarray, cls: int) -> dict[str, Any]:
    """Inset of Fig. 2a: the maximum activations of the samples predicted as ``cls``, sorted,
    coloured by their true class, with the peak named."""
    sel = probs.argmax(1) == cls
    act = probs.max(1)[sel]
    order = np.argsort(act)
    ins = ax.inset_axes((0.56, 0.5, 0.41, 0.36))
    ins.scatter(np.arange(act.size), act[order], c=np.array(CLASS_COLORS)[y[sel][order]], s=4,
                lw=0)
    peak = float(act.max()) if act.size else float("nan")
    ins.set_title(f"predicted class {cls + 1}: {act.size} samples, peak {peak:.2f}", fontsize=6,
                  pad=2)
    ins.set_xlabel("sample (sorted)", fontsize=6, labelpad=1)
    ins.set_ylabel("max activation", fontsize=6, labelpad=1)
    ins.tick_params(labelsize=5)
    return {"class": cls + 1, "samples": int(act.size), "peak": peak}


def activation_panels(panels: Sequence[tuple[str, np.ndarray, np.ndarray]],
                      path_stem: str | Path, ncols: int = 2, insets: Sequence[int] = (0,),
                      inset_classes: dict[int, int] | None = None) -> list[Path]:
    """Fig. 2a-d: for each panel (title, probs (N, 4), true labels (N,)) the maximum output
    activation of every validation sample, placed at its predicted class (jittered) and coloured
    by its true class. The panels numbered in ``insets`` (default the first: Fig. 2a, the
    untrained network A) get the paper's inset, the samples predicted as one class
    (``inset_classes[i]``, 0-based; default :func:`inset_class`)."""
    plt = _plt()
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.3 * nrows), squeeze=False)
    rng = np.random.default_rng(0)
    for i, (ax, (title, probs, y)) in enumerate(zip(axes.flat, panels, strict=False)):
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
        if i in insets:
            cls = (inset_classes or {}).get(i, inset_class(probs))
            _activation_inset(ax, probs, np.asarray(y), cls)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    handles = [plt.Line2D([], [], ls="", marker="o", color=c, label=f"true class {k + 1}")
               for k, c in enumerate(CLASS_COLORS)]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return save(fig, path_stem)
