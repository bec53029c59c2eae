"""Wigner functions of single-mode Fock-basis density matrices (pure JAX, exact).

For a single-mode density matrix ``rho`` (``D x D``, truncated Fock basis) the Wigner function is
``W(x, p) = sum_{m,n} rho[m, n] W_{mn}(x, p)``, where ``W_{mn}`` is the Wigner function of the
operator ``|m><n|``. With ``alpha = (x + i p) / sqrt(2 hbar)`` the ``W_{mn}`` satisfy the
three-term recurrences (Leonhardt, *Measuring the Quantum State of Light*, 1997; the iterative
scheme QuTiP and Strawberry Fields use)::

    W_{00} = e^{-2|alpha|^2} / (pi hbar)
    W_{0n} = 2 alpha W_{0,n-1} / sqrt(n)
    W_{mm} = (2 alpha^* W_{m-1,m} - sqrt(m) W_{m-1,m-1}) / sqrt(m)
    W_{mn} = (2 alpha W_{m,n-1} - sqrt(m) W_{m-1,n-1}) / sqrt(n)          (n > m)

and ``W = sum_m rho[m, m] W_{mm} + 2 Re sum_{n > m} rho[m, n] W_{mn}``. Every term is exact: no
expansion is truncated beyond the state's own cutoff, so the result is the Wigner function of the
truncated state as stored (its integral over the plane is ``Tr rho``, not renormalised, as for
every measurement in :mod:`hybridcv.fock`). The grid is vectorised: one array operation per
``(m, n)`` (NumPy, host side: for figures and checks).

Conventions: ``hbar = 2`` by default (``x = a + a^dag``), so the vacuum has
``W = e^{-(x^2 + p^2)/2} / (2 pi)`` and ``<x> = 2 Re alpha`` for a coherent state.
"""

from __future__ import annotations

import numpy as np

from hybridcv.fock.conventions import HBAR


def wigner(rho, x, p, hbar: float = HBAR) -> np.ndarray:
    """``W(x, p)`` of a single-mode density matrix ``rho`` (``(D, D)`` or batched
    ``(..., D, D)``) on the grid ``x`` (``(Nx,)``) by ``p`` (``(Np,)``); shape ``(..., Np, Nx)``
    (rows are p, as for ``matplotlib.pyplot.pcolormesh(x, p, W)``).

    NumPy on the host, in float64 whatever the input dtype: this is for pictures and checks, not
    for gradients (``D^2`` whole-grid operations; 60 x 60 on a 141 x 141 grid takes ~0.1 s)."""
    rho = np.asarray(rho, np.complex128)
    if rho.ndim < 2 or rho.shape[-1] != rho.shape[-2]:
        raise ValueError(f"a single-mode density matrix is (..., D, D); got {rho.shape}")
    d = rho.shape[-1]
    x = np.asarray(x, np.float64)
    p = np.asarray(p, np.float64)
    alpha = (x[None, :] + 1j * p[:, None]) / np.sqrt(2.0 * hbar)  # (Np, Nx)
    lead = rho.shape[:-2]
    coef = rho.reshape(lead + (d, d, 1, 1))
    row = [np.exp(-2.0 * np.abs(alpha) ** 2) / (np.pi * hbar) + 0j]  # W_{0n}, n = 0..D-1
    for n in range(1, d):
        row.append(2.0 * alpha * row[n - 1] / np.sqrt(n))
    total = np.real(coef[..., 0, 0, :, :]) * np.real(row[0])
    for n in range(1, d):
        total = total + 2.0 * np.real(coef[..., 0, n, :, :] * row[n])
    for m in range(1, d):
        prev, row = row, [None] * d
        row[m] = (2.0 * np.conj(alpha) * prev[m] - np.sqrt(m) * prev[m - 1]) / np.sqrt(m)
        total = total + np.real(coef[..., m, m, :, :] * row[m])
        for n in range(m + 1, d):
            row[n] = (2.0 * alpha * row[n - 1] - np.sqrt(m) * prev[n - 1]) / np.sqrt(n)
            total = total + 2.0 * np.real(coef[..., m, n, :, :] * row[n])
    return np.broadcast_to(total, lead + alpha.shape).copy()


def ket_wigner(ket, x, p, hbar: float = HBAR) -> np.ndarray:
    """:func:`wigner` of a single-mode ket ``(..., D)`` (its density matrix ``|psi><psi|``)."""
    ket = np.asarray(ket, np.complex128)
    return wigner(ket[..., :, None] * np.conj(ket)[..., None, :], x, p, hbar)


def wigner_moments(w, x, p) -> dict[str, np.ndarray]:
    """Integral, ``<x>`` and ``<p>`` of a Wigner function on a uniform grid (rectangle rule):
    ``<x> = int x W dx dp`` (not divided by the integral, as in :mod:`hybridcv.fock.kets`)."""
    w, x, p = np.asarray(w), np.asarray(x), np.asarray(p)
    area = (x[1] - x[0]) * (p[1] - p[0])
    return {"norm": np.sum(w, axis=(-2, -1)) * area,
            "quad_x": np.sum(w * x[None, :], axis=(-2, -1)) * area,
            "quad_p": np.sum(w * p[:, None], axis=(-2, -1)) * area}
