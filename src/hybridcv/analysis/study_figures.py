"""The study figures of the paper: Fig. 1d and Fig. 3a-c, as PNG and SVG.

* Fig. 1d -- parameter count against modes for L = 1, 3, 5, both kinds (from the counting rules,
  §2.8 and §3; no training needed).
* Fig. 3a -- violins of the max validation accuracy (A14) of the 120-parameter hybrid and the
  124-parameter classical net, with the 0.72 threshold line, the poorly-trained band and the
  failed band (<= 0.30, A12), the runs as points (hybrid coloured by cutoff) and the
  well-trained mean ± sd.
* Fig. 3b -- share of poorly trained (and failed) nets per size.
* Fig. 3c -- violins of every size on a parameter-count axis, with each kind's well-trained
  mean ± sd line.

Matplotlib is imported inside the functions and used through its object API (``Figure``, saved
with the Agg and SVG backends), so no global backend is switched. Each function returns
``{"paths": [png, svg], ...counts}`` -- e.g. ``"violins"``, the number of violin bodies drawn.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from hybridcv.analysis.stats import size_stats
from hybridcv.data import FAILED_THRESHOLD, WELL_TRAINED_THRESHOLD
from hybridcv.models.counting import count_parameters

__all__ = ["COLORS", "all_figures", "fig1d", "fig3a", "fig3b", "fig3c"]

COLORS = {"hybrid": "#7b3294", "classical": "#e08214"}
CUTOFF_CMAP = "viridis"
NETWORK_A = 120  # hybrid M=2, L=1
NETWORK_B = 124  # classical M=2, L=1


def _figure(w: float, h: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), layout="constrained")


def _save(fig: Any, out_dir: str | os.PathLike, name: str) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.png", out / f"{name}.svg"]
    fig.savefig(paths[0], dpi=150)
    fig.savefig(paths[1])
    return paths


def _df(table: Any) -> Any:
    import pandas as pd

    return table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)


def _bands(ax: Any, with_poor: bool = True) -> None:
    ax.axhspan(0.0, FAILED_THRESHOLD, color="#d7191c", alpha=0.10, lw=0,
               label=f"failed (≤ {FAILED_THRESHOLD:.2f})")
    if with_poor:
        ax.axhspan(FAILED_THRESHOLD, WELL_TRAINED_THRESHOLD, color="#fdae61", alpha=0.12, lw=0,
                   label="poorly trained")
    ax.axhline(WELL_TRAINED_THRESHOLD, color="k", ls="--", lw=1,
               label=f"linear SVM ({WELL_TRAINED_THRESHOLD:.2f})")


def _style_violins(parts: dict, color: str) -> None:
    for body in parts["bodies"]:
        body.set_facecolor(color)
        body.set_edgecolor(color)
        body.set_alpha(0.35)
    for key in ("cbars", "cmins", "cmaxes", "cmedians"):
        if key in parts:
            parts[key].set_color(color)
            parts[key].set_linewidth(0.8)


def fig1d(out_dir: str | os.PathLike, modes: range = range(1, 6),
          layers: tuple[int, ...] = (1, 3, 5), name: str = "fig1d") -> dict[str, Any]:
    """Parameter count vs modes for each ``layers`` value, hybrid (solid) and classical (dashed)."""
    fig = _figure(5.0, 3.6)
    ax = fig.add_subplot()
    m = list(modes)
    n_lines = 0
    markers = dict(zip(layers, "osD^v", strict=False))
    for kind, ls in (("hybrid", "-"), ("classical", "--")):
        for layer in layers:
            p = [count_parameters(kind, k, layer) for k in m]
            ax.plot(m, p, ls=ls, marker=markers.get(layer, "o"), color=COLORS[kind],
                    label=f"{kind}, L = {layer}", alpha=0.5 + 0.5 * layer / max(layers))
            n_lines += 1
    ax.set_xlabel("modes M (classical: matched to M)")
    ax.set_ylabel("parameters")
    ax.set_xticks(m)
    ax.set_title("Fig. 1d: network size")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return {"paths": _save(fig, out_dir, name), "lines": n_lines}


def fig3a(table: Any, out_dir: str | os.PathLike, metric: str = "max_val_acc",
          sizes: tuple[int, int] = (NETWORK_A, NETWORK_B), name: str = "fig3a"
          ) -> dict[str, Any]:
    """Violins at the hybrid ``sizes[0]`` and classical ``sizes[1]`` parameter counts."""
    from matplotlib import colormaps

    df = _df(table)
    fig = _figure(4.6, 4.0)
    ax = fig.add_subplot()
    _bands(ax)
    n_violins = 0
    labels = []
    rng = np.random.default_rng(0)
    cutoffs = sorted(int(c) for c in df.loc[df["kind"] == "hybrid", "cutoff"].dropna().unique())
    cmap = colormaps[CUTOFF_CMAP]
    ccolor = {c: cmap(i / max(len(cutoffs) - 1, 1)) for i, c in enumerate(cutoffs)}
    for pos, (kind, n) in enumerate((("hybrid", sizes[0]), ("classical", sizes[1]))):
        g = df[(df["kind"] == kind) & (df["n_params"] == n)]
        labels.append(f"{kind}\n{n} params (n={len(g)})")
        if not len(g):
            continue
        acc = g[metric].to_numpy(float)
        parts = ax.violinplot([acc], positions=[pos], widths=0.7, showextrema=False)
        _style_violins(parts, COLORS[kind])
        n_violins += len(parts["bodies"])
        x = pos + rng.uniform(-0.08, 0.08, len(acc))
        if kind == "hybrid" and g["cutoff"].notna().all():
            for c in cutoffs:
                sel = (g["cutoff"] == c).to_numpy()
                if sel.any():
                    ax.scatter(x[sel], acc[sel], s=10, color=ccolor[c], zorder=3,
                               label=f"cutoff {c}")
        else:
            ax.scatter(x, acc, s=10, color=COLORS[kind], zorder=3)
        good = acc[acc > WELL_TRAINED_THRESHOLD]
        if len(good):
            sd = good.std(ddof=1) if len(good) > 1 else 0.0
            ax.errorbar([pos + 0.42], [good.mean()], yerr=[sd], fmt="o", color="k", ms=4,
                        capsize=3, zorder=4)
            ax.annotate(f"{good.mean():.2f} ± {sd:.2f}", (pos + 0.47, good.mean()),
                        fontsize=7, va="center")
    ax.set_xticks([0, 1], labels)
    ax.set_xlim(-0.6, 1.9)
    ax.set_ylim(0.0, 1.0)
    ax.set_ylabel("max validation accuracy" if metric == "max_val_acc" else metric)
    ax.set_title(f"Fig. 3a: {sizes[0]} vs {sizes[1]} parameters")
    ax.legend(fontsize=6, loc="lower right")
    return {"paths": _save(fig, out_dir, name), "violins": n_violins}


def fig3b(table: Any, out_dir: str | os.PathLike, metric: str = "max_val_acc",
          name: str = "fig3b") -> dict[str, Any]:
    """Share of poorly trained nets per size (bars, by parameter count), failed stacked on top."""
    st = size_stats(_df(table), metric).sort_values(["n_params", "kind"]).reset_index(drop=True)
    fig = _figure(max(5.0, 0.28 * len(st) + 1.5), 3.4)
    ax = fig.add_subplot()
    x = np.arange(len(st))
    colors = [COLORS.get(k, "grey") for k in st["kind"]]
    poor = 100 * st["share_poorly_trained"].to_numpy(float)
    failed = 100 * st["share_failed"].to_numpy(float)
    ax.bar(x, poor, color=colors, alpha=0.8)
    ax.bar(x, failed, bottom=poor, color=colors, alpha=0.35, hatch="///", edgecolor="k", lw=0)
    ax.set_xticks(x, [str(n) for n in st["n_params"]], rotation=90, fontsize=7)
    ax.set_xlabel("parameters")
    ax.set_ylabel("% of nets at or below 0.72")
    ax.set_title("Fig. 3b: nets at or below 0.72 per size")
    from matplotlib.patches import Patch

    handles = [Patch(color=COLORS[k], label=k) for k in COLORS]
    handles += [Patch(facecolor="grey", alpha=0.8, label="poorly trained"),
                Patch(facecolor="grey", alpha=0.35, hatch="///", label=f"failed (≤ "
                      f"{FAILED_THRESHOLD:.2f})")]
    ax.legend(handles=handles, fontsize=7)
    ax.grid(axis="y", alpha=0.3)
    return {"paths": _save(fig, out_dir, name), "bars": len(st)}


def fig3c(table: Any, out_dir: str | os.PathLike, metric: str = "max_val_acc",
          name: str = "fig3c", width: float = 12.0) -> dict[str, Any]:
    """Violins of every size at its parameter count, with each kind's well-trained mean ± sd."""
    df = _df(table)
    fig = _figure(8.0, 4.2)
    ax = fig.add_subplot()
    _bands(ax, with_poor=False)
    n_violins = 0
    for kind in ("hybrid", "classical"):
        g = df[df["kind"] == kind]
        if not len(g):
            continue
        counts = sorted(int(n) for n in g["n_params"].unique())
        data = [g.loc[g["n_params"] == n, metric].to_numpy(float) for n in counts]
        parts = ax.violinplot(data, positions=counts, widths=width, showextrema=False)
        _style_violins(parts, COLORS[kind])
        n_violins += len(parts["bodies"])
        st = size_stats(g, metric)
        st = st[st["mean_well"].notna()].sort_values("n_params")
        ax.errorbar(st["n_params"], st["mean_well"], yerr=st["sd_well"].fillna(0.0),
                    color=COLORS[kind], marker="o", ms=3, lw=1.2, capsize=2,
                    label=f"{kind}: well-trained mean ± sd")
    ax.set_xlabel("parameters")
    ax.set_ylabel("max validation accuracy" if metric == "max_val_acc" else metric)
    ax.set_ylim(0.0, 1.0)
    ax.set_title("Fig. 3c: every size")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    return {"paths": _save(fig, out_dir, name), "violins": n_violins}


def all_figures(table: Any, out_dir: str | os.PathLike, metric: str = "max_val_acc"
                ) -> dict[str, dict[str, Any]]:
    """Fig. 1d, 3a, 3b, 3c into ``out_dir``; returns each function's result by name."""
    return {"fig1d": fig1d(out_dir), "fig3a": fig3a(table, out_dir, metric),
            "fig3b": fig3b(table, out_dir, metric), "fig3c": fig3c(table, out_dir, metric)}
