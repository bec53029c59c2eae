"""One look for every figure: the colour of each network kind, of each gate group, of the
outcome bands, and the cutoff colour map.

Every figure module takes its colours from here, so the hybrid has one colour and the classical
network another in Fig. 1b, 1d, 2e, 3a-c, 4a-b, the ENOB distribution and the cutoff study alike
(issue 14 point 9). The two kind colours are the purple / orange pair of ColorBrewer's PuOr
scheme: distinct for the common colour-vision deficiencies and in greyscale.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hybridcv.io import atomic_output

__all__ = ["BAND_COLORS", "CLASS_COLORS", "CUTOFF_CMAP", "GROUP_COLORS", "KIND_COLORS",
           "KIND_LABELS", "NETWORK_MARK", "kind_color", "save_figure"]

#: the colour of each network kind, in every figure
KIND_COLORS: dict[str, str] = {"hybrid": "#7b3294", "classical": "#e08214"}
#: the paper's names for the kinds (networks A and B are one size of each)
KIND_LABELS: dict[str, str] = {"hybrid": "hybrid", "classical": "classical"}
#: noise on one gate group at a time (Fig. 4b, the ENOB distribution): none of them purple or
#: orange, so a group is never mistaken for a kind
GROUP_COLORS: dict[str, str] = {
    "all": KIND_COLORS["hybrid"],
    "displacement": "#1b9e77",
    "squeezing": "#386cb0",
    "kerr": "#c51b7d",
    "interferometer": "#66a61e",
    "dense": "#666666",
}
#: the four classes of the data set (Fig. 1c, Fig. 2a-d)
CLASS_COLORS: tuple[str, ...] = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")
#: the outcome bands of Fig. 3: failed (<= 0.30) and poorly trained (<= 0.72)
BAND_COLORS: dict[str, str] = {"failed": "#d7191c", "poor": "#fdae61"}
#: the colour map of the cutoffs (points of Fig. 3a)
CUTOFF_CMAP = "viridis"
#: the marker line of networks A and B in Fig. 3a (the paper's white line)
NETWORK_MARK: dict[str, object] = {"color": "white", "lw": 2.2, "path_color": "black"}


def kind_color(kind: str) -> str:
    """The colour of ``kind`` (grey for anything that is neither hybrid nor classical)."""
    return KIND_COLORS.get(kind, "#808080")


def save_figure(fig: Any, path_stem: str | Path, formats: Sequence[str] = ("png", "svg"),
                dpi: float | str = "figure", tight: bool = False) -> list[Path]:
    """Write ``fig`` as ``<stem>.<format>`` for each of ``formats`` (rasters at ``dpi``; ``tight``
    crops to the drawn area), creating the folder; returns the paths in ``formats`` order. The
    one place every figure of hybridcv is written."""
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        with atomic_output(path) as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, **({"bbox_inches": "tight"} if tight else {}))
        paths.append(path)
    return paths
