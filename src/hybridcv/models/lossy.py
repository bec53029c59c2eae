"""Beyond the paper: lossy hybrid networks, finite-shot homodyne readout, noise-aware training.

**Loss model** (:class:`LossModel`). Every loss is the pure-loss channel of
:mod:`hybridcv.fock.mixed` (transmissivity ``eta``, exact Kraus form) on every mode:

* ``layer_eta``: after each CV layer. From the first loss on, the network runs on batched
  density matrices ``(B, D^M, D^M)`` (stored as ket axes then bra axes) with the same gate
  kernels. The loss after the *last* layer is exact to move into the readout (below), so a
  one-layer network (network A) with loss needs no ``D^{2M}`` density matrix at all;
  ``method="dm"`` forces the full density-matrix simulation (benchmarks, cross-checks);
* ``detection_eta`` (loss before detection) and ``detector_efficiency`` (an inefficient homodyne
  detector is a perfect one behind a beamsplitter of transmissivity ``eta_d``) compose into one
  readout transmissivity ``eta_r = detection_eta * detector_efficiency``. Loss on other modes
  does not change a mode's reduced state, so it is applied to each mode's reduced dm
  ``(B, D, D)`` only; for the exact readout it is the identity ``Tr(x E(rho)) = sqrt(eta_r)
  Tr(x rho)``, which holds exactly in the truncated basis too (``E_k`` never leaves it).

**Finite-shot readout** (``shots = N``). Each mode's ``<x>`` is replaced by the mean of ``N``
homodyne outcomes drawn from that mode's x-quadrature density (:func:`hybridcv.fock.mixed.
sample_homodyne`; the detector sees the normalised state, so the sample mean estimates
``<x>/Tr rho``, not the paper's unnormalised ``<x>``: the two agree to 1 % while the trace
stays >= 0.99, as at initialisation inside a_max; training can lower the trace, e.g. to 0.83
for network A at cutoff 11, see ``hybridcv cutoff-study``).
Gradient: straight-through, ``xq = exact + stop_gradient(sample_mean - exact)``: the forward
value is the shot-noisy readout (an unbiased estimate of the normalised ``<x>``) and the backward
pass uses the Jacobian of the exact expectation. With a fixed key the samples are reproducible;
the trainer passes a fresh key every step (and ``PRNGKey(0)`` for its evaluation passes).

**Noise-aware training** (:func:`make_param_noise`): every step the forward pass sees the weights
plus fresh Gaussian noise ``N(0, sigma^2)`` with the paper's Eq. 2 ranges,
``sigma = R / (2^ENOB - 1)``: dense kernels and biases ``R = 2``, phases/angles/Kerr ``R = 2 pi``,
amplitudes ``r, a``: ``R = max(|r|, |a|)`` of the *current* weights (stop-gradient). It reuses
:func:`hybridcv.noise.sigma_tree` and :func:`hybridcv.noise.perturb`. The gradient of the
perturbed weights with respect to the clean ones is the identity (the noise is additive and its
scale carries no gradient), so the update is the gradient of the loss at the noisy point.

Usage::

    fwd = make_forward(spec, a_max, loss=0.9, detector_efficiency=0.95, shots=100)
    Trainer(spec, config, data, a_max, forward_fn=fwd, param_noise=make_param_noise(6.0))
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock import measure, mixed
from hybridcv.fock.circuit import product_ket
from hybridcv.models.hybrid import Forward, cv_layers, encode, encoded_kets, readout
from hybridcv.models.network import forward as plain_forward
from hybridcv.models.spec import HybridSpec, Spec

SHOT_KEY_SALT = 0x5407  # folded into the step key so shot noise and weight noise are independent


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


METHODS = ("auto", "dm")


def lossy_forward(spec: HybridSpec, params: dict, x: jax.Array, a_max: float,
                  model: LossModel, key: jax.Array | None = None,
                  n_grid: int = mixed.DEFAULT_GRID, method: str = "auto") -> Forward:
    """Forward pass of a hybrid network under ``model``; ``Forward(probs, xq, trace)``.

    ``method="dm"`` runs the whole circuit on density matrices (from the encoded product state
    on). ``"auto"`` gives the same result cheaper: the state stays a ket up to the first loss,
    and the loss after the *last* layer is applied to each mode's reduced dm, since tracing out
    the other modes commutes with (trace-preserving) loss on them: ``Tr_{j!=k} E^{(all)}(rho) =
    E^{(k)}(rho_k)``. So a one-layer network with loss never forms its ``D^{2M}`` dm. ``key`` is
    needed only for a finite-shot readout. Shapes as in
    :func:`hybridcv.models.hybrid.hybrid_forward`.
    """
    if method not in METHODS:
        raise ValueError(f"method {method!r} not in {list(METHODS)}")
    enc = encode(spec, params, x, a_max)
    kets = encoded_kets(spec, enc)  # (B, M, D)
    m, eta = spec.modes, model.layer_eta
    readout_eta = model.readout_eta
    if model.has_layer_loss and method == "dm":
        dm = mixed.product_dm([mixed.ket_to_dm(kets[:, w]) for w in range(m)])
        dm = cv_layers(spec, params["cv"], dm, layout="dm",
                       after_layer=lambda s: mixed.apply_loss_all(s, eta))
        tr = mixed.trace(dm)
        rhos = jnp.stack([mixed.reduced_dm(dm, k) for k in range(m)], axis=1)  # (B, M, D, D)
    elif model.has_layer_loss and spec.layers > 1:
        spec1 = dataclasses.replace(spec, layers=1)

        def layer(i):
            return jax.tree_util.tree_map(lambda a: a[i:i + 1], params["cv"])

        ket = cv_layers(spec1, layer(0), product_ket([kets[:, w] for w in range(m)]))
        dm = mixed.ket_to_dm(ket)
        for i in range(1, spec.layers):  # loss after layer i-1, then layer i on the dm
            dm = cv_layers(spec1, layer(i), mixed.apply_loss_all(dm, eta),
                           layout="dm")
        tr = mixed.trace(dm)
        rhos = jnp.stack([mixed.reduced_dm(dm, k) for k in range(m)], axis=1)
        readout_eta = readout_eta * eta
    else:
        ket = cv_layers(spec, params["cv"], product_ket([kets[:, w] for w in range(m)]))
        tr = measure.trace(ket)
        readout_eta = readout_eta * eta  # loss after the only/last layer, moved to the readout
        if model.shots is None:
            # Tr(x E(rho_k)) = sqrt(eta) Tr(x rho_k) exactly (module docstring)
            xq = measure.quad_x_all(ket) * np.sqrt(readout_eta)
            return readout(params, xq, tr)
        rhos = jnp.stack([mixed.ket_reduced_dm(ket, k) for k in range(m)], axis=1)
    if readout_eta < 1.0:
        rhos = mixed.apply_loss_single(rhos, readout_eta)
    xq = mixed.mode_moments(rhos)["quad_x"]
    if model.shots is not None:
        if key is None:
            raise ValueError("a finite-shot readout needs a PRNG key")
        k = jax.random.fold_in(key, SHOT_KEY_SALT)
        samples = mixed.sample_homodyne(k, rhos, model.shots, n_grid)
        xq = xq + jax.lax.stop_gradient(jnp.mean(samples, axis=-1) - xq)
    return readout(params, xq, tr)


def make_forward(spec: Spec, a_max: float | None, loss: float = 1.0,
                 detector_efficiency: float = 1.0, shots: int | None = None,
                 detection_loss: float = 1.0, n_grid: int = mixed.DEFAULT_GRID,
                 method: str = "auto") -> Callable:
    """A ``forward_fn(params, x, key) -> Forward`` for :class:`hybridcv.train.loop.Trainer`.

    ``loss``: transmissivity after each CV layer; ``detection_loss``: transmissivity before
    detection; ``detector_efficiency``: homodyne efficiency; ``shots``: N-shot readout (None =
    exact); ``method``: ``"auto"`` or ``"dm"`` (see :func:`lossy_forward`). With every setting
    ideal it is the plain forward pass. Classical specs accept only ideal settings
    (``ValueError`` otherwise).
    """
    model = LossModel(loss, detection_loss, detector_efficiency, shots)
    if not isinstance(spec, HybridSpec):
        if not model.ideal:
            raise ValueError("--loss, --detector-efficiency and --shots apply to hybrid "
                             f"networks only, not to a {spec.kind} network")
        return lambda p, x, key: plain_forward(spec, p, x, a_max)
    if a_max is None:
        raise ValueError("a hybrid network needs a resolved a_max (see resolve_a_max)")
    if model.ideal:
        return lambda p, x, key: plain_forward(spec, p, x, a_max)
    if method not in METHODS:
        raise ValueError(f"method {method!r} not in {list(METHODS)}")
    return lambda p, x, key: lossy_forward(spec, p, x, a_max, model, key, n_grid, method)


#: the record options that change the network at inference (weight noise is training only)
INFERENCE_KEYS = ("loss", "detector_efficiency", "shots")


def inference_options(options: Mapping[str, Any] | None) -> tuple[tuple[str, Any], ...]:
    """The inference settings among a record's ``options``, as sorted, hashable pairs (a static
    argument of jitted code); ``()`` for a plain run."""
    return tuple(sorted((k, v) for k, v in (options or {}).items() if k in INFERENCE_KEYS))


def forward_for(spec: Spec, a_max: float | None,
                options: Mapping[str, Any] | tuple | None = None) -> Callable:
    """:func:`make_forward` of the network a run was trained with, from its record ``options``
    (or :func:`inference_options` pairs): ``forward_fn(params, x, key) -> Forward``."""
    return make_forward(spec, a_max, **dict(inference_options(dict(options or ()))))


# ---- noise-aware training ------------------------------------------------------------------
def make_param_noise(bits: float, group: str = "all") -> Callable:
    """``param_noise(key, params) -> params + N(0, sigma^2)`` with ``sigma = R / (2^bits - 1)``
    per leaf (paper Eq. 2 ranges, module docstring), fresh for every key. ``group`` restricts the
    noise to one parameter group of :mod:`hybridcv.noise.groups` (the rest get exactly none)."""
    from hybridcv.noise import check_bits, perturb, sigma_tree

    check_bits(bits)
    bits = float(bits)

    def param_noise(key: jax.Array, params: Any) -> Any:
        sig = sigma_tree(jax.lax.stop_gradient(params), bits, group, other_bits=math.inf)
        return perturb(key, params, sig)

    return param_noise


BEYOND_KEYS = ("loss", "detector_efficiency", "shots", "train_noise_bits")


def record_options(kind: str, loss: float = 1.0, detector_efficiency: float = 1.0,
                   shots: int | None = None, train_noise_bits: float | None = None) -> dict:
    """The non-default beyond-the-paper settings of a run, as stored in its record and hashed
    into its run id (an ideal run keeps its plain run id). Loss, detector efficiency and shots
    act on hybrid networks only; weight noise during training on both kinds."""
    options: dict[str, Any] = {}
    if kind == "hybrid":
        model = LossModel(loss, 1.0, detector_efficiency, shots)
        if model.layer_eta < 1.0:
            options["loss"] = model.layer_eta
        if model.detector_efficiency < 1.0:
            options["detector_efficiency"] = model.detector_efficiency
        if model.shots is not None:
            options["shots"] = model.shots
    if train_noise_bits is not None:
        if isinstance(train_noise_bits, bool) or not isinstance(train_noise_bits, (int, float)) \
                or not train_noise_bits > 0:
            raise ValueError(f"train_noise_bits must be a number > 0, got {train_noise_bits!r}")
        options["train_noise_bits"] = float(train_noise_bits)
    return options


def trainer_kwargs(spec: Spec, a_max: float | None, loss: float = 1.0,
                   detector_efficiency: float = 1.0, shots: int | None = None,
                   train_noise_bits: float | None = None) -> tuple[dict, dict]:
    """``(trainer_kwargs, options)`` for :func:`hybridcv.train.run.train_records`: the
    ``forward_fn``/``param_noise`` hooks and the record options (only non-default settings, so
    an ideal run keeps its plain run id)."""
    kwargs: dict[str, Any] = {}
    model = LossModel(loss, 1.0, detector_efficiency, shots)
    if not model.ideal:
        kwargs["forward_fn"] = make_forward(spec, a_max, loss, detector_efficiency, shots)
    if train_noise_bits is not None:
        kwargs["param_noise"] = make_param_noise(train_noise_bits)
    kind = "hybrid" if model.ideal else getattr(spec, "kind", "hybrid")
    options = record_options(kind, loss, detector_efficiency, shots, train_noise_bits)
    return kwargs, options


# ---- evaluation ----------------------------------------------------------------------------
def accuracy_vs_shots(spec: HybridSpec, params: dict, a_max: float, x: Any, y: Any,
                      shots: Sequence[int | None], repeats: int = 5, seed: int = 0,
                      loss: float = 1.0, detector_efficiency: float = 1.0) -> list[dict]:
    """Accuracy of trained ``params`` on ``(x, y)`` read out with N shots, for each N of
    ``shots`` (``None`` = exact), over ``repeats`` independent shot keys: one row per N with the
    mean and sd (``ddof=1``) of the accuracy."""
    x = jnp.asarray(x, jnp.float32)
    y = jnp.asarray(y)
    rows = []
    for n in shots:
        fwd = jax.jit(make_forward(spec, a_max, loss, detector_efficiency, n))
        reps = 1 if n is None else repeats
        accs = []
        for r in range(reps):
            probs = fwd(params, x, jax.random.PRNGKey(seed * 1000 + r)).probs
            accs.append(float(jnp.mean(jnp.argmax(probs, -1) == y)))
        a = np.asarray(accs)
        rows.append({"shots": n, "acc_mean": float(a.mean()),
                     "acc_sd": float(a.std(ddof=1)) if a.size > 1 else 0.0, "repeats": reps})
    return rows
