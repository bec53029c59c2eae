"""Homodyne detection of ``x`` on one mode: the quadrature density and finite-shot sampling.

``p(x) = <x|rho_k|x> = sum_{m,n} rho_k[m, n] psi_m(x) psi_n(x)`` with the Hermite functions
``psi_n(x) = (2^n n! sqrt(pi hbar))^(-1/2) H_n(x / sqrt(hbar)) exp(-x^2 / (2 hbar))`` (hbar = 2),
built with their stable three-term recurrence; not divided by the trace.

Finite-shot sampling (:func:`sample_homodyne`) draws from this density *normalised by the trace*
(a detector sees a normalised state) by inverse-CDF sampling on a fine grid: the density is
evaluated at the midpoints of ``n_grid`` equal bins on ``[-L, L]`` (``L`` past the classical
turning point of level ``D - 1`` by 6 vacuum widths, where the truncated density is below ~1e-8
of its peak), a bin is chosen with probability proportional to its midpoint density and the
sample is uniform within it. That is exact sampling of the piecewise-constant (midpoint)
approximation of ``p``; its mean differs from the exact ``<x> / Tr rho`` by ``O(h^2)`` (about
1e-5 for the default 2048 bins), far below the shot noise of any practical N. A fixed key gives
the same samples.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock.conventions import HBAR

DEFAULT_GRID = 2048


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
