"""Circuits as lists of primitive ops, the template blocks, and running them on a ket.

A primitive :class:`Op` names a gate (``Dgate``, ``Sgate``, ``Rgate``, ``Kgate``, ``BSgate``), the
modes it acts on and its parameters (scalars or arrays with a leading batch axis). The blocks of
the reference format (``Interferometer``, ``CVNeuralNetLayer``, ``HybridEncoding``) expand into
primitive ops exactly as PennyLane's templates do (shared/reference/README.md, "PennyLane
templates"); the expansions are checked against each reference case's ``ops_expanded``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from hybridcv.fock import gates
from hybridcv.fock.apply import apply_to_dm, apply_to_ket, dm_gate_pairs
from hybridcv.fock.kernel import resolve_kernel
from hybridcv.fock.native import apply_gates_native

PRIMITIVE_ARITY: dict[str, tuple[int, int]] = {
    # gate: (number of params, number of modes)
    "Dgate": (2, 1),
    "Sgate": (2, 1),
    "Rgate": (1, 1),
    "Kgate": (1, 1),
    "BSgate": (2, 2),
}

ENCODING_ORDERS: dict[str, tuple[str, ...]] = {
    "DSK": ("Dgate", "Sgate", "Kgate"),
    "SDK": ("Sgate", "Dgate", "Kgate"),
}


class Gate(NamedTuple):
    """One gate array: ``kind`` (:data:`hybridcv.fock.apply.GATE_KINDS`: ``"matrix"`` or
    ``"parity"`` ``(D, D)``, ``"diag"`` ``(D,)``, ``"blocks"`` ``(2D-1, D, D)`` as built by
    :func:`hybridcv.fock.gates.beamsplitter_blocks`), the ``modes`` it acts on and the ``array``,
    optionally with a leading per-sample batch axis."""

    kind: str
    modes: tuple[int, ...]
    array: Any


class Op(NamedTuple):
    """One primitive gate: ``gate`` name, ``modes`` it acts on, ``params`` (scalars or batched)."""

    gate: str
    modes: tuple[int, ...]
    params: tuple[Any, ...]


def rectangular_mesh_pairs(wires: Sequence[int]) -> list[tuple[int, int]]:
    """Beamsplitter wire pairs of PennyLane's rectangular (Clements) Interferometer, in order.

    ``for m in range(M): for k, (w1, w2) in enumerate(pairs): if (m + k) % 2 != 1: BS on (w1, w2)``.
    """
    wires = list(wires)
    pairs = []
    for m in range(len(wires)):
        for k, (w1, w2) in enumerate(zip(wires[:-1], wires[1:], strict=True)):
            if (m + k) % 2 != 1:
                pairs.append((w1, w2))
    return pairs


def interferometer_ops(theta, phi, varphi, wires: Sequence[int]) -> list[Op]:
    """``qml.Interferometer(theta, phi, varphi, mesh='rectangular', beamsplitter='pennylane')``.

    ``K = M(M-1)/2`` beamsplitters ``BSgate(theta[n], phi[n])`` on the mesh pairs, then
    ``Rgate(varphi[i])`` on every wire. For one wire it is only the rotation.
    """
    ops = [
        Op("BSgate", pair, (theta[n], phi[n]))
        for n, pair in enumerate(rectangular_mesh_pairs(wires)) if len(wires) > 1
    ]
    ops += [Op("Rgate", (w,), (varphi[i],)) for i, w in enumerate(wires)]
    return ops


def cv_layer_ops(p: Mapping[str, Any], wires: Sequence[int]) -> list[Op]:
    """One CV neural-network layer (Killoran et al. 2019; PennyLane ``CVNeuralNetLayers`` order).

    ``U1(theta_1, phi_1, varphi_1) -> S(r, phi_r) -> U2(theta_2, phi_2, varphi_2) -> D(a, phi_a)
    -> K(k)``; paper-spec §2.3. ``p`` holds one row of each PennyLane weight array.
    """
    ops = interferometer_ops(p["theta_1"], p["phi_1"], p["varphi_1"], wires)
    ops += [Op("Sgate", (w,), (p["r"][i], p["phi_r"][i])) for i, w in enumerate(wires)]
    ops += interferometer_ops(p["theta_2"], p["phi_2"], p["varphi_2"], wires)
    ops += [Op("Dgate", (w,), (p["a"][i], p["phi_a"][i])) for i, w in enumerate(wires)]
    ops += [Op("Kgate", (w,), (p["k"][i],)) for i, w in enumerate(wires)]
    return ops


def cv_layer_gates(p: Mapping[str, Any], wires: Sequence[int], cutoff: int,
                   dtype=gates.DEFAULT_DTYPE) -> list[Gate]:
    """The gate arrays of one CV layer, in order: the same circuit as ``cv_layer_ops(p, wires)``
    in fewer, larger pieces. Every gate kind of the layer is built in one batched call (one
    recurrence for all M squeezers, one for all M displacements, one spectral build for all
    beamsplitters of each interferometer), and the single-mode gates between two meshes are fused
    per wire into one matrix: ``S R(varphi_1)`` after the first mesh, ``K D R(varphi_2)`` after the
    second (products of the truncated matrices, in the same order, so the result is identical)."""
    wires = tuple(wires)
    pairs = rectangular_mesh_pairs(wires) if len(wires) > 1 else []

    def stack(name):
        return jnp.stack([jnp.asarray(v) for v in p[name]])

    def mesh(theta, phi):
        if not pairs:
            return []
        blocks = gates.beamsplitter_blocks(stack(theta), stack(phi), cutoff=cutoff, dtype=dtype)
        return [Gate("blocks", pair, blocks[..., n, :, :, :]) for n, pair in enumerate(pairs)]

    def per_wire(mats, kind="matrix"):
        return [Gate(kind, (w,), mats[..., i, :, :]) for i, w in enumerate(wires)]

    rot1 = gates.rotation_diag(stack("varphi_1"), cutoff=cutoff, dtype=dtype)
    rot2 = gates.rotation_diag(stack("varphi_2"), cutoff=cutoff, dtype=dtype)
    sq = gates.squeezing(stack("r"), stack("phi_r"), cutoff=cutoff, dtype=dtype)
    disp = gates.displacement(stack("a"), stack("phi_a"), cutoff=cutoff, dtype=dtype)
    kerr = gates.kerr_diag(stack("k"), cutoff=cutoff, dtype=dtype)
    return (mesh("theta_1", "phi_1") + per_wire(sq * rot1[..., None, :], "parity")  # S diag(R1)
            + mesh("theta_2", "phi_2")
            + per_wire(kerr[..., :, None] * disp * rot2[..., None, :]))  # K @ D @ diag(R2)


def apply_cv_layer(state: jax.Array, p: Mapping[str, Any], wires: Sequence[int], cutoff: int,
                   dtype=gates.DEFAULT_DTYPE, layout: str = "ket",
                   kernel: str | None = None) -> jax.Array:
    """Same result as ``run_ops(state, cv_layer_ops(p, wires), ...)``: :func:`cv_layer_gates`
    applied by :func:`apply_gates`."""
    return apply_gates(state, cv_layer_gates(p, wires, cutoff, dtype), layout, kernel)


def hybrid_encoding_ops(p: Mapping[str, Any], wires: Sequence[int], order: str = "DSK") -> list[Op]:
    """The hybrid encoding block: per wire, in wire order, D(a, phi_a), S(r, phi_r), K(kappa).

    ``order="DSK"`` is the reference ``HybridEncoding`` op; ``"SDK"`` is the paper's Methods and
    the authors' code (paper-spec §2.2, A2). Each entry of ``p`` is indexed by wire position and
    may carry a trailing batch axis (``p["a"][i]`` of shape ``(batch,)``).
    """
    if order not in ENCODING_ORDERS:
        raise ValueError(f"encoding order {order!r} is not one of {sorted(ENCODING_ORDERS)}")
    make = {
        "Dgate": lambda i, w: Op("Dgate", (w,), (p["a"][i], p["phi_a"][i])),
        "Sgate": lambda i, w: Op("Sgate", (w,), (p["r"][i], p["phi_r"][i])),
        "Kgate": lambda i, w: Op("Kgate", (w,), (p["kappa"][i],)),
    }
    return [make[g](i, w) for i, w in enumerate(wires) for g in ENCODING_ORDERS[order]]


def gate_operator(op: Op, cutoff: int, dtype) -> Gate:
    """The array of one primitive op: a ``diag``, ``matrix`` or ``blocks`` :class:`Gate`."""
    g, prm = op.gate, op.params
    if g == "Dgate":
        return Gate("matrix", op.modes,
                    gates.displacement(prm[0], prm[1], cutoff=cutoff, dtype=dtype))
    if g == "Sgate":
        return Gate("parity", op.modes,
                    gates.squeezing(prm[0], prm[1], cutoff=cutoff, dtype=dtype))
    if g == "Rgate":
        return Gate("diag", op.modes, gates.rotation_diag(prm[0], cutoff=cutoff, dtype=dtype))
    if g == "Kgate":
        return Gate("diag", op.modes, gates.kerr_diag(prm[0], cutoff=cutoff, dtype=dtype))
    if g == "BSgate":
        return Gate("blocks", op.modes,
                    gates.beamsplitter_blocks(prm[0], prm[1], cutoff=cutoff, dtype=dtype))
    raise ValueError(f"unknown gate {g!r}; allowed: {sorted(PRIMITIVE_ARITY)}")


LAYOUTS = ("ket", "dm")


def apply_gates(state: jax.Array, gate_list: Sequence[Gate], layout: str = "ket",
                kernel: str | None = None) -> jax.Array:
    """Apply gates first to last to a batched ket (``layout="ket"``) or density matrix
    (``"dm"``: ``M`` ket axes then ``M`` bra axes; each gate acts as ``U rho U^dag``).

    ``kernel`` (:mod:`hybridcv.fock.kernel`): ``"native"`` runs the whole sequence in one call of
    the compiled CPU kernel (a dm as a ``2M``-mode ket with ``U^*`` on the bra axes), ``"xla"``
    gate by gate with :mod:`hybridcv.fock.apply`; ``"auto"``/``None`` picks the native kernel on
    the CPU when it is built. Both give the same state."""
    if layout not in LAYOUTS:
        raise ValueError(f"layout {layout!r} not in {list(LAYOUTS)}")
    gate_list = [Gate(*g) for g in gate_list]
    if resolve_kernel(kernel) == "native":
        if layout == "dm":
            m = (state.ndim - 1) // 2
            gate_list = [Gate(*h) for g in gate_list for h in dm_gate_pairs(*g, m)]
        return apply_gates_native(state, gate_list)
    applier = apply_to_ket if layout == "ket" else apply_to_dm
    for g in gate_list:
        state = applier(state, g.kind, g.array, g.modes)
    return state


def run_ops(state: jax.Array, ops: Iterable[Op], cutoff: int, dtype=gates.DEFAULT_DTYPE,
            layout: str = "ket", kernel: str | None = None) -> jax.Array:
    """Apply primitive ops first to last (:func:`gate_operator`, :func:`apply_gates`)."""
    return apply_gates(state, [gate_operator(op, cutoff, dtype) for op in ops], layout, kernel)


def vacuum(n_modes: int, cutoff: int, batch: int = 1, dtype=gates.DEFAULT_DTYPE) -> jax.Array:
    """The vacuum ket ``|0...0>``, shape ``(batch,) + (cutoff,) * n_modes``."""
    ket = jnp.zeros((batch,) + (cutoff,) * n_modes, dtype=dtype)
    return ket.at[(slice(None),) + (0,) * n_modes].set(1.0)


def product_ket(mode_kets: Sequence[jax.Array]) -> jax.Array:
    """Tensor product of single-mode kets ``(batch, D)`` into ``(batch, D, ..., D)``."""
    out = mode_kets[0]
    for k in mode_kets[1:]:
        out = out[..., None] * k.reshape(k.shape[:1] + (1,) * (out.ndim - 1) + k.shape[1:])
    return out
