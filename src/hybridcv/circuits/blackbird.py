"""Strawberry Fields' Blackbird text (``.xbb``), read into and written from a
:class:`~hybridcv.circuits.Circuit`.

Read (:func:`load_blackbird`), one statement a line, ``#`` starting a comment:

* ``name NAME``, ``version X.Y``, ``target NAME (key=value, ...)``: the cutoff is the target's
  ``cutoff_dim`` (or the ``cutoff`` argument, which wins);
* variable declarations ``float x = 0.3``, ``complex z = 0.1+0.2j``, ``int n = 2``: the value
  an expression of numbers, earlier variables, ``pi`` and ``sqrt``/``exp``/``log``/``sin``/
  ``cos``/``tan``/``arcsin``/``arccos``/``arctan``/``sinh``/``cosh``/``tanh``;
* operations ``Sgate(0.5, 0) | [0]``, ``BSgate(pi/4, 0) | (0, 1)``, ``Fouriergate | 0``, with
  positional or keyword arguments and Blackbird's free parameters ``{theta}`` (which become
  :class:`~hybridcv.circuits.ops.Param`);
* measurements (``MeasureFock``, ``MeasureHomodyne``, ``MeasureX``, ``MeasureP``,
  ``MeasureHD``, ``MeasureHeterodyne``, ``MeasureThreshold``) are not circuit operations here:
  refused by default, recorded (:attr:`Blackbird.measurements`) with ``measurements="record"``.

Anything else (arrays, ``for`` loops, ``New``/``Del``, unknown operations, complex values
where a real parameter is needed) is a ValueError/TypeError naming the line. The number of modes
is the largest mode used plus one, unless ``modes`` is given.

Write (:func:`to_blackbird`): the ``name``/``version``/``target fock (cutoff_dim=D)`` header and
one line per operation with full-precision values (``repr``) and ``{name}`` for free
parameters; an ``Interferometer`` is written as its ``BSgate``/``Rgate`` decomposition, a
``Ket``/``DensityMatrix`` or a per-sample array is refused (Blackbird has no such value).
"""

from __future__ import annotations

import ast
import math
import re
from typing import Any, NamedTuple

import numpy as np

from hybridcv.circuits import ops as O
from hybridcv.circuits.program import Circuit
from hybridcv.fock.circuit import interferometer_ops

MEASUREMENTS = ("MeasureFock", "MeasureHomodyne", "MeasureX", "MeasureP", "MeasureHD",
                "MeasureHeterodyne", "MeasureThreshold")
_FUNCS = {n: getattr(np, n) for n in ("sqrt", "exp", "log", "sin", "cos", "tan", "arcsin",
                                      "arccos", "arctan", "sinh", "cosh", "tanh")}
_CONSTS = {"pi": math.pi}
_TYPES = {"float": float, "complex": complex, "int": int}
_DECL = re.compile(r"^(float|complex|int|bool|str|array|float\s+array|complex\s+array|"
                   r"int\s+array)\s+(\w+)(\s*\[.*\])?\s*=\s*(.*)$")
_READABLE = tuple(n for n in O.OPERATIONS if n not in ("PennyLaneInterferometer",
                                                        "Interferometer", "Ket",
                                                        "DensityMatrix"))


class Measurement(NamedTuple):
    """A measurement statement kept by ``measurements="record"``: its name, keyword/positional
    arguments as written, modes and line number."""

    name: str
    args: str
    modes: tuple[int, ...]
    line: int


class Blackbird(NamedTuple):
    """What :func:`load_blackbird` read: the circuit and the program's header."""

    circuit: Circuit
    name: str | None
    version: str | None
    target: str | None
    target_options: dict[str, Any]
    measurements: list[Measurement]


