"""Simulate a circuit written in the reference op format (:mod:`hybridcv.fock.op_list`).

Two functions, one circuit:

* :func:`simulate` — the checked, inspecting entry point (the CLI's ``hybridcv simulate``):
  every value is validated, the result comes back as **NumPy** (:class:`SimulationResult`) and
  an overflow is a :class:`~hybridcv.errors.NonFiniteError` naming the op. Not differentiable:
  ``jax.grad`` through it fails (its values leave JAX).
* :func:`simulate_jax` — the **differentiable** entry point: the same circuit and the same
  outputs as **JAX arrays** (:class:`JaxSimulationResult`), usable under ``jax.jit``,
  ``jax.grad`` and ``jax.vmap``; gate parameters may be traced values. Its result is not
  checked for overflow (a traced value cannot be inspected): read ``norm``, or run
  :func:`simulate` once.

``ops`` is the list format of the ``ops`` field of the reference cases (tests/data/README.md):
primitive gates ``{"gate": "Dgate", "params": [r, phi], "modes": [m]}`` and the three block ops
``Interferometer``, ``CVNeuralNetLayer`` and ``HybridEncoding`` with dicts of parameter lists.
Input is validated up front, so mistakes raise ``ValueError``/``TypeError`` naming the bad value,
never a traceback from inside JAX. The circuit starts from the vacuum and runs
op by op; every gate builder and contraction is jitted once per (cutoff, dtype).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.errors import NonFiniteError
from hybridcv.fock import density, kets
from hybridcv.fock.circuit import Op, apply_gates, gate_operator, run_ops, vacuum
from hybridcv.fock.conventions import LOSS_GATE, real_dtype
from hybridcv.fock.memory import check_memory, check_state_size, estimate_kernel, simulate_bytes
from hybridcv.fock.moments import state_moments
from hybridcv.fock.op_list import (
    check_jax_values,
    expand,
    is_traced,
    parse_checked,
    parse_ops,
    to_arrays,
)
from hybridcv.fock.photon_loss import apply_loss
from hybridcv.fock.validate import check_cutoff, check_dtype, check_positive_int


@dataclass(frozen=True)
class SimulationResult:
    """Outputs of :func:`simulate`. Moments are per mode and *not* divided by ``norm``.

    ``ket``: ``(D,) * n_modes`` for pure states (``None`` once the state is mixed); ``dm``: the
    density matrix in the interleaved order ``dm[n0, n0', n1, n1', ...]`` (``None`` if pure).
    """

    ket: np.ndarray | None
    norm: float
    quad_x: np.ndarray
    quad_p: np.ndarray
    mean_photon: np.ndarray
    quad_x_var: np.ndarray
    quad_p_var: np.ndarray
    photon_var: np.ndarray
    dm: np.ndarray | None = None
    purity: float | None = None

    @property
    def is_mixed(self) -> bool:
        return self.dm is not None

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (no state arrays)."""
        out = {
            "is_mixed": self.is_mixed,
            "norm": float(self.norm),
            "quad_x": self.quad_x.tolist(),
            "quad_p": self.quad_p.tolist(),
            "mean_photon": self.mean_photon.tolist(),
            "quad_x_var": self.quad_x_var.tolist(),
            "quad_p_var": self.quad_p_var.tolist(),
            "photon_var": self.photon_var.tolist(),
        }
        if self.purity is not None:
            out["purity"] = float(self.purity)
        return out


def _run(state: jax.Array, ops: list[Op], cutoff: int, dtype, mixed: bool,
         kernel: str | None = None) -> jax.Array:
    """Apply primitive ops (and, on a dm, ``LossChannel`` ops) first to last: each run of gates
    between two losses is one :func:`~hybridcv.fock.circuit.apply_gates` call."""
    if not mixed:
        return run_ops(state, ops, cutoff, dtype, "ket", kernel)
    pending: list = []
    for op in [*ops, None]:
        if op is not None and op.gate != LOSS_GATE:
            pending.append(gate_operator(op, cutoff, dtype))
            continue
        if pending:
            state = apply_gates(state, pending, "dm", kernel)
            pending = []
        if op is not None:
            state = apply_loss(state, op.params[0], op.modes[0])
    return state


def _final_state(prims: list[Op], n_modes: int, cutoff: int, dtype,
                 kernel: str | None) -> tuple[jax.Array, bool]:
    """The batch-1 state after ``prims`` from the vacuum: a ket up to the first
    ``LossChannel``, a density matrix from there on; and whether it is mixed."""
    first = next((i for i, op in enumerate(prims) if op.gate == LOSS_GATE), len(prims))
    state = _run(vacuum(n_modes, cutoff, 1, dtype), prims[:first], cutoff, dtype, False, kernel)
    mixed = first < len(prims)
    if mixed:
        state = _run(density.ket_to_dm(state), prims[first:], cutoff, dtype, True, kernel)
    return state, mixed


