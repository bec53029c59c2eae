"""Run options: how a run differs from the paper's ideal network (docs/method.md §11).

:class:`RunOptions` is the one home of the beyond-the-paper settings — photon loss after each CV
layer, detector efficiency, a finite-shot readout, noise-aware training — for every front end
(the CLI flags, a study's ``[beyond]`` table, a worker's task, a record's ``options``). It
validates on construction (errors name the option and the allowed range), turns into the
``options`` of a record and back, and gives the forward function the network runs with
(:meth:`RunOptions.forward`). The weight-noise hook of noise-aware training is built from
:attr:`RunOptions.train_noise_bits` by :func:`hybridcv.noise.training_noise`, next to the noise
model it uses.

Only settings that differ from the default enter a record (and its run id), so a plain run keeps
its plain run id.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from hybridcv.models.forward import ForwardFn, make_forward
from hybridcv.models.lossy import LossModel
from hybridcv.models.spec import Spec


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class RunOptions:
    """Beyond-the-paper settings of a run; the defaults are the paper's ideal network.

    ``loss``: transmissivity in [0, 1] of the pure-loss channel after each CV layer (hybrid
    only); ``detector_efficiency``: homodyne detection efficiency in [0, 1] (hybrid only);
    ``shots``: an N-shot homodyne readout instead of the exact ``<x>`` (hybrid only);
    ``train_noise_bits``: fresh Gaussian weight noise at this many effective bits (> 0) on every
    training step (both kinds).
    """

    loss: float = 1.0
    detector_efficiency: float = 1.0
    shots: int | None = None
    train_noise_bits: float | None = None

    def __post_init__(self) -> None:
        for name in ("loss", "detector_efficiency"):
            v = _number(name, getattr(self, name))
            if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"{name} must be a transmissivity in [0, 1], got "
                                 f"{getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        if self.shots is not None:
            if isinstance(self.shots, bool) or not isinstance(self.shots, (int, np.integer)):
                raise TypeError(f"shots must be an integer >= 1, got {self.shots!r}")
            if self.shots < 1:
                raise ValueError(f"shots must be >= 1, got {self.shots}")
            object.__setattr__(self, "shots", int(self.shots))
        if self.train_noise_bits is not None:
            bits = _number("train_noise_bits", self.train_noise_bits)
            if not bits > 0:  # also NaN
                raise ValueError(f"train_noise_bits must be > 0 (effective bits), got "
                                 f"{self.train_noise_bits!r}")
            object.__setattr__(self, "train_noise_bits", bits)

    # ---- construction ----------------------------------------------------------------------
    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The option names, in record order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_record(cls, options: Mapping[str, Any] | None) -> RunOptions:
        """The options of a record's (or a study's ``[beyond]``) ``options`` dict; unknown keys
        are a ``ValueError`` naming them."""
        options = dict(options or {})
        unknown = sorted(k for k in options if k not in cls.keys())
        if unknown:
            raise ValueError(f"unknown run option(s) {', '.join(map(repr, unknown))}; allowed: "
                             f"{', '.join(cls.keys())}")
        return cls(**options)

    @classmethod
    def from_settings(cls, **settings: Any) -> RunOptions:
        """Options from keyword settings where ``None`` means "the default" (CLI flags)."""
        return cls.from_record({k: v for k, v in settings.items() if v is not None})

    def to_record(self) -> dict[str, Any]:
        """The non-default settings, as stored in a record's ``options`` and hashed into its
        run id (``{}`` for the paper's network)."""
        out: dict[str, Any] = {}
        if self.loss < 1.0:
            out["loss"] = self.loss
        if self.detector_efficiency < 1.0:
            out["detector_efficiency"] = self.detector_efficiency
        if self.shots is not None:
            out["shots"] = self.shots
        if self.train_noise_bits is not None:
            out["train_noise_bits"] = self.train_noise_bits
        return out

    # ---- what they mean --------------------------------------------------------------------
    @property
    def physical(self) -> bool:
        """True when the network itself differs (loss, detector efficiency or shots)."""
        return self.loss < 1.0 or self.detector_efficiency < 1.0 or self.shots is not None

    @property
    def plain(self) -> bool:
        """True for the paper's network trained the paper's way."""
        return not self.physical and self.train_noise_bits is None

    def for_kind(self, kind: str) -> RunOptions:
        """The options that act on a network of ``kind``: a classical network has no photons,
        so it keeps only the weight noise."""
        if kind == "hybrid":
            return self
        return RunOptions(train_noise_bits=self.train_noise_bits)

    def inference(self) -> RunOptions:
        """The options that define the network at evaluation (weight noise is training only)."""
        return replace(self, train_noise_bits=None)

    @property
    def loss_model(self) -> LossModel:
        """The physics of the network: :class:`~hybridcv.models.lossy.LossModel` with the loss
        after each layer, the detector efficiency and the shots."""
        return LossModel(self.loss, 1.0, self.detector_efficiency, self.shots)

    def forward(self, spec: Spec, a_max: float | None,
                gradient: str = "autodiff") -> ForwardFn:
        """The forward function ``(params, x, key) -> Forward`` of ``spec`` under these options
        (:func:`hybridcv.models.forward.make_forward`); ``ValueError`` for loss or shots on a
        classical network."""
        return make_forward(spec, a_max, self.loss_model, gradient)
