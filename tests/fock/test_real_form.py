"""The real-array form of a CV layer (cv_layer_gates_real): the same circuit as the complex form
(cv_layer_gates), on both kernels, and the real builders it uses."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.fock import gates
from hybridcv.fock.circuit import (
    Gate,
    apply_gates,
    cv_layer_gates,
    cv_layer_gates_real,
    fuse_phases,
)
from hybridcv.fock.native import native_available
from hybridcv.models.hybrid import CV_NAMES, cv_shapes

KERNELS = ["xla"] + (["native"] if native_available() else [])


def _layer(rng, modes):
    shapes = cv_shapes(modes, 1)
    return {n: jnp.asarray(rng.uniform(-3, 3, shapes[n][1:]) * (0.2 if n in ("r", "a") else 1))
            for n in CV_NAMES}


def test_real_builders_equal_the_complex_gates_at_zero_phase(x64):
    th = jnp.array([0.3, 1.7, -2.2])
    c = jnp.complex128
    np.testing.assert_allclose(gates.beamsplitter_blocks_real(th, 6, c),
                               gates.beamsplitter_blocks(th, 0.0, 6, c), atol=1e-14)
    np.testing.assert_allclose(gates.displacement_real(th, 7, c), gates.displacement(th, 0.0, 7, c),
                               atol=1e-14)
    np.testing.assert_allclose(gates.squeezing_real(th / 4, 7, c),
                               gates.squeezing(th / 4, 0.0, 7, c), atol=1e-14)
    assert gates.displacement_real(th, 7, c).dtype == jnp.float64


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("modes,cutoff", [(1, 6), (2, 7), (3, 5), (4, 4)])
def test_real_form_is_the_same_layer(modes, cutoff, kernel, x64):
    rng = np.random.default_rng(modes)
    p = _layer(rng, modes)
    shape = (3,) + (cutoff,) * modes
    ket = jnp.asarray(rng.normal(size=shape) + 1j * rng.normal(size=shape))
    want = apply_gates(ket, cv_layer_gates(p, range(modes), cutoff, jnp.complex128), kernel="xla")
    real = cv_layer_gates_real(p, range(modes), cutoff, jnp.complex128)
    assert all(not jnp.iscomplexobj(g.array) for g in real)
    got = apply_gates(ket, real, kernel=kernel)
    np.testing.assert_allclose(np.asarray(got), np.asarray(want), atol=1e-12)

    def loss(p, build):
        out = apply_gates(ket, build(p, range(modes), cutoff, jnp.complex128), kernel=kernel)
        return jnp.sum(jnp.abs(out[:, 0]) ** 2)

    g_real = jax.grad(loss)(p, cv_layer_gates_real)
    g_cplx = jax.grad(loss)(p, cv_layer_gates)
    for n in CV_NAMES:
        np.testing.assert_allclose(np.asarray(g_real[n]), np.asarray(g_cplx[n]), atol=1e-10)


def test_fuse_phases_merges_runs_and_keeps_the_order_of_other_gates():
    one = jnp.ones(3)
    gl = [Gate("phase", (0,), one), Gate("phase", (1,), 2 * one), Gate("phase", (0,), 3 * one),
          Gate("rmatrix", (1,), jnp.eye(3)), Gate("phase", (1,), one), Gate("rmatrix", (0,),
                                                                            jnp.eye(3))]
    out = fuse_phases(gl)
    assert [(g.kind, g.modes) for g in out] == [("phase", (1,)), ("rmatrix", (1,)),
                                                ("phase", (0,)), ("rmatrix", (0,)),
                                                ("phase", (1,))]
    np.testing.assert_allclose(np.asarray(out[2].array), 4 * np.ones(3))
