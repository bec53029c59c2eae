"""The reference op-list format (``hybridcv.fock.simulate``) to and from a
:class:`~hybridcv.circuits.Circuit`.

An op is ``{"gate": name, "params": [...], "modes": [...]}`` (tests/data/README.md). Accepted by
:func:`append_ops`: every operation name of :data:`hybridcv.circuits.ops.OPERATIONS` with its
parameters in SF's order (defaults may be left out), and the reference blocks
``Interferometer`` (PennyLane angles: ``{"theta", "phi", "varphi"}``), ``CVNeuralNetLayer`` and
``HybridEncoding`` (dicts of per-wire lists), which are expanded into their primitive gates
exactly as :func:`hybridcv.fock.simulate` expands them. An unknown gate name, bad modes
or values are a one-line ``ValueError``/``TypeError`` naming the op's index and gate.

:func:`to_ops` writes the same format back: one dict per operation (``PennyLaneInterferometer``
as the reference ``Interferometer`` block, ``Interferometer(U)`` as its decomposition into
``BSgate``/``Rgate``; a ``Vgate`` with a non-default grid carries ``"gamma_max"``). For a circuit
of reference gates only, the output is accepted by :func:`hybridcv.fock.simulate` and
``Circuit.from_ops(to_ops(c), ...)`` equals ``c``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hybridcv.circuits import ops as O
from hybridcv.fock.circuit import cv_layer_ops, hybrid_encoding_ops
from hybridcv.fock.gates_sf import DEFAULT_GAMMA_MAX
from hybridcv.fock.op_list import BLOCK_KEYS, iter_op_dicts

#: the names :func:`append_ops` accepts
KNOWN_GATES = sorted((set(O.OPERATIONS) - {"PennyLaneInterferometer"}) | set(BLOCK_KEYS))


def _make(name: str, params: Any, extra: Mapping[str, Any]) -> O.Operation:
    cls = O.OPERATIONS[name]
    if isinstance(params, Mapping):
        raise TypeError(f"params must be a list of values, got a dict {sorted(params)}")
    if params is None:
        params = []
    if not isinstance(params, Sequence) or isinstance(params, str):
        raise TypeError(f"params must be a list of values, got {params!r}")
    params = list(params)
    if name == "Fock" and params and isinstance(params[0], float) and params[0].is_integer():
        params[0] = int(params[0])
    kwargs = {"gamma_max": extra["gamma_max"]} if name == "Vgate" and "gamma_max" in extra else {}
    try:
        return cls(*params, **kwargs)
    except TypeError as exc:
        if "positional argument" in str(exc) or "takes" in str(exc):
            raise TypeError(f"takes parameters {cls.param_names}, got {params!r}") from None
        raise


def _block_ops(gate: str, prm: Any, modes: tuple[int, ...]) -> list[O.Operation]:
    spec = BLOCK_KEYS[gate]
    if not isinstance(prm, Mapping) or set(prm) != set(spec):
        got = sorted(prm) if isinstance(prm, Mapping) else prm
        raise ValueError(f"params must be a dict with keys {sorted(spec)}, got {got!r}")
    m = len(modes)
    sizes = {"K": m * (m - 1) // 2, "M": m}
    for k, kind in spec.items():
        n = len(prm[k]) if hasattr(prm[k], "__len__") else -1
        if n != sizes[kind]:
            raise ValueError(f"{k} needs {sizes[kind]} value(s), got {prm[k]!r}")
    if gate == "Interferometer":
        op = O.PennyLaneInterferometer(prm["theta"], prm["phi"], prm["varphi"])
        return [op.on(*modes)]
    prims = (cv_layer_ops(prm, modes) if gate == "CVNeuralNetLayer"
             else hybrid_encoding_ops(prm, modes, order="DSK"))
    return [O.OPERATIONS[p.gate](*p.params).on(*p.modes) for p in prims]


def append_ops(circuit: Any, ops: Any) -> Any:
    """Append an op list (module docstring) to ``circuit`` and return it; every op is validated
    as it is added, errors name ``op i (gate)``. ``Circuit.from_ops(ops, n_modes, cutoff)`` is
    this on a new circuit."""
    for i, d, gate in iter_op_dicts(ops, KNOWN_GATES):
        modes = d.get("modes")
        if not isinstance(modes, Sequence) or isinstance(modes, str):
            raise TypeError(f"op {i} ({gate}): 'modes' must be a list of ints, got {modes!r}")
        try:
            if gate in BLOCK_KEYS:
                circuit._check_modes(O.PennyLaneInterferometer((), (), ()), list(modes))
                for op in _block_ops(gate, d.get("params"), tuple(int(m) for m in modes)):
                    circuit.append(op)
            else:
                circuit.append(_make(gate, d.get("params"), d), *modes)
        except (TypeError, ValueError) as exc:
            msg = str(exc)
            raise type(exc)(f"op {i} ({gate}): {msg.removeprefix(gate + ': ')}") from None
    return circuit


def _value(v: Any) -> Any:
    if isinstance(v, O.Param) or O.is_traced(v):
        return v
    arr = np.asarray(v)
    return arr.item() if arr.ndim == 0 else v


def to_ops(circuit: Any) -> list[dict]:
    """The op list of ``circuit`` (module docstring)."""
    out: list[dict] = []
    for op in circuit.ops:
        modes = list(op.modes)
        if isinstance(op, O.PennyLaneInterferometer):
            prm = {k: (list(v) if isinstance(v, tuple) else v)
                   for k, v in zip(op.param_names, op.params, strict=True)}
            out.append({"gate": "Interferometer", "params": prm, "modes": modes})
        elif isinstance(op, O.Interferometer):
            for p in op.decomposition():
                out.append({"gate": p.gate, "params": [float(x) for x in p.params],
                            "modes": list(p.modes)})
        else:
            d = {"gate": op.name, "params": [_value(v) for v in op.params], "modes": modes}
            if isinstance(op, O.Vgate) and op.gamma_max != DEFAULT_GAMMA_MAX:
                d["gamma_max"] = op.gamma_max
            out.append(d)
    return out
