"""PennyLane ``CVNeuralNetLayers`` weight arrays of a hybrid network.

The CV-layer parameters of :mod:`hybridcv.models.hybrid` already carry PennyLane's names and
shapes. ``qml.CVNeuralNetLayers.shape(n_layers, n_wires)`` returns, in argument order::

    [(L, K)] * 2 + [(L, M)] * 3 + [(L, K)] * 2 + [(L, M)] * 4,   K = M (M - 1) / 2

for ``theta_1, phi_1, varphi_1, r, phi_r, theta_2, phi_2, varphi_2, a, phi_a, k``
(``pennylane/templates/layers/cv_neural_net.py``). Use them as::

    w = numpy.load("cv_layers.npz")
    qml.CVNeuralNetLayers(*[w[n] for n in PENNYLANE_ORDER], wires=range(M))

on a ``strawberryfields.fock`` device with ``cutoff_dim`` = the network's cutoff and ``hbar=2``
(the PennyLane-SF default), after the encoding ``qml.Squeezing(r, phi_r)``,
``qml.Displacement(a, phi_a)``, ``qml.Kerr(kappa)`` per wire (order SDK; DSK swaps the first
two), with readout ``qml.expval(qml.X(i))`` on every wire.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hybridcv.models.vocab import CV_NAMES, cv_shapes

#: the positional argument order of ``qml.CVNeuralNetLayers``
PENNYLANE_ORDER = CV_NAMES


def pennylane_shapes(n_layers: int, n_wires: int) -> list[tuple[int, int]]:
    """``qml.CVNeuralNetLayers.shape(n_layers, n_wires)``, in :data:`PENNYLANE_ORDER`
    (:func:`hybridcv.models.vocab.cv_shapes`, the one definition; the same list as
    :func:`hybridcv.circuits.templates.cv_neural_net_layers_shapes`)."""
    shapes = cv_shapes(n_wires, n_layers)
    return [shapes[n] for n in PENNYLANE_ORDER]


def pennylane_arrays(cv: Mapping[str, Any], n_layers: int, n_wires: int,
                     dtype=np.float32) -> dict[str, np.ndarray]:
    """The 11 weight arrays, checked against :func:`pennylane_shapes`."""
    out = {}
    for name, shape in zip(PENNYLANE_ORDER, pennylane_shapes(n_layers, n_wires), strict=True):
        a = np.asarray(cv[name], dtype=dtype)
        if a.shape != shape:
            raise ValueError(f"CV weight {name!r} has shape {a.shape}, PennyLane's "
                             f"CVNeuralNetLayers expects {shape} for {n_layers} layer(s) on "
                             f"{n_wires} wire(s)")
        out[name] = a
    return out
