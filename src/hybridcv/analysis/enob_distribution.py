"""The ENOB distribution (``hybridcv noise --distribution``): summary and figure.

Input rows are those of :func:`hybridcv.noise.distribution.near_ideal_distribution`, one per
(network, noise group, noise seed) with its near-ideal ENOB (NaN when the curve never stays
within 10 % of the noise-free accuracy on the grid).

* :func:`summarize` -- per (kind, group): networks, noise seeds, curves, how many reached the
  threshold, and over those the mean, sample SD (``ddof=1``), median, min and max of the
  near-ideal bits, beside the paper's single-network value. Curves that never reach it are
  counted, not averaged (a NaN is never a number in the table).
* :func:`plot_distribution` -- violins of the near-ideal bits, per network kind (noise on every
  weight) and per gate group of the hybrid, every curve a point, the paper's value a star.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hybridcv.analysis.style import GROUP_COLORS, kind_color, save_figure
from hybridcv.noise.select import PAPER_NEAR_IDEAL

__all__ = ["STEM", "paper_bits", "plot_distribution", "summarize"]

STEM = "fig4c_enob_distribution"
_ORDER = ("all", "displacement", "squeezing", "kerr", "interferometer", "dense")


def paper_bits(kind: str, group: str) -> float | None:
    """The paper's near-ideal ENOB of ``kind`` with noise on ``group`` (docs/method.md §8; one
    network each), or None."""
    return PAPER_NEAR_IDEAL.get(f"{kind}/{group}")


def _key(row: Mapping[str, Any]) -> tuple[int, int]:
    return (0 if row["kind"] == "hybrid" else 1, _ORDER.index(row["group"])
            if row["group"] in _ORDER else len(_ORDER))


def summarize(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One summary row per (kind, group) of the distribution rows (see the module docstring)."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["kind"], r["group"]), []).append(r)
    out = []
    for (kind, group), rs in sorted(groups.items(), key=lambda kv: _key(
            {"kind": kv[0][0], "group": kv[0][1]})):
        b = np.array([r["near_ideal_bits"] for r in rs], dtype=float)
        ok = b[np.isfinite(b)]
        out.append({
            "kind": kind, "group": group,
            "networks": len({r["run_id"] for r in rs}),
            "noise_seeds": len({r["noise_seed"] for r in rs}),
            "curves": len(rs), "reached": int(ok.size),
            "mean": float(ok.mean()) if ok.size else math.nan,
            "sd": float(ok.std(ddof=1)) if ok.size > 1 else math.nan,
            "median": float(np.median(ok)) if ok.size else math.nan,
            "min": float(ok.min()) if ok.size else math.nan,
            "max": float(ok.max()) if ok.size else math.nan,
            "paper": paper_bits(kind, group),
        })
    return out


def _violins(ax: Any, groups: list[tuple[str, np.ndarray, str]], rng: np.random.Generator
             ) -> int:
    n = 0
    for i, (_, vals, color) in enumerate(groups):
        ok = vals[np.isfinite(vals)]
        if ok.size > 1 and np.ptp(ok) > 0:
            parts = ax.violinplot([ok], positions=[i], widths=0.7, showextrema=False)
            for body in parts["bodies"]:
                body.set_facecolor(color)
                body.set_edgecolor(color)
                body.set_alpha(0.35)
            n += 1
        ax.scatter(i + rng.uniform(-0.1, 0.1, ok.size), ok, s=9, color=color, zorder=3, lw=0)
        if ok.size:
            ax.hlines(np.median(ok), i - 0.3, i + 0.3, color="k", lw=1.2, zorder=4)
    return n


def plot_distribution(rows: Sequence[Mapping[str, Any]], out_stem: str | Path,
                      formats: Sequence[str] = ("png", "svg")) -> dict[str, Any]:
    """Violins of the near-ideal ENOB: left per network kind (noise on every weight), right per
    gate group of the hybrid (when present); black bar: median; star: the paper's value; the
    count under each label says how many curves reached the threshold. Returns
    ``{"paths": [...], "violins": n}``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    if not rows:
        raise ValueError("no ENOB distribution rows to plot")
    summary = {(s["kind"], s["group"]): s for s in summarize(rows)}
    kinds = [k for k in ("hybrid", "classical") if (k, "all") in summary]
    gates = [g for g in _ORDER[1:5] if ("hybrid", g) in summary]
    panels = [("noise on every weight", [(k, "all") for k in kinds])] if kinds else []
    if gates:
        panels.append(("hybrid, noise on one gate group", [("hybrid", g) for g in gates]))
    fig = Figure(figsize=(3.0 + 1.2 * sum(len(p[1]) for p in panels), 4.0), dpi=150,
                 layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(panels), sharey=True, squeeze=False,
                        width_ratios=[max(len(p[1]), 1.5) for p in panels])[0]
    rng = np.random.default_rng(0)
    n_violins = 0
    for ax, (title, keys) in zip(axes, panels, strict=True):
        groups = []
        for kind, group in keys:
            vals = np.array([r["near_ideal_bits"] for r in rows
                             if r["kind"] == kind and r["group"] == group], float)
            color = kind_color(kind) if group == "all" else GROUP_COLORS.get(group, "#808080")
            groups.append((f"{kind}/{group}", vals, color))
        n_violins += _violins(ax, groups, rng)
        for i, (kind, group) in enumerate(keys):
            paper = paper_bits(kind, group)
            if paper is not None:
                ax.scatter([i + 0.38], [paper], marker="*", s=60, color="k", zorder=5)
        labels = []
        for kind, group in keys:
            s = summary[(kind, group)]
            name = kind if group == "all" else group
            labels.append(f"{name}\n{s['reached']} of {s['curves']} curves\n"
                          f"{s['networks']} nets x {s['noise_seeds']} seeds")
        ax.set_xticks(range(len(keys)), labels, fontsize=7)
        ax.set_xlim(-0.6, len(keys) - 0.4)
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("near-ideal ENOB (bits)")
    handles = [Line2D([], [], ls="", marker="o", color="0.4", ms=4,
                      label="one network and noise seed"),
               Line2D([], [], color="k", lw=1.2, label="median"),
               Line2D([], [], ls="", marker="*", color="k", ms=8,
                      label="paper (one network)")]
    axes[-1].legend(handles=handles, fontsize=7, loc="lower right", framealpha=0.9)
    fig.suptitle("Near-ideal ENOB over every well-trained network and several noise seeds",
                 fontsize=9)
    paths = save_figure(fig, out_stem, formats)
    return {"paths": paths, "violins": n_violins}