def _eval(node: ast.AST, env: dict[str, Any], where: str) -> Any:
    """A Blackbird expression: numbers, variables, ``pi``, arithmetic, the functions of
    :data:`_FUNCS`, and ``{name}`` free parameters."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, complex)) and \
            not isinstance(node.value, bool):
        return node.value
    if isinstance(node, ast.Set) and len(node.elts) == 1 and isinstance(node.elts[0], ast.Name):
        return O.Param(node.elts[0].id)
    if isinstance(node, ast.Name):
        if node.id in env:
            return env[node.id]
        if node.id in _CONSTS:
            return _CONSTS[node.id]
        raise ValueError(f"{where}: unknown name {node.id!r}")
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _eval(node.operand, env, where)
        _no_param(v, where)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub, ast.Mult,
                                                            ast.Div, ast.Pow)):
        a, b = _eval(node.left, env, where), _eval(node.right, env, where)
        _no_param(a, where)
        _no_param(b, where)
        ops = {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b,
               ast.Div: lambda: a / b, ast.Pow: lambda: a**b}
        return ops[type(node.op)]()
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and \
            node.func.id in _FUNCS and not node.keywords:
        args = [_eval(a, env, where) for a in node.args]
        for a in args:
            _no_param(a, where)
        return complex(_FUNCS[node.func.id](*args)) if any(
            isinstance(a, complex) for a in args) else float(_FUNCS[node.func.id](*args))
    raise ValueError(f"{where}: unsupported expression {ast.unparse(node)!r}")


def _no_param(v: Any, where: str) -> None:
    if isinstance(v, O.Param):
        raise ValueError(f"{where}: arithmetic on the free parameter {{{v.name}}} is not "
                         "supported")


def _modes(text: str, where: str) -> tuple[int, ...]:
    try:
        node = ast.parse(text.strip(), mode="eval").body
    except SyntaxError:
        raise ValueError(f"{where}: cannot read the modes {text.strip()!r}") from None
    elts = node.elts if isinstance(node, (ast.List, ast.Tuple)) else [node]
    out = []
    for e in elts:
        if not (isinstance(e, ast.Constant) and isinstance(e.value, int)
                and not isinstance(e.value, bool)):
            raise ValueError(f"{where}: modes must be integers, got {text.strip()!r}")
        out.append(e.value)
    return tuple(out)


def load_blackbird(text: str, cutoff: int | None = None, modes: int | None = None,
                   measurements: str = "refuse") -> Blackbird:
    """Read a Blackbird program (module docstring) into a :class:`Blackbird` holding the
    :class:`~hybridcv.circuits.Circuit`."""
    if measurements not in ("refuse", "record"):
        raise ValueError(f"measurements must be 'refuse' or 'record', got {measurements!r}")
    name = version = target = None
    options: dict[str, Any] = {}
    env: dict[str, Any] = {}
    placed: list[tuple[int, O.Operation, tuple[int, ...]]] = []
    measured: list[Measurement] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        where = f"line {n}"
        if not line:
            continue
        head = line.split(None, 1)[0]
        if head == "name":
            name = line[4:].strip()
            continue
        if head == "version":
            version = line[7:].strip()
            continue
        if head == "target":
            m = re.match(r"^target\s+(\w+)\s*(?:\((.*)\))?\s*$", line)
            if not m:
                raise ValueError(f"{where}: cannot read the target statement {line!r}")
            target = m.group(1)
            for k, v in re.findall(r"(\w+)\s*=\s*([^,]+)", m.group(2) or ""):
                v = v.strip()
                options[k] = int(v) if re.fullmatch(r"-?\d+", v) else v
            continue
        decl = _DECL.match(line)
        if decl:
            typ = decl.group(1)
            if "array" in typ or typ in ("bool", "str"):
                raise ValueError(f"{where}: {typ} variables are not supported ({line!r})")
            try:
                expr = ast.parse(decl.group(4), mode="eval").body
            except SyntaxError:
                raise ValueError(f"{where}: cannot read {decl.group(4)!r}") from None
            value = _eval(expr, env, where)
            if isinstance(value, O.Param):
                raise ValueError(f"{where}: a variable cannot be a free parameter")
            try:
                env[decl.group(2)] = _TYPES[typ](value)
            except TypeError:
                raise TypeError(f"{where}: {value!r} is not a {typ}") from None
            continue
        if "|" not in line:
            raise ValueError(f"{where}: unsupported statement {line!r}")
        lhs, rhs = line.rsplit("|", 1)
        where = f"line {n} ({lhs.strip()})"
        try:
            call = ast.parse(lhs.strip(), mode="eval").body
        except SyntaxError:
            raise ValueError(f"line {n}: cannot read the operation {lhs.strip()!r}") from None
        func = call.func if isinstance(call, ast.Call) else call
        if not isinstance(func, ast.Name):
            raise ValueError(f"line {n}: unsupported statement {line!r}")
        op_name = func.id
        mds = _modes(rhs, where)
        if op_name in MEASUREMENTS:
            if measurements == "refuse":
                raise ValueError(f"{where}: measurements are not circuit operations here; "
                                 "load with measurements='record' to keep them aside")
            args = ast.unparse(call)[len(op_name):] if isinstance(call, ast.Call) else ""
            measured.append(Measurement(op_name, args.strip("()"), mds, n))
            continue
        if op_name not in _READABLE:
            raise ValueError(f"{where}: unsupported operation {op_name!r}; supported: "
                             f"{', '.join(sorted(_READABLE))} and measurements")
        args = [_eval(a, env, where) for a in call.args] if isinstance(call, ast.Call) else []
        kwargs = ({k.arg: _eval(k.value, env, where) for k in call.keywords}
                  if isinstance(call, ast.Call) else {})
        try:
            op = O.OPERATIONS[op_name](*args, **kwargs)
        except TypeError as exc:
            if "argument" in str(exc):
                raise TypeError(f"{where}: {O.OPERATIONS[op_name].__name__} takes "
                                f"{O.OPERATIONS[op_name].param_names}") from None
            raise TypeError(f"line {n}: {exc}") from None
        except ValueError as exc:
            raise ValueError(f"line {n}: {exc}") from None
        placed.append((n, op, mds))
    d = cutoff if cutoff is not None else options.get("cutoff_dim")
    if d is None:
        raise ValueError("the program gives no cutoff: add `target fock (cutoff_dim=N)` or "
                         "pass cutoff=N")
    used = [m for _, _, mds in placed for m in mds] + [m for x in measured for m in x.modes]
    n_modes = modes if modes is not None else (max(used) + 1 if used else 1)
    circuit = Circuit(n_modes, d, name=name)
    for n, op, mds in placed:
        try:
            circuit.append(op, *mds)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"line {n}: {exc}") from None
    for x in measured:
        if any(not 0 <= m < n_modes for m in x.modes):
            raise ValueError(f"line {x.line} ({x.name}): mode out of range 0..{n_modes - 1}")
    return Blackbird(circuit, name, version, target, options, measured)


def _bb_value(v: Any, where: str) -> str:
    if isinstance(v, O.Param):
        if v.index:
            raise ValueError(f"{where}: the array element {v} has no Blackbird form (a free "
                             "parameter there is one scalar name); bind the weights first")
        return "{" + v.name + "}"
    if O.is_traced(v) or np.ndim(v) != 0:
        raise ValueError(f"{where}: Blackbird has no per-sample array or traced values")
    x = np.asarray(v).item()
    return repr(int(x)) if isinstance(x, (int, np.integer)) else repr(float(x))


def to_blackbird(circuit: Circuit, name: str | None = None, version: str = "1.0") -> str:
    """The Blackbird text of ``circuit`` (module docstring)."""
    lines = [f"name {name or circuit.name or 'hybridcv'}", f"version {version}",
             f"target fock (cutoff_dim={circuit.cutoff})", ""]

    def one(gate: str, params: tuple, modes: tuple, where: str) -> None:
        args = ", ".join(_bb_value(v, where) for v in params)
        head = f"{gate}({args})"
        lines.append(f"{head} | [{', '.join(str(m) for m in modes)}]")

    for op in circuit.ops:
        where = str(op)
        if isinstance(op, O._StatePreparation):
            raise ValueError(f"{where}: a user state has no Blackbird form")
        if isinstance(op, O.Interferometer):
            for p in op.decomposition():
                one(p.gate, p.params, p.modes, where)
        elif isinstance(op, O.PennyLaneInterferometer):
            if any(isinstance(v, O.Param) for v in op.params):
                raise ValueError(f"{where}: free angle vectors have no Blackbird form")
            for p in interferometer_ops(*op.params, op.modes):
                one(p.gate, p.params, p.modes, where)
        else:
            if isinstance(op, O.Vgate) and op.gamma_max != O.Vgate(0.0).gamma_max:
                raise ValueError(f"{where}: Blackbird has no gamma_max option")
            one(op.name, op.params, op.modes, where)
    return "\n".join(lines) + "\n"
