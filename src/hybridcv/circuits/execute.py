"""Running a :class:`~hybridcv.circuits.Circuit`: a pure JAX function of its parameters.

:func:`run` resolves every free :class:`~hybridcv.circuits.ops.Param` from the ``params`` pytree,
builds each operation's exact truncated matrix with the builders of :mod:`hybridcv.fock` and
applies them first to last. The state starts as the product of the preparations (vacuum on every
unprepared mode) and is a ket until the first channel (or from the start, a density matrix, when
a mixed preparation appears); it is never renormalised, and its trace is always reported
(:class:`Result`; a trace below 1 measures the weight the cutoff lost).

Kernels. The operations whose arrays are gate kinds of :mod:`hybridcv.fock.apply` (``Dgate``,
``Sgate``, ``Rgate``, ``Kgate``, ``BSgate``, ``Interferometer``, and also ``Pgate`` (parity
matrix), ``Vgate`` (matrix), ``Fouriergate`` (diagonal), ``MZgate`` and ``CKgate``
(photon-number blocks)) run in runs of consecutive gates through
:func:`hybridcv.fock.circuit.apply_gates`, so ``kernel="native"`` (the compiled CPU kernel) and
``kernel="xla"`` both serve them. ``S2gate`` (difference blocks), ``CXgate``/``CZgate`` (dense
two-mode tensors), the channels and the preparations always run on the pure-JAX (XLA) path.

Batching. A parameter given as a ``(batch,)`` array (per-sample, data-dependent) gives its
gate a leading batch axis, broadcast against the rest of the circuit; every batched parameter
of one run must have the same batch size. The result then carries that leading axis.

Size. Before anything is allocated the final state's size (a density matrix once mixed, times
the batch) is checked as :func:`hybridcv.fock.simulate` checks it
(:class:`hybridcv.fock.memory.SizeError`).

dtype. complex64 by default (the circuit's ``dtype``); complex128 needs 64-bit JAX
(:func:`hybridcv.fock.x64_for`); nothing here changes JAX's global configuration.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.circuits import ops as O
from hybridcv.fock import density, kets, states
from hybridcv.fock import gates_sf as g1
from hybridcv.fock import gates_two_mode as g2
from hybridcv.fock.channels import apply_thermal_loss
from hybridcv.fock.circuit import Gate, Op, apply_gates, gate_operator, interferometer_ops
from hybridcv.fock.circuit import vacuum as vacuum_state
from hybridcv.fock.memory import check_memory, check_state_size, simulate_bytes
from hybridcv.fock.moments import mode_moments
from hybridcv.fock.photon_loss import apply_loss
from hybridcv.fock.validate import check_dtype


class XlaUnitary(NamedTuple):
    """A unitary step outside the gate kinds: ``fn(state, array, axes)`` on a ket's axes (on a
    dm: ``array`` on the ket axes, then ``conj(array)`` on the bra axes)."""

    fn: Callable
    modes: tuple[int, ...]
    array: Any


class ChannelStep(NamedTuple):
    """A channel on one mode of a dm: ``fn(dm, *values, mode)``."""

    fn: Callable
    mode: int
    values: tuple


def apply_dense_two_mode(state: jax.Array, u: jax.Array, axes: tuple[int, int]) -> jax.Array:
    """``psi'[.., m, .., n, ..] = sum_pq U[m, n, p, q] psi[.., p, .., q, ..]`` on two array axes;
    ``u``: ``(D, D, D, D)`` or ``(batch, D, D, D, D)`` (a batch-1 state is broadcast)."""
    j, k = axes
    s = jnp.moveaxis(state, (j, k), (-2, -1))
    if u.ndim == 4:
        out = jnp.einsum("...pq,mnpq->...mn", s, u)
    else:
        if s.shape[0] != u.shape[0]:
            s = jnp.broadcast_to(s, (u.shape[0],) + s.shape[1:])
        out = jnp.einsum("b...pq,bmnpq->b...mn", s, u)
    return jnp.moveaxis(out, (-2, -1), (j, k))


def _s2_apply(state: jax.Array, blocks: jax.Array, axes: tuple[int, int]) -> jax.Array:
    return g2.apply_difference_blocks(state, blocks, axes=tuple(int(a) for a in axes))


# ---------------------------------------------------------------- parameters


def _flatten(params: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A nested dict pytree as ``{"outer.inner": value}`` (``Param("outer.inner")``)."""
    out: dict[str, Any] = {}
    for k, v in params.items():
        if not isinstance(k, str):
            raise TypeError(f"run: parameter names are strings, got {k!r}")
        if isinstance(v, Mapping):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def _lookup(op: O.Operation, pname: str, p: O.Param, params: Mapping[str, Any],
            reads: dict[str, list[tuple[int, ...]]]) -> Any:
    """The value of the free ``p`` (its element ``p.index`` of an array value, checked against
    the array's shape), noting the read in ``reads``."""
    if p.name not in params:
        raise ValueError(f"{op}: parameter {pname} is the free Param({p.name!r}) but "
                         f"run(params) has no value for it (keys: {sorted(params)})")
    reads.setdefault(p.name, []).append(p.index)
    v = params[p.name]
    if not p.index:
        return v
    shape = np.shape(v)
    if len(shape) < len(p.index) or any(i >= n for i, n in zip(p.index, shape, strict=False)):
        raise ValueError(f"{op}: parameter {pname} is {p}, but run(params)[{p.name!r}] has "
                         f"shape {shape}")
    return (v if isinstance(v, (jax.Array, np.ndarray)) else np.asarray(v))[p.index]