@functools.partial(jax.jit, static_argnames=("mixed",))
def _outputs(state: jax.Array, mixed: bool) -> dict[str, jax.Array]:
    """Trace, purity (dm only) and the per-mode moments of a batch-1 state."""
    out = {k: v[0] for k, v in state_moments(state, mixed).items()}
    out["norm"] = (density.trace(state) if mixed else kets.trace(state))[0]
    if mixed:
        out["purity"] = density.purity(state)[0]
    return out


def _check_size(parsed, prims: list[Op], n_modes: int, cutoff: int, dtype,
                kernel: str | None = None) -> None:
    """:class:`~hybridcv.fock.memory.SizeError` before any state is allocated when the circuit's
    state (a density matrix after a loss) cannot be held here."""
    mixed = any(op.gate == LOSS_GATE for op in prims)
    check_state_size(n_modes, cutoff, 1, False, "simulate")
    if mixed:
        check_state_size(n_modes, cutoff, 1, True, "simulate (a LossChannel makes it mixed)")
    two = sum(len(op.modes) == 2 for op in prims)
    est = simulate_bytes(n_modes, cutoff, dtype, mixed, n_single=len(prims) - two + 1,
                         n_two_mode=two, kernel=estimate_kernel(kernel))
    check_memory(est, f"simulate: {n_modes} modes at cutoff {cutoff} ({np.dtype(dtype).name}"
                      f"{', mixed' if mixed else ''})")


def _finite(tree: Any) -> bool:
    return all(bool(np.all(np.isfinite(np.asarray(x)))) for x in jax.tree_util.tree_leaves(tree))


def _first_overflow(prims: list[Op], owners: list[int], parsed, n_modes: int, cutoff: int,
                    dtype, kernel: str | None) -> str:
    """The op (index, gate, parameters) after which the state first stops being finite,
    found by replaying the primitives one at a time (only after a non-finite result)."""
    state, mixed = vacuum(n_modes, cutoff, 1, dtype), False
    for op, owner in zip(prims, owners, strict=True):
        if op.gate == LOSS_GATE and not mixed:
            state, mixed = density.ket_to_dm(state), True
        state = _run(state, [op], cutoff, dtype, mixed, kernel)
        if not _finite(state):
            gate, modes, params = parsed[owner]
            shown = params if not isinstance(params, dict) else {k: list(v)
                                                                  for k, v in params.items()}
            return f"op {owner} ({gate} {shown} on modes {list(modes)})"
    return "the moments of the final state"


def simulate(ops: Any, n_modes: int, cutoff: int, dtype: Any = jnp.complex64,
             kernel: str | None = None) -> SimulationResult:
    """Simulate ``ops`` from the vacuum on ``n_modes`` modes with a per-mode Fock ``cutoff``.

    Gates are the exact truncated matrix elements; the state is never renormalised. Two back
    ends, one circuit: the state is a ket up to the first ``LossChannel`` and a density matrix
    (:mod:`hybridcv.fock.density`) from there on. Returns the final ket (or the density matrix
    in the reference's interleaved order), its trace ``norm``, the purity of a mixed state and
    per mode ``quad_x``, ``quad_p`` (hbar = 2), ``mean_photon`` and the variances
    (:mod:`hybridcv.fock.moments`), none divided by the trace (tests/data/README.md).
    Before anything is allocated the state's size is checked (:mod:`hybridcv.fock.memory`:
    :class:`~hybridcv.fock.memory.SizeError`); a result that is not finite although the inputs
    were (an overflow) is a :class:`~hybridcv.errors.NonFiniteError` naming the op.
    ``dtype``: ``complex64`` (default) or ``complex128`` (requires ``jax_enable_x64``).
    ``kernel``: ``"auto"``, ``"native"`` or ``"xla"`` (:mod:`hybridcv.fock.kernel`; ``None`` =
    the process default).

    Returns NumPy arrays and floats: **not differentiable** (``jax.grad`` through it raises
    ``TracerArrayConversionError``). For gradients, ``jit`` or ``vmap`` use
    :func:`simulate_jax`, the same circuit with JAX arrays out.
    """
    n_modes = check_positive_int("n_modes", n_modes)
    cutoff = check_cutoff(cutoff)
    dtype = check_dtype(dtype)
    parsed = parse_ops(ops, n_modes)
    rdt = real_dtype(dtype)
    # Eager: every gate builder is jitted per (cutoff, dtype) and the gates between two losses
    # run as one sequence (one native-kernel call, or one jitted contraction per gate), so a new
    # circuit costs no fresh compilation of the whole graph.
    arrays = to_arrays(parsed, rdt)
    owners: list[int] = []
    prims: list[Op] = []
    for i, (p, a) in enumerate(zip(parsed, arrays, strict=True)):
        ops_i = expand([p], [a])
        prims += ops_i
        owners += [i] * len(ops_i)
    _check_size(parsed, prims, n_modes, cutoff, dtype, kernel)
    state, mixed = _final_state(prims, n_modes, cutoff, dtype, kernel)
    out = {k: np.asarray(v) for k, v in _outputs(state, mixed).items()}
    if not (_finite(out) and _finite(state)):
        where = _first_overflow(prims, owners, parsed, n_modes, cutoff, dtype, kernel)
        raise NonFiniteError(f"simulate: the state overflowed (NaN or inf) at {where}: its "
                             f"amplitudes cannot be represented in {np.dtype(dtype).name} at "
                             f"cutoff {cutoff}; use smaller parameters")
    return SimulationResult(
        ket=None if mixed else np.asarray(state[0]), norm=float(out["norm"]),
        quad_x=out["quad_x"], quad_p=out["quad_p"], mean_photon=out["mean_photon"],
        quad_x_var=out["quad_x_var"], quad_p_var=out["quad_p_var"], photon_var=out["photon_var"],
        dm=np.asarray(density.to_interleaved(state)[0]) if mixed else None,
        purity=float(out["purity"]) if mixed else None,
    )


