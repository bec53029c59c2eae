"""The paper's Fig. 1a-c, drawn from the model specs and the data set: the hybrid circuit (1a),
its parameter-matched classical network (1b) and two features of the validation set (1c).

Any size can be drawn: the circuit has a wire per qumode and a block per gate of the encoding
and of every CV layer (docs/method.md §2), the classical network a column per layer with the
widths of :func:`hybridcv.models.counting.classical_widths` (at most 12 neurons drawn per
column, the rest elided). matplotlib is imported lazily; figures are PNG and SVG.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hybridcv.analysis.style import CLASS_COLORS, KIND_COLORS
from hybridcv.analysis.training_figures import _plt, save
from hybridcv.models.spec import ClassicalSpec, HybridSpec

#: the paper's Fig. 1c shows "Feature 1 and Feature 6"; read as 1-based feature numbers
FIG1C_FEATURES = (1, 6)

_GATE_COLORS = {"enc": "#c6dbef", "U": "#fdd0a2", "S": "#c7e9c0", "D": "#dadaeb",
                "K": "#fcbba1", "dense": "#e0e0e0", "x": "#ffffff"}


def _box(ax, x: float, y0: float, y1: float, text: str, color: str, width: float = 0.7) -> None:
    import matplotlib.patches as mpatches

    ax.add_patch(mpatches.FancyBboxPatch((x - width / 2, y0 - 0.3), width, y1 - y0 + 0.6,
                                         boxstyle="round,pad=0.02", fc=color, ec="0.25", lw=0.8))
    ax.text(x, (y0 + y1) / 2, text, ha="center", va="center", fontsize=8)


def fig1a(spec: HybridSpec, path_stem: str | Path) -> dict[str, Any]:
    """Fig. 1a: the hybrid network as a circuit. Classical input layer (n_in -> 5M, sigmoid
    scaling), per qumode the encoding gates in the spec's order, then each CV layer U1, S, U2, D,
    K (PennyLane order), homodyne x-detection per mode, and the classical output layer
    (M -> n_out, softmax). Returns the paths and the number of gate blocks drawn."""
    plt = _plt()
    m = spec.modes
    enc = {"SDK": ("S", "D", "K"), "DSK": ("D", "S", "K")}[spec.encoding_order]
    cols: list[tuple[str, str, bool]] = [("dense", f"Dense\n{spec.n_in}→{5 * m}\nσ·scale", True)]
    cols += [("enc", g, False) for g in enc]
    for layer in range(spec.layers):
        cols += [("U", f"U₁\n({layer + 1})", True), ("S", "S", False), ("U", f"U₂\n({layer + 1})",
                                                                         True),
                 ("D", "D", False), ("K", "Φ", False)]
    cols += [("x", "x̂", False), ("dense", f"Dense\n{m}→{spec.n_out}\nsoftmax", True)]
    width = 0.95 * len(cols) + 1.5
    fig, ax = plt.subplots(figsize=(min(width, 22), 0.7 * m + 1.6))
    ys = np.arange(m)[::-1].astype(float)
    x0, x1 = 0.0, float(len(cols) - 1)
    for y in ys:
        ax.plot([x0 + 0.4, x1 - 0.4], [y, y], color="0.2", lw=1, zorder=0)
        ax.text(x0 - 0.5, y, f"qumode {m - 1 - int(y)}", fontsize=7, color="0.3", ha="right",
                va="center")
    for i, (kind, text, span) in enumerate(cols):
        if span:
            _box(ax, float(i), ys.min(), ys.max(), text, _GATE_COLORS[kind], 0.8)
        else:
            for y in ys:
                _box(ax, float(i), y, y, text, _GATE_COLORS[kind], 0.55)
    ax.set_xlim(-1.5, len(cols) - 0.4)
    ax.set_ylim(ys.min() - 0.8, ys.max() + 0.9)
    ax.axis("off")
    ax.set_title(f"Fig. 1a: hybrid network, M = {m} qumodes, L = {spec.layers} CV layer(s), "
                 f"cutoff {spec.cutoff}, {spec.n_params} parameters", fontsize=9)
    n_blocks = sum(1 if span else m for _, _, span in cols)
    return {"paths": save(fig, path_stem), "blocks": n_blocks}


def fig1b(spec: ClassicalSpec, path_stem: str | Path, max_drawn: int = 12) -> dict[str, Any]:
    """Fig. 1b: the classical network as neurons and connections, a column per layer with the
    spec's widths (input, hidden layers, output); columns wider than ``max_drawn`` are elided.
    Returns the paths and the number of neurons drawn."""
    plt = _plt()
    widths = spec.widths
    fig, ax = plt.subplots(figsize=(1.6 * len(widths) + 1, 4.2))
    pos: list[np.ndarray] = []
    for w in widths:
        n = min(w, max_drawn)
        pos.append(np.linspace(-(n - 1) / 2, (n - 1) / 2, n) if n > 1 else np.zeros(1))
    for j in range(len(widths) - 1):
        for ya in pos[j]:
            for yb in pos[j + 1]:
                ax.plot([j, j + 1], [ya, yb], color="0.75", lw=0.4, zorder=0)
    for j, w in enumerate(widths):
        color = KIND_COLORS["classical"] if 0 < j < len(widths) - 1 else "0.85"
        ax.scatter(np.full(len(pos[j]), j), pos[j], s=120, color=color, ec="0.2", zorder=2)
        if w > max_drawn:
            ax.text(j, 0, "⋮", ha="center", va="center", fontsize=14, zorder=3)
        name = "input" if j == 0 else "output" if j == len(widths) - 1 else f"hidden {j}"
        act = ("" if j == 0 else " softmax" if j == len(widths) - 1
               else (" relu" if spec.input_activation == "relu" or j > 1 else " linear"))
        ax.text(j, min(p.min() for p in pos) - 0.8, f"{name}\n{w}{act}", ha="center",
                va="top", fontsize=8)
    ax.axis("off")
    ax.set_title(f"Fig. 1b: classical network matched to M = {spec.modes}, L = {spec.layers}: "
                 f"{'-'.join(map(str, widths))}, {spec.n_params} parameters", fontsize=9)
    return {"paths": save(fig, path_stem), "neurons": sum(len(p) for p in pos)}


def fig1c(x: np.ndarray, y: np.ndarray, path_stem: str | Path,
          features: tuple[int, int] = FIG1C_FEATURES) -> dict[str, Any]:
    """Fig. 1c: two features (1-based numbers) of a data set, a panel per class: every sample in
    grey, the class's samples in its colour, the region they span (convex hull) shaded."""
    from scipy.spatial import ConvexHull

    plt = _plt()
    i, j = features[0] - 1, features[1] - 1
    if not (0 <= i < x.shape[1] and 0 <= j < x.shape[1]):
        raise ValueError(f"features must be in 1..{x.shape[1]}, got {features}")
    classes = sorted(np.unique(y).tolist())
    fig, axes = plt.subplots(1, len(classes), figsize=(2.8 * len(classes), 3.0),
                             sharex=True, sharey=True)
    areas = {}
    for ax, c in zip(np.atleast_1d(axes), classes, strict=True):
        pts = x[y == c][:, [i, j]]
        ax.scatter(x[:, i], x[:, j], s=4, color="0.8")
        color = CLASS_COLORS[int(c) % len(CLASS_COLORS)]
        if len(pts) >= 3:
            hull = ConvexHull(pts)
            ax.fill(pts[hull.vertices, 0], pts[hull.vertices, 1], color=color, alpha=0.2)
            areas[int(c)] = float(hull.volume)
        ax.scatter(pts[:, 0], pts[:, 1], s=6, color=color, label=f"class {c}")
        ax.set_title(f"class {c} ({len(pts)} samples)", fontsize=9)
        ax.set_xlabel(f"feature {features[0]}")
    np.atleast_1d(axes)[0].set_ylabel(f"feature {features[1]}")
    fig.suptitle(f"Fig. 1c: features {features[0]} and {features[1]} (1-based) of the validation "
                 "set; shaded: the region each class spans", fontsize=9)
    return {"paths": save(fig, path_stem), "hull_areas": areas}