def _check_reads(params: Mapping[str, Any], reads: dict[str, list[tuple[int, ...]]]) -> None:
    """ValueError when an array read by indexed Params has leading axes longer than the
    indices read (values no operation uses, as an unknown name is)."""
    for name, idxs in reads.items():
        k = min(len(ix) for ix in idxs)
        if k == 0:
            continue
        need = tuple(max(ix[a] for ix in idxs) + 1 for a in range(k))
        shape = np.shape(params[name])
        if shape[:k] != need:
            raise ValueError(f"run: params[{name!r}] has shape {shape}, but the circuit reads "
                             f"its leading axes {need} only (an array of that shape is "
                             f"expected)")


def _resolve(op: O.Operation, params: Mapping[str, Any], reads: dict[str, list[tuple[int, ...]]],
             cutoff: int) -> list[Any]:
    """The operation's parameter values with every Param looked up (and checked: real and
    finite, and for a ``Vgate`` converged at the cutoff, when concrete)."""
    out = []
    for pname, v in zip(op.param_names, op.params, strict=True):
        if isinstance(v, O.Param):
            v = _lookup(op, pname, v, params, reads)
            if not isinstance(op, (O._StatePreparation, O.PennyLaneInterferometer)):
                O.check_real(f"{op}", pname, v)
        out.append(v)
    if isinstance(op, O.PennyLaneInterferometer):
        op.length_check(len(op.modes), out)
    if isinstance(op, O.Vgate) and isinstance(op.params[0], O.Param):
        O.check_cubic_phase(out[0], cutoff, op.gamma_max)
    if isinstance(op, (O.LossChannel, O.ThermalLossChannel)):
        O._check_unit_interval(f"{op}", "T", out[0])
    if isinstance(op, (O.ThermalLossChannel, O.Thermal)):
        O._check_nonnegative(f"{op}", op.param_names[-1], out[-1])
    return out


def _batch_of(op: O.Operation, values: list[Any]) -> set[int]:
    """The per-sample batch sizes the values carry (empty if none; size 1 broadcasts)."""
    sizes = set()
    if isinstance(op, O._StatePreparation):
        v = values[0]
        core = len(op.modes) * (1 if isinstance(op, O.Ket) else 2)
        if np.ndim(v) == core + 1:
            sizes.add(int(np.shape(v)[0]))
    elif isinstance(op, O.PennyLaneInterferometer):
        for v in values:
            if not isinstance(v, tuple) and np.ndim(v) == 2:
                sizes.add(int(np.shape(v)[1]))
            elif isinstance(v, tuple):
                sizes |= {int(np.shape(x)[0]) for x in v if np.ndim(x) == 1}
    elif not isinstance(op, O.Interferometer):
        sizes = {int(np.shape(v)[0]) for v in values if np.ndim(v) == 1}
    if len(sizes - {1}) > 1:
        raise ValueError(f"{op}: per-sample parameters of different batch sizes {sorted(sizes)}")
    return sizes


# ---------------------------------------------------------------- operations to steps


