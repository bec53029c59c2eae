"""Input validation of ``simulate``, batched contraction against per-sample loops, and the
measurements against a plain numpy computation with explicit ``a``, ``a^dag`` matrices."""

from __future__ import annotations

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.fock import (
    apply_diagonal,
    apply_matrix,
    apply_two_mode_blocks,
    gates,
    mean_photon,
    photon_variance,
    quad_p,
    quad_variances,
    quad_x,
    simulate,
    trace,
)

D_OP = {"gate": "Dgate", "params": [0.2, 0.1], "modes": [0]}


# ---------------------------------------------------------------- simulate: argument checks


@pytest.mark.parametrize(
    "cutoff, exc, shown",
    [(0, ValueError, "0"), (-1, ValueError, "-1"), (2.5, TypeError, "2.5"),
     (True, TypeError, "True"), ("5", TypeError, "'5'"), (None, TypeError, "None")],
)
def test_bad_cutoff(cutoff, exc, shown):
    with pytest.raises(exc, match=rf"cutoff.*{re.escape(shown)}"):
        simulate([D_OP], 1, cutoff)


@pytest.mark.parametrize(
    "n_modes, exc, shown",
    [(0, ValueError, "0"), (-2, ValueError, "-2"), (1.0, TypeError, "1.0"),
     (False, TypeError, "False"), ("2", TypeError, "'2'")],
)
def test_bad_n_modes(n_modes, exc, shown):
    with pytest.raises(exc, match=rf"n_modes.*{re.escape(shown)}"):
        simulate([D_OP], n_modes, 4)


def _sim(op, n_modes=2, cutoff=4):
    return simulate([D_OP, op], n_modes, cutoff)


@pytest.mark.parametrize(
    "op, exc, pattern",
    [
        # mode index out of range, names the mode and the allowed range
        ({"gate": "Dgate", "params": [0.1, 0.0], "modes": [2]}, ValueError, r"mode 2.*0\.\.1"),
        ({"gate": "Rgate", "params": [0.1], "modes": [-1]}, ValueError, r"mode -1"),
        ({"gate": "BSgate", "params": [0.1, 0.0], "modes": [0, 5]}, ValueError, r"mode 5"),
        ({"gate": "Rgate", "params": [0.1], "modes": [1.0]}, TypeError, r"mode 1\.0"),
        ({"gate": "Rgate", "params": [0.1], "modes": 0}, TypeError, r"modes.*0"),
        # the same mode twice
        ({"gate": "BSgate", "params": [0.1, 0.0], "modes": [1, 1]}, ValueError,
         r"twice.*\[1, 1\]"),
        # wrong number of modes for the gate
        ({"gate": "BSgate", "params": [0.1, 0.0], "modes": [0]}, ValueError, r"2 mode.*\[0\]"),
        ({"gate": "Sgate", "params": [0.1, 0.0], "modes": [0, 1]}, ValueError,
         r"1 mode.*\[0, 1\]"),
        # wrong number of params
        ({"gate": "Dgate", "params": [0.1], "modes": [0]}, ValueError, r"2 value.*\[0\.1\]"),
        ({"gate": "Kgate", "params": [0.1, 0.2], "modes": [0]}, ValueError,
         r"1 value.*\[0\.1, 0\.2\]"),
        ({"gate": "Rgate", "params": 0.3, "modes": [0]}, ValueError, r"0\.3"),
        # unknown gate
        ({"gate": "Xgate", "params": [0.1], "modes": [0]}, ValueError, r"unknown gate 'Xgate'"),
        ({"gate": "dgate", "params": [0.1, 0.0], "modes": [0]}, ValueError, r"'dgate'"),
        # non-finite and non-numeric params
        ({"gate": "Dgate", "params": [float("nan"), 0.0], "modes": [0]}, ValueError,
         r"nan.*finite"),
        ({"gate": "Sgate", "params": [0.1, float("inf")], "modes": [0]}, ValueError,
         r"inf.*finite"),
        ({"gate": "Kgate", "params": [float("-inf")], "modes": [1]}, ValueError, r"-inf"),
        ({"gate": "Dgate", "params": ["abc", 0.0], "modes": [0]}, TypeError, r"'abc'"),
        ({"gate": "Dgate", "params": [0.1, 1j], "modes": [0]}, TypeError, r"1j"),
        ({"gate": "Rgate", "params": [None], "modes": [0]}, TypeError, r"None"),
        ({"gate": "Rgate", "params": [True], "modes": [0]}, TypeError, r"True"),
    ],
)
def test_bad_primitive_op(op, exc, pattern):
    with pytest.raises(exc, match=pattern):
        _sim(op)


