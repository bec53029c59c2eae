"""Strawberry Fields Blackbird text for a hybrid network's quantum part, and a parser for it.

The program is the primitive op list of :mod:`hybridcv.fock.circuit`: per mode the encoding
gates (``encoding_order``, default S, D, K), then L CV layers expanded as PennyLane's
``CVNeuralNetLayers`` (beamsplitters on increasing mode pairs ``[j, j+1]``, so the Strawberry
Fields 0.23 ``BSgate | (q[j], q[0])`` pitfall never arises). Syntax (Blackbird grammar 1.0,
``XanaduAI/blackbird`` ``src/blackbird.g4``)::

    name hybridcv_<run id>
    version 1.0
    target fock (cutoff_dim=11)
    Sgate({enc0_r}, {enc0_phi_r}) | 0
    BSgate(0.78539818525314331, 1.5707963705062866) | [0, 1]
    MeasureHomodyne(phi=0.0) | 0                      # only with measure=True

Numbers are written with ``repr(float(v))``, which round-trips every float32 and float64 value
exactly. Encoding parameters are either numbers (one input sample) or Blackbird free parameters
``{enc<m>_<key>}``, key in ``r, phi_r, a, phi_a, kappa`` (Strawberry Fields binds them with
``eng.run(prog, args={...})``). The readout of the paper is ``<x_k>`` (hbar = 2) on every mode,
the mean of ``MeasureHomodyne(phi=0)`` samples; it is written as comments unless ``measure``.

:func:`parse_blackbird` reads back exactly the subset written here (header, comments, the five
primitive gates with number or free-parameter arguments, ``Measure*`` statements) into the
reference op format of :func:`hybridcv.fock.simulate`; anything else is a
``ValueError`` naming the line.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hybridcv.fock.circuit import PRIMITIVE_ARITY, Op, cv_layer_ops, hybrid_encoding_ops
from hybridcv.models.spec import HybridSpec
from hybridcv.models.vocab import CV_NAMES, ENC_KEYS, cv_shapes


@dataclass(frozen=True)
class FreeParameter:
    """A Blackbird free parameter ``{name}``."""

    name: str

    def __str__(self) -> str:
        return "{" + self.name + "}"


def encoding_parameter_names(modes: int) -> list[list[str]]:
    """``[[enc0_r, enc0_phi_r, enc0_a, enc0_phi_a, enc0_kappa], ...]`` per mode."""
    return [[f"enc{m}_{k}" for k in ENC_KEYS] for m in range(modes)]


def network_ops(spec: HybridSpec, cv: Mapping[str, Any], enc: Any | None = None) -> list[Op]:
    """The quantum part as primitive ops: encoding (``enc (M, 5)`` gate parameters of one
    sample, or free parameters if None), then the L CV layers; parameters as Python objects."""
    wires = tuple(range(spec.modes))
    if enc is None:
        names = encoding_parameter_names(spec.modes)
        p = {k: [FreeParameter(names[m][i]) for m in wires] for i, k in enumerate(ENC_KEYS)}
    else:
        e = np.asarray(enc)
        if e.shape != (spec.modes, 5):
            raise ValueError(f"enc must have shape ({spec.modes}, 5), got {e.shape}")
        p = {k: [_scalar(v) for v in e[:, i]] for i, k in enumerate(ENC_KEYS)}
    ops = hybrid_encoding_ops(p, wires, order=spec.encoding_order)
    for layer in range(spec.layers):
        row = {n: [_scalar(v) for v in np.asarray(cv[n])[layer]] for n in CV_NAMES}
        ops += cv_layer_ops(row, wires)
    return ops


def _scalar(v: Any) -> Any:
    return v if isinstance(v, FreeParameter) else float(v)


def ops_to_reference(ops: Sequence[Op]) -> list[dict[str, Any]]:
    """Primitive ops -> the reference dict format ``{"gate", "params", "modes"}``."""
    return [{"gate": op.gate, "params": list(op.params), "modes": list(op.modes)} for op in ops]


def _fmt(v: Any) -> str:
    if isinstance(v, FreeParameter):
        return str(v)
    return repr(float(v))


def to_blackbird(spec: HybridSpec, cv: Mapping[str, Any], a_max: float,
                 enc: Any | None = None, name: str = "hybridcv_network", measure: bool = False,
                 header: Sequence[str] = ()) -> str:
    """Blackbird program text of the quantum part (see the module docstring)."""
    if not re.fullmatch(r"[A-Za-z][0-9A-Za-z_]*", name):
        raise ValueError(f"Blackbird program name {name!r} must match [A-Za-z][0-9A-Za-z_]*")
    m, d = spec.modes, spec.cutoff
    order = " -> ".join(spec.encoding_order)
    lines = [f"# {h}" for h in header]
    lines += [
        f"# hybridcv hybrid network, quantum part: {m} mode(s), {spec.layers} CV layer(s), "
        f"Fock cutoff {d}, hbar = 2, a_max = {a_max!r}",
        f"# encoding per mode: {order}, parameters "
        f"{'of one input sample' if enc is not None else 'free'}; then CVNeuralNetLayers "
        "(U1, S, U2, D, K per layer)",
    ]
    if enc is None:
        lines += [
            "# free parameters {enc<m>_<key>} for mode m, key in r, phi_r, a, phi_a, kappa: with",
            "#   y = x @ dense_in.kernel + dense_in.bias (classical.npz, x the 8 input features)",
            "#   (r, phi_r, a, phi_a, kappa)_m = sigmoid(y[5m:5m+5])",
            "#                                   * (a_max, 2pi, a_max, 2pi, 2pi)",
        ]
        if spec.legacy_block_scaling:
            lines.append("#   (legacy block scaling: see manifest.json 'encoding'.'scale')")
    lines += [f"name {name}", "version 1.0", f"target fock (cutoff_dim={d})", ""]
    ops = network_ops(spec, cv, enc)
    n_enc = 3 * m
    per_layer = (len(ops) - n_enc) // spec.layers
    for i, op in enumerate(ops):
        if i == 0:
            lines.append("# encoding")
        elif i >= n_enc and (i - n_enc) % per_layer == 0:
            lines.append(f"# CV layer {(i - n_enc) // per_layer + 1}")
        args = ", ".join(_fmt(v) for v in op.params)
        modes = (str(op.modes[0]) if len(op.modes) == 1
                 else "[" + ", ".join(map(str, op.modes)) + "]")
        lines.append(f"{op.gate}({args}) | {modes}")
    lines.append("")
    lines.append("# readout: <x_k> = mean of homodyne x samples (phi = 0, hbar = 2) on every mode, "
                 "not renormalised; then dense_out and softmax (classical.npz)")
    for k in range(m):
        lines.append(f"{'' if measure else '# '}MeasureHomodyne(phi=0.0) | {k}")
    return "\n".join(lines) + "\n"


# ---- parsing ---------------------------------------------------------------------------------
@dataclass
class BlackbirdProgram:
    """A parsed program: header, ops in the reference format (params: floats or
    :class:`FreeParameter`), and the measurement statements ``(name, kwargs, modes)``."""

    name: str
    version: str
    target: str | None = None
    target_options: dict[str, Any] = field(default_factory=dict)
    ops: list[dict[str, Any]] = field(default_factory=list)
    measurements: list[tuple[str, dict[str, Any], list[int]]] = field(default_factory=list)

    @property
    def free_parameters(self) -> list[str]:
        seen: list[str] = []
        for op in self.ops:
            for p in op["params"]:
                if isinstance(p, FreeParameter) and p.name not in seen:
                    seen.append(p.name)
        return seen

    @property
    def n_modes(self) -> int:
        modes = [m for op in self.ops for m in op["modes"]]
        modes += [m for _, _, ms in self.measurements for m in ms]
        return max(modes) + 1 if modes else 0

    def bind(self, values: Mapping[str, float]) -> list[dict[str, Any]]:
        """The ops with every free parameter replaced by ``values[name]`` (KeyError naming any
        missing one)."""
        missing = [n for n in self.free_parameters if n not in values]
        if missing:
            raise KeyError(f"no value for free parameter(s) {missing}")
        return [{**op, "params": [float(values[p.name]) if isinstance(p, FreeParameter)
                                  else p for p in op["params"]]} for op in self.ops]


_STATEMENT = re.compile(r"^([A-Za-z][0-9A-Za-z_]*)\s*(?:\((.*)\))?\s*\|\s*(.+)$")
_NAME = re.compile(r"[A-Za-z][0-9A-Za-z_]*")
_NUMBER = re.compile(r"[+-]?\d+(\.\d+)?([eE][+-]?\d+)?")


def _value(text: str, where: str) -> Any:
    t = text.strip()
    if t.startswith("{") and t.endswith("}") and _NAME.fullmatch(t[1:-1].strip()):
        return FreeParameter(t[1:-1].strip())
    if _NUMBER.fullmatch(t):
        return float(t)
    if t in ("True", "False"):
        return t == "True"
    raise ValueError(f"{where}: unsupported argument {t!r} (this parser reads numbers and "
                     "free parameters {name})")


def _modes(text: str, where: str) -> list[int]:
    t = text.strip()
    if (t.startswith("[") and t.endswith("]")) or (t.startswith("(") and t.endswith(")")):
        t = t[1:-1]
    try:
        return [int(m) for m in t.split(",")]
    except ValueError:
        raise ValueError(f"{where}: bad mode list {text.strip()!r}") from None


def parse_blackbird(text: str) -> BlackbirdProgram:
    """Parse the Blackbird subset written by :func:`to_blackbird` (see the module docstring)."""
    name = version = None
    prog: BlackbirdProgram | None = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        where = f"line {lineno}"
        if prog is None:
            if name is None:
                m = re.fullmatch(r"name\s+([A-Za-z][0-9A-Za-z_]*)", line)
                if not m:
                    raise ValueError(f"{where}: a Blackbird program starts with 'name <name>', "
                                     f"got {line!r}")
                name = m.group(1)
                continue
            m = re.fullmatch(r"version\s+(\d+\.\d+)", line)
            if not m:
                raise ValueError(f"{where}: expected 'version <x.y>' after the name, got {line!r}")
            version = m.group(1)
            prog = BlackbirdProgram(name, version)
            continue
        if line.startswith("target") and not prog.ops and prog.target is None:
            m = re.fullmatch(r"target\s+([0-9A-Za-z._]+)\s*(?:\((.*)\))?", line)
            if not m:
                raise ValueError(f"{where}: bad target line {line!r}")
            prog.target = m.group(1)
            for kv in filter(None, (s.strip() for s in (m.group(2) or "").split(","))):
                k, sep, v = kv.partition("=")
                if not sep:
                    raise ValueError(f"{where}: target option {kv!r} is not key=value")
                val = _value(v, where)
                prog.target_options[k.strip()] = int(val) if float(val).is_integer() else val
            continue
        m = _STATEMENT.fullmatch(line)
        if not m:
            raise ValueError(f"{where}: cannot parse {line!r}")
        gate, argtext, modetext = m.groups()
        args, kwargs = [], {}
        for a in filter(None, (s.strip() for s in (argtext or "").split(","))):
            k, sep, v = a.partition("=")
            if sep and _NAME.fullmatch(k.strip()):
                kwargs[k.strip()] = _value(v, where)
            else:
                args.append(_value(a, where))
        modes = _modes(modetext, where)
        if gate.startswith("Measure"):
            prog.measurements.append((gate, kwargs, modes))
            continue
        if gate not in PRIMITIVE_ARITY:
            raise ValueError(f"{where}: gate {gate!r} is outside the exported subset "
                             f"{sorted(PRIMITIVE_ARITY)}")
        n_par, n_modes = PRIMITIVE_ARITY[gate]
        if kwargs or len(args) != n_par or len(modes) != n_modes:
            raise ValueError(f"{where}: {gate} takes {n_par} positional parameter(s) on "
                             f"{n_modes} mode(s), got {line!r}")
        prog.ops.append({"gate": gate, "params": args, "modes": modes})
    if prog is None:
        raise ValueError("not a Blackbird program: no 'name' and 'version' header")
    return prog


def cv_from_ops(spec: HybridSpec, ops: Sequence[Mapping[str, Any]], dtype=np.float32
                ) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """Invert :func:`network_ops`: the CV weights ``{name: (L, ·)}`` and the encoding ``(M, 5)``
    (None if it is free) from an op list, checking every gate and mode against the template."""
    shapes = cv_shapes(spec.modes, spec.layers)
    slots = {n: np.empty(s, dtype=object) for n, s in shapes.items()}
    for n, arr in slots.items():
        for idx in np.ndindex(arr.shape):
            arr[idx] = ("cv", n, idx)
    enc_slots = np.empty((spec.modes, 5), dtype=object)
    for idx in np.ndindex(enc_slots.shape):
        enc_slots[idx] = ("enc", idx)
    template = _template_ops(spec, slots, enc_slots)
    if len(template) != len(ops):
        raise ValueError(f"expected {len(template)} gates for {spec.modes} mode(s) and "
                         f"{spec.layers} layer(s), got {len(ops)}")
    cv = {n: np.zeros(s, dtype=dtype) for n, s in shapes.items()}
    enc = np.zeros((spec.modes, 5), dtype=dtype)
    enc_free = []
    for i, (t, op) in enumerate(zip(template, ops, strict=True)):
        if t.gate != op["gate"] or list(t.modes) != list(op["modes"]):
            raise ValueError(f"gate {i}: expected {t.gate} on {list(t.modes)}, got "
                             f"{op['gate']} on {list(op['modes'])}")
        for slot, v in zip(t.params, op["params"], strict=True):
            if slot[0] == "cv":
                if isinstance(v, FreeParameter):
                    raise ValueError(f"gate {i}: CV weight {slot[1]}{list(slot[2])} is a free "
                                     f"parameter {v}")
                cv[slot[1]][slot[2]] = v
            else:
                enc_free.append(isinstance(v, FreeParameter))
                if not enc_free[-1]:
                    enc[slot[1]] = v
    if any(enc_free) and not all(enc_free):
        raise ValueError("the encoding mixes numbers and free parameters")
    return cv, (None if all(enc_free) else enc)


def _template_ops(spec: HybridSpec, slots: dict, enc_slots: np.ndarray) -> list[Op]:
    wires = tuple(range(spec.modes))
    p = {k: [enc_slots[m, i] for m in wires] for i, k in enumerate(ENC_KEYS)}
    ops = hybrid_encoding_ops(p, wires, order=spec.encoding_order)
    for layer in range(spec.layers):
        ops += cv_layer_ops({n: list(slots[n][layer]) for n in CV_NAMES}, wires)
    return ops