def _steps(op: O.Operation, v: list[Any], d: int, dt) -> list[Any]:
    """The :class:`~hybridcv.fock.circuit.Gate`, :class:`XlaUnitary` or :class:`ChannelStep`
    of one gate or channel."""
    m = op.modes
    name = op.name
    if name in ("Dgate", "Sgate", "Rgate", "Kgate", "BSgate"):
        return [gate_operator(Op(name, m, tuple(v)), d, dt)]
    if name == "Pgate":
        return [Gate("parity", m, g1.quadratic_phase(v[0], cutoff=d, dtype=dt))]
    if name == "Vgate":
        return [Gate("matrix", m, g1.cubic_phase(v[0], cutoff=d, dtype=dt,
                                                 gamma_max=op.gamma_max))]
    if name == "Fouriergate":
        return [Gate("diag", m, g1.fourier_diag(cutoff=d, dtype=dt))]
    if name == "MZgate":
        return [Gate("blocks", m, g2.mzgate_blocks(v[0], v[1], cutoff=d, dtype=dt))]
    if name == "CKgate":
        return [Gate("blocks", m, g2.cross_kerr_blocks(v[0], cutoff=d, dtype=dt))]
    if name == "S2gate":
        return [XlaUnitary(_s2_apply, m, g2.two_mode_squeezing_blocks(v[0], v[1], cutoff=d,
                                                                      dtype=dt))]
    if name == "CXgate":
        return [XlaUnitary(apply_dense_two_mode, m, g2.controlled_x(v[0], cutoff=d, dtype=dt))]
    if name == "CZgate":
        return [XlaUnitary(apply_dense_two_mode, m, g2.controlled_z(v[0], cutoff=d, dtype=dt))]
    if name == "Interferometer":
        return [gate_operator(p, d, dt) for p in op.decomposition()]
    if name == "PennyLaneInterferometer":
        return [gate_operator(p, d, dt) for p in interferometer_ops(*v, m)]
    if name == "LossChannel":
        return [ChannelStep(apply_loss, m[0], (v[0],))]
    if name == "ThermalLossChannel":
        return [ChannelStep(apply_thermal_loss, m[0], (v[0], v[1]))]
    raise ValueError(f"{op}: no Fock-basis implementation")  # pragma: no cover


def _preparation(op: O.Operation, v: list[Any], d: int, dt) -> tuple[jax.Array, bool]:
    """``(array, is_dm)`` of a preparation with a leading batch axis: a ket ``(B, D, .., D)``
    of its modes or a dm ``(B, ket axes.., bra axes..)``."""
    name = op.name
    if name == "Vacuum":
        arr = states.vacuum_ket(d, dt)
    elif name == "Coherent":
        arr = states.coherent_ket(v[0], v[1], d, dt)
    elif name == "Squeezed":
        arr = states.squeezed_ket(v[0], v[1], d, dt)
    elif name == "DisplacedSqueezed":
        arr = states.displaced_squeezed_ket(*v, cutoff=d, dtype=dt)
    elif name == "Fock":
        arr = states.fock_ket(v[0], d, dt)
    elif name == "Catstate":
        arr = states.cat_ket(*v, cutoff=d, dtype=dt)
    elif name == "Thermal":
        arr = states.thermal_dm(v[0], cutoff=d, dtype=dt)
        return (arr if arr.ndim == 3 else arr[None]), True
    elif name == "Ket":
        arr = jnp.asarray(v[0]).astype(dt)
        k = len(op.modes)
        return (arr if arr.ndim == k + 1 else arr[None]), False
    elif name == "DensityMatrix":
        arr = jnp.asarray(v[0]).astype(dt)
        k = len(op.modes)
        if arr.ndim == 2 * k:
            arr = arr[None]
        perm = [0] + [1 + 2 * i for i in range(k)] + [2 + 2 * i for i in range(k)]
        return jnp.transpose(arr, perm), True
    else:  # pragma: no cover
        raise ValueError(f"{op}: not a preparation")
    return (arr if arr.ndim == 2 else arr[None]), False


def _initial_state(pieces: list[tuple[tuple[int, ...], jax.Array, bool]], n_modes: int,
                   d: int, dt) -> tuple[jax.Array, bool]:
    """The product of the prepared pieces (vacuum elsewhere), modes in order; a dm if any
    piece is mixed. Batch axes of size 1 and B broadcast."""
    prepared = {m for modes, _, _ in pieces for m in modes}
    pieces = list(pieces) + [((m,), states.vacuum_ket(d, dt)[None], False)
                             for m in range(n_modes) if m not in prepared]
    mixed = any(is_dm for _, _, is_dm in pieces)
    if not pieces or (len(pieces) == n_modes and not mixed and not prepared):
        return vacuum_state(n_modes, d, 1, dt), False
    out, labels = None, []
    for modes, arr, is_dm in pieces:
        if mixed and not is_dm:
            arr = density.ket_to_dm(arr)
        labels += [("k", m) for m in modes] + ([("b", m) for m in modes] if mixed else [])
        if out is None:
            out = arr
            continue
        out = (out.reshape(out.shape + (1,) * (arr.ndim - 1))
               * arr.reshape(arr.shape[:1] + (1,) * (out.ndim - 1) + arr.shape[1:]))
    perm = [0] + [1 + labels.index(("k", m)) for m in range(n_modes)]
    if mixed:
        perm += [1 + labels.index(("b", m)) for m in range(n_modes)]
    return jnp.transpose(out, perm), mixed


