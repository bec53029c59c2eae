"""Forward functions: the variants of the one forward pass that training and evaluation call.

A forward function is ``forward(params, x, key) -> Forward`` (``key`` draws shot noise; the
plain variants ignore it). :func:`make_forward` picks the variant from a network spec, a
:class:`~hybridcv.models.lossy.LossModel` and a gradient method:

* plain: :func:`hybridcv.models.network.forward` (hybrid or classical);
* lossy / finite-shot: :func:`hybridcv.models.hybrid.hybrid_forward` with the loss model;
* parameter shift: :func:`hybridcv.models.param_shift.parameter_shift_forward`, the same values
  with the quantum layer's gradient from shifted circuits only.

All of them run the same quantum pass (:func:`hybridcv.models.hybrid.quantum_layer`).
"""

from __future__ import annotations

from collections.abc import Callable

import jax

from hybridcv.fock.homodyne import DEFAULT_GRID
from hybridcv.models.hybrid import Forward, hybrid_forward
from hybridcv.models.lossy import IDEAL, METHODS, LossModel
from hybridcv.models.network import forward as plain_forward
from hybridcv.models.param_shift import parameter_shift_forward
from hybridcv.models.spec import HybridSpec, Spec, require_a_max

#: how the quantum layer is differentiated: backpropagation through the simulation, or the
#: hardware-compatible parameter-shift rules (docs/method.md A19)
GRADIENTS = ("autodiff", "parameter_shift")

ForwardFn = Callable[[dict, jax.Array, jax.Array | None], Forward]


def make_forward(spec: Spec, a_max: float | None, loss: LossModel | None = None,
                 gradient: str = "autodiff", n_grid: int = DEFAULT_GRID,
                 method: str = "auto") -> ForwardFn:
    """The forward function of ``spec`` under ``loss`` (None: ideal) with ``gradient``.

    ``a_max=None`` takes ``spec.a_max``. ``ValueError`` for a lossy or parameter-shift classical
    network (no photons, no quantum layer), a hybrid one with neither ``a_max`` nor
    ``spec.a_max``, parameter shift combined with loss or
    shots (the shift rules are for the ideal circuit), or an unknown gradient or method.
    """
    loss = IDEAL if loss is None else loss
    if gradient not in GRADIENTS:
        raise ValueError(f"gradient {gradient!r} not in {list(GRADIENTS)}")
    if method not in METHODS:
        raise ValueError(f"method {method!r} not in {list(METHODS)}")
    if not isinstance(spec, HybridSpec):
        if not loss.ideal:
            raise ValueError("--loss, --detector-efficiency and --shots apply to hybrid "
                             f"networks only, not to a {spec.kind} network")
        if gradient != "autodiff":
            raise ValueError(f"gradient {gradient!r} needs a hybrid spec (a {spec.kind} "
                             "network has no quantum layer)")
        return lambda p, x, key: plain_forward(spec, p, x)
    a_max = require_a_max(spec, a_max, "make_forward")
    if gradient == "parameter_shift":
        if not loss.ideal:
            raise ValueError("gradient 'parameter_shift' needs the ideal circuit: no --loss, "
                             "--detector-efficiency or --shots")
        return lambda p, x, key: parameter_shift_forward(spec, p, x, a_max)
    if loss.ideal:
        return lambda p, x, key: plain_forward(spec, p, x, a_max)
    return lambda p, x, key: hybrid_forward(spec, p, x, a_max, loss, key, n_grid, method)
