"""PennyLane's ``CVNeuralNetLayers`` template (:mod:`hybridcv.circuits.templates`): its shapes
are PennyLane's, its initialiser draws PennyLane's distributions, it builds the same state as the
paper's CV layers, and ``jax.grad`` through it agrees with finite differences."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.circuits import (
    Circuit,
    Param,
    cv_neural_net_layers,
    cv_neural_net_layers_shapes,
    init_cv_neural_net_layers,
)
from hybridcv.circuits.blackbird import to_blackbird
from hybridcv.export.pennylane import pennylane_shapes
from hybridcv.fock import x64_for
from hybridcv.fock.circuit import cv_layer_ops, run_ops, vacuum
from hybridcv.models.hybrid import QuantumLayer
from hybridcv.models.vocab import CV_NAMES

# PennyLane's documented weight shapes, ``qml.CVNeuralNetLayers.shape(n_layers, n_wires)``
# (pennylane/templates/layers/cv_neural_net.py, ``shape``; the template's docstring: "theta_1
# (tensor_like): shape (L, K) ... phi_1 (L, K), varphi_1 (L, M), r (L, M), phi_r (L, M),
# theta_2 (L, K), phi_2 (L, K), varphi_2 (L, M), a (L, M), phi_a (L, M), k (L, M)", with
# K = M(M-1)/2), written out for M = 1, 2, 3 wires.
PENNYLANE_REFERENCE = {
    (1, 1): [(1, 0), (1, 0), (1, 1), (1, 1), (1, 1), (1, 0), (1, 0), (1, 1), (1, 1), (1, 1),
             (1, 1)],
    (2, 1): [(2, 0), (2, 0), (2, 1), (2, 1), (2, 1), (2, 0), (2, 0), (2, 1), (2, 1), (2, 1),
             (2, 1)],
    (1, 2): [(1, 1), (1, 1), (1, 2), (1, 2), (1, 2), (1, 1), (1, 1), (1, 2), (1, 2), (1, 2),
             (1, 2)],
    (3, 2): [(3, 1), (3, 1), (3, 2), (3, 2), (3, 2), (3, 1), (3, 1), (3, 2), (3, 2), (3, 2),
             (3, 2)],
    (2, 3): [(2, 3), (2, 3), (2, 3), (2, 3), (2, 3), (2, 3), (2, 3), (2, 3), (2, 3), (2, 3),
             (2, 3)],
    (4, 3): [(4, 3), (4, 3), (4, 3), (4, 3), (4, 3), (4, 3), (4, 3), (4, 3), (4, 3), (4, 3),
             (4, 3)],
}


@pytest.mark.parametrize(("n_layers", "n_wires"), sorted(PENNYLANE_REFERENCE))
def test_shapes_are_pennylanes(n_layers: int, n_wires: int) -> None:
    shapes = cv_neural_net_layers_shapes(n_layers, n_wires)
    assert shapes == PENNYLANE_REFERENCE[(n_layers, n_wires)]
    assert shapes == pennylane_shapes(n_layers, n_wires)  # the export's arrays: one definition
    w = init_cv_neural_net_layers(jax.random.PRNGKey(1), n_layers, n_wires)
    assert list(w) == list(CV_NAMES) and [v.shape for v in w.values()] == shapes


def test_shapes_refuse_nonsense() -> None:
    for bad in ((0, 2), (2, 0), (1.5, 2)):
        with pytest.raises((TypeError, ValueError)):
            cv_neural_net_layers_shapes(*bad)


def test_init_draws_pennylanes_distributions() -> None:
    """qml.init.cvqnn_layers_all: angles U[0, 2 pi), r, a, k ~ N(0, 0.1). At a fixed key the
    draw is deterministic; every bound is >= 5 standard errors wide (so another key would pass
    too), and each fails for a plausible wrong distribution (noted per check)."""
    w = init_cv_neural_net_layers(jax.random.PRNGKey(0), n_layers=400, n_wires=3)
    active = np.concatenate([np.asarray(w[n]).ravel() for n in ("r", "a", "k")])
    angles = np.concatenate([np.asarray(w[n]).ravel() for n in CV_NAMES
                             if n not in ("r", "a", "k")])
    assert all(w[n].dtype == jnp.float32 for n in CV_NAMES)
    n_act, n_ang = active.size, angles.size  # 3600 and 9600 draws
    # angles: inside [0, 2 pi), filling it (fails for [0, pi) or [-pi, pi))
    assert angles.min() >= 0.0 and angles.max() < 2 * math.pi
    assert angles.min() < 0.01 and angles.max() > 2 * math.pi - 0.01
    sd_uniform = 2 * math.pi / math.sqrt(12)
    assert abs(angles.mean() - math.pi) < 5 * sd_uniform / math.sqrt(n_ang)
    assert abs(angles.std() - sd_uniform) < 0.05 * sd_uniform  # SE of the sd is 0.7 %
    # a flat histogram: each of 8 bins holds 1/8 (SE 0.34 %; a normal would fail)
    counts = np.histogram(angles, bins=8, range=(0.0, 2 * math.pi))[0] / n_ang
    assert np.all(np.abs(counts - 1 / 8) < 5 * math.sqrt(1 / 8 * 7 / 8 / n_ang))
    # active weights: mean 0 (fails for U[0, 0.1]), sd 0.1 (fails for N(0, 1) or sd 0.05)
    assert abs(active.mean()) < 5 * 0.1 / math.sqrt(n_act)
    assert abs(active.std() - 0.1) < 5 * 0.1 / math.sqrt(2 * n_act)
    # normal, not uniform: 68.3 % within one sd (U[-0.17, 0.17] with sd 0.1 gives 57.7 %)
    inside = np.mean(np.abs(active) < 0.1)
    assert abs(inside - 0.6827) < 5 * math.sqrt(0.6827 * 0.3173 / n_act)


def test_init_options_and_reproducibility() -> None:
    key = jax.random.PRNGKey(3)
    a = init_cv_neural_net_layers(key, 2, 2)
    b = init_cv_neural_net_layers(key, 2, 2)
    assert all(np.array_equal(a[n], b[n]) for n in CV_NAMES)
    c = init_cv_neural_net_layers(key, 50, 2, low=-1.0, high=1.0, mean_active=2.0,
                                  std_active=0.0)
    assert np.all(np.asarray(c["k"]) == 2.0) and np.all(np.abs(np.asarray(c["phi_a"])) <= 1.0)
    with pytest.raises(ValueError, match="low < high"):
        init_cv_neural_net_layers(key, 1, 2, low=1.0, high=1.0)
    with pytest.raises(TypeError, match="real float"):
        init_cv_neural_net_layers(key, 1, 2, dtype=jnp.complex64)


def _random_weights(seed: int, n_layers: int, n_wires: int) -> dict[str, np.ndarray]:
    """Angles U[0, 2 pi), active weights N(0, 0.25): larger than PennyLane's init, so the state
    is far from the vacuum."""
    rng = np.random.default_rng(seed)
    shapes = cv_neural_net_layers_shapes(n_layers, n_wires)
    return {n: (rng.normal(0.0, 0.25, s) if n in ("r", "a", "k")
                else rng.uniform(0.0, 2 * math.pi, s)).astype(np.float32)
            for n, s in zip(CV_NAMES, shapes, strict=True)}


@pytest.mark.parametrize(("n_wires", "n_layers"), [(2, 1), (2, 2), (3, 1), (3, 2)])
def test_same_state_as_the_papers_layers(n_wires: int, n_layers: int) -> None:
    cutoff = 5 if n_wires == 3 else 6
    w = _random_weights(10 * n_wires + n_layers, n_layers, n_wires)
    free = cv_neural_net_layers(Circuit(n_wires, cutoff), "w", n_layers=n_layers)
    got = np.asarray(free.run({"w": w}).state)
    # the paper's network: QuantumLayer.cv_layers on the vacuum (fused gates, one sequence)
    layer = QuantumLayer(modes=n_wires, layers=n_layers, cutoff=cutoff, dtype="complex64")
    paper = np.asarray(layer.cv_layers({n: jnp.asarray(v) for n, v in w.items()},
                                       vacuum(n_wires, cutoff)))[0]
    # and the reference op list of hybridcv.fock.circuit, layer by layer
    ops = [op for lyr in range(n_layers)
           for op in cv_layer_ops({n: w[n][lyr] for n in CV_NAMES}, range(n_wires))]
    ref = np.asarray(run_ops(vacuum(n_wires, cutoff), ops, cutoff))[0]
    assert got.shape == (cutoff,) * n_wires and got.dtype == np.complex64
    assert 1e-3 < 1.0 - np.sum(np.abs(got[(0,) * n_wires]) ** 2)  # far from the vacuum
    np.testing.assert_allclose(got, paper, atol=1e-5)
    np.testing.assert_allclose(got, ref, atol=1e-5)
    # fixed weights (dict or PennyLane's positional list) build the same circuit's state
    fixed = cv_neural_net_layers(Circuit(n_wires, cutoff), [w[n] for n in CV_NAMES])
    np.testing.assert_allclose(np.asarray(fixed.run().state), got, atol=1e-6)
    assert len(fixed) == len(free) == n_layers * (2 + 3 * n_wires)


def test_one_wire_and_chosen_wires() -> None:
    w = _random_weights(0, 2, 1)  # theta, phi of shape (2, 0): no beamsplitter
    one = cv_neural_net_layers(Circuit(1, 6), "w", n_layers=2)
    ops = [op for lyr in range(2) for op in cv_layer_ops({n: w[n][lyr] for n in CV_NAMES}, [0])]
    np.testing.assert_allclose(np.asarray(one.run({"w": w}).state),
                               np.asarray(run_ops(vacuum(1, 6), ops, 6))[0], atol=1e-5)
    # on wires (2, 0) of a three-mode circuit, in that order, mode 1 untouched
    w2 = _random_weights(1, 1, 2)
    prog = cv_neural_net_layers(Circuit(3, 4), w2, wires=(2, 0))
    ops = [op for op in cv_layer_ops({n: w2[n][0] for n in CV_NAMES}, (2, 0))]
    np.testing.assert_allclose(np.asarray(prog.run().state),
                               np.asarray(run_ops(vacuum(3, 4), ops, 4))[0], atol=1e-5)
    assert float(prog.run().mean_photon(1)) == 0.0


def test_grad_matches_central_difference() -> None:
    """d<x_0>/dw by jax.grad through circuit.run and by a central difference, in complex128."""
    w = {n: v.astype(np.float64) for n, v in _random_weights(7, 2, 2).items()}
    with x64_for("complex128"):
        prog = cv_neural_net_layers(Circuit(2, 8, dtype=jnp.complex128), "w", n_layers=2)

        def x0(weights):
            return prog.run({"w": weights}).quad_x(0)

        grad = jax.jit(jax.grad(x0))({n: jnp.asarray(v) for n, v in w.items()})
        for name, idx in (("r", (0, 1)), ("theta_2", (1, 0)), ("k", (0, 0))):
            h = 1e-5
            up = {**w, name: w[name].copy()}
            dn = {**w, name: w[name].copy()}
            up[name][idx] += h
            dn[name][idx] -= h
            fd = (float(x0(up)) - float(x0(dn))) / (2 * h)
            assert abs(float(grad[name][idx]) - fd) < 1e-7 * max(1.0, abs(fd)), (name, fd)
            assert abs(fd) > 1e-3  # the weight matters


def test_wrong_weights_are_refused() -> None:
    w = _random_weights(2, 1, 2)
    c = Circuit(2, 4)
    with pytest.raises(ValueError, match=r"weight r has shape \(1, 3\)"):
        cv_neural_net_layers(c, {**w, "r": np.zeros((1, 3))})
    with pytest.raises(ValueError, match="missing"):
        cv_neural_net_layers(c, {n: w[n] for n in CV_NAMES[:-1]})
    with pytest.raises(ValueError, match="11 in the order"):
        cv_neural_net_layers(c, [w[n] for n in CV_NAMES[:5]])
    with pytest.raises(ValueError, match="give n_layers"):
        cv_neural_net_layers(c, "w")
    with pytest.raises(ValueError, match=r"2 layer\(s\) needs \(2, 1\)"):
        cv_neural_net_layers(c, w, n_layers=2)
    with pytest.raises(TypeError, match="weights must be"):
        cv_neural_net_layers(c, 3.0)
    assert len(c) == 0  # nothing was appended by a refused call
    free = cv_neural_net_layers(Circuit(2, 4), "w", n_layers=1)
    with pytest.raises(ValueError, match=r"params\['w.r'\] has shape \(2, 2\)"):
        free.run({"w": {**w, "r": np.zeros((2, 2))}})  # a layer more than the circuit has
    with pytest.raises(ValueError, match=r"has shape \(1, 1\)"):
        free.run({"w": {**w, "a": np.zeros((1, 1))}})  # a wire short
    with pytest.raises(ValueError, match="theta needs 1 angle"):
        free.run({"w": {**w, "theta_1": np.zeros((1, 2))}})  # a beamsplitter too many
    with pytest.raises(ValueError, match="no Blackbird form"):
        to_blackbird(free)
    assert "BSgate" in to_blackbird(cv_neural_net_layers(Circuit(2, 4), w))


def test_indexed_param() -> None:
    p = Param("w.r", (1, 0))
    assert str(p) == "w.r[1, 0]" and p != Param("w.r") and p.index == (1, 0)
    with pytest.raises(TypeError, match="index"):
        Param("w.r", (-1,))
    with pytest.raises(TypeError, match="index"):
        Param("w.r", [0])
