"""The fused, batched CV layer equals the plain op-by-op expansion."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from hybridcv.fock.circuit import Op, apply_cv_layer, cv_layer_ops, run_ops, vacuum

NAMES = ["theta_1", "phi_1", "varphi_1", "r", "phi_r", "theta_2", "phi_2", "varphi_2", "a",
         "phi_a", "k"]


@pytest.mark.parametrize("modes", [1, 2, 3, 4])
def test_fused_layer_equals_expansion(x64, modes):
    rng = np.random.default_rng(modes)
    k = modes * (modes - 1) // 2
    p = {n: jnp.asarray(rng.uniform(-1, 1, k if n in ("theta_1", "phi_1", "theta_2", "phi_2")
                                    else modes)) for n in NAMES}
    d = 5
    ket = vacuum(modes, d, 2, jnp.complex128)
    prep = [Op("Dgate", (w,), (jnp.asarray([0.3, -0.2]), jnp.asarray([0.1, 0.4])))
            for w in range(modes)]
    ket = run_ops(ket, prep, d, jnp.complex128)
    got = apply_cv_layer(ket, p, range(modes), d, jnp.complex128)
    want = run_ops(ket, cv_layer_ops(p, range(modes)), d, jnp.complex128)
    np.testing.assert_allclose(np.asarray(got), np.asarray(want), atol=1e-14)
