"""Every pure-state reference case (tests/data/sf_fock_cases.json.gz) against simulate()."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.fock import gates, simulate
from hybridcv.fock.simulate import expand, parse_ops


def _ket(outputs: dict) -> np.ndarray:
    re, im = np.array(outputs["ket_real"]), np.array(outputs["ket_imag"])
    return np.reshape(re + 1j * im, outputs["ket_shape"])


def test_all_cases_complex128(pure_cases, x64):
    assert len(pure_cases) == 120
    worst_ket = worst_mom = 0.0
    for case in pure_cases:
        res = simulate(case["ops"], case["n_modes"], case["cutoff"], dtype=jnp.complex128)
        out = case["outputs"]
        err = np.abs(res.ket - _ket(out)).max()
        assert err < 1e-10, (case["id"], err)
        pairs = [
            (res.quad_x, out["quad_x_mean"]), (res.quad_p, out["quad_p_mean"]),
            (res.mean_photon, out["mean_photon"]), (res.quad_x_var, out["quad_x_var"]),
            (res.quad_p_var, out["quad_p_var"]), (res.photon_var, out["photon_var"]),
            (np.array([res.norm]), np.array([out["norm"]])),
        ]
        mom = max(np.abs(np.asarray(a) - np.asarray(b)).max() for a, b in pairs)
        assert mom < 1e-9, (case["id"], mom)
        worst_ket, worst_mom = max(worst_ket, err), max(worst_mom, mom)
    print(f"complex128: worst ket error {worst_ket:.2e}, worst moment error {worst_mom:.2e}")


def test_all_cases_complex64(pure_cases):
    worst = 0.0
    for case in pure_cases:
        res = simulate(case["ops"], case["n_modes"], case["cutoff"])
        assert res.ket.dtype == np.complex64
        err = np.abs(res.ket - _ket(case["outputs"])).max()
        assert err < 2e-5, (case["id"], err)
        worst = max(worst, err)
    print(f"complex64: worst ket error {worst:.2e}")


_BUILDERS = {
    "Dgate": lambda p, c: gates.displacement(p[0], p[1], c, jnp.complex128),
    "Sgate": lambda p, c: gates.squeezing(p[0], p[1], c, jnp.complex128),
    "Rgate": lambda p, c: gates.rotation(p[0], c, jnp.complex128),
    "Kgate": lambda p, c: gates.kerr(p[0], c, jnp.complex128),
    "BSgate": lambda p, c: gates.beamsplitter(p[0], p[1], c, jnp.complex128),
}


def test_gate_matrices(pure_cases, x64):
    n = 0
    for case in pure_cases:
        for gm in case.get("gate_matrices") or []:
            ref = np.reshape(np.array(gm["real"]) + 1j * np.array(gm["imag"]), gm["shape"])
            got = np.asarray(_BUILDERS[gm["gate"]](gm["params"], gm["cutoff"]))
            assert got.shape == ref.shape
            err = np.abs(got - ref).max()
            assert err < 1e-12, (case["id"], gm["gate"], err)
            n += 1
    assert n >= 18


def test_block_expansion_matches_ops_expanded(pure_cases):
    """Interferometer / CVNeuralNetLayer / HybridEncoding expand exactly as the reference did."""
    checked = 0
    for case in pure_cases:
        parsed = parse_ops(case["ops"], case["n_modes"])
        ops = expand(parsed, [p for _, _, p in parsed])
        ref = case["ops_expanded"]
        assert len(ops) == len(ref), case["id"]
        for op, r in zip(ops, ref, strict=True):
            assert op.gate == r["gate"] and list(op.modes) == r["modes"], case["id"]
            np.testing.assert_allclose(np.array(op.params, float), r["params"], rtol=0, atol=0)
        checked += any(o["gate"] in ("Interferometer", "CVNeuralNetLayer", "HybridEncoding")
                       for o in case["ops"])
    assert checked >= 30


@pytest.mark.parametrize("cutoff", [1, 2, 7, 11])
def test_beamsplitter_dense_equals_expm(x64, cutoff):
    """Dense BS equals the exact operator: expm of the generator in a larger space, then cut.

    The generator conserves the total photon number N = n_j + n_k, so truncating each mode at
    ``big`` keeps every block of N <= big - 1 whole; the kept entries (n_j, n_k < cutoff) have
    N <= 2 cutoff - 2, so ``big = 2 cutoff`` makes the cut of the truncated expm exact."""
    from scipy.linalg import expm

    theta, phi, big = 0.7, 0.4, 2 * cutoff
    a = np.diag(np.sqrt(np.arange(1, big)), 1)
    aj, ak = np.kron(a, np.eye(big)), np.kron(np.eye(big), a)
    gen = theta * (np.exp(1j * phi) * aj @ ak.conj().T - np.exp(-1j * phi) * aj.conj().T @ ak)
    full = expm(gen).reshape(big, big, big, big)[:cutoff, :cutoff, :cutoff, :cutoff]
    got = np.asarray(gates.beamsplitter(theta, phi, cutoff, jnp.complex128))
    np.testing.assert_allclose(got, full, atol=1e-12)
