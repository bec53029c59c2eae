"""Batched density matrices, the pure-loss channel and homodyne detection (pure JAX).

Layout. A density matrix of ``M`` modes is stored as ``(batch, D, ..., D, D, ..., D)``: the
``M`` ket axes (mode k on axis ``k + 1``, as for kets) followed by the ``M`` bra axes (mode k on
axis ``M + k + 1``), so ``rho[b, n0, n1, .., n0', n1', ..] = <n0 n1 ..| rho_b |n0' n1' ..>``.
A gate ``U`` acts as ``U rho U^dag``: the ket kernels apply ``U`` on the ket axis and ``U^*`` on
the bra axis (:func:`hybridcv.fock.apply.apply_to_dm`), so no ``D^M x D^M`` matrix is ever
formed. :func:`to_interleaved` converts to the reference order
``dm[n0, n0', n1, n1', ...]`` (shared/reference/README.md, "Density-matrix index order").

Pure loss (transmissivity ``T``, ``a -> sqrt(T) a + sqrt(1 - T) b``, ``b`` in vacuum and traced
out), exact Kraus form in the truncated Fock basis::

    rho -> sum_k E_k rho E_k^dag,
    E_k = sum_{n=k}^{D-1} sqrt(C(n, k)) sqrt(T)^(n-k) sqrt(1-T)^k |n-k><n|     (0^0 = 1).

``E_k`` only lowers the photon number by ``k``, so on one mode
``rho'[m, m'] = sum_k c_k(m+k) c_k(m'+k) rho[m+k, m'+k]`` with ``c_k(n) = <n-k|E_k|n>``:
:func:`apply_loss` evaluates this as ``D`` shifted slices of the (ket axis, bra axis) pair,
``O(D^3)`` per pair instead of ``O(D^4)`` for a contraction with the Kraus tensor. The channel
maps the truncated space into itself and preserves the trace (``sum_k E_k^dag E_k = 1`` there).

Measurements follow :mod:`hybridcv.fock.measure` (hbar = 2, nothing divided by the trace,
second moments with ``x^2``, ``p^2`` formed in a ``(D + 5)``-dimensional space and then cut, i.e.
diagonal ``2n + 1`` for every ``n < D``).

Homodyne detection of ``x`` on one mode: ``p(x) = <x|rho_k|x> = sum_{m,n} rho_k[m, n]
psi_m(x) psi_n(x)`` with the Hermite functions ``psi_n(x) = (2^n n! sqrt(pi hbar))^(-1/2)
H_n(x / sqrt(hbar)) exp(-x^2 / (2 hbar))`` (hbar = 2), built with their stable three-term
recurrence. Finite-shot sampling (:func:`sample_homodyne`) draws from this density *normalised by
the trace* (a detector sees a normalised state) by inverse-CDF sampling on a fine grid: the
density is evaluated at the midpoints of ``n_grid`` equal bins on ``[-L, L]`` (``L`` past the
classical turning point of level ``D - 1`` by 6 vacuum widths, where the truncated density is
below ~1e-8 of its peak), a bin is chosen with probability proportional to its midpoint density
and the sample is uniform within it. That is exact sampling of the piecewise-constant (midpoint)
approximation of ``p``; its mean differs from the exact ``<x> / Tr rho`` by ``O(h^2)`` (about
1e-5 for the default 2048 bins), far below the shot noise of any practical N. A fixed key gives
the same samples.
"""

from __future__ import annotations

import functools
import math
import string

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock import gates
from hybridcv.fock.circuit import Op, apply_gates, gate_operator, vacuum
from hybridcv.fock.validate import check_cutoff

HBAR = 2.0
LOSS_GATE = "LossChannel"
DEFAULT_GRID = 2048


