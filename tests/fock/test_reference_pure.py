"""Every pure-state reference case (tests/data/sf_fock_cases.json.gz) against simulate()."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.fock import gates, simulate
from hybridcv.fock.op_list import expand, parse_ops


def _ket(outputs: dict) -> np.ndarray:
    re, im = np.array(outputs["ket_real"]), np.array(outputs["ket_imag"])
    return np.reshape(re + 1j * im, outputs["ket_shape"])


def _gates_of(case: dict) -> set[str]:
    return {op["gate"] for op in case["ops"]}


def representative(cases: list[dict]) -> list[dict]:
    """The cases complex128 checks (complex64 checks all of them): for every gate kind, the case
    with the largest state (``cutoff ** n_modes``) that uses it, and for every number of modes,
    the case with the highest cutoff; the first such case on a tie, in file order. (Every case
    is a few compiled programs of its own, so all 120 in both dtypes cost a minute of CPU.)"""
    order = {c["id"]: i for i, c in enumerate(cases)}

    def first_largest(pool, size):
        return max(pool, key=lambda c: (size(c), -order[c["id"]]))

    picked = {}
    for gate in sorted(set().union(*map(_gates_of, cases))):
        c = first_largest([c for c in cases if gate in _gates_of(c)],
                          lambda c: c["cutoff"] ** c["n_modes"])
        picked[c["id"]] = c
    for m in sorted({c["n_modes"] for c in cases}):
        c = first_largest([c for c in cases if c["n_modes"] == m], lambda c: c["cutoff"])
        picked[c["id"]] = c
    return sorted(picked.values(), key=lambda c: order[c["id"]])


def test_representative_cases_cover_every_gate_kind_and_mode_count(pure_cases):
    sub = representative(pure_cases)
    assert set().union(*map(_gates_of, sub)) == set().union(*map(_gates_of, pure_cases))
    assert {c["n_modes"] for c in sub} == {1, 2, 3, 4}
    assert max(c["cutoff"] for c in sub) == max(c["cutoff"] for c in pure_cases) == 12
    assert [c["id"] for c in sub] == ["pub-011", "pub-012", "pub-055", "pub-058", "pub-091",
                                      "pub-103", "pub-116"]


def test_representative_cases_complex128(pure_cases, x64):
    """Ket to 1e-10 and moments to 1e-9 on the representative cases; complex64 (below) checks
    every one of the 120 cases to 2e-5, and tests/fock/test_native.py a tenth of them in
    complex128 on both kernels."""
    assert len(pure_cases) == 120
    worst_ket = worst_mom = 0.0
    for case in representative(pure_cases):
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
    assert len(pure_cases) == 120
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
