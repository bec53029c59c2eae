"""The gate-progression figure: Wigner functions of every mode after each stage of the quantum
layer (:mod:`hybridcv.analysis.phase_space`), one row per mode, one column per stage."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybridcv.analysis.phase_space import Stage
from hybridcv.analysis.training_figures import _plt, save


def gate_progression_figure(stages: list[Stage], axis: np.ndarray, path_stem: str | Path,
                            title: str = "") -> list[Path]:
    """Write ``<stem>.png`` and ``.svg``: ``W(x, p)`` of each mode (rows) after each stage
    (columns) on one symmetric colour scale (red positive, blue negative: negativity marks a
    non-classical state), with a cross at the Fock-basis ``(<x>, <p>)``."""
    plt = _plt()
    modes = stages[0].rhos.shape[0]
    n = len(stages)
    fig, axes = plt.subplots(modes, n, figsize=(1.9 * n + 1.2, 1.9 * modes + 0.8),
                             squeeze=False, sharex=True, sharey=True)
    vmax = max(float(np.abs(st.wigner).max()) for st in stages)
    mesh = None
    for j, st in enumerate(stages):
        for k in range(modes):
            ax = axes[k, j]
            mesh = ax.pcolormesh(axis, axis, st.wigner[k], cmap="RdBu_r", vmin=-vmax, vmax=vmax,
                                 shading="auto", rasterized=True)
            ax.plot(st.quad_x[k], st.quad_p[k], "k+", ms=6)
            ax.set_aspect("equal")
            if k == 0:
                ax.set_title(st.label, fontsize=8)
            if j == 0:
                ax.set_ylabel(f"mode {k}\np")
            if k == modes - 1:
                ax.set_xlabel("x")
    cbar = fig.colorbar(mesh, ax=axes, shrink=0.8, pad=0.01)
    cbar.set_label("W(x, p)")
    handle = axes[0, 0].plot([], [], "k+", ms=6, label="(<x>, <p>) from the Fock basis")[0]
    fig.legend(handles=[handle], loc="lower left", fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path_stem)