# ---- layout --------------------------------------------------------------------------------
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
    ..)`` (shared/reference/README.md)."""
    m = n_modes_of(dm)
    perm = [0] + [a for k in range(m) for a in (k + 1, m + k + 1)]
    return jnp.transpose(dm, perm)


def from_interleaved(dm: jax.Array) -> jax.Array:
    """Inverse of :func:`to_interleaved`."""
    m = n_modes_of(dm)
    perm = [0] + [2 * k + 1 for k in range(m)] + [2 * k + 2 for k in range(m)]
    return jnp.transpose(dm, perm)


def dm_matrix(dm: jax.Array) -> jax.Array:
    """``(batch, D^M, D^M)`` matrix, mode 0 most significant on both sides."""
    b, d = dm.shape[0], dm.shape[1]
    size = d ** n_modes_of(dm)
    return dm.reshape(b, size, size)


# ---- pure loss -----------------------------------------------------------------------------
def _loss_coefficients(t, cutoff: int, rdt) -> jax.Array:
    """``c[k, n] = sqrt(C(n, k)) sqrt(T)^(n-k) sqrt(1-T)^k`` for ``n >= k`` (else 0), with
    ``0^0 = 1``; shape ``t.shape + (D, D)``. Real and differentiable in ``T`` in (0, 1)."""
    t = jnp.asarray(t, rdt)[..., None, None]
    n = np.arange(cutoff)
    k = n[:, None]
    ex_t = np.maximum(n[None, :] - k, 0)  # exponent of sqrt(T)
    valid = n[None, :] >= k
    lgam = np.vectorize(math.lgamma)
    log_binom = np.where(valid, lgam(n[None, :] + 1.0) - lgam(k + 1.0)
                         - lgam(np.maximum(n[None, :] - k, 0) + 1.0), 0.0)
    binom = jnp.asarray(np.sqrt(np.exp(log_binom)) * valid, rdt)

    def powh(base, ex):  # base^(ex/2), exactly 1 where ex == 0 (also for base 0)
        ex = jnp.asarray(ex, rdt)
        safe = jnp.where(ex > 0, base, 1.0)
        return jnp.where(ex > 0, safe ** (0.5 * ex), 1.0)

    return binom * powh(t, ex_t) * powh(1.0 - t, np.broadcast_to(k, ex_t.shape))


@functools.partial(jax.jit, static_argnames=("cutoff", "dtype"))
def loss_kraus(t, cutoff: int, dtype=gates.DEFAULT_DTYPE) -> jax.Array:
    """Kraus operators of the pure-loss channel, ``[k, m, n] = <m|E_k|n>``, shape ``(D, D, D)``
    (``E_k = sum_{n>=k} sqrt(C(n,k)) sqrt(T)^(n-k) sqrt(1-T)^k |n-k><n|``, the reference's
    ``loss_kraus`` order). ``t`` may carry leading batch axes."""
    cutoff = check_cutoff(cutoff)
    c = _loss_coefficients(t, cutoff, gates.real_dtype(dtype))  # (..., k, n)
    n = np.arange(cutoff)
    # E_k[m, n] = c[k, n] if m == n - k
    sel = (n[None, :, None] == (n[None, None, :] - n[:, None, None])).astype(np.float32)
    return (c[..., :, None, :] * jnp.asarray(sel, c.dtype)).astype(dtype)


@functools.partial(jax.jit, static_argnames=("mode",))
def apply_loss(dm: jax.Array, t, mode: int) -> jax.Array:
    """Pure-loss channel of transmissivity ``t`` (scalar, or ``(batch,)``) on one mode of a batched
    dm: ``rho'[m, m'] = sum_k c_k(m+k) c_k(m'+k) rho[m+k, m'+k]`` on (ket axis, bra axis) of
    ``mode``; ``O(D^3)`` per pair, never a ``D^M x D^M`` matrix."""
    m = n_modes_of(dm)
    d = dm.shape[1]
    rdt = dm.real.dtype
    t = jnp.asarray(t, rdt)
    c = _loss_coefficients(t, d, rdt)  # (..., k, n)
    s = jnp.moveaxis(dm, (mode + 1, m + mode + 1), (-2, -1))
    pad = jnp.pad(s, [(0, 0)] * (s.ndim - 2) + [(0, d), (0, d)])
    cpad = jnp.pad(c, [(0, 0)] * (c.ndim - 1) + [(0, d)])
    lead = (c.shape[0],) + (1,) * (s.ndim - 3) if c.ndim == 3 else (1,) * (s.ndim - 2)
    out = jnp.zeros_like(s)
    for k in range(d):
        ck = cpad[..., k, k:k + d]  # c_k(m + k), zero past the cutoff
        w = (ck[..., :, None] * ck[..., None, :]).reshape(lead + (d, d)).astype(s.dtype)
        out = out + w * pad[..., k:k + d, k:k + d]
    return jnp.moveaxis(out, (-2, -1), (mode + 1, m + mode + 1))


def apply_loss_all(dm: jax.Array, t) -> jax.Array:
    """The same pure-loss channel on every mode."""
    for k in range(n_modes_of(dm)):
        dm = apply_loss(dm, t, k)
    return dm


def apply_loss_single(rho: jax.Array, t) -> jax.Array:
    """Pure loss on batched single-mode dms ``(..., D, D)`` (any leading axes)."""
    lead = rho.shape[:-2]
    flat = rho.reshape((-1,) + rho.shape[-2:])
    return apply_loss(flat, t, 0).reshape(lead + rho.shape[-2:])


# ---- measurements --------------------------------------------------------------------------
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


def ket_reduced_dm(ket: jax.Array, mode: int) -> jax.Array:
    """Reduced dm of one mode of a batched ket, ``(batch, D, D)``, without forming the full dm."""
    s = jnp.moveaxis(ket, mode + 1, -1)
    flat = s.reshape(s.shape[0], -1, s.shape[-1])
    return jnp.einsum("bki,bkj->bij", flat, jnp.conj(flat))


def _lowering_weights(d: int, shift: int) -> np.ndarray:
    """``W[n, m] = sqrt(n! / (n - shift)!)`` where ``m = n - shift`` (else 0), so that
    ``sum(W * rho) = sum_n sqrt(n!/(n-shift)!) rho[n, n - shift] = Tr(a^shift rho)``."""
    w = np.zeros((d, d))
    for n in range(shift, d):
        w[n, n - shift] = np.sqrt(np.prod(np.arange(n - shift + 1, n + 1, dtype=np.float64)))
    return w


def mode_moments(rho: jax.Array) -> dict[str, jax.Array]:
    """Moments of single-mode dms ``(..., D, D)`` (hbar = 2, not divided by the trace):
    ``trace, quad_x, quad_p, mean_photon, photon_var, quad_x_var, quad_p_var``.

    ``<a> = Tr(a rho)``, ``<a^2>``; ``Var x = sum_n (2n+1) P(n) + 2 Re<a^2> - <x>^2`` and
    ``Var p = sum_n (2n+1) P(n) - 2 Re<a^2> - <p>^2`` (the (D+5)-space convention of
    :func:`hybridcv.fock.measure.quad_variances`). Written as weighted sums over ``rho`` (no
    diagonal gathers), which compile fast.
    """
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


def quad_x_all(dm: jax.Array) -> jax.Array:
    """``<x_k>`` of every mode, ``(batch, M)``: the homodyne readout."""
    return jnp.stack([mode_moments(reduced_dm(dm, k))["quad_x"] for k in range(n_modes_of(dm))],
                     axis=-1)


# ---- homodyne ------------------------------------------------------------------------------
def hermite_functions(x, cutoff: int, hbar: float = HBAR) -> jax.Array:
    """``psi_n(x)`` for ``n < cutoff``, shape ``x.shape + (cutoff,)``, by the stable recurrence
    ``psi_{n+1} = sqrt(2/(n+1)) u psi_n - sqrt(n/(n+1)) psi_{n-1}``, ``u = x / sqrt(hbar)``."""
    x = jnp.asarray(x)
    u = x / np.sqrt(hbar)
    psi0 = (np.pi * hbar) ** -0.25 * jnp.exp(-0.5 * u * u)
    out = [psi0]
    if cutoff > 1:
        out.append(np.sqrt(2.0) * u * psi0)
    for n in range(1, cutoff - 1):
        out.append(np.sqrt(2.0 / (n + 1)) * u * out[n] - np.sqrt(n / (n + 1)) * out[n - 1])
    return jnp.stack(out, axis=-1)


def homodyne_density(rho: jax.Array, x) -> jax.Array:
    """``p(x) = sum_mn rho[m, n] psi_m(x) psi_n(x)`` (not divided by the trace) for single-mode
    dms ``rho (..., D, D)`` on points ``x (G,)``; shape ``(..., G)``."""
    psi = hermite_functions(jnp.asarray(x, rho.real.dtype), rho.shape[-1]).astype(rho.dtype)
    return jnp.real(jnp.einsum("gm,...mn,gn->...g", psi, rho, psi))


def grid_half_width(cutoff: int, hbar: float = HBAR) -> float:
    """``L``: the classical turning point ``sqrt(hbar (2D - 1))`` of level ``D - 1`` plus six
    vacuum widths ``6 sqrt(hbar / 2)``."""
    return float(np.sqrt(hbar * (2 * cutoff - 1)) + 6.0 * np.sqrt(hbar / 2))


def sample_homodyne(key: jax.Array, rho: jax.Array, shots: int,
                    n_grid: int = DEFAULT_GRID) -> jax.Array:
    """``shots`` x-quadrature outcomes for each single-mode dm ``rho (..., D, D)``, shape
    ``(..., shots)``, drawn from ``p(x) / Tr rho`` by inverse-CDF sampling on ``n_grid`` bins of
    ``[-L, L]`` (module docstring). Not differentiable (use a straight-through readout)."""
    d = rho.shape[-1]
    half = grid_half_width(d)
    h = 2.0 * half / n_grid
    rdt = rho.real.dtype
    mid = jnp.asarray(-half + h * (np.arange(n_grid) + 0.5), rdt)
    dens = jnp.maximum(homodyne_density(jax.lax.stop_gradient(rho), mid), 0.0)
    cdf = jnp.cumsum(dens, axis=-1)
    cdf = cdf / cdf[..., -1:]
    k_bin, k_pos = jax.random.split(key)
    lead = rho.shape[:-2]
    u = jax.random.uniform(k_bin, lead + (shots,), rdt)
    flat_cdf = cdf.reshape(-1, n_grid)
    flat_u = u.reshape(-1, shots)
    idx = jax.vmap(lambda c, q: jnp.searchsorted(c, q, side="right"))(flat_cdf, flat_u)
    idx = jnp.minimum(idx, n_grid - 1).reshape(lead + (shots,))
    jitter = jax.random.uniform(k_pos, lead + (shots,), rdt)
    return -half + h * (idx.astype(rdt) + jitter)


# ---- circuits ------------------------------------------------------------------------------
def run_mixed_ops(state: jax.Array, ops: list[Op], cutoff: int, dtype,
                  kernel: str | None = None) -> jax.Array:
    """Apply primitive ops (and ``LossChannel`` ops) to a batched dm, first to last: each run of
    gates between two losses is one :func:`~hybridcv.fock.circuit.apply_gates` call."""
    pending: list = []
    for op in ops + [None]:
        if op is not None and op.gate != LOSS_GATE:
            pending.append(gate_operator(op, cutoff, dtype))
            continue
        if pending:
            state = apply_gates(state, pending, "dm", kernel)
            pending = []
        if op is not None:
            state = apply_loss(state, op.params[0], op.modes[0])
    return state


def simulate_mixed(parsed, params, n_modes: int, cutoff: int, dtype, kernel: str | None = None):
    """Back end of :func:`hybridcv.fock.simulate` for circuits with a ``LossChannel``.

    The circuit runs on the ket up to the first loss (cheaper), then on the density matrix.
    Returns a :class:`~hybridcv.fock.simulate.SimulationResult` with ``ket=None``, ``dm`` in the
    reference's interleaved order ``dm[n0, n0', n1, n1', ...]``, ``norm`` = trace, ``purity`` and
    the per-mode moments (not divided by the trace).
    """
    from hybridcv.fock.circuit import run_ops
    from hybridcv.fock.simulate import SimulationResult, expand

    ops = expand(parsed, params)
    first = next(i for i, op in enumerate(ops) if op.gate == LOSS_GATE)
    ket = run_ops(vacuum(n_modes, cutoff, 1, dtype), ops[:first], cutoff, dtype, kernel=kernel)
    dm = run_mixed_ops(ket_to_dm(ket), ops[first:], cutoff, dtype, kernel)
    out = _mixed_outputs(dm)
    mom = {k: np.asarray(v) for k, v in out["moments"].items()}
    return SimulationResult(
        ket=None, norm=float(out["trace"]), quad_x=mom["quad_x"], quad_p=mom["quad_p"],
        mean_photon=mom["mean_photon"], quad_x_var=mom["quad_x_var"],
        quad_p_var=mom["quad_p_var"], photon_var=mom["photon_var"],
        dm=np.asarray(to_interleaved(dm)[0]), purity=float(out["purity"]),
    )


@jax.jit
def _mixed_outputs(dm: jax.Array) -> dict:
    rhos = jnp.stack([reduced_dm(dm, k)[0] for k in range(n_modes_of(dm))])
    return {"trace": trace(dm)[0], "purity": purity(dm)[0], "moments": mode_moments(rhos)}