def _interferometer(**over):
    p = {"theta": [0.1, 0.2, 0.3], "phi": [0.0, 0.1, 0.2], "varphi": [0.1, 0.2, 0.3]}
    p.update(over)
    return {"gate": "Interferometer", "params": p, "modes": [0, 1, 2]}


@pytest.mark.parametrize(
    "op, exc, pattern",
    [
        (_interferometer(theta=[0.1, 0.2]), ValueError, r"theta needs 3 value.*\[0\.1, 0\.2\]"),
        (_interferometer(varphi=[0.1, 0.2, 0.3, 0.4]), ValueError, r"varphi needs 3 value"),
        (_interferometer(phi=[[0.1, 0.2, 0.3]]), ValueError, r"phi needs 3 value"),
        (_interferometer(theta=[0.1, float("nan"), 0.3]), ValueError, r"theta value nan"),
        (_interferometer(phi=[0.1, "x", 0.3]), TypeError, r"phi value 'x'"),
        ({"gate": "Interferometer", "params": {"theta": [0.1, 0.2, 0.3], "phi": [0, 0, 0]},
          "modes": [0, 1, 2]}, ValueError, r"keys.*varphi.*got \['phi', 'theta'\]"),
        (_interferometer(extra=[1.0]), ValueError, r"'extra'"),
        ({"gate": "Interferometer", "params": [0.1, 0.2], "modes": [0, 1]}, ValueError,
         r"dict.*\[0\.1, 0\.2\]"),
        ({"gate": "HybridEncoding", "params": {"a": [0.1], "phi_a": [0.0], "r": [0.1],
          "phi_r": [0.0], "kappa": [0.1]}, "modes": [0, 1]}, ValueError, r"a needs 2 value"),
        ({"gate": "Interferometer", "params": {"theta": [], "phi": [], "varphi": []},
          "modes": []}, ValueError, r"at least one wire"),
        ({"gate": "Interferometer", "params": {"theta": [0.1], "phi": [0.0], "varphi": [0, 0]},
          "modes": [0, 0]}, ValueError, r"twice.*\[0, 0\]"),
    ],
)
def test_bad_block_op(op, exc, pattern):
    with pytest.raises(exc, match=pattern):
        _sim(op, n_modes=3)


@pytest.mark.parametrize(
    "ops, exc, pattern",
    [
        ("Dgate", TypeError, r"ops must be a list.*str"),
        ({"gate": "Dgate"}, TypeError, r"ops must be a list.*dict"),
        ([["Dgate", [0.1, 0.0], [0]]], TypeError, r"op 0 must be a dict.*'Dgate'"),
        ([D_OP, {"params": [0.1], "modes": [0]}], TypeError, r"op 1 must be a dict"),
    ],
)
def test_bad_op_list(ops, exc, pattern):
    with pytest.raises(exc, match=pattern):
        simulate(ops, 1, 4)


def test_errors_name_the_op_index():
    ops = [D_OP, D_OP, {"gate": "Rgate", "params": [0.1], "modes": [3]}]
    with pytest.raises(ValueError, match=r"^op 2 \(Rgate\): mode 3"):
        simulate(ops, 2, 4)


def test_complex128_without_x64(no_x64):
    assert not jax.config.jax_enable_x64
    with pytest.raises(ValueError, match=r"complex128.*jax_enable_x64"):
        simulate([D_OP], 1, 4, dtype=jnp.complex128)
    with pytest.raises(ValueError, match=r"jax_enable_x64"):
        simulate([D_OP], 1, 4, dtype="complex128")
    assert not jax.config.jax_enable_x64  # the library did not flip the setting itself


@pytest.mark.parametrize(
    "dtype, shown",
    [(jnp.float32, "float32"), ("float64", "float64"), (np.complex256, "complex256"),
     ("int32", "int32"), ("nonsense", "nonsense")],
)
def test_bad_dtype(dtype, shown):
    with pytest.raises(TypeError, match=rf"dtype.*{shown}"):
        simulate([D_OP], 1, 4, dtype=dtype)


