"""Reverse-mode gradients through every gate builder agree with central finite differences.

All checks run in complex128 (``x64`` fixture). A circuit starts from ``vacuum``, runs through
``run_ops`` and ends in a weighted real loss of ``quad_x``, ``quad_p``, ``mean_photon`` and the
quadrature variances of every mode. ``jax.grad`` of that loss with respect to every gate
parameter must equal the central difference ``(L(p + h e_i) - L(p - h e_i)) / 2h`` to 1e-6
relative to the largest gradient entry (absolute floor 1e-9 for gradients that are exactly 0,
such as the phase of a displacement with r = 0).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

from hybridcv.fock import (
    Op,
    cv_layer_ops,
    hybrid_encoding_ops,
    mean_photon,
    quad_p,
    quad_variances,
    quad_x,
    run_ops,
    vacuum,
)

C128 = jnp.complex128
STEP = 1e-5
RTOL = 1e-6
FLOOR = 1e-3  # relative tolerance applies to max(|grad|_max, FLOOR): absolute floor 1e-9


@jax.jit  # compiled once per ket shape and shared by all tests; the gates stay op-by-op
def _loss_of_ket(ket: jax.Array) -> jax.Array:
    """A real scalar that depends on amplitudes and phases of every mode and batch element."""
    n_modes, batch = ket.ndim - 1, ket.shape[0]
    wb = jnp.linspace(1.0, 0.5, batch)  # distinct per-sample weights: no cancellation by symmetry
    total = jnp.zeros((), dtype=jnp.float64)
    for k in range(n_modes):
        vx, vp = quad_variances(ket, k)
        per_sample = (
            (0.7 + 0.1 * k) * quad_x(ket, k)
            - (0.4 - 0.2 * k) * quad_p(ket, k)
            + (0.3 + 0.05 * k) * mean_photon(ket, k)
            + 0.05 * vx
            - 0.03 * vp
        )
        total = total + jnp.sum(wb * per_sample)
    return total


def _circuit_loss(build: Callable[[Any], list[Op]], n_modes: int, cutoff: int, batch: int = 1):
    def loss(params):
        ket = vacuum(n_modes, cutoff, batch=batch, dtype=C128)
        return _loss_of_ket(run_ops(ket, build(params), cutoff, dtype=C128))

    return loss


def _check_grad(loss: Callable[[Any], jax.Array], params: Any, expect_nonzero: bool = True):
    """Compare ``jax.grad(loss)`` with central differences on every scalar entry of ``params``."""
    flat, unravel = ravel_pytree(params)
    assert flat.dtype == jnp.float64
    # eager on purpose: every gate builder and contraction is jitted per (cutoff, dtype) and
    # cached across tests, which is far cheaper than compiling each whole circuit here
    def f(v):
        return loss(unravel(v))

    grad = np.asarray(jax.grad(f)(flat))
    base = np.asarray(flat)
    fd = np.empty(base.size)
    for i in range(base.size):
        e = np.zeros_like(base)
        e[i] = STEP
        fd[i] = (float(f(jnp.asarray(base + e))) - float(f(jnp.asarray(base - e)))) / (2 * STEP)
    scale = max(np.abs(fd).max(), FLOOR)
    err = np.abs(grad - fd).max()
    assert err <= RTOL * scale, f"max |grad - fd| = {err:.3e}, scale {scale:.3e}\n{grad}\n{fd}"
    if expect_nonzero:
        assert np.abs(grad).max() > 1e-2, grad
    return grad, fd


def _prep(n_modes: int) -> list[Op]:
    """Fixed coherent preparation so phase gates (R, K) and S have phases to act on."""
    return [Op("Dgate", (k,), (0.35 - 0.1 * k, 0.6 + 0.9 * k)) for k in range(n_modes)]


# ---------------------------------------------------------------- single-mode primitives

SINGLE = {
    "Dgate": 2,
    "Sgate": 2,
    "Rgate": 1,
    "Kgate": 1,
}


def _single_ops(gate: str):
    def build(p):
        return _prep(1) + [Op(gate, (0,), tuple(p)), Op("Dgate", (0,), (0.2, -0.4))]

    return build


@pytest.mark.parametrize(
    "gate, params",
    [
        ("Dgate", [0.3, 0.7]),
        ("Dgate", [-0.45, 2.1]),
        ("Dgate", [0.0, 0.5]),  # r = 0: d/dphi is exactly 0, d/dr is not
        ("Sgate", [0.25, -0.8]),
        ("Sgate", [-0.3, 0.4]),
        ("Sgate", [0.0, 1.3]),
        ("Rgate", [0.9]),
        ("Rgate", [0.0]),
        ("Kgate", [0.15]),
        ("Kgate", [-0.2]),
    ],
)
def test_single_mode_gate_scalar(x64, gate, params):
    p = [jnp.asarray(v, dtype=jnp.float64) for v in params]
    grad, _ = _check_grad(_circuit_loss(_single_ops(gate), 1, 5), p)
    if gate in ("Dgate", "Sgate") and params[0] == 0.0:
        assert abs(grad[1]) < 1e-12  # the phase of a zero-amplitude gate does nothing
        assert abs(grad[0]) > 1e-2


@pytest.mark.parametrize("gate", sorted(SINGLE))
def test_single_mode_gate_batched(x64, gate):
    """Per-sample parameters of shape (B,), B = 3, on a ket of batch 3 (including r = 0, r < 0)."""
    rows = {
        "Dgate": [[0.3, 0.0, -0.4], [0.7, 1.1, -2.0]],
        "Sgate": [[0.2, 0.0, -0.35], [0.5, -1.2, 2.4]],
        "Rgate": [[0.0, 0.8, -1.7]],
        "Kgate": [[0.1, 0.0, -0.25]],
    }[gate]
    p = [jnp.asarray(r, dtype=jnp.float64) for r in rows]
    loss = _circuit_loss(_single_ops(gate), 1, 5, batch=3)
    grad, _ = _check_grad(loss, p)
    # no cross-talk: sample b's gradient equals the gradient of the unbatched circuit for b alone
    grad = grad.reshape(len(rows), 3)
    wb = np.linspace(1.0, 0.5, 3)
    for b in range(3):
        g1 = jax.grad(_circuit_loss(_single_ops(gate), 1, 5))([x[b] for x in p])
        np.testing.assert_allclose(grad[:, b], wb[b] * np.array(g1), rtol=1e-12, atol=1e-14)


# ---------------------------------------------------------------- beamsplitter


def _bs_ops(modes: tuple[int, int], n_modes: int):
    def build(p):
        return _prep(n_modes) + [Op("BSgate", modes, (p[0], p[1]))]

    return build


@pytest.mark.parametrize(
    "params",
    [[0.6, 0.3], [-0.9, 1.7], [0.0, 0.8]],  # theta = 0: d/dphi is exactly 0
)
def test_beamsplitter_scalar(x64, params):
    p = [jnp.asarray(v, dtype=jnp.float64) for v in params]
    grad, _ = _check_grad(_circuit_loss(_bs_ops((0, 1), 2), 2, 4), p)
    if params[0] == 0.0:
        assert abs(grad[1]) < 1e-12 and abs(grad[0]) > 1e-2


def test_beamsplitter_batched(x64):
    p = [jnp.asarray([0.5, 0.0, -1.1]), jnp.asarray([0.2, 0.9, -2.3])]
    _check_grad(_circuit_loss(_bs_ops((0, 1), 2), 2, 4, batch=3), p)


@pytest.mark.parametrize("modes", [(1, 0), (2, 0)])
def test_beamsplitter_mode_orders_three_modes(x64, modes):
    """BS on [1, 0] then [0, 2], and on [2, 0] then [0, 1], in a 3-mode circuit."""

    def build(p):
        return _prep(3) + [
            Op("BSgate", modes, (p[0], p[1])),
            Op("BSgate", (modes[1], 3 - modes[0] - modes[1]), (p[2], p[3])),
        ]

    p = [jnp.asarray(v, dtype=jnp.float64) for v in (0.7, -0.4, 0.3, 1.2)]
    _check_grad(_circuit_loss(build, 3, 4), p)


def test_beamsplitter_batched_on_reversed_pair(x64):
    def build(p):
        return _prep(3) + [Op("BSgate", (2, 0), (p[0], p[1]))]

    p = [jnp.asarray([0.4, -0.8, 0.0]), jnp.asarray([0.3, 0.0, -1.5])]
    _check_grad(_circuit_loss(build, 3, 4, batch=3), p)


# ---------------------------------------------------------------- blocks


def _layer_params(rng: np.random.Generator, m: int) -> dict[str, jax.Array]:
    k = m * (m - 1) // 2
    sizes = {
        "theta_1": k, "phi_1": k, "varphi_1": m, "r": m, "phi_r": m, "theta_2": k,
        "phi_2": k, "varphi_2": m, "a": m, "phi_a": m, "k": m,
    }
    scale = {"r": 0.2, "a": 0.4, "k": 0.2}
    return {n: jnp.asarray(rng.uniform(-1, 1, s) * scale.get(n, 1.5)) for n, s in sizes.items()}


@pytest.mark.parametrize("m, cutoff", [(2, 5), (3, 4)])
def test_cv_layer_all_params(x64, m, cutoff):
    wires = list(range(m))
    params = _layer_params(np.random.default_rng(7 + m), m)

    def build(p):
        # a displaced input so the first interferometer acts on a non-vacuum state
        return _prep(m) + cv_layer_ops(p, wires)

    grad, _ = _check_grad(_circuit_loss(build, m, cutoff), params)
    assert grad.size == sum(v.size for v in params.values())
    assert np.all(np.abs(grad) > 1e-6)  # every parameter of the layer matters for this loss


def _encoding_params(rng: np.random.Generator, m: int, batch: int | None = None):
    shape = (m,) if batch is None else (m, batch)
    return {
        "a": jnp.asarray(rng.uniform(-0.5, 0.5, shape)),
        "phi_a": jnp.asarray(rng.uniform(-3, 3, shape)),
        "r": jnp.asarray(rng.uniform(-0.3, 0.3, shape)),
        "phi_r": jnp.asarray(rng.uniform(-3, 3, shape)),
        "kappa": jnp.asarray(rng.uniform(-0.3, 0.3, shape)),
    }


@pytest.mark.parametrize("order", ["SDK", "DSK"])
def test_hybrid_encoding_all_params(x64, order):
    params = _encoding_params(np.random.default_rng(3), 2)

    def build(p):
        # an interferometer after the encoding makes the Kerr phases visible in <x>, <p>
        return hybrid_encoding_ops(p, [0, 1], order=order) + [Op("BSgate", (0, 1), (0.7, 0.4))]

    grad, _ = _check_grad(_circuit_loss(build, 2, 5), params)
    assert np.all(np.abs(grad) > 1e-6)


@pytest.mark.parametrize("order", ["SDK", "DSK"])
def test_hybrid_encoding_batched(x64, order):
    """Data-dependent encoding: every entry p[name][i] has shape (B,), B = 3."""
    params = _encoding_params(np.random.default_rng(5), 2, batch=3)

    def build(p):
        return hybrid_encoding_ops(p, [0, 1], order=order) + [Op("BSgate", (1, 0), (0.5, -0.3))]

    _check_grad(_circuit_loss(build, 2, 5, batch=3), params)


def test_encoding_orders_differ(x64):
    """SDK and DSK are different circuits (so the two parametrisations above test two things)."""
    params = _encoding_params(np.random.default_rng(3), 2)
    losses = [
        float(_circuit_loss(lambda p, o=o: hybrid_encoding_ops(p, [0, 1], order=o), 2, 5)(params))
        for o in ("SDK", "DSK")
    ]
    assert abs(losses[0] - losses[1]) > 1e-3
