"""Wigner functions against the analytic ones of known states (hbar = 2)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.fock import gates
from hybridcv.fock.wigner import ket_wigner, wigner, wigner_moments

X = np.linspace(-7, 7, 141)
P = np.linspace(-7, 7, 141)
XX, PP = np.meshgrid(X, P)


def _gauss(x0, p0, vx, vp):
    return np.exp(-(XX - x0) ** 2 / (2 * vx) - (PP - p0) ** 2 / (2 * vp)) / (2 * np.pi
                                                                         * np.sqrt(vx * vp))


def _vac(d):
    return jnp.zeros(d, jnp.complex128).at[0].set(1.0)


def test_vacuum_coherent_squeezed_fock_and_cat(x64):
    d = 60  # the truncated tails are below 1e-12 for these states
    cases = {
        "vacuum": (_vac(d), _gauss(0, 0, 1, 1)),
        "coherent": (gates.coherent_column(1.2, 0.7, d, jnp.complex128),
                     _gauss(2.4 * np.cos(0.7), 2.4 * np.sin(0.7), 1, 1)),
        "squeezed": (gates.squeezed_vacuum(0.4, 0.0, d, jnp.complex128),
                     _gauss(0, 0, np.exp(-0.8), np.exp(0.8))),
        "fock1": (jnp.zeros(d, jnp.complex128).at[1].set(1.0),
                  (XX ** 2 + PP ** 2 - 1) * np.exp(-(XX ** 2 + PP ** 2) / 2) / (2 * np.pi)),
    }
    a = 1.5
    cat = gates.coherent_column(a, 0.0, d, jnp.complex128) + gates.coherent_column(
        -a, 0.0, d, jnp.complex128)
    n2 = 1 / (2 * (1 + np.exp(-2 * a * a)))
    want_cat = n2 / (2 * np.pi) * (np.exp(-((XX - 2 * a) ** 2 + PP ** 2) / 2)
                                   + np.exp(-((XX + 2 * a) ** 2 + PP ** 2) / 2)
                                   + 2 * np.exp(-(XX ** 2 + PP ** 2) / 2) * np.cos(2 * a * PP))
    cases["cat"] = (cat * np.sqrt(n2), want_cat)
    for name, (ket, want) in cases.items():
        got = np.asarray(ket_wigner(ket, X, P))
        assert got.shape == (len(P), len(X))
        assert np.abs(got - want).max() < 1e-10, name


def test_integral_and_mean_x_match_the_fock_moments(x64):
    ket = gates.displacement(0.8, 0.3, 30, jnp.complex128) @ gates.squeezed_vacuum(
        0.3, 1.0, 30, jnp.complex128)
    w = ket_wigner(ket, X, P)
    mom = wigner_moments(w, X, P)
    from hybridcv.fock import kets

    assert abs(float(mom["norm"]) - 1.0) < 1e-6
    assert abs(float(mom["quad_x"]) - float(kets.quad_x(ket[None], 0)[0])) < 1e-6
    assert abs(float(mom["quad_p"]) - float(kets.quad_p(ket[None], 0)[0])) < 1e-6


def test_batched_density_matrices_and_mixed_state(x64):
    k0, k1 = _vac(12), gates.coherent_column(1.0, 0.0, 12, jnp.complex128)
    rho = 0.5 * (k0[:, None] * k0[None, :].conj() + k1[:, None] * k1[None, :].conj())
    both = jnp.stack([rho, k0[:, None] * k0[None, :].conj()])
    w = wigner(both, X, P)
    assert w.shape == (2, len(P), len(X))
    np.testing.assert_allclose(np.asarray(w[1]), _gauss(0, 0, 1, 1), atol=1e-12)
    half = 0.5 * (np.asarray(ket_wigner(k0, X, P)) + np.asarray(ket_wigner(k1, X, P)))
    np.testing.assert_allclose(np.asarray(w[0]), half, atol=1e-12)


def test_bad_shape_is_rejected():
    with pytest.raises(ValueError, match="single-mode density matrix"):
        wigner(jnp.ones((3, 4)), X, P)