# ---------------------------------------------------------------- the run


def run(circuit: Any, params: Mapping[str, Any] | None = None, *, dtype: Any = None,
        kernel: str | None = None) -> Result:
    """The final state of ``circuit`` (module docstring) as a :class:`Result`.

    ``params``: ``{name: value}`` for every free :class:`~hybridcv.circuits.ops.Param` (a
    scalar, a ``(batch,)`` array, traced values included); nested dicts name their leaves with
    dots (``{"enc": {"r": 0.1}}`` is ``Param("enc.r")``); a missing or unknown name is a
    ValueError. ``dtype``: complex64/complex128 (default: the circuit's). ``kernel``:
    ``"auto"``, ``"native"``, ``"xla"`` or ``None`` (the process default,
    :mod:`hybridcv.fock.kernel`) for the gate kinds both kernels support; the rest runs on XLA.
    Pure: no state is kept between calls, so ``jax.jit``, ``jax.grad`` and ``jax.vmap`` of a
    function calling it work (the circuit's structure and cutoff are static).
    """
    dt = check_dtype(circuit.dtype if dtype is None else dtype)
    d, n_modes = circuit.cutoff, circuit.n_modes
    params = {} if params is None else params
    if not isinstance(params, Mapping):
        raise TypeError(f"run: params must be a dict {{name: value}}, got {type(params).__name__}")
    params = _flatten(params)
    reads: dict[str, list[tuple[int, ...]]] = {}
    resolved = [(op, _resolve(op, params, reads, d)) for op in circuit.ops]
    unknown = sorted(set(params) - set(reads))
    if unknown:
        raise ValueError(f"run: params has values for {unknown}, which no operation uses (free "
                         f"parameters: {circuit.free_parameters()})")
    _check_reads(params, reads)
    sizes = set().union(*(_batch_of(op, v) for op, v in resolved))
    if len(sizes - {1}) > 1:
        raise ValueError(f"run: per-sample parameters of different batch sizes {sorted(sizes)}")
    batch = max(sizes, default=1)
    mixed_end = circuit.is_mixed
    check_state_size(n_modes, d, batch, mixed_end, f"Circuit.run ({n_modes} modes, cutoff {d})")
    two = sum(op.n_modes == 2 for op in circuit.ops)
    est = simulate_bytes(n_modes, d, dt, mixed_end, len(circuit.ops) - two + 1, two,
                         batch=batch)
    check_memory(est, f"Circuit.run: {n_modes} modes at cutoff {d} ({np.dtype(dt).name}"
                      f"{', mixed' if mixed_end else ''}{f', batch {batch}' if batch > 1 else ''})")
    pieces = [(op.modes, *_preparation(op, v, d, dt)) for op, v in resolved
              if op.category == "preparation"]
    state, mixed = _initial_state(pieces, n_modes, d, dt)
    pending: list[Gate] = []

    def flush(state: jax.Array) -> jax.Array:
        if pending:
            state = apply_gates(state, list(pending), "dm" if mixed else "ket", kernel)
            pending.clear()
        return state

    for op, v in resolved:
        if op.category == "preparation":
            continue
        for step in _steps(op, v, d, dt):
            if isinstance(step, Gate):
                pending.append(step)
                continue
            state = flush(state)
            if isinstance(step, XlaUnitary):
                axes = tuple(k + 1 for k in step.modes)
                state = step.fn(state, step.array, axes)
                if mixed:
                    bra = tuple(k + 1 + n_modes for k in step.modes)
                    state = step.fn(state, jnp.conj(step.array), bra)
            else:
                if not mixed:
                    state, mixed = density.ket_to_dm(state), True
                state = step.fn(state, *step.values, step.mode)
    state = flush(state)
    return Result(state, mixed, bool(sizes), n_modes, d)


