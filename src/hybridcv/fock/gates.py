"""Gate matrices in the truncated Fock basis (pure JAX, no classes, no I/O).

Every function returns the block of *exact matrix elements* ``<m|U|n>`` (all indices below the
static ``cutoff``) of the *untruncated* operator — the convention of Strawberry Fields / The Walrus
and of ``shared/reference`` — never ``expm`` of a truncated generator. The matrices are built with
the stable recurrences of The Walrus (``thewalrus.fock_gradients``), vectorised over whole columns
(one ``lax.scan`` step per column), so graphs stay small and compile fast.

Conventions (hbar = 2):

* ``D(r, phi) = exp(alpha a^dag - alpha^* a)``, ``alpha = r e^{i phi}``
* ``S(r, phi) = exp((z^* a^2 - z a^dag^2) / 2)``, ``z = r e^{i phi}``
* ``R(phi) = exp(i phi n)`` and ``K(kappa) = exp(i kappa n^2)`` (exact diagonals)
* ``BS(theta, phi) = exp(theta (e^{i phi} a_j a_k^dag - e^{-i phi} a_j^dag a_k))``

Parameters may be scalars or carry leading batch axes; the matrix axes come last. The dtype
argument is the complex dtype of the result (``jnp.complex64`` by default); parameters are cast to
the matching real dtype.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

DEFAULT_DTYPE = jnp.complex64

# Gate builders are jitted per (cutoff, dtype) so eager, op-by-op use (``simulate``) compiles
# each gate kind once; inside a larger ``jit`` they are simply inlined.
_gate_jit = functools.partial(jax.jit, static_argnames=("cutoff", "dtype"))


def real_dtype(dtype) -> jnp.dtype:
    """The real dtype matching a complex dtype (complex64 -> float32, complex128 -> float64)."""
    return jnp.finfo(jnp.dtype(dtype)).dtype


def _prep(dtype, *params):
    rdt = real_dtype(dtype)
    arrs = [jnp.asarray(p, dtype=rdt) for p in params]
    return jnp.broadcast_arrays(*arrs) if len(arrs) > 1 else arrs


@_gate_jit
def coherent_column(r, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """First column of D: the truncated coherent state ``<n|D(alpha)|0>``.

    ``<n|alpha> = e^{-|alpha|^2/2} alpha^n / sqrt(n!)``; shape ``(*batch, cutoff)``.
    """
    r, phi = _prep(dtype, r, phi)
    alpha = (r * jnp.exp(1j * phi.astype(dtype))).astype(dtype)
    inv_sqrt = jnp.asarray(1.0 / np.sqrt(np.arange(1, cutoff)), dtype=dtype)

    def step(prev, c):
        new = prev * alpha * c
        return new, new

    first = jnp.exp(-0.5 * r**2).astype(dtype)
    if cutoff == 1:
        return first[..., None]
    _, rest = lax.scan(step, first, inv_sqrt)
    return jnp.concatenate([first[..., None], jnp.moveaxis(rest, 0, -1)], axis=-1)


@_gate_jit
def displacement(r, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Displacement matrix ``D[m, n] = <m|D(r e^{i phi})|n>``, shape ``(*batch, cutoff, cutoff)``.

    The Walrus recurrence, one column at a time::

        D[m, 0] = alpha / sqrt(m) D[m-1, 0]
        D[m, n] = -alpha^* / sqrt(n) D[m, n-1] + sqrt(m / n) D[m-1, n-1]
    """
    r, phi = _prep(dtype, r, phi)
    alpha = (r * jnp.exp(1j * phi.astype(dtype))).astype(dtype)
    col0 = coherent_column(r, phi, cutoff, dtype)
    if cutoff == 1:
        return col0[..., None]
    sqrt_m = jnp.asarray(np.sqrt(np.arange(cutoff)), dtype=dtype)
    ns = jnp.asarray(1.0 / np.sqrt(np.arange(1, cutoff)), dtype=dtype)
    mc = -jnp.conj(alpha)[..., None]

    def step(col, inv_sqrt_n):
        shifted = jnp.concatenate([jnp.zeros_like(col[..., :1]), col[..., :-1]], axis=-1)
        new = inv_sqrt_n * (mc * col + sqrt_m * shifted)
        return new, new

    _, cols = lax.scan(step, col0, ns)
    return jnp.concatenate([col0[..., :, None], jnp.moveaxis(cols, 0, -1)], axis=-1)


