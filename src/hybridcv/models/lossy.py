"""The physics of a lossy network and of its readout: the loss model, and homodyne readout
through loss and with finite shots (docs/method.md §11).

**Loss model** (:class:`LossModel`). Every loss is the pure-loss channel of
:mod:`hybridcv.fock.loss` (transmissivity ``eta``, exact Kraus form) on every mode:

* ``layer_eta``: after each CV layer. From the first loss on, the network runs on batched
  density matrices (:mod:`hybridcv.fock.density`) with the same gate kernels. The loss after
  the *last* layer is exact to move into the readout (below), so a one-layer network (network
  A) with loss needs no ``D^{2M}`` density matrix at all;
* ``detection_eta`` (loss before detection) and ``detector_efficiency`` (an inefficient homodyne
  detector is a perfect one behind a beamsplitter of transmissivity ``eta_d``) compose into one
  readout transmissivity ``eta_r = detection_eta * detector_efficiency``. Loss on other modes
  does not change a mode's reduced state, so it is applied to each mode's reduced dm
  ``(B, D, D)`` only; for the exact readout it is the identity ``Tr(x E(rho)) = sqrt(eta_r)
  Tr(x rho)``, which holds exactly in the truncated basis too (``E_k`` never leaves it).

**Finite-shot readout** (``shots = N``). Each mode's ``<x>`` is replaced by the mean of ``N``
homodyne outcomes drawn from that mode's x-quadrature density
(:func:`hybridcv.fock.homodyne.sample_homodyne`; the detector sees the normalised state, so the
sample mean estimates ``<x>/Tr rho``, not the paper's unnormalised ``<x>``: the two agree to 1 %
while the trace stays >= 0.99, as at initialisation inside a_max; training can lower the trace,
e.g. to 0.83 for network A at cutoff 11, see ``hybridcv cutoff-study``). Gradient:
straight-through, ``xq = exact + stop_gradient(sample_mean - exact)``: the forward value is the
shot-noisy readout (an unbiased estimate of the normalised ``<x>``) and the backward pass uses
the Jacobian of the exact expectation. With a fixed key the samples are reproducible.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock import density, kets
from hybridcv.fock.homodyne import DEFAULT_GRID, sample_homodyne
from hybridcv.fock.loss import apply_loss_single
from hybridcv.fock.moments import mode_moments

SHOT_KEY_SALT = 0x5407  # folded into the step key so shot noise and weight noise are independent
#: how a lossy circuit is simulated: ``auto`` (ket until the first loss, last loss moved into the
#: readout) or ``dm`` (density matrices from the encoded state on; benchmarks, cross-checks)
METHODS = ("auto", "dm")


def _check_eta(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number in [0, 1], got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise ValueError(f"{name} must be a transmissivity in [0, 1], got {value!r}")
    return v


@dataclass(frozen=True)
class LossModel:
    """Loss and readout settings of a hybrid network (module docstring). Defaults: ideal."""

    layer_eta: float = 1.0
    detection_eta: float = 1.0
    detector_efficiency: float = 1.0
    shots: int | None = None

    def __post_init__(self) -> None:
        for name in ("layer_eta", "detection_eta", "detector_efficiency"):
            object.__setattr__(self, name, _check_eta(name, getattr(self, name)))
        if self.shots is not None:
            if isinstance(self.shots, bool) or not isinstance(self.shots, (int, np.integer)):
                raise TypeError(f"shots must be a positive int or None, got {self.shots!r}")
            if self.shots < 1:
                raise ValueError(f"shots must be >= 1 (or None for exact <x>), got {self.shots}")
            object.__setattr__(self, "shots", int(self.shots))

    @property
    def readout_eta(self) -> float:
        return self.detection_eta * self.detector_efficiency

    @property
    def has_layer_loss(self) -> bool:
        """True when the network must run on density matrices (loss inside the circuit)."""
        return self.layer_eta < 1.0

    @property
    def ideal(self) -> bool:
        return not self.has_layer_loss and self.readout_eta == 1.0 and self.shots is None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


IDEAL = LossModel()


def homodyne_readout(state: jax.Array, n_modes: int, readout_eta: float,
                     shots: int | None = None, key: jax.Array | None = None,
                     n_grid: int = DEFAULT_GRID) -> tuple[jax.Array, jax.Array]:
    """``(<x> (B, M), trace (B,))`` read from a batched ket ``(B, D^M)`` or density matrix
    ``(B, D^M, D^M)`` through a loss of transmissivity ``readout_eta`` on every mode, exactly or
    as the mean of ``shots`` homodyne samples (module docstring; ``key`` draws them).

    An exact readout of a ket needs no reduced state: ``<x>`` scales by ``sqrt(readout_eta)``.
    Otherwise each mode's reduced dm goes through the loss channel and is read (or sampled) there.
    """
    mixed = state.ndim == 2 * n_modes + 1
    if not mixed:
        tr = kets.trace(state)
        if shots is None:
            xq = kets.quad_x_all(state)
            if readout_eta != 1.0:  # Tr(x E(rho_k)) = sqrt(eta) Tr(x rho_k) exactly
                xq = xq * np.sqrt(readout_eta)
            return xq, tr
        rhos = jnp.stack([kets.ket_reduced_dm(state, k) for k in range(n_modes)], axis=1)
    else:
        tr = density.trace(state)
        rhos = jnp.stack([density.reduced_dm(state, k) for k in range(n_modes)], axis=1)
    if readout_eta < 1.0:
        rhos = apply_loss_single(rhos, readout_eta)
    xq = mode_moments(rhos)["quad_x"]
    if shots is not None:
        if key is None:
            raise ValueError("a finite-shot readout needs a PRNG key")
        k = jax.random.fold_in(key, SHOT_KEY_SALT)
        samples = sample_homodyne(k, rhos, shots, n_grid)
        xq = xq + jax.lax.stop_gradient(jnp.mean(samples, axis=-1) - xq)
    return xq, tr
