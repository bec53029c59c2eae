"""The reference op-list format: ``[{"gate": "Dgate", "params": [r, phi], "modes": [m]}, ...]``
(the ``ops`` field of the reference cases, tests/data/README.md; docs/circuits.md), parsed and
checked up front so that a mistake is a ``ValueError``/``TypeError`` naming the op and the value,
never a traceback from inside JAX, and expanded into the primitive gates of
:mod:`hybridcv.fock.circuit`.

Primitive gates take a list of real parameters; the three block ops ``Interferometer``,
``CVNeuralNetLayer`` and ``HybridEncoding`` take dicts of parameter lists (:data:`BLOCK_KEYS`:
``K = M(M-1)/2`` entries per interferometer angle list, ``M`` per wire list). Run by
:mod:`hybridcv.fock.simulation`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock.circuit import (
    PRIMITIVE_ARITY,
    Op,
    cv_layer_ops,
    hybrid_encoding_ops,
    interferometer_ops,
)
from hybridcv.fock.conventions import LOSS_GATE

BLOCK_KEYS: dict[str, dict[str, str]] = {
    # block: {param name: "K" (M(M-1)/2 entries) or "M" (one per wire)}
    "Interferometer": {"theta": "K", "phi": "K", "varphi": "M"},
    "CVNeuralNetLayer": {
        "theta_1": "K", "phi_1": "K", "varphi_1": "M", "r": "M", "phi_r": "M",
        "theta_2": "K", "phi_2": "K", "varphi_2": "M", "a": "M", "phi_a": "M", "k": "M",
    },
    "HybridEncoding": {"a": "M", "phi_a": "M", "r": "M", "phi_r": "M", "kappa": "M"},
}
ALLOWED_GATES = sorted(PRIMITIVE_ARITY) + sorted(BLOCK_KEYS) + [LOSS_GATE]


def _check_modes(op_i: int, gate: str, modes: Any, n_modes: int, count: int | None) -> tuple:
    where = f"op {op_i} ({gate})"
    if not isinstance(modes, Sequence) or isinstance(modes, str):
        raise TypeError(f"{where}: 'modes' must be a list of ints, got {modes!r}")
    for m in modes:
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)):
            raise TypeError(f"{where}: mode {m!r} is not an int")
        if not 0 <= m < n_modes:
            raise ValueError(f"{where}: mode {m} out of range; allowed 0..{n_modes - 1}")
    if len(set(modes)) != len(modes):
        raise ValueError(f"{where}: the same mode appears twice in modes={list(modes)}")
    if count is not None and len(modes) != count:
        raise ValueError(f"{where}: needs {count} mode(s), got modes={list(modes)}")
    if count is None and len(modes) < 1:
        raise ValueError(f"{where}: needs at least one wire, got modes={list(modes)}")
    return tuple(int(m) for m in modes)


def check_values(where: str, name: str, values: Any, length: int) -> list[float]:
    arr = np.asarray(values, dtype=object)
    if arr.ndim != 1 or len(arr) != length:
        raise ValueError(f"{where}: {name} needs {length} value(s), got {values!r}")
    out = []
    for v in arr:
        if hasattr(v, "ndim") and getattr(v, "ndim", 1) == 0 and not isinstance(v, bool):
            v = np.asarray(v).item()  # 0-d numpy / JAX arrays
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise TypeError(f"{where}: {name} value {v!r} is not a real number")
        if not math.isfinite(float(v)):
            raise ValueError(f"{where}: {name} value {v!r} is not finite")
        out.append(float(v))
    return out


def is_traced(v: Any) -> bool:
    return isinstance(v, jax.core.Tracer)


def check_jax_values(where: str, name: str, values: Any, length: int) -> list[Any]:
    """:func:`check_values` for :func:`simulate_jax`: a list (or 1-d array) of ``length`` real
    scalars, any of which may be a traced JAX value (checked for shape and dtype only; the
    concrete ones as in :func:`check_values`). Returns the values themselves, so gradients
    flow through them."""
    shape = getattr(values, "shape", None)
    if shape is not None:
        if tuple(shape) != (length,):
            raise ValueError(f"{where}: {name} needs {length} value(s), got an array of shape "
                             f"{tuple(shape)}")
        items = [values[i] for i in range(length)]
    elif isinstance(values, Sequence) and not isinstance(values, str):
        if len(values) != length:
            raise ValueError(f"{where}: {name} needs {length} value(s), got {values!r}")
        items = list(values)
    else:
        raise ValueError(f"{where}: {name} needs {length} value(s), got {values!r}")
    out = []
    for v in items:
        if is_traced(v):
            if v.shape != () or jnp.iscomplexobj(v):
                raise TypeError(f"{where}: {name} value {v!r} is not a real scalar "
                                f"(shape {v.shape}, dtype {v.dtype})")
            out.append(v)
        else:
            out.append(check_values(where, name, [v], 1)[0])
    return out


def parse_ops(ops: Any, n_modes: int) -> list[tuple[str, tuple[int, ...], Any]]:
    """Validate a reference-format op list; returns ``(gate, modes, params)`` per op.

    ``params`` is a list of floats for primitives and a dict of float lists for blocks.
    """
    return parse_checked(ops, n_modes, check_values)


def iter_op_dicts(ops: Any, allowed: Sequence[str]) -> Iterator[tuple[int, Mapping[str, Any],
                                                                       str]]:
    """``(i, op, gate)`` for each op of an op list, after the checks every reader of the format
    makes (:func:`parse_ops`, :func:`hybridcv.circuits.convert.append_ops`): a list of dicts,
    each with a ``gate`` in ``allowed``; a ``TypeError``/``ValueError`` naming ``op i``
    otherwise."""
    if not isinstance(ops, Sequence) or isinstance(ops, (str, bytes)):
        raise TypeError(f"ops must be a list of op dicts, got {type(ops).__name__}")
    for i, op in enumerate(ops):
        if not isinstance(op, Mapping) or "gate" not in op:
            raise TypeError(f"op {i} must be a dict with 'gate', 'params', 'modes'; got {op!r}")
        gate = op["gate"]
        if gate not in allowed:
            raise ValueError(f"op {i}: unknown gate {gate!r}; allowed: {', '.join(allowed)}")
        yield i, op, gate


def parse_checked(ops: Any, n_modes: int, check: Any) -> list[tuple[str, tuple[int, ...], Any]]:
    """:func:`parse_ops` with the value check ``check(where, name, values, length) -> list``."""
    parsed = []
    for i, op, gate in iter_op_dicts(ops, ALLOWED_GATES):
        where = f"op {i} ({gate})"
        if gate in PRIMITIVE_ARITY or gate == LOSS_GATE:
            n_par, n_md = PRIMITIVE_ARITY.get(gate, (1, 1))
            modes = _check_modes(i, gate, op.get("modes"), n_modes, n_md)
            params = check(where, "params", op.get("params"), n_par)
            if gate == LOSS_GATE and not is_traced(params[0]) and not 0.0 <= params[0] <= 1.0:
                raise ValueError(f"{where}: transmissivity T={params[0]!r} outside [0, 1]")
        else:
            modes = _check_modes(i, gate, op.get("modes"), n_modes, None)
            prm = op.get("params")
            spec = BLOCK_KEYS[gate]
            if not isinstance(prm, Mapping) or set(prm) != set(spec):
                got = sorted(prm) if isinstance(prm, Mapping) else prm
                raise ValueError(f"{where}: params must be a dict with keys {sorted(spec)}, "
                                 f"got {got!r}")
            m = len(modes)
            sizes = {"K": m * (m - 1) // 2, "M": m}
            params = {k: check(where, k, prm[k], sizes[spec[k]]) for k in spec}
        parsed.append((gate, modes, params))
    return parsed


def expand(parsed: Sequence[tuple[str, tuple[int, ...], Any]], params: Sequence[Any]) -> list[Op]:
    """Expand parsed ops (with ``params`` replaced by traced arrays) into primitive :class:`Op`."""
    out: list[Op] = []
    for (gate, modes, _), prm in zip(parsed, params, strict=True):
        if gate == "Interferometer":
            out += interferometer_ops(prm["theta"], prm["phi"], prm["varphi"], modes)
        elif gate == "CVNeuralNetLayer":
            out += cv_layer_ops(prm, modes)
        elif gate == "HybridEncoding":
            out += hybrid_encoding_ops(prm, modes, order="DSK")
        else:
            out.append(Op(gate, modes, tuple(prm)))
    return out


def to_arrays(parsed, rdt) -> list:
    """The ops' parameters as arrays of the real dtype; ``ValueError`` naming the op whose value
    the dtype cannot represent (no numpy overflow warning)."""
    big = float(np.finfo(rdt).max)
    out = []
    for i, (gate, _, p) in enumerate(parsed):
        values = [v for vs in p.values() for v in vs] if isinstance(p, dict) else list(p)
        for v in values:
            if abs(float(v)) > big:
                raise ValueError(f"op {i} ({gate}): value {v!r} overflows {np.dtype(rdt).name} "
                                 f"(largest {big:.3g}); use a smaller value or complex128")
        if isinstance(p, dict):
            out.append({k: jnp.asarray(v, dtype=rdt) for k, v in p.items()})
        else:
            out.append([jnp.asarray(v, dtype=rdt) for v in p])
    return out