def test_valid_inputs_accepted_in_many_spellings(x64):
    """numpy ints/floats and numpy arrays are fine; ints for params are fine."""
    ops = [
        {"gate": "Dgate", "params": np.array([0.3, 0.1]), "modes": [np.int64(1)]},
        {"gate": "Rgate", "params": [1], "modes": (0,)},
        {"gate": "BSgate", "params": [np.float32(0.5), 0], "modes": [1, 0]},
    ]
    res = simulate(ops, np.int32(2), np.int64(6), dtype="complex128")
    assert res.ket.shape == (6, 6) and res.ket.dtype == np.complex128
    assert res.norm == pytest.approx(1.0, abs=1e-5)


# ---------------------------------------------------------------- batched contraction


def _random_ket(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.normal(size=shape) + 1j * rng.normal(size=shape)


@pytest.mark.parametrize("axes", [(1, 2), (2, 1), (3, 1), (2, 3)])
def test_batched_blocks_equal_per_sample_loop(x64, axes):
    rng = np.random.default_rng(0)
    b, d = 3, 4
    ket = jnp.asarray(_random_ket(rng, (b, d, d, d)))
    theta, phi = jnp.asarray([0.3, -1.1, 0.0]), jnp.asarray([0.5, 2.0, -0.7])
    blocks = gates.beamsplitter_blocks(theta, phi, d, jnp.complex128)
    assert blocks.shape == (b, 2 * d - 1, d, d)
    got = np.asarray(apply_two_mode_blocks(ket, blocks, axes=axes))
    for i in range(b):
        one = gates.beamsplitter_blocks(theta[i], phi[i], d, jnp.complex128)
        ref = np.asarray(apply_two_mode_blocks(ket[i : i + 1], one, axes=axes))[0]
        np.testing.assert_allclose(got[i], ref, rtol=0, atol=1e-13)
    # and the samples really differ (different gates on different inputs)
    assert np.abs(got[0] - got[1]).max() > 0.1


@pytest.mark.parametrize("axis", [1, 2, 3])
def test_batched_matrix_equals_per_sample_loop(x64, axis):
    rng = np.random.default_rng(1)
    b, d = 3, 4
    ket = jnp.asarray(_random_ket(rng, (b, d, d, d)))
    u = jnp.asarray(_random_ket(rng, (b, d, d)))
    got = np.asarray(apply_matrix(ket, u, axis=axis))
    for i in range(b):
        ref = np.moveaxis(np.tensordot(u[i], np.asarray(ket[i]), axes=([1], [axis - 1])), 0,
                          axis - 1)
        np.testing.assert_allclose(got[i], ref, rtol=0, atol=1e-12)
        loop = np.asarray(apply_matrix(ket[i : i + 1], u[i], axis=axis))[0]
        np.testing.assert_allclose(got[i], loop, rtol=0, atol=1e-12)


@pytest.mark.parametrize("axis", [1, 2])
def test_batched_diagonal_equals_per_sample_loop(x64, axis):
    rng = np.random.default_rng(2)
    b, d = 3, 5
    ket = jnp.asarray(_random_ket(rng, (b, d, d)))
    kappa = jnp.asarray([0.1, -0.4, 1.3])
    diag = gates.kerr_diag(kappa, d, jnp.complex128)
    got = np.asarray(apply_diagonal(ket, diag, axis=axis))
    for i in range(b):
        dense = np.asarray(gates.kerr(kappa[i], d, jnp.complex128))
        ref = np.moveaxis(np.tensordot(dense, np.asarray(ket[i]), axes=([1], [axis - 1])), 0,
                          axis - 1)
        np.testing.assert_allclose(got[i], ref, rtol=0, atol=1e-13)


@pytest.mark.parametrize("theta, phi", [(0.7, 0.4), (-1.3, 2.2), (0.0, 0.9)])
def test_dense_beamsplitter_equals_blocks(x64, theta, phi):
    """``gates.beamsplitter`` (dense, [out1, out2, in1, in2]) equals the block contraction."""
    rng = np.random.default_rng(3)
    d = 5
    ket = _random_ket(rng, (2, d, d))
    dense = np.asarray(gates.beamsplitter(theta, phi, d, jnp.complex128))
    blocks = gates.beamsplitter_blocks(theta, phi, d, jnp.complex128)
    fwd = np.asarray(apply_two_mode_blocks(jnp.asarray(ket), blocks, axes=(1, 2)))
    np.testing.assert_allclose(fwd, np.einsum("mnpq,bpq->bmn", dense, ket), atol=1e-13)
    # gate's first mode on axis 2: psi'[b, n, m] = sum BS[m, n, p, q] psi[b, q, p]
    rev = np.asarray(apply_two_mode_blocks(jnp.asarray(ket), blocks, axes=(2, 1)))
    np.testing.assert_allclose(rev, np.einsum("mnpq,bqp->bnm", dense, ket), atol=1e-13)
    # B_[k,j](theta, phi) = B_[j,k](-theta, -phi)
    neg = gates.beamsplitter_blocks(-theta, -phi, d, jnp.complex128)
    np.testing.assert_allclose(
        rev, np.asarray(apply_two_mode_blocks(jnp.asarray(ket), neg, axes=(1, 2))), atol=1e-13
    )


# ---------------------------------------------------------------- measurements vs numpy


def _numpy_moments(psi: np.ndarray, d: int) -> dict[str, np.ndarray]:
    """Moments of an (unnormalised) 2-mode ket ``psi[n0, n1]`` with explicit kron operators."""
    a = np.diag(np.sqrt(np.arange(1, d)), 1)
    big = d + 5
    ab = np.diag(np.sqrt(np.arange(1, big)), 1)
    x2 = ((ab + ab.T) @ (ab + ab.T))[:d, :d]  # formed in a larger space, then cut
    p2 = (-(ab - ab.T) @ (ab - ab.T))[:d, :d]  # (-i)^2 (a - a^dag)^2
    eye = np.eye(d)
    v = psi.reshape(-1)  # C order: mode 0 most significant, matches kron(op0, op1)
    out: dict[str, list] = {k: [] for k in ("x", "p", "n", "nvar", "xvar", "pvar")}
    for k in range(2):
        def lift(op, k=k):
            return np.kron(op, eye) if k == 0 else np.kron(eye, op)

        def ev(op):
            return np.vdot(v, lift(op) @ v)

        x, p = ev(a + a.T), ev(-1j * (a - a.T))
        n, n2 = ev(a.T @ a), ev(a.T @ a @ a.T @ a)
        out["x"].append(x.real)
        out["p"].append(p.real)
        out["n"].append(n.real)
        out["nvar"].append((n2 - n**2).real)
        out["xvar"].append((ev(x2) - x**2).real)
        out["pvar"].append((ev(p2) - p**2).real)
        assert abs(x.imag) + abs(p.imag) < 1e-12  # Hermitian observables
    res = {k: np.array(v_) for k, v_ in out.items()}
    res["trace"] = np.array(np.vdot(v, v).real)
    return res


@pytest.mark.parametrize("d", [2, 3, 6])
def test_measurements_against_numpy(x64, d):
    rng = np.random.default_rng(10 + d)
    kets = _random_ket(rng, (3, d, d)) * 0.4  # unnormalised on purpose: nothing is divided
    got = {
        "x": np.stack([np.asarray(quad_x(jnp.asarray(kets), k)) for k in range(2)], -1),
        "p": np.stack([np.asarray(quad_p(jnp.asarray(kets), k)) for k in range(2)], -1),
        "n": np.stack([np.asarray(mean_photon(jnp.asarray(kets), k)) for k in range(2)], -1),
        "nvar": np.stack([np.asarray(photon_variance(jnp.asarray(kets), k)) for k in range(2)],
                         -1),
        "xvar": np.stack([np.asarray(quad_variances(jnp.asarray(kets), k)[0]) for k in range(2)],
                         -1),
        "pvar": np.stack([np.asarray(quad_variances(jnp.asarray(kets), k)[1]) for k in range(2)],
                         -1),
        "trace": np.asarray(trace(jnp.asarray(kets))),
    }
    for b in range(kets.shape[0]):
        ref = _numpy_moments(kets[b], d)
        for name, val in ref.items():
            np.testing.assert_allclose(got[name][b], val, rtol=1e-12, atol=1e-12, err_msg=name)
    assert abs(got["trace"][0] - 1.0) > 0.05  # the test state is not normalised


def test_variance_top_level_convention(x64):
    """The top Fock level keeps its a a^dag term: Var x of |D-1> is 2D - 1, not D - 1."""
    d = 4
    ket = jnp.zeros((1, d, d), dtype=jnp.complex128).at[0, d - 1, 0].set(1.0)
    vx, vp = quad_variances(ket, 0)
    assert float(vx[0]) == pytest.approx(2 * d - 1, abs=1e-12)
    assert float(vp[0]) == pytest.approx(2 * d - 1, abs=1e-12)
    vx1, _ = quad_variances(ket, 1)
    assert float(vx1[0]) == pytest.approx(1.0, abs=1e-12)  # mode 1 is in the vacuum
