"""PennyLane's ``CVNeuralNetLayers`` template on a :class:`~hybridcv.circuits.Circuit`: its weight
shapes, its initialiser and the layers themselves.

Layer ``l`` on the wires ``w_0 .. w_{M-1}`` (Killoran et al., "Continuous-variable quantum
neural networks", Phys. Rev. Research 1, 033063 (2019); PennyLane's
``pennylane/templates/layers/cv_neural_net.py``, removed with PennyLane's CV support)::

    U(theta_1[l], phi_1[l], varphi_1[l])          the first interferometer
    S(r[l, i], phi_r[l, i])        on wire w_i    squeezing
    U(theta_2[l], phi_2[l], varphi_2[l])          the second interferometer
    D(a[l, i], phi_a[l, i])        on wire w_i    displacement
    K(k[l, i])                     on wire w_i    Kerr

``U(theta, phi, varphi)`` is PennyLane's ``Interferometer`` with ``mesh="rectangular"`` and
``beamsplitter="pennylane"`` (:class:`~hybridcv.circuits.ops.PennyLaneInterferometer`): the
``K = M(M-1)/2`` beamsplitters ``BSgate(theta[n], phi[n])`` on the pairs of the rectangular mesh
(:func:`hybridcv.fock.circuit.rectangular_mesh_pairs`), then ``Rgate(varphi[i])`` on every wire.
The gates are Strawberry Fields 0.23's with hbar = 2, the conventions of PennyLane-SF's
``strawberryfields.fock`` device: ``S(z) = exp((z^* a^2 - z a^dag^2)/2)``, ``z = r e^{i phi_r}``;
``D(alpha) = exp(alpha a^dag - alpha^* a)``, ``alpha = a e^{i phi_a}``; ``K(k) = exp(i k n^2)``;
``BS(theta, phi) = exp(theta (e^{i phi} a_1 a_2^dag - e^{-i phi} a_1^dag a_2))``;
``R(varphi) = exp(i varphi n)``.

This is the layer of the paper's network, gate for gate
(:func:`hybridcv.fock.circuit.cv_layer_ops`, :meth:`hybridcv.models.hybrid.QuantumLayer.cv_layers`);
tests/circuits/test_templates.py checks the states agree. The weight names, shapes and order are
those of :mod:`hybridcv.models.vocab` (``CV_NAMES``, ``cv_shapes``), PennyLane's own.

Example (docs/migrating.md)::

    import jax
    from hybridcv.circuits import Circuit
    from hybridcv.circuits.templates import cv_neural_net_layers, init_cv_neural_net_layers

    weights = init_cv_neural_net_layers(jax.random.PRNGKey(0), n_layers=2, n_wires=2)
    prog = cv_neural_net_layers(Circuit(modes=2, cutoff=6), "w", n_layers=2)
    x0 = lambda w: prog.run({"w": w}).quad_x(0)     # qml.expval(qml.X(0)), hbar = 2
    jax.grad(x0)(weights)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.circuits.ops import (
    Dgate,
    Kgate,
    Param,
    PennyLaneInterferometer,
    Sgate,
    is_traced,
)
from hybridcv.circuits.program import Circuit
from hybridcv.fock.validate import check_positive_int
from hybridcv.models.vocab import ACTIVE_NAMES, CV_NAMES, cv_shapes

Weights = Mapping[str, Any] | Sequence[Any] | str


def cv_neural_net_layers_shapes(n_layers: int, n_wires: int) -> list[tuple[int, int]]:
    """``qml.CVNeuralNetLayers.shape(n_layers, n_wires)``: the 11 weight shapes in PennyLane's
    argument order (:data:`hybridcv.models.vocab.CV_NAMES`): ``theta_1, phi_1`` ``(L, K)``,
    ``varphi_1, r, phi_r`` ``(L, M)``, ``theta_2, phi_2`` ``(L, K)``,
    ``varphi_2, a, phi_a, k`` ``(L, M)``, with ``L = n_layers``, ``M = n_wires`` and
    ``K = M(M-1)/2`` beamsplitters per interferometer (:func:`hybridcv.models.vocab.cv_shapes`)."""
    shapes = cv_shapes(check_positive_int("n_wires", n_wires),
                       check_positive_int("n_layers", n_layers))
    return [shapes[n] for n in CV_NAMES]


def init_cv_neural_net_layers(key: jax.Array, n_layers: int, n_wires: int, *,
                              low: float = 0.0, high: float = 2.0 * math.pi,
                              mean_active: float = 0.0, std_active: float = 0.1,
                              dtype: Any = jnp.float32) -> dict[str, jax.Array]:
    """Initial weights as PennyLane's ``qml.init.cvqnn_layers_all(n_layers, n_wires)`` drew
    them (``pennylane/init.py``; the module was deprecated in PennyLane 0.19,
    PennyLaneAI/pennylane#1689, for ``CVNeuralNetLayers.shape``):

    * the angles and phases ``theta_1, phi_1, varphi_1, phi_r, theta_2, phi_2, varphi_2,
      phi_a`` uniform on ``[low, high) = [0, 2 pi)`` (``cvqnn_layers_theta_uniform`` etc.);
    * the "active" weights ``r, a, k`` (squeezing, displacement, Kerr:
      :data:`hybridcv.models.vocab.ACTIVE_NAMES`) normal with mean ``mean_active = 0`` and
      standard deviation ``std_active = 0.1`` (``cvqnn_layers_r_normal``,
      ``cvqnn_layers_a_normal``, ``cvqnn_layers_kappa_normal``).

    ``key``: a JAX PRNG key (split once per weight, so the draw is reproducible but not equal to
    NumPy's stream that PennyLane used). Returns ``{name: array}`` of the real ``dtype``, in
    PennyLane's argument order, with the shapes of :func:`cv_neural_net_layers_shapes`. (A JAX
    transformation of the dict, an optimiser's update say, returns its keys sorted: take the
    positional list as ``[weights[n] for n in CV_NAMES]``.)"""
    shapes = cv_neural_net_layers_shapes(n_layers, n_wires)
    if not high > low:
        raise ValueError(f"init_cv_neural_net_layers: need low < high, got [{low}, {high})")
    if not std_active >= 0.0:
        raise ValueError(f"init_cv_neural_net_layers: std_active must be >= 0, got {std_active}")
    dt = jnp.dtype(dtype)
    if not jnp.issubdtype(dt, jnp.floating):
        raise TypeError(f"init_cv_neural_net_layers: dtype must be a real float type, got "
                        f"{dt.name}")
    out = {}
    for name, k, shape in zip(CV_NAMES, jax.random.split(key, len(CV_NAMES)), shapes,
                              strict=True):
        if name in ACTIVE_NAMES:
            out[name] = mean_active + std_active * jax.random.normal(k, shape, dt)
        else:
            out[name] = jax.random.uniform(k, shape, dt, low, high)
    return out


def _named(weights: Weights) -> dict[str, Any]:
    """``{name: array or Param}`` for the 11 weights, from a mapping, a positional sequence in
    PennyLane's order, or a prefix string (``Param(f"{prefix}.{name}")`` each)."""
    if isinstance(weights, str):
        if not weights:
            raise ValueError("cv_neural_net_layers: a Param prefix must be a non-empty string")
        return {n: Param(f"{weights}.{n}") for n in CV_NAMES}
    if isinstance(weights, Mapping):
        missing = [n for n in CV_NAMES if n not in weights]
        extra = sorted(set(weights) - set(CV_NAMES))
        if missing or extra:
            raise ValueError(f"cv_neural_net_layers: weights need exactly the keys {CV_NAMES}; "
                             f"missing {missing}, unknown {extra}")
        return {n: weights[n] for n in CV_NAMES}
    if isinstance(weights, Sequence):
        if len(weights) != len(CV_NAMES):
            raise ValueError(f"cv_neural_net_layers: {len(weights)} weight arrays given, "
                             f"CVNeuralNetLayers takes {len(CV_NAMES)} in the order {CV_NAMES}")
        return dict(zip(CV_NAMES, weights, strict=True))
    raise TypeError(f"cv_neural_net_layers: weights must be a dict, a sequence of 11 arrays or "
                    f"a Param prefix string, got {type(weights).__name__}")


def _checked(named: dict[str, Any], n_wires: int, n_layers: int | None
             ) -> tuple[dict[str, Any], int]:
    """The weights as arrays (traced values kept) or whole-array Params, and the number of
    layers (from ``n_layers`` or the arrays), the arrays checked against PennyLane's shapes."""
    out: dict[str, Any] = {}
    for n, v in named.items():
        if isinstance(v, Param):
            if v.index:
                raise ValueError(f"cv_neural_net_layers: weight {n} must be a whole-array "
                                 f"Param, got {v}")
            out[n] = v
        else:
            out[n] = v if is_traced(v) else np.asarray(v)
            if np.ndim(out[n]) != 2:
                raise ValueError(f"cv_neural_net_layers: weight {n} must be a 2-d array "
                                 f"(layers, ...), got shape {np.shape(v)}")
    layers = {np.shape(v)[0] for v in out.values() if not isinstance(v, Param)}
    if n_layers is None:
        if not layers:
            raise ValueError("cv_neural_net_layers: with Param weights give n_layers")
        n_layers = max(layers)
    n_layers = check_positive_int("n_layers", n_layers)
    shapes = dict(zip(CV_NAMES, cv_neural_net_layers_shapes(n_layers, n_wires), strict=True))
    for n, v in out.items():
        if not isinstance(v, Param) and np.shape(v) != shapes[n]:
            raise ValueError(f"cv_neural_net_layers: weight {n} has shape {np.shape(v)}; "
                             f"CVNeuralNetLayers on {n_wires} wire(s) with {n_layers} layer(s) "
                             f"needs {shapes[n]}")
    return out, n_layers


def cv_neural_net_layers(circuit: Circuit, weights: Weights, wires: Sequence[int] | None = None,
                         *, n_layers: int | None = None) -> Circuit:
    """Append ``qml.CVNeuralNetLayers(*weights, wires=wires)`` (module docstring) to
    ``circuit``, in place; returns the circuit (calls chain, as :meth:`Circuit.append`).

    ``weights``: the 11 arrays of :func:`cv_neural_net_layers_shapes` as a dict
    ``{name: array}`` (:func:`init_cv_neural_net_layers`) or a sequence in PennyLane's order,
    fixed values (concrete or traced); any of them a :class:`~hybridcv.circuits.ops.Param`
    naming a whole array; or a prefix string ``"w"`` for ``Param("w.theta_1")`` ...
    ``Param("w.k")``, so ``circuit.run({"w": weights})`` is a differentiable function of the
    weight dict. A free array feeds its gates element by element (``Param("w.r", (l, i))``) and
    the run checks its shape. ``n_layers`` is needed when no weight is an array (else it is
    read from them, and checked). ``wires``: the modes, in PennyLane's wire order (default all
    modes of the circuit, ``0 .. M-1``).
    """
    wires = tuple(range(circuit.n_modes)) if wires is None else tuple(wires)
    if not wires:
        raise ValueError("cv_neural_net_layers: needs at least one wire")
    w, n_layers = _checked(_named(weights), len(wires), n_layers)

    def row(name: str, layer: int) -> Any:
        v = w[name]
        return Param(v.name, (layer,)) if isinstance(v, Param) else v[layer]

    def elem(name: str, layer: int, i: int) -> Any:
        v = w[name]
        return Param(v.name, (layer, i)) if isinstance(v, Param) else v[layer, i]

    for layer in range(n_layers):
        circuit.append(PennyLaneInterferometer(row("theta_1", layer), row("phi_1", layer),
                                               row("varphi_1", layer)), *wires)
        for i, m in enumerate(wires):
            circuit.append(Sgate(elem("r", layer, i), elem("phi_r", layer, i)), m)
        circuit.append(PennyLaneInterferometer(row("theta_2", layer), row("phi_2", layer),
                                               row("varphi_2", layer)), *wires)
        for i, m in enumerate(wires):
            circuit.append(Dgate(elem("a", layer, i), elem("phi_a", layer, i)), m)
        for i, m in enumerate(wires):
            circuit.append(Kgate(elem("k", layer, i)), m)
    return circuit


__all__ = ["cv_neural_net_layers", "cv_neural_net_layers_shapes", "init_cv_neural_net_layers"]
