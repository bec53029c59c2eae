"""The model's vocabulary: network kinds, the CV-layer parameter names, shapes and noise groups,
and the encoding features. Every tuple of names the package uses is defined here, once.

CV-layer weights carry PennyLane's ``CVNeuralNetLayers`` names, in its argument order, with
shape ``(L, K)`` for the four interferometer angles (``K = M(M-1)/2`` beamsplitters) and
``(L, M)`` for the rest (docs/method.md §2.3). The encoding reads five features per mode,
mode-major (docs/method.md §2.2).
"""

from __future__ import annotations

import math

#: the two network kinds of a study
KINDS = ("hybrid", "classical")

#: CV-layer weights, in ``qml.CVNeuralNetLayers`` argument order
CV_NAMES = ("theta_1", "phi_1", "varphi_1", "r", "phi_r",
            "theta_2", "phi_2", "varphi_2", "a", "phi_a", "k")
#: the beamsplitter angles, one per beamsplitter of a mesh: shape ``(L, K)``
BEAMSPLITTER_NAMES = ("theta_1", "phi_1", "theta_2", "phi_2")
#: the squeezing and displacement amplitudes (L1-regularised, a_max-initialised)
AMPLITUDE_NAMES = ("r", "a")
#: PennyLane's "active" CV-layer weights (squeezing, displacement, Kerr: the gates that change
#: the photon number), drawn near zero by ``qml.init.cvqnn_layers_all``; the rest are angles
ACTIVE_NAMES = ("r", "a", "k")

#: the CV-layer weights of each gate group of the per-gate noise analysis (docs/method.md §8)
GATE_GROUPS: dict[str, tuple[str, ...]] = {
    "displacement": ("a", "phi_a"),
    "squeezing": ("r", "phi_r"),
    "kerr": ("k",),
    "interferometer": ("theta_1", "theta_2", "phi_1", "phi_2", "varphi_1", "varphi_2"),
}
#: every noise group: ``all`` first, the gate groups, then the dense layers
GROUPS: tuple[str, ...] = ("all", *GATE_GROUPS, "dense")
#: the leaves of a dense layer
DENSE_LEAVES = ("kernel", "bias")

#: per-mode encoding features, in the order :func:`hybridcv.models.hybrid.encode` returns them:
#: squeezing amplitude and phase, displacement amplitude and phase, Kerr strength
FEATURES = ("r_s", "phi_s", "a_d", "phi_d", "kappa")
#: the same features under their reference-format names (``HybridEncoding`` and exports)
ENC_KEYS = ("r", "phi_r", "a", "phi_a", "kappa")
#: how each feature is scaled after the sigmoid: by a_max (amplitudes) or by 2 pi (phases)
FEATURE_SCALES = ("amp", "phase", "amp", "phase", "phase")
N_FEATURES = len(FEATURES)

TWO_PI = 2.0 * math.pi


def cv_shapes(modes: int, layers: int) -> dict[str, tuple[int, int]]:
    """PennyLane ``CVNeuralNetLayers`` weight shapes: ``(L, K)`` for the beamsplitter angles,
    ``K = M(M-1)/2``, and ``(L, M)`` for everything else."""
    k = modes * (modes - 1) // 2
    return {n: (layers, k if n in BEAMSPLITTER_NAMES else modes) for n in CV_NAMES}
