"""``simulate_jax``: the differentiable entry point of the circuit simulator (issue 14, point 3:
``jax.grad`` through ``hybridcv.fock.simulate`` fails, its results are NumPy)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.fock import HBAR, native_available, simulate, simulate_jax, x64_for

R, PHI, CUTOFF = 0.5, 0.3, 12
KERNELS = ["xla"] + (["native"] if native_available() else [])


def _coherent(r, phi) -> list[dict]:
    return [{"gate": "Dgate", "params": [r, phi], "modes": [0]}]


def _circuit(r) -> list[dict]:
    """Two modes: displacement, squeezing, a beamsplitter, a rotation, Kerr, then loss."""
    return [
        {"gate": "Dgate", "params": [r, 0.4], "modes": [0]},
        {"gate": "Sgate", "params": [0.2, 0.1], "modes": [1]},
        {"gate": "BSgate", "params": [0.7, 0.2], "modes": [0, 1]},
        {"gate": "Rgate", "params": [0.3], "modes": [1]},
        {"gate": "Kgate", "params": [0.05], "modes": [0]},
    ]


@pytest.mark.parametrize("kernel", KERNELS)
def test_grad_of_x_is_the_analytic_derivative(kernel) -> None:
    """Coherent state D(r, phi)|0>: <x> = sqrt(2 hbar) r cos(phi), so d<x>/dr = sqrt(2 hbar)
    cos(phi) = 1.9107 and d<x>/dphi = -sqrt(2 hbar) r sin(phi) = -0.2955 (hbar = 2)."""
    def x_of(r, phi):
        return simulate_jax(_coherent(r, phi), 1, CUTOFF, kernel=kernel).quad_x[0]

    dr, dphi = jax.grad(x_of, argnums=(0, 1))(R, PHI)
    assert HBAR == 2.0
    np.testing.assert_allclose(float(dr), np.sqrt(2 * HBAR) * np.cos(PHI), rtol=1e-5)
    np.testing.assert_allclose(float(dphi), -np.sqrt(2 * HBAR) * R * np.sin(PHI), rtol=1e-4)
    eps = 1e-3
    fd = (float(x_of(R + eps, PHI)) - float(x_of(R - eps, PHI))) / (2 * eps)
    np.testing.assert_allclose(float(dr), fd, rtol=1e-3)


@pytest.mark.parametrize("kernel", KERNELS)
def test_grad_matches_finite_difference_in_a_two_mode_circuit(kernel) -> None:
    """d<x_1>/dr through a beamsplitter, squeezing and Kerr, against a central difference of
    the NumPy simulate (x64, so the difference is accurate)."""
    with x64_for("complex128"):
        def x1(r):
            return simulate_jax(_circuit(r), 2, 12, jnp.complex128, kernel).quad_x[1]

        g = float(jax.grad(x1)(0.6))
        eps = 1e-5
        fd = (simulate(_circuit(0.6 + eps), 2, 12, jnp.complex128, kernel).quad_x[1]
              - simulate(_circuit(0.6 - eps), 2, 12, jnp.complex128, kernel).quad_x[1]) / (2 * eps)
    assert abs(g) > 0.1  # the beamsplitter moves a visible share of <x> into mode 1
    np.testing.assert_allclose(g, fd, rtol=1e-7)


def test_outputs_equal_simulate() -> None:
    """Same circuit, same numbers: every field of simulate_jax equals simulate's, pure and
    mixed (a LossChannel turns the state into a density matrix)."""
    for ops in (_circuit(0.6), _circuit(0.6) + [
            {"gate": "LossChannel", "params": [0.8], "modes": [0]}]):
        ref, got = simulate(ops, 2, 8), simulate_jax(ops, 2, 8)
        assert isinstance(got.quad_x, jax.Array)
        for name in ("quad_x", "quad_p", "mean_photon", "quad_x_var", "quad_p_var",
                     "photon_var", "norm"):
            np.testing.assert_allclose(np.asarray(getattr(got, name)), getattr(ref, name),
                                       rtol=1e-5, atol=1e-6, err_msg=name)
        if ref.is_mixed:
            assert got.ket is None and got.dm.shape == (8, 8, 8, 8)
            np.testing.assert_allclose(np.asarray(got.dm), ref.dm, atol=1e-6)
            np.testing.assert_allclose(float(got.purity), ref.purity, rtol=1e-5)
        else:
            assert got.dm is None and got.purity is None and got.ket.shape == (8, 8)
            np.testing.assert_allclose(np.asarray(got.ket), ref.ket, atol=1e-6)


def test_grad_through_loss_and_jit() -> None:
    """After a loss of transmissivity T a coherent state keeps <n> = T r^2: d<n>/dT = r^2 =
    0.25; under jit the whole result comes back as a pytree of JAX arrays."""
    @jax.jit
    def run(t):
        return simulate_jax(_coherent(R, PHI) + [
            {"gate": "LossChannel", "params": [t], "modes": [0]}], 1, CUTOFF)

    out = run(0.7)
    np.testing.assert_allclose(float(out.mean_photon[0]), 0.7 * R**2, rtol=1e-5)
    g = jax.grad(lambda t: run(t).mean_photon[0])(0.7)
    np.testing.assert_allclose(float(g), R**2, rtol=1e-5)


def test_vmap_over_a_parameter() -> None:
    rs = jnp.asarray([0.1, 0.3, 0.5])
    xs = jax.vmap(lambda r: simulate_jax(_coherent(r, PHI), 1, CUTOFF).quad_x[0])(rs)
    np.testing.assert_allclose(np.asarray(xs), 2 * np.asarray(rs) * np.cos(PHI), rtol=1e-5)


def test_block_op_with_array_parameters() -> None:
    """A CVNeuralNetLayer whose parameter lists are JAX arrays: the gradient w.r.t. the
    displacement a equals the finite difference."""
    def layer(a0):
        a = jnp.stack([a0, jnp.asarray(0.2)])
        p = {"theta_1": [0.3], "phi_1": [0.1], "varphi_1": [0.2, 0.4], "r": [0.1, 0.05],
             "phi_r": [0.0, 0.3], "theta_2": [0.5], "phi_2": [0.2], "varphi_2": [0.1, 0.0],
             "a": a, "phi_a": [0.2, 0.1], "k": [0.02, 0.01]}
        return simulate_jax([{"gate": "CVNeuralNetLayer", "params": p, "modes": [0, 1]}],
                            2, 10).quad_x[0]

    g = float(jax.grad(layer)(0.3))
    fd = (float(layer(0.3 + 1e-2)) - float(layer(0.3 - 1e-2))) / 2e-2
    np.testing.assert_allclose(g, fd, rtol=2e-3)
    assert abs(g) > 0.5


def test_simulate_is_the_numpy_one() -> None:
    """The documented difference: simulate (NumPy out) cannot be differentiated."""
    with pytest.raises(jax.errors.TracerArrayConversionError):
        jax.grad(lambda r: simulate(_coherent(r, PHI), 1, 8).quad_x[0])(R)


def test_bad_input_is_named() -> None:
    with pytest.raises(ValueError, match="unknown gate 'Xgate'"):
        simulate_jax([{"gate": "Xgate", "params": [1.0], "modes": [0]}], 1, 5)
    with pytest.raises(ValueError, match=r"op 0 \(Dgate\): params needs 2 value\(s\)"):
        jax.grad(lambda r: simulate_jax([{"gate": "Dgate", "params": [r], "modes": [0]}], 1,
                                        5).quad_x[0])(0.1)
    with pytest.raises(TypeError, match="not a real scalar"):
        jax.grad(lambda r: simulate_jax(_coherent(r * jnp.ones(2), 0.0), 1, 5).quad_x[0])(0.1)
    with pytest.raises(ValueError, match="not finite"):
        simulate_jax(_coherent(float("nan"), 0.0), 1, 5)
    with pytest.raises(ValueError, match=r"op 0 \(Dgate\): value 1e\+39 overflows float32"):
        simulate_jax(_coherent(1e39, 0.0), 1, 5)
    with pytest.raises(ValueError, match=r"transmissivity T=1.5 outside \[0, 1\]"):
        simulate_jax([{"gate": "LossChannel", "params": [1.5], "modes": [0]}], 1, 5)
