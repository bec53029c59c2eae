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


def _phase_matrix(phi: jax.Array, cutoff: int, dtype, half: bool = False) -> jax.Array:
    """``e^{i phi (m - n)}`` (or ``e^{i phi (m - n) / 2}``), shape ``(*batch, cutoff, cutoff)``.

    ``R(phi) U(r, 0) R(-phi)`` has entries ``e^{i phi (m - n)} U[m, n]``: D(r, phi) and
    S(r, phi) are real matrices of r dressed with these phases (for S with phi / 2, since
    ``R(t) a^2 R(-t) = e^{-2it} a^2``). Built as an outer product of two phase vectors
    (2D complex exponentials instead of D^2).
    """
    m = jnp.arange(cutoff, dtype=phi.dtype) * (0.5 if half else 1.0)
    v = jnp.exp(1j * (phi[..., None] * m)).astype(dtype)
    return v[..., :, None] * jnp.conj(v)[..., None, :]


def _shift_down(col: jax.Array) -> jax.Array:
    """``out[m] = col[m - 1]``, ``out[0] = 0`` along the last axis."""
    return jnp.concatenate([jnp.zeros_like(col[..., :1]), col[..., :-1]], axis=-1)


def _coherent_real(r: jax.Array, cutoff: int) -> jax.Array:
    """``e^{-r^2/2} r^n / sqrt(n!)`` for real r, shape ``(*batch, cutoff)``."""
    inv_sqrt = np.concatenate([[1.0], 1.0 / np.sqrt(np.arange(1, cutoff))])
    factors = jnp.asarray(np.cumprod(inv_sqrt), r.dtype)
    return jnp.exp(-0.5 * r**2)[..., None] * _powers(r, cutoff) * factors


