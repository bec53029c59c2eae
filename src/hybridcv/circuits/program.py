"""The :class:`Circuit`: a list of placed operations on ``modes`` modes at a static ``cutoff``.

Two ways to build one, giving equal circuits:

* Strawberry Fields' context (``sf.Program``)::

      prog = Circuit(modes=2, cutoff=8)
      with prog.context as q:
          Sgate(0.3) | q[0]
          S2gate(0.2) | (q[0], q[1])

* plain composition: ``prog.append(Sgate(0.3), 0)`` (in place, returns the circuit, so calls
  chain) or ``prog >> Sgate(0.3).on(0)`` (a new circuit, the old one unchanged, as
  MrMustard's ``>>``).

Every operation is validated when it is added (a one-line ``ValueError``/``TypeError`` naming
the operation and the value): mode out of range, the same mode twice, a wrong number of modes,
a preparation after a gate on that mode (or a second preparation), a Fock level the cutoff
cannot hold, a ``Vgate`` whose elements have not converged at the cutoff, a user state of the
wrong shape. Parameters are validated when the operation is made (:mod:`hybridcv.circuits.ops`).

A circuit is a pure function of its free parameters: ``circuit.run(params)`` with ``params`` a
dict pytree ``{name: value}`` for every :class:`~hybridcv.circuits.ops.Param`, so ``jax.jit``,
``jax.grad`` and ``jax.vmap`` go through it (:mod:`hybridcv.circuits.execute`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import jax.numpy as jnp
import numpy as np

from hybridcv.circuits.ops import (
    Interferometer,
    Operation,
    Param,
    PennyLaneInterferometer,
    Preparation,
    _StatePreparation,
)
from hybridcv.circuits.registers import ACTIVE, RegRef
from hybridcv.fock.conventions import DEFAULT_DTYPE
from hybridcv.fock.memory import check_state_size
from hybridcv.fock.validate import check_cutoff, check_positive_int


class Circuit:
    """A CV circuit on ``modes`` modes with the per-mode Fock ``cutoff`` (static) and default
    complex ``dtype`` (complex64; complex128 inside :func:`hybridcv.fock.x64_for`).

    Attributes: ``n_modes``, ``cutoff``, ``dtype``, ``ops`` (the placed operations, in order),
    ``name``. Equality compares those (not the name)."""

    def __init__(self, modes: int, cutoff: int, dtype: Any = DEFAULT_DTYPE,
                 name: str | None = None) -> None:
        self.n_modes = check_positive_int("modes", modes)
        self.cutoff = check_cutoff(cutoff)
        check_state_size(self.n_modes, self.cutoff, what="Circuit")
        dt = np.dtype(dtype)
        if dt.name not in ("complex64", "complex128"):
            raise TypeError(f"Circuit: dtype must be complex64 or complex128, got {dt.name!r}")
        self.dtype = jnp.dtype(dt)
        self.name = name
        self.ops: list[Operation] = []

    # ---- building
    @property
    @contextlib.contextmanager
    def context(self) -> Iterator[tuple[RegRef, ...]]:
        """``with circuit.context as q:`` then ``Gate(...) | q[i]`` appends (SF's
        ``Program.context``); ``q`` is a tuple of :class:`RegRef`."""
        ACTIVE.append(self)
        try:
            yield tuple(RegRef(self, i) for i in range(self.n_modes))
        finally:
            ACTIVE.pop()

    def append(self, op: Operation, *modes: int) -> Circuit:
        """Validate ``op`` on ``modes`` (or on its own ``op.modes`` when none are given) and
        append it; returns this circuit (calls chain)."""
        if not isinstance(op, Operation):
            raise TypeError(f"append needs an operation (Sgate(...), ...), got {op!r}")
        if not modes:
            if op.modes is None:
                raise ValueError(f"{op.name}: give the modes, circuit.append(op, 0) or "
                                 "op.on(0)")
            modes = op.modes
        self._append(op, list(modes))
        return self

    def __rshift__(self, op: Operation) -> Circuit:
        """``circuit >> op.on(0)``: a new circuit with ``op`` appended (this one unchanged)."""
        if not isinstance(op, Operation):
            return NotImplemented
        return self.copy().append(op)

    def copy(self) -> Circuit:
        out = Circuit(self.n_modes, self.cutoff, self.dtype, self.name)
        out.ops = list(self.ops)
        return out

    def _check_modes(self, op: Operation, modes: Sequence[Any]) -> tuple[int, ...]:
        where = op.name
        for m in modes:
            if isinstance(m, bool) or not isinstance(m, (int, np.integer)):
                raise TypeError(f"{where}: mode {m!r} is not an int")
            if not 0 <= m < self.n_modes:
                raise ValueError(f"{where}: mode {m} out of range; the circuit has modes "
                                 f"0..{self.n_modes - 1}")
        if len(set(modes)) != len(modes):
            raise ValueError(f"{where}: the same mode appears twice in modes {list(modes)}")
        want = op.n_modes
        if want is not None and len(modes) != want:
            raise ValueError(f"{where} acts on {want} mode(s), got modes {list(modes)}")
        if not modes:
            raise ValueError(f"{where}: needs at least one mode")
        if isinstance(op, Interferometer) and len(modes) != op.size:
            raise ValueError(f"{where}: a {op.size}x{op.size} unitary on {len(modes)} mode(s) "
                             f"{list(modes)}")
        return tuple(int(m) for m in modes)

    def _append(self, op: Operation, modes: Sequence[Any]) -> Operation:
        placed = op.on(*self._check_modes(op, modes))
        if isinstance(placed, PennyLaneInterferometer):
            placed.length_check(len(placed.modes))
        if isinstance(placed, Preparation):
            self._check_preparation(placed)
        placed.check(self.cutoff)
        self.ops.append(placed)
        return placed

    def _check_preparation(self, op: Operation) -> None:
        for prev in self.ops:
            shared = sorted(set(prev.modes) & set(op.modes))
            if not shared:
                continue
            if isinstance(prev, Preparation):
                raise ValueError(f"{op.name} on mode {shared[0]}: the mode is already prepared "
                                 f"by {prev}")
            raise ValueError(f"{op.name} on mode {shared[0]}: a preparation must come before "
                             f"every gate on its mode, but {prev} is earlier")
        if isinstance(op, _StatePreparation):
            _check_user_state(op, self.cutoff)

    # ---- reading
    def free_parameters(self) -> list[str]:
        """Names of the free :class:`~hybridcv.circuits.ops.Param` values, sorted."""
        return sorted(set().union(*(op.free_parameters() for op in self.ops)))

    @property
    def is_mixed(self) -> bool:
        """Whether the final state is a density matrix (a channel or a mixed preparation)."""
        return any(op.category == "channel" or op.mixed for op in self.ops)

    def __len__(self) -> int:
        return len(self.ops)

    def __iter__(self) -> Iterator[Operation]:
        return iter(self.ops)

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Circuit) and self.n_modes == other.n_modes
                and self.cutoff == other.cutoff and self.dtype == other.dtype
                and [o.key() for o in self.ops] == [o.key() for o in other.ops])

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __str__(self) -> str:
        """SF's ``Program.print()``: one ``Gate(params) | (q[i], q[j])`` line per operation."""
        from hybridcv.circuits.draw import text

        return text(self)

    def __repr__(self) -> str:
        return (f"Circuit(modes={self.n_modes}, cutoff={self.cutoff}, "
                f"dtype={self.dtype.name}, ops={len(self.ops)})")

    def draw(self, ax: Any = None, **kwargs: Any) -> Any:
        """A matplotlib figure: a wire per mode, a box per operation, two-mode gates spanning
        their wires (:func:`hybridcv.circuits.draw.draw`)."""
        from hybridcv.circuits.draw import draw

        return draw(self, ax=ax, **kwargs)

    # ---- running and converting
    def run(self, params: Mapping[str, Any] | None = None, *, dtype: Any = None,
            kernel: str | None = None) -> Any:
        """The final state from the vacuum (:func:`hybridcv.circuits.execute.run`)."""
        from hybridcv.circuits.execute import run

        return run(self, params, dtype=dtype, kernel=kernel)

    @classmethod
    def from_ops(cls, ops: Any, n_modes: int, cutoff: int, dtype: Any = DEFAULT_DTYPE) -> Circuit:
        """A circuit from the reference op-list format of :func:`hybridcv.fock.simulate`
        (:func:`hybridcv.circuits.convert.append_ops`)."""
        from hybridcv.circuits.convert import append_ops

        return append_ops(cls(n_modes, cutoff, dtype), ops)

    def to_ops(self) -> list[dict]:
        """The op-list format (:func:`hybridcv.circuits.convert.to_ops`)."""
        from hybridcv.circuits.convert import to_ops

        return to_ops(self)


def _check_user_state(op: _StatePreparation, cutoff: int) -> None:
    """Shape, finiteness (and hermiticity) of a concrete ``Ket``/``DensityMatrix`` state; stores
    whether it carries a batch axis."""
    from hybridcv.circuits.ops import Ket, is_traced
    from hybridcv.fock import states

    v = op.params[0]
    k = len(op.modes)
    if isinstance(v, Param) or is_traced(v):
        return
    nd = np.ndim(v)
    core = k if isinstance(op, Ket) else 2 * k
    if nd not in (core, core + 1):
        kind = "ket" if isinstance(op, Ket) else "density matrix"
        raise ValueError(f"{op.name} on {k} mode(s): a {kind} at cutoff {cutoff} has "
                         f"{core} axes of size {cutoff} (or a leading batch axis); got shape "
                         f"{np.shape(v)}")
    op.batched = nd == core + 1
    try:
        if isinstance(op, Ket):
            states.prepare_ket(v, cutoff, k, batched=op.batched)
        else:
            states.prepare_dm(v, cutoff, k, batched=op.batched)
    except ValueError as exc:
        raise ValueError(f"{op.name} on modes {list(op.modes)}: {exc}") from None


__all__ = ["Circuit", "RegRef"]