@jax.tree_util.register_pytree_node_class
class Result:
    """The final state of a run and its readouts (a pytree: ``jax.jit`` may return it).

    ``state``: the ket ``(D,) * M`` (mode k on axis k), or once mixed the density matrix in
    hybridcv's layout (``M`` ket axes, then ``M`` bra axes, :mod:`hybridcv.fock.density`); with
    a leading batch axis when some parameter was per-sample (``batched``). ``trace``:
    ``sum |psi|^2`` or ``Tr rho``, always computed (not renormalised: below 1 by the weight the
    cutoff lost). Expectations are not divided by the trace (hbar = 2:
    ``<x> = 2 Re <a>``, ``<p> = 2 Im <a>``), as in Strawberry Fields' Fock backend.
    """

    def __init__(self, state: jax.Array, mixed: bool, batched: bool, n_modes: int, cutoff: int,
                 trace: jax.Array | None = None) -> None:
        self._state = state
        self.is_mixed = mixed
        self.batched = batched
        self.n_modes = n_modes
        self.cutoff = cutoff
        if trace is None:
            trace = density.trace(state) if mixed else kets.trace(state)
        self._trace = trace

    def tree_flatten(self):
        return (self._state, self._trace), (self.is_mixed, self.batched, self.n_modes,
                                            self.cutoff)

    @classmethod
    def tree_unflatten(cls, aux, children):
        state, trace = children
        return cls(state, *aux, trace=trace)

    def _out(self, x: jax.Array) -> jax.Array:
        return x if self.batched else x[0]

    def _mode(self, mode: int) -> int:
        if isinstance(mode, bool) or not isinstance(mode, (int, np.integer)) or not (
                0 <= mode < self.n_modes):
            raise ValueError(f"mode {mode!r} out of range 0..{self.n_modes - 1}")
        return int(mode)

    @property
    def state(self) -> jax.Array:
        return self._out(self._state)

    @property
    def trace(self) -> jax.Array:
        return self._out(self._trace)

    def ket(self) -> jax.Array | None:
        """The ket (``None`` once the state is mixed)."""
        return None if self.is_mixed else self.state

    def dm(self, layout: str = "interleaved") -> jax.Array:
        """The density matrix (``|psi><psi|`` of a pure state): ``"interleaved"`` (SF's and the
        reference data's ``[n0, n0', n1, n1', ...]``) or ``"ket_bra"`` (hybridcv's)."""
        if layout not in ("interleaved", "ket_bra"):
            raise ValueError(f"layout {layout!r} is not 'interleaved' or 'ket_bra'")
        rho = self._state if self.is_mixed else density.ket_to_dm(self._state)
        return self._out(density.to_interleaved(rho) if layout == "interleaved" else rho)

    def purity(self) -> jax.Array:
        """``Tr rho^2`` (not normalised; ``trace^2`` for a ket)."""
        p = density.purity(self._state) if self.is_mixed else self._trace**2
        return self._out(p)

    def reduced_dm(self, mode: int) -> jax.Array:
        """The reduced density matrix ``[i, j] = <i|rho_k|j>`` of one mode."""
        k = self._mode(mode)
        fn = density.reduced_dm if self.is_mixed else kets.ket_reduced_dm
        return self._out(fn(self._state, k))

    def fock_probabilities(self, mode: int) -> jax.Array:
        """``P_k(n)``, ``n < cutoff``, of one mode."""
        k = self._mode(mode)
        if self.is_mixed:
            rho = density.reduced_dm(self._state, k)
            return self._out(jnp.real(jnp.diagonal(rho, axis1=-2, axis2=-1)))
        return self._out(kets.fock_probabilities(self._state, k))

    def _moment(self, mode: int, name: str, fn: Callable) -> jax.Array:
        k = self._mode(mode)
        if self.is_mixed:
            return self._out(mode_moments(density.reduced_dm(self._state, k))[name])
        return self._out(fn(self._state, k))

    def mean_photon(self, mode: int) -> jax.Array:
        """``<n_k>``."""
        return self._moment(mode, "mean_photon", kets.mean_photon)

    def quad_x(self, mode: int) -> jax.Array:
        """``<x_k> = 2 Re <a_k>`` (hbar = 2)."""
        return self._moment(mode, "quad_x", kets.quad_x)

    def quad_p(self, mode: int) -> jax.Array:
        """``<p_k> = 2 Im <a_k>`` (hbar = 2)."""
        return self._moment(mode, "quad_p", kets.quad_p)

    def __repr__(self) -> str:
        kind = "dm" if self.is_mixed else "ket"
        try:
            tr = np.round(np.asarray(self.trace), 6).tolist()
        except Exception:  # noqa: BLE001 - a traced trace
            tr = "<traced>"
        return (f"Result({kind}, modes={self.n_modes}, cutoff={self.cutoff}, "
                f"shape={tuple(self.state.shape)}, trace={tr})")
