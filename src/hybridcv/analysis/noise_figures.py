"""Fig. 4 of the paper: accuracy against the effective number of bits (ENOB) of the weights.

* Fig. 4a (:func:`plot_fig4a`): the hybrid network A against the classical network B, noise on
  every weight; mean +- SD over draws as a band, the near-ideal threshold (0.9 x the noise-free
  accuracy) and the ENOB where each curve reaches it, and the 9-bit state of the art
  [Zhang 2022] as a vertical line.
* Fig. 4b (:func:`plot_fig4b`): the hybrid with noise on one gate group at a time (displacement,
  squeezing, Kerr, interferometer; everything else at 32 bits).

Input curves are :class:`hybridcv.noise.RobustnessCurve` objects (anything with ``bits``,
``mean(split)``, ``sd(split)``, ``clean(split)``, ``near_ideal(split)``, ``kind``, ``group`` and
``meta``). Figures are built on a bare :class:`matplotlib.figure.Figure` with the Agg canvas (no
pyplot, no global backend change); matplotlib is imported inside the functions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hybridcv.analysis.style import GROUP_COLORS, kind_color, save_figure

#: The state-of-the-art photonic weight precision quoted by the paper [Zhang 2022].
SOTA_BITS = 9.0
FORMATS = ("png", "svg")
#: line styles of the marks every Fig. 4 panel explains in its legend
THRESHOLD_STYLE = ":"
NEAR_IDEAL_STYLE = "-."
FIG4A_STEM = "fig4a_enob"
FIG4B_STEM = "fig4b_enob_per_gate"

_KIND_NAMES = {"hybrid": "A (hybrid)", "classical": "B (classical)"}
_GROUP_NAMES = {
    "displacement": "displacement D",
    "squeezing": "squeezing S",
    "kerr": "Kerr \u03a6",
    "interferometer": "interferometers U",
    "all": "all weights",
    "dense": "dense layers",
}


def _label(curve: Any, by: str) -> tuple[str, str]:
    if by == "kind":
        color, name = kind_color(curve.kind), _KIND_NAMES.get(curve.kind,
                                                               curve.kind or "network")
        n = curve.meta.get("n_params") if isinstance(curve.meta, dict) else None
        if n:
            name = f"{name}, {n} params"
        if curve.group != "all":
            name = f"{name}, {curve.group}"
        return color, name
    return GROUP_COLORS.get(curve.group, "#808080"), _GROUP_NAMES.get(curve.group, curve.group)


def _fmt_bits(b: float) -> str:
    return "not reached" if b is None or math.isnan(b) else f"{b:.1f} bits"


def plot_enob_curves(curves: Sequence[Any], out_stem: str | Path, *, title: str,
                     label_by: str = "kind", split: str = "val", show_train: bool = False,
                     sota_bits: float | None = SOTA_BITS,
                     formats: Sequence[str] = FORMATS) -> list[Path]:
    """Accuracy (``split``) vs ENOB for each curve, mean +- SD band; returns the files written
    (``out_stem.png``, ``out_stem.svg``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not curves:
        raise ValueError("no curves to plot")
    fig = Figure(figsize=(6.4, 4.6), dpi=150)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    from matplotlib.lines import Line2D

    thresholds = {round(c.near_ideal(split).threshold, 9) for c in curves}
    shared = len(thresholds) == 1  # one network (Fig. 4b): a single threshold line
    if shared:
        ax.axhline(thresholds.pop(), color="0.4", ls=THRESHOLD_STYLE, lw=1)
    for c in curves:
        color, name = _label(c, label_by)
        mean, sd = c.mean(split), c.sd(split)
        ni = c.near_ideal(split)
        ax.plot(c.bits, mean, "-o", color=color, ms=3, lw=1.5, label=name)
        ax.fill_between(c.bits, mean - sd, mean + sd, color=color, alpha=0.2, lw=0)
        if show_train:
            ax.plot(c.bits, c.mean("train"), "--", color=color, lw=1, alpha=0.8)
        if not shared:
            ax.axhline(ni.threshold, color=color, ls=THRESHOLD_STYLE, lw=1)
        if not math.isnan(ni.bits):
            ax.axvline(ni.bits, color=color, ls=NEAR_IDEAL_STYLE, lw=1,
                       label=f"{name}: near ideal at {_fmt_bits(ni.bits)}")
        else:
            ax.plot([], [], ls="", label=f"{name}: near ideal {_fmt_bits(ni.bits)}")
    if sota_bits is not None:
        ax.axvline(sota_bits, color="k", ls="--", lw=1.2,
                   label=f"state of the art ({sota_bits:g} bits)")
    ax.plot([], [], color="0.4", ls=THRESHOLD_STYLE, lw=1,
            label="0.9 \u00d7 noise-free accuracy (near-ideal threshold)")
    ax.fill_between([], [], [], color="0.5", alpha=0.2, lw=0, label="mean \u00b1 SD over draws")
    if show_train:
        ax.add_line(Line2D([], [], color="0.4", ls="--", lw=1, label="training accuracy"))
    ax.set_xlabel("effective number of bits (ENOB)")
    what = "validation" if split == "val" else "training"
    ax.set_ylabel(f"{what} accuracy")
    lo = min(float(c.bits[0]) for c in curves)
    hi = max(float(c.bits[-1]) for c in curves)
    if sota_bits is not None:
        hi = max(hi, sota_bits)
    ax.set_xlim(lo - 0.25, hi + 0.25)
    ax.set_ylim(0.0, 1.0)
    ax.grid(alpha=0.3)
    draws = curves[0].draws if hasattr(curves[0], "draws") else None
    note = f"mean \u00b1 SD over {draws} draws"
    ax.set_title(f"{title}\n{note}", fontsize=9)
    n_entries = len(ax.get_legend_handles_labels()[1])
    ax.legend(loc="lower right", fontsize=6.5, framealpha=0.9, ncol=2 if n_entries > 8 else 1)
    fig.tight_layout()
    written = save_figure(fig, out_stem, formats)
    return written


def plot_fig4a(curves: Sequence[Any], out_dir: str | Path, **kwargs: Any) -> list[Path]:
    """Fig. 4a: accuracy vs ENOB of every weight, one curve per network kind."""
    kwargs.setdefault("title", "Fig. 4a: noise on every weight")
    kwargs.setdefault("show_train", True)
    return plot_enob_curves(curves, Path(out_dir) / FIG4A_STEM, label_by="kind", **kwargs)


def plot_fig4b(curves: Sequence[Any], out_dir: str | Path, **kwargs: Any) -> list[Path]:
    """Fig. 4b: hybrid accuracy vs ENOB of one gate group at a time (others at 32 bits)."""
    kwargs.setdefault("title", "Fig. 4b: hybrid, noise on one gate group (others 32 bits)")
    return plot_enob_curves(curves, Path(out_dir) / FIG4B_STEM, label_by="group", **kwargs)
