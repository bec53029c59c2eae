"""Pure states: measurements on batched kets ``(batch, D, ..., D)``, mode k on axis ``k + 1``.

hbar = 2: ``x = a + a^dag`` and ``p = -i (a - a^dag)``. As in Strawberry Fields and the reference
data, expectations are taken on the truncated state *without dividing by its trace*: the trace
(squared norm) is returned separately as the truncation diagnostic (docs/method.md §2.4, A17).
These are the fast readout kernels of the network (``trace``, ``quad_x_all``); the moments that
:func:`hybridcv.fock.simulate` reports for both layouts come from :mod:`hybridcv.fock.moments`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def _sum_except_batch(x: jax.Array) -> jax.Array:
    return jnp.sum(x, axis=tuple(range(1, x.ndim)))


def trace(ket: jax.Array) -> jax.Array:
    """``Tr rho = sum_n |psi_n|^2 = sum_n (Re psi_n)^2 + (Im psi_n)^2`` per batch element (the
    squared 2-norm), shape ``(batch,)``; on the real and imaginary planes, whose gradient XLA
    runs in about half the time of ``|psi|^2``'s."""
    re, im = jnp.real(ket), jnp.imag(ket)
    return _sum_except_batch(re * re + im * im)


def fock_probabilities(ket: jax.Array, mode: int) -> jax.Array:
    """Marginal photon-number distribution ``P_k(n)`` of one mode, shape ``(batch, D)``."""
    p = jnp.abs(ket) ** 2
    axes = tuple(a for a in range(1, ket.ndim) if a != mode + 1)
    return jnp.sum(p, axis=axes)


def mean_annihilation(ket: jax.Array, mode: int) -> jax.Array:
    """``<a_k> = sum_n sqrt(n) psi^*_{..n-1..} psi_{..n..}``, complex, shape ``(batch,)``."""
    ax = mode + 1
    d = ket.shape[ax]
    lo = jax.lax.slice_in_dim(ket, 0, d - 1, axis=ax)
    hi = jax.lax.slice_in_dim(ket, 1, d, axis=ax)
    shape = [1] * ket.ndim
    shape[ax] = d - 1
    w = jnp.asarray(np.sqrt(np.arange(1, d)), dtype=ket.real.dtype).reshape(shape)
    return _sum_except_batch(jnp.conj(lo) * hi * w)


def quad_x(ket: jax.Array, mode: int) -> jax.Array:
    """``<x_k> = 2 Re <a_k>`` (hbar = 2), shape ``(batch,)``."""
    return 2.0 * jnp.real(mean_annihilation(ket, mode))


def quad_p(ket: jax.Array, mode: int) -> jax.Array:
    """``<p_k> = 2 Im <a_k>`` (hbar = 2), shape ``(batch,)``."""
    return 2.0 * jnp.imag(mean_annihilation(ket, mode))


def quad_x_all(ket: jax.Array) -> jax.Array:
    """``<x_k>`` for every mode, shape ``(batch, n_modes)``: the homodyne readout of the paper.

    The same sum as :func:`quad_x`, ``2 Re sum_n sqrt(n) psi^*_{..n-1..} psi_{..n..}``, written on
    the real and imaginary planes (``Re(conj(u) v) = Re u Re v + Im u Im v``), whose gradient XLA
    runs in about half the time of the complex product's."""
    re, im = jnp.real(ket), jnp.imag(ket)
    out = []
    for k in range(ket.ndim - 1):
        ax = k + 1
        d = ket.shape[ax]
        shape = [1] * ket.ndim
        shape[ax] = d - 1
        w = jnp.asarray(2.0 * np.sqrt(np.arange(1, d)), dtype=re.dtype).reshape(shape)
        lo_re, hi_re = (jax.lax.slice_in_dim(re, a, b, axis=ax) for a, b in ((0, d - 1), (1, d)))
        lo_im, hi_im = (jax.lax.slice_in_dim(im, a, b, axis=ax) for a, b in ((0, d - 1), (1, d)))
        out.append(_sum_except_batch((lo_re * hi_re + lo_im * hi_im) * w))
    return jnp.stack(out, axis=-1)


def mean_photon(ket: jax.Array, mode: int) -> jax.Array:
    """``<n_k> = sum_n n P_k(n)``, shape ``(batch,)``."""
    p = fock_probabilities(ket, mode)
    return p @ jnp.arange(p.shape[-1], dtype=p.dtype)


def photon_variance(ket: jax.Array, mode: int) -> jax.Array:
    """``sum_n n^2 P_k(n) - <n_k>^2``, shape ``(batch,)``."""
    p = fock_probabilities(ket, mode)
    n = jnp.arange(p.shape[-1], dtype=p.dtype)
    return p @ n**2 - (p @ n) ** 2


def _second_moment_a2(ket: jax.Array, mode: int) -> jax.Array:
    """``<a_k^2> = sum_n sqrt(n (n-1)) psi^*_{n-2} psi_n``."""
    ax = mode + 1
    d = ket.shape[ax]
    if d < 3:
        return jnp.zeros(ket.shape[0], dtype=ket.dtype)
    lo = jax.lax.slice_in_dim(ket, 0, d - 2, axis=ax)
    hi = jax.lax.slice_in_dim(ket, 2, d, axis=ax)
    shape = [1] * ket.ndim
    shape[ax] = d - 2
    n = np.arange(2, d)
    w = jnp.asarray(np.sqrt(n * (n - 1)), dtype=ket.real.dtype).reshape(shape)
    return _sum_except_batch(jnp.conj(lo) * hi * w)


def quad_variances(ket: jax.Array, mode: int) -> tuple[jax.Array, jax.Array]:
    """``(Var x_k, Var p_k)`` with ``x^2``, ``p^2`` formed in a larger space, then cut.

    In that convention the diagonal of ``x^2`` and ``p^2`` is ``2n + 1`` for every ``n < D``
    (the top level keeps its ``a a^dag`` term) and the off-diagonal is ``+-(a^2 + a^dag^2)``.
    """
    probs = fock_probabilities(ket, mode)
    diag = probs @ (2.0 * jnp.arange(probs.shape[-1], dtype=probs.dtype) + 1.0)
    a2 = 2.0 * jnp.real(_second_moment_a2(ket, mode))
    x, p = quad_x(ket, mode), quad_p(ket, mode)
    return diag + a2 - x**2, diag - a2 - p**2


def ket_reduced_dm(ket: jax.Array, mode: int) -> jax.Array:
    """``rho_k = Tr_{other modes} |psi><psi|`` of one mode, ``[b, i, j] = <i|rho_k|j>``, shape
    ``(batch, D, D)``, without forming the full density matrix."""
    s = jnp.moveaxis(ket, mode + 1, -1)
    flat = s.reshape(s.shape[0], -1, s.shape[-1])
    return jnp.einsum("bki,bkj->bij", flat, jnp.conj(flat))
