"""Mixed states: the batched density-matrix layout, trace, purity and reduced states (pure JAX).

Layout. A density matrix of ``M`` modes is stored as ``(batch, D, ..., D, D, ..., D)``: the
``M`` ket axes (mode k on axis ``k + 1``, as for kets) followed by the ``M`` bra axes (mode k on
axis ``M + k + 1``), so ``rho[b, n0, n1, .., n0', n1', ..] = <n0 n1 ..| rho_b |n0' n1' ..>``.
A gate ``U`` acts as ``U rho U^dag``: the ket kernels apply ``U`` on the ket axis and ``U^*`` on
the bra axis (:func:`hybridcv.fock.apply.apply_to_dm`, or the ``"dm"`` layout of
:func:`hybridcv.fock.circuit.apply_gates`), so no ``D^M x D^M`` matrix is ever formed.
:func:`to_interleaved` converts to the reference order ``dm[n0, n0', n1, n1', ...]``
(tests/data/README.md).
"""

from __future__ import annotations

import string

import jax
import jax.numpy as jnp


def n_modes_of(dm: jax.Array) -> int:
    """Number of modes of a batched dm ``(batch, D^M ket axes, D^M bra axes)``."""
    if dm.ndim % 2 != 1 or dm.ndim < 3:
        raise ValueError(f"a batched density matrix has 2M + 1 axes, got shape {dm.shape}")
    return (dm.ndim - 1) // 2


@jax.jit
def ket_to_dm(ket: jax.Array) -> jax.Array:
    """``|psi><psi|``: ``(batch, D, .., D)`` -> ``(batch, ket axes.., bra axes..)``."""
    m = ket.ndim - 1
    b = ket.shape[0]
    return (ket.reshape(ket.shape + (1,) * m)
            * jnp.conj(ket).reshape((b,) + (1,) * m + ket.shape[1:]))


def product_dm(mode_dms: list[jax.Array]) -> jax.Array:
    """Tensor product of single-mode dms ``(batch, D, D)`` into the batched M-mode layout."""
    letters = string.ascii_letters
    m = len(mode_dms)
    ins = [f"z{letters[i]}{letters[m + i]}" for i in range(m)]
    out = "z" + letters[:m] + letters[m:2 * m]
    return jnp.einsum(",".join(ins) + "->" + out, *mode_dms)


@jax.jit
def to_interleaved(dm: jax.Array) -> jax.Array:
    """Internal ``(batch, n0, n1, .., n0', n1', ..)`` -> reference ``(batch, n0, n0', n1, n1',
    ..)``."""
    m = n_modes_of(dm)
    perm = [0] + [a for k in range(m) for a in (k + 1, m + k + 1)]
    return jnp.transpose(dm, perm)


def dm_matrix(dm: jax.Array) -> jax.Array:
    """``(batch, D^M, D^M)`` matrix, mode 0 most significant on both sides."""
    b, d = dm.shape[0], dm.shape[1]
    size = d ** n_modes_of(dm)
    return dm.reshape(b, size, size)


def trace(dm: jax.Array) -> jax.Array:
    """``Tr rho`` per batch element, real, shape ``(batch,)``."""
    return jnp.real(jnp.trace(dm_matrix(dm), axis1=1, axis2=2))


def purity(dm: jax.Array) -> jax.Array:
    """``Tr rho^2 = sum_ij rho_ij rho_ji`` (not normalised), shape ``(batch,)``."""
    mat = dm_matrix(dm)
    return jnp.real(jnp.sum(mat * jnp.swapaxes(mat, 1, 2), axis=(1, 2)))


def reduced_dm(dm: jax.Array, mode: int) -> jax.Array:
    """``rho_k = Tr_{other modes} rho``, ``[b, i, j] = <i|rho_k|j>``, shape ``(batch, D, D)``."""
    m = n_modes_of(dm)
    letters = string.ascii_letters
    ket = list(letters[:m])
    bra = list(letters[:m])
    ket[mode], bra[mode] = "Y", "Z"
    return jnp.einsum("X" + "".join(ket) + "".join(bra) + "->XYZ", dm)
