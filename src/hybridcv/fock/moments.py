"""Per-mode moments of a state, computed once for both layouts (ket or density matrix).

Every moment is read off the reduced state ``rho_k`` of each mode (hbar = 2, nothing divided by
the trace), so kets and density matrices share one implementation:

* ``<a> = Tr(a rho)``, ``<x> = 2 Re <a>``, ``<p> = 2 Im <a>``;
* ``<n> = sum_n n P(n)`` and ``Var n = sum_n n^2 P(n) - <n>^2`` with ``P(n) = rho[n, n]``;
* ``Var x = sum_n (2n+1) P(n) + 2 Re<a^2> - <x>^2`` and ``Var p = sum_n (2n+1) P(n) - 2 Re<a^2>
  - <p>^2``: ``x^2`` and ``p^2`` formed in a ``(D + 5)``-dimensional space and then cut, so
  their diagonal is ``2n + 1`` for every ``n < D`` (the reference convention,
  tests/data/README.md).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock.density import n_modes_of, reduced_dm
from hybridcv.fock.kets import ket_reduced_dm

MOMENTS = ("quad_x", "quad_p", "mean_photon", "quad_x_var", "quad_p_var", "photon_var")


def _lowering_weights(d: int, shift: int) -> np.ndarray:
    """``W[n, m] = sqrt(n! / (n - shift)!)`` where ``m = n - shift`` (else 0), so that
    ``sum(W * rho) = sum_n sqrt(n!/(n-shift)!) rho[n, n - shift] = Tr(a^shift rho)``."""
    w = np.zeros((d, d))
    for n in range(shift, d):
        w[n, n - shift] = np.sqrt(np.prod(np.arange(n - shift + 1, n + 1, dtype=np.float64)))
    return w


def mode_moments(rho: jax.Array) -> dict[str, jax.Array]:
    """Moments of single-mode dms ``(..., D, D)`` (module docstring): ``trace`` and
    :data:`MOMENTS`, each of shape ``(...)``. Written as weighted sums over ``rho`` (no diagonal
    gathers), which compile fast."""
    d = rho.shape[-1]
    rdt = rho.real.dtype
    eye = jnp.asarray(np.eye(d), rdt)
    probs = jnp.sum(jnp.real(rho) * eye, axis=-1)
    n = jnp.arange(d, dtype=rdt)

    def weighted(shift):
        return jnp.sum(rho * jnp.asarray(_lowering_weights(d, shift), rdt), axis=(-2, -1))

    a1 = weighted(1)
    a2 = 2.0 * jnp.real(weighted(2))
    qx, qp = 2.0 * jnp.real(a1), 2.0 * jnp.imag(a1)
    diag = jnp.sum(probs * (2.0 * n + 1.0), axis=-1)
    mean_n = jnp.sum(probs * n, axis=-1)
    return {
        "trace": jnp.sum(probs, axis=-1), "quad_x": qx, "quad_p": qp, "mean_photon": mean_n,
        "photon_var": jnp.sum(probs * n**2, axis=-1) - mean_n**2,
        "quad_x_var": diag + a2 - qx**2, "quad_p_var": diag - a2 - qp**2,
    }


def reduced_states(state: jax.Array, mixed: bool) -> jax.Array:
    """Every mode's reduced dm of a batched ket (``mixed=False``) or dm, ``(batch, M, D, D)``."""
    if mixed:
        return jnp.stack([reduced_dm(state, k) for k in range(n_modes_of(state))], axis=1)
    return jnp.stack([ket_reduced_dm(state, k) for k in range(state.ndim - 1)], axis=1)


def state_moments(state: jax.Array, mixed: bool) -> dict[str, jax.Array]:
    """:data:`MOMENTS` of every mode, ``(batch, M)`` each, of a batched ket or dm."""
    out = mode_moments(reduced_states(state, mixed))
    del out["trace"]
    return out