class JaxSimulationResult(NamedTuple):
    """Outputs of :func:`simulate_jax`: the fields of :class:`SimulationResult` as JAX arrays
    (a pytree, so a jitted function may return it). Moments are per mode, shape ``(n_modes,)``,
    *not* divided by ``norm``; ``norm`` and ``purity`` are scalars.

    ``ket``: ``(D,) * n_modes`` for a pure state (``None`` once mixed); ``dm``: the density
    matrix in the interleaved order ``dm[n0, n0', n1, n1', ...]`` (``None`` if pure);
    ``purity``: ``Tr rho^2`` of a mixed state (``None`` if pure).
    """

    ket: jax.Array | None
    norm: jax.Array
    quad_x: jax.Array
    quad_p: jax.Array
    mean_photon: jax.Array
    quad_x_var: jax.Array
    quad_p_var: jax.Array
    photon_var: jax.Array
    dm: jax.Array | None = None
    purity: jax.Array | None = None


def simulate_jax(ops: Any, n_modes: int, cutoff: int, dtype: Any = jnp.complex64,
                 kernel: str | None = None) -> JaxSimulationResult:
    """The differentiable :func:`simulate`: ``ops`` from the vacuum on ``n_modes`` modes at a
    per-mode Fock ``cutoff``, with JAX arrays out (:class:`JaxSimulationResult`).

    The same circuit and conventions as :func:`simulate` (exact truncated gate matrices, no
    renormalisation, hbar = 2: ``<x_k> = 2 Re <a_k>``, ``<p_k> = 2 Im <a_k>``), a ket up to
    the first ``LossChannel`` and a density matrix from there on. Gate parameters may be
    Python or NumPy numbers, JAX scalars or traced values, so ``jax.grad``, ``jax.jit`` and
    ``jax.vmap`` go through it: e.g. for the coherent state ``D(r, phi)|0>``,
    ``d<x>/dr = sqrt(2 hbar) cos(phi) = 2 cos(phi)`` (up to the truncation at ``cutoff``).
    The op structure (gate names, modes, how many values) is checked as in :func:`simulate`,
    and concrete values too; a traced value is checked for shape and dtype only (a traced
    ``LossChannel`` transmissivity is not checked to lie in [0, 1]). The state's size is
    checked before allocation (:class:`~hybridcv.fock.memory.SizeError`), and a concrete value
    the dtype cannot represent is a ``ValueError`` naming the op. The *result* is **not checked
    for overflow** (a traced value cannot be inspected): a too-large amplitude gives non-finite
    moments; check ``norm`` or run :func:`simulate` on the concrete values.
    ``dtype``, ``kernel``: as in :func:`simulate` (both kernels are differentiable).
    """
    n_modes = check_positive_int("n_modes", n_modes)
    cutoff = check_cutoff(cutoff)
    dtype = check_dtype(dtype)
    rdt = real_dtype(dtype)
    parsed = parse_checked(ops, n_modes, check_jax_values)

    big = float(np.finfo(rdt).max)

    def as_array(i: int, gate: str, v: Any) -> jax.Array:
        if not is_traced(v) and abs(float(v)) > big:
            raise ValueError(f"op {i} ({gate}): value {v!r} overflows {np.dtype(rdt).name} "
                             f"(largest {big:.3g}); use a smaller value or complex128")
        return jnp.asarray(v).astype(rdt)

    arrays = [{k: [as_array(i, g, v) for v in vs] for k, vs in p.items()} if isinstance(p, dict)
              else [as_array(i, g, v) for v in p] for i, (g, _, p) in enumerate(parsed)]
    prims = expand(parsed, arrays)
    _check_size(parsed, prims, n_modes, cutoff, dtype, kernel)
    state, mixed = _final_state(prims, n_modes, cutoff, dtype, kernel)
    out = _outputs(state, mixed)
    return JaxSimulationResult(
        ket=None if mixed else state[0], norm=out["norm"], quad_x=out["quad_x"],
        quad_p=out["quad_p"], mean_photon=out["mean_photon"], quad_x_var=out["quad_x_var"],
        quad_p_var=out["quad_p_var"], photon_var=out["photon_var"],
        dm=density.to_interleaved(state)[0] if mixed else None,
        purity=out["purity"] if mixed else None)