@_gate_jit
def coherent_column(r, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """First column of D: the truncated coherent state ``<n|D(alpha)|0>``.

    ``<n|alpha> = e^{-|alpha|^2/2} alpha^n / sqrt(n!)``, ``alpha = r e^{i phi}``; shape
    ``(*batch, cutoff)``.
    """
    r, phi = _prep(dtype, r, phi)
    n = jnp.arange(cutoff, dtype=r.dtype)
    return _coherent_real(r, cutoff).astype(dtype) * jnp.exp(1j * (phi[..., None] * n)).astype(
        dtype)


def _displacement_real(r: jax.Array, cutoff: int) -> jax.Array:
    """``<m|D(r)|n>`` for real r by The Walrus recurrence, one column per ``lax.scan`` step::

        D[m, 0] = r / sqrt(m) D[m-1, 0],   D[m, n] = (-r D[m, n-1] + sqrt(m) D[m-1, n-1]) / sqrt(n)
    """
    col0 = _coherent_real(r, cutoff)
    if cutoff == 1:
        return col0[..., None]
    sqrt_m = jnp.asarray(np.sqrt(np.arange(cutoff)), r.dtype)
    inv_sqrt_n = jnp.asarray(1.0 / np.sqrt(np.arange(1, cutoff)), r.dtype)
    mr = -r[..., None]

    def step(col, c):
        new = c * (mr * col + sqrt_m * _shift_down(col))
        return new, new

    _, cols = lax.scan(step, col0, inv_sqrt_n)
    return jnp.concatenate([col0[..., :, None], jnp.moveaxis(cols, 0, -1)], axis=-1)


@_gate_jit
def displacement(r, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Displacement matrix ``D[m, n] = <m|D(r e^{i phi})|n>``, shape ``(*batch, cutoff, cutoff)``.

    ``D(r e^{i phi}) = R(phi) D(r) R(-phi)``, so ``D[m, n] = e^{i phi (m - n)} D_r[m, n]`` with the
    real matrix ``D_r`` of The Walrus recurrence (``alpha = r`` real)::

        D[m, 0] = alpha / sqrt(m) D[m-1, 0]
        D[m, n] = -alpha^* / sqrt(n) D[m, n-1] + sqrt(m / n) D[m-1, n-1]
    """
    r, phi = _prep(dtype, r, phi)
    return _displacement_real(r, cutoff).astype(dtype) * _phase_matrix(phi, cutoff, dtype)


@_gate_jit
def squeezed_vacuum(r, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """First column of S: ``<m|S(r e^{i phi})|0>``, shape ``(*batch, cutoff)``.

    Even m only: ``sqrt(sech r) (-e^{i phi} tanh r)^{m/2} sqrt((m-1)!!/m!!)``, built as the
    product ``prod_{j<=m/2} (-t) sqrt((2j-1)/(2j))`` (The Walrus' first column).
    """
    r, phi = _prep(dtype, r, phi)
    t = (jnp.tanh(r) * jnp.exp(1j * phi.astype(dtype))).astype(dtype)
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
    return col0 * jnp.sqrt(1.0 / jnp.cosh(r)).astype(dtype)[..., None]


def _squeezing_real(r: jax.Array, cutoff: int) -> jax.Array:
    """``<m|S(r)|n>`` for real r (The Walrus recurrence, ``t = tanh r``, ``s = sech r``)::

        S[m, n] = t sqrt((n-1)/n) S[m, n-2] + s sqrt(m/n) S[m-1, n-1]
    """
    col0 = jnp.real(squeezed_vacuum(r, jnp.zeros_like(r), cutoff,
                                    jnp.result_type(r, jnp.complex64)))
    if cutoff == 1:
        return col0[..., None]
    t = jnp.tanh(r)[..., None]
    s = (1.0 / jnp.cosh(r))[..., None]
    sqrt_m = jnp.asarray(np.sqrt(np.arange(cutoff)), r.dtype)
    n = np.arange(1, cutoff)
    consts = (jnp.asarray(np.sqrt((n - 1) / n), r.dtype), jnp.asarray(1.0 / np.sqrt(n), r.dtype))

    def step(carry, c):
        prev2, prev1 = carry
        new = c[0] * t * prev2 + c[1] * s * sqrt_m * _shift_down(prev1)
        return (prev1, new), new

    _, cols = lax.scan(step, (jnp.zeros_like(col0), col0), consts)
    return jnp.concatenate([col0[..., :, None], jnp.moveaxis(cols, 0, -1)], axis=-1)


@_gate_jit
def squeezing(r, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Squeezing matrix ``S[m, n] = <m|S(r e^{i phi})|n>``, shape ``(*batch, cutoff, cutoff)``.

    The Walrus recurrence with ``t = e^{i phi} tanh r`` and ``s = sech r``::

        S[0, 0] = sqrt(s),  S[m, 0] = -t sqrt((m-1)/m) S[m-2, 0]
        S[m, n] = t^* sqrt((n-1)/n) S[m, n-2] + s sqrt(m/n) S[m-1, n-1]

    evaluated as ``e^{i phi (m - n)/2} S_r[m, n]`` with the real ``S_r`` (``S(z) = R(phi/2) S(r)
    R(-phi/2)``); so for example ``<2|S|0> = -e^{i phi} tanh(r) sqrt(sech r) / sqrt 2``.
    """
    r, phi = _prep(dtype, r, phi)
    return _squeezing_real(r, cutoff).astype(dtype) * _phase_matrix(phi, cutoff, dtype, half=True)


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
    """Diagonal of ``K(kappa) = exp(i kappa n^2)``, shape ``(*batch, cutoff)``."""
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


@functools.cache
def _bs_eigenbasis(cutoff: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact spectral form of ``BS(theta, 0)`` on every photon-number block (float64, numpy).

    On the block of total photon number N (basis ``|m, N-m>``, m = 0..N, untruncated) the
    generator ``G = a_j a_k^dag - a_j^dag a_k`` is the real antisymmetric tridiagonal matrix
    ``G[m-1, m] = sqrt(m (N-m+1))``, ``G[m+1, m] = -sqrt((m+1)(N-m))``. With the Hermitian
    ``H = iG = V diag(lam) V^dag`` (``lam = N - 2l``): ``exp(theta G) = V e^{-i theta lam} V^dag``.
    Returns ``V`` restricted to the rows kept by the cutoff, padded to ``(2D-1, D, 2D-1)``, and
    ``lam`` padded to ``(2D-1, 2D-1)``.
    """
    n_tot = 2 * cutoff - 1
    vpad = np.zeros((n_tot, cutoff, n_tot), dtype=np.complex128)
    lam = np.zeros((n_tot, n_tot))
    for n in range(n_tot):
        m = np.arange(n)
        g = np.zeros((n + 1, n + 1))
        g[m, m + 1] = np.sqrt((m + 1) * (n - m))
        g[m + 1, m] = -np.sqrt((m + 1) * (n - m))
        w, v = np.linalg.eigh(1j * g)
        rows = [k for k in range(n + 1) if k < cutoff and n - k < cutoff]
        vpad[n, rows, : n + 1] = v[rows]
        lam[n, : n + 1] = w
    return vpad, lam


@_gate_jit
def beamsplitter_blocks(theta, phi, cutoff: int, dtype=DEFAULT_DTYPE) -> jax.Array:
    """Photon-number blocks of ``BS(theta, phi)``: ``B[N, m, p] = <m, N-m| BS |p, N-p>``.

    Shape ``(*batch, 2*cutoff - 1, cutoff, cutoff)``; entries whose second-mode index ``N-m`` or
    ``N-p`` is outside ``[0, cutoff)`` are zero. BS conserves the total photon number N, so every
    block of the untruncated operator is finite and exact, and these blocks hold every non-zero
    element of the truncated gate (``O(D^3)`` numbers, not ``D^4``). With
    ``BS(theta, phi) = R_k(phi) BS(theta, 0) R_k(-phi)``::

        B[N, m, p] = e^{i phi (p - m)} sum_l V_N[m, l] e^{-i theta lam_l} V_N[p, l]^*

    (:func:`_bs_eigenbasis`): no recurrence, and derivatives in theta and phi are elementwise.
    """
    theta, phi = _prep(dtype, theta, phi)
    vpad, lam = _bs_eigenbasis(cutoff)
    v = jnp.asarray(vpad, dtype)
    eig = jnp.exp(-1j * (theta[..., None, None] * jnp.asarray(lam, theta.dtype)).astype(dtype))
    blocks = jnp.einsum("Nml,...Nl,Npl->...Nmp", v, eig, jnp.conj(v))
    return blocks * _phase_matrix(-phi, cutoff, dtype)[..., None, :, :]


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