@_gate_jit
def squeezing(r, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Squeezing matrix ``S[m, n] = <m|S(r e^{i phi})|n>``, shape ``(*batch, cutoff, cutoff)``.

    The Walrus recurrence with ``t = e^{i phi} tanh r`` and ``s = sech r``::

        S[0, 0] = sqrt(s),  S[m, 0] = -t sqrt((m-1)/m) S[m-2, 0]
        S[m, n] = t^* sqrt((n-1)/n) S[m, n-2] + s sqrt(m/n) S[m-1, n-1]

    so for example ``<2|S|0> = -e^{i phi} tanh(r) sqrt(sech r) / sqrt 2``.
    """
    r, phi = _prep(dtype, r, phi)
    t = (jnp.tanh(r) * jnp.exp(1j * phi.astype(dtype))).astype(dtype)
    s = (1.0 / jnp.cosh(r)).astype(dtype)
    m_idx = np.arange(cutoff)
    sqrt_m = jnp.asarray(np.sqrt(m_idx), dtype=dtype)
    # column 0: only even m, S[m,0] = prod_{j=1}^{m/2} (-t) sqrt((2j-1)/(2j)) * sqrt(s)
    coef0 = np.zeros(cutoff)
    pow0 = np.zeros(cutoff, dtype=np.int32)
    acc = 1.0
    for m in range(0, cutoff, 2):
        if m > 0:
            acc *= np.sqrt((m - 1) / m)
        coef0[m] = acc
        pow0[m] = m // 2
    tpows = _powers(-t, (cutoff - 1) // 2 + 1)  # (*batch, P)
    col0 = jnp.take(tpows, jnp.asarray(pow0), axis=-1) * jnp.asarray(coef0, dtype=dtype)
    col0 = col0 * jnp.sqrt(s)[..., None]
    if cutoff == 1:
        return col0[..., None]
    zero = jnp.zeros_like(col0)
    tc = jnp.conj(t)[..., None]
    sc = s[..., None]

    def shift(col):
        return jnp.concatenate([jnp.zeros_like(col[..., :1]), col[..., :-1]], axis=-1)

    def step(carry, consts):
        prev2, prev1 = carry
        a, b = consts  # sqrt((n-1)/n), 1/sqrt(n)
        new = a * tc * prev2 + b * sc * sqrt_m * shift(prev1)
        return (prev1, new), new

    n = np.arange(1, cutoff)
    consts = (
        jnp.asarray(np.sqrt((n - 1) / n), dtype=dtype),
        jnp.asarray(1.0 / np.sqrt(n), dtype=dtype),
    )
    _, cols = lax.scan(step, (zero, col0), consts)
    return jnp.concatenate([col0[..., :, None], jnp.moveaxis(cols, 0, -1)], axis=-1)


def _powers(z: jax.Array, n: int) -> jax.Array:
    """``[z^0, z^1, ..., z^(n-1)]`` on a new last axis (products only: safe gradients at 0)."""
    out = [jnp.ones_like(z)]
    for _ in range(1, n):
        out.append(out[-1] * z)
    return jnp.stack(out, axis=-1)


@_gate_jit
def rotation_diag(phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Diagonal of ``R(phi) = exp(i phi n)``: ``e^{i phi n}``, shape ``(*batch, cutoff)``."""
    (phi,) = _prep(dtype, phi)
    n = jnp.arange(cutoff, dtype=phi.dtype)
    return jnp.exp(1j * (phi[..., None] * n).astype(dtype))


@_gate_jit
def kerr_diag(kappa, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Diagonal of ``K(kappa) = exp(i kappa n^2)``: ``e^{i kappa n^2}``, shape ``(*batch, cutoff)``."""
    (kappa,) = _prep(dtype, kappa)
    n2 = jnp.arange(cutoff, dtype=kappa.dtype) ** 2
    return jnp.exp(1j * (kappa[..., None] * n2).astype(dtype))


def rotation(phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Dense ``R(phi)`` (for tests and export; kernels use :func:`rotation_diag`)."""
    d = rotation_diag(phi, cutoff, dtype)
    return d[..., :, None] * jnp.eye(cutoff, dtype=dtype)


def kerr(kappa, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Dense ``K(kappa)`` (for tests and export; kernels use :func:`kerr_diag`)."""
    d = kerr_diag(kappa, cutoff, dtype)
    return d[..., :, None] * jnp.eye(cutoff, dtype=dtype)


@_gate_jit
def beamsplitter_blocks(theta, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Photon-number blocks of ``BS(theta, phi)``: ``B[N, m, p] = <m, N-m| BS |p, N-p>``.

    Shape ``(*batch, 2*cutoff - 1, cutoff, cutoff)``; entries whose second-mode index ``N-m`` or
    ``N-p`` is outside ``[0, cutoff)`` are zero. BS conserves the total photon number N, so these
    blocks hold every non-zero element of the truncated gate (cost ``O(cutoff^3)``, not
    ``cutoff^4``). With ``t = cos theta`` and ``r = e^{i phi} sin theta`` the full
    ``(N+1) x (N+1)`` blocks follow The Walrus recurrence, one N at a time::

        q = N - p >= 1:  Z_N[m, p] = (-r^* sqrt(m) Z_{N-1}[m-1, p] + t sqrt(N-m) Z_{N-1}[m, p]) / sqrt(q)
        p = N:           Z_N[m, N] = ( t sqrt(m) Z_{N-1}[m-1, N-1] + r sqrt(N-m) Z_{N-1}[m, N-1]) / sqrt(N)
    """
    theta, phi = _prep(dtype, theta, phi)
    ct = jnp.cos(theta).astype(dtype)
    st = (jnp.sin(theta) * jnp.exp(1j * phi.astype(dtype))).astype(dtype)
    nmax = 2 * cutoff - 2
    size = nmax + 1
    batch = ct.shape
    idx = np.arange(size)
    sqrt_i = np.sqrt(idx)
    z0 = jnp.zeros(batch + (size, size), dtype=dtype).at[..., 0, 0].set(1.0)
    if nmax == 0:
        return z0[..., None, :cutoff, :cutoff]
    ctb, stb = ct[..., None, None], st[..., None, None]

    def step(z, n):
        # z: full block Z_{n-1} embedded in (size, size), zero outside [0, n-1]^2.
        nf = n.astype(real_dtype(dtype))
        sqrt_m = jnp.asarray(sqrt_i, dtype=dtype)[:, None]
        sqrt_nm = jnp.sqrt(jnp.maximum(nf - jnp.asarray(idx, dtype=real_dtype(dtype)), 0.0))
        sqrt_nm = sqrt_nm.astype(dtype)[:, None]
        shifted = jnp.concatenate([jnp.zeros_like(z[..., :1, :]), z[..., :-1, :]], axis=-2)
        q = nf - jnp.asarray(idx, dtype=real_dtype(dtype))
        inv_sqrt_q = jnp.where(q > 0, 1.0 / jnp.sqrt(jnp.maximum(q, 1.0)), 0.0).astype(dtype)
        cols_q = (-jnp.conj(stb) * sqrt_m * shifted + ctb * sqrt_nm * z) * inv_sqrt_q[None, :]
        # the new column p = n, from column n-1 of Z_{n-1}
        zl = jnp.take(z, n - 1, axis=-1)
        sl = jnp.take(shifted, n - 1, axis=-1)
        inv_sqrt_n = (1.0 / jnp.sqrt(nf)).astype(dtype)
        coln = (ct[..., None] * sqrt_m[:, 0] * sl + st[..., None] * sqrt_nm[:, 0] * zl) * inv_sqrt_n
        is_n = jnp.asarray(idx)[None, :] == n
        new = jnp.where(is_n, coln[..., :, None], cols_q)
        # rows m > n are zero by construction (sqrt(N-m) clipped, shift of zeros).
        new = jnp.where(jnp.asarray(idx)[:, None] <= n, new, 0.0)
        return new, new

    _, blocks = lax.scan(step, z0, jnp.arange(1, size))
    blocks = jnp.concatenate([z0[None], blocks], axis=0)  # (N, *batch, size, size)
    blocks = jnp.moveaxis(blocks, 0, -3)[..., :cutoff, :cutoff]
    # zero where the second mode's photon number N - m or N - p leaves [0, cutoff)
    N = idx[:, None]
    valid = (N - idx[None, :cutoff] >= 0) & (N - idx[None, :cutoff] < cutoff)  # (N, m)
    mask = valid[:, :, None] & valid[:, None, :]
    return jnp.where(jnp.asarray(mask), blocks, 0.0)


def beamsplitter(theta, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Dense ``BS[m, n, p, q] = <m, n| BS(theta, phi) |p, q>`` (out_1, out_2, in_1, in_2).

    For tests and export only; the contraction kernels use :func:`beamsplitter_blocks`.
    """
    blocks = beamsplitter_blocks(theta, phi, cutoff, dtype)
    m = np.arange(cutoff)
    N = m[:, None] + m[None, :]  # N = m + n
    # out[..., m, n, p, q] = blocks[..., m+n, m, p] * [p + q == m + n]
    g = blocks[..., N, m[:, None], :]  # (*batch, m, n, p)
    q_of = N[:, :, None] - m[None, None, :]  # q = m + n - p
    onehot = (q_of[..., None] == m[None, None, None, :]).astype(np.float64)  # (m, n, p, q)
    return g[..., None] * jnp.asarray(onehot, dtype=dtype)
