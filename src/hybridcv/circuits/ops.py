"""Typed circuit operations with Strawberry Fields 0.23 names, parameters and defaults (hbar = 2).

Every operation is a small immutable record: its parameter values (in SF's order, defaults
filled in) and, once placed on a circuit, the modes it acts on. Nothing here builds a matrix;
:mod:`hybridcv.circuits.execute` maps each operation to the exact builder of :mod:`hybridcv.fock`.
The conventions are those of ``strawberryfields.ops`` 0.23 (and of the builders, which are
checked against SF's own matrices in tests/fock/test_sf_reference.py):

Single-mode gates

* ``Dgate(r, phi=0)``: ``D(alpha) = exp(alpha a^dag - alpha^* a)``, ``alpha = r e^{i phi}``.
* ``Sgate(r, phi=0)``: ``S(z) = exp((z^* a^2 - z a^dag^2) / 2)``, ``z = r e^{i phi}``.
* ``Rgate(theta)``: ``R(theta) = exp(i theta n)``.
* ``Kgate(kappa)``: ``K(kappa) = exp(i kappa n^2)``.
* ``Pgate(s)``: ``P(s) = exp(i s x^2 / (2 hbar))`` (the exact operator; SF's Fock backend applies
  its decomposition, which differs by the global phase ``e^{i arctan(s/2)/2}``).
* ``Vgate(gamma)``: ``V(gamma) = exp(i gamma x^3 / (3 hbar))``, exact elements by quadrature,
  refused when they have not converged at the cutoff
  (:func:`hybridcv.fock.gates_sf.cubic_phase_check`).
* ``Fouriergate()``: ``F = R(pi/2)``.

Two-mode gates (modes ``(q[i], q[j])`` in that order)

* ``BSgate(theta=pi/4, phi=0)``: ``exp(theta (e^{i phi} a_i a_j^dag - e^{-i phi} a_i^dag a_j))``.
* ``MZgate(phi_in, phi_ex)``: ``BS(pi/4, pi/2) R_i(phi_in) BS(pi/4, pi/2) R_i(phi_ex)``.
* ``S2gate(r, phi=0)``: ``exp(z a_i^dag a_j^dag - z^* a_i a_j)``, ``z = r e^{i phi}``.
* ``CKgate(kappa)``: ``exp(i kappa n_i n_j)``.
* ``CXgate(s=1)``: ``exp(-i s x_i p_j / hbar)``; ``CZgate(s=1)``: ``exp(i s x_i x_j / hbar)``.

Many-mode gates: ``Interferometer(U)`` (SF's rectangular Clements mesh,
:func:`hybridcv.fock.interferometer.interferometer_from_unitary`) and
``Interferometer.from_pennylane(theta, phi, varphi)`` (PennyLane's ``Interferometer`` angles).

Channels (the state becomes a density matrix): ``LossChannel(T)``,
``ThermalLossChannel(T, nbar)``.

Preparations (before any gate on their modes): ``Vacuum()``, ``Coherent(r=0, phi=0)``,
``Squeezed(r=0, phi=0)``, ``DisplacedSqueezed(r_d=0, phi_d=0, r_s=0, phi_s=0)``, ``Fock(n=0)``,
``Catstate(a=0, phi=0, p=0)``, ``Thermal(n=0)`` (mixed), ``Ket(state)``,
``DensityMatrix(state)`` (mixed; SF's interleaved layout ``[n0, n0', n1, n1', ...]``).

Parameters. A real parameter is a Python or NumPy number, a JAX scalar (traced values included),
a 1-d array of per-sample values (a leading batch axis, broadcast over the circuit), or a free
:class:`Param` resolved from the ``params`` pytree of :meth:`hybridcv.circuits.Circuit.run`. A
complex, non-finite or non-numeric value is refused at construction, naming the operation and
the parameter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import jax
import numpy as np

from hybridcv.circuits.registers import append_to_registers

#: the categories of :class:`Operation`
CATEGORIES = ("gate", "channel", "preparation")


@dataclass(frozen=True)
class Param:
    """A free (symbolic) parameter: its value is looked up by ``name`` in the ``params`` pytree
    given to :meth:`hybridcv.circuits.Circuit.run` (a scalar, or a ``(batch,)`` array of
    per-sample values; traced values under ``jit``/``grad``/``vmap`` included).

    ``index`` (default ``()``: the whole value) reads one element or row of an array value:
    ``Param("w.r", (l, i))`` is ``params["w"]["r"][l, i]``, so one weight array of a template
    (:func:`hybridcv.circuits.templates.cv_neural_net_layers`) feeds many gates. The run checks
    each index against the array's shape and refuses an array whose leading axes are larger
    than the indices read from it (values no operation uses)."""

    name: str
    index: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"Param needs a non-empty string name, got {self.name!r}")
        idx = self.index
        if not isinstance(idx, tuple) or any(
                isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0
                for i in idx):
            raise TypeError(f"Param {self.name!r}: index must be a tuple of non-negative ints, "
                            f"got {idx!r}")
        object.__setattr__(self, "index", tuple(int(i) for i in idx))

    def __str__(self) -> str:
        if not self.index:
            return self.name
        return f"{self.name}[{', '.join(str(i) for i in self.index)}]"


def is_traced(v: Any) -> bool:
    """True for a JAX tracer (a value inside ``jit``/``grad``/``vmap``)."""
    return isinstance(v, jax.core.Tracer)


def check_real(where: str, name: str, v: Any) -> Any:
    """``v`` if it is a valid real parameter (module docstring), else TypeError/ValueError
    naming ``where`` (the operation) and ``name`` (the parameter). Traced values are checked for
    dtype and rank only."""
    if isinstance(v, Param):
        return v
    if is_traced(v):
        if np.issubdtype(v.dtype, np.complexfloating):
            raise TypeError(f"{where}: parameter {name} must be real, got a complex traced value")
        if v.ndim > 1:
            raise ValueError(f"{where}: parameter {name} must be a scalar or a (batch,) array, "
                             f"got shape {v.shape}")
        return v
    if isinstance(v, (bool, np.bool_)) or isinstance(v, str):
        raise TypeError(f"{where}: parameter {name} must be a real number, got {v!r}")
    try:
        arr = np.asarray(v)
    except Exception as exc:  # noqa: BLE001 - anything that is not array-like
        raise TypeError(f"{where}: parameter {name} must be a real number, got {v!r}") from exc
    if np.issubdtype(arr.dtype, np.complexfloating):
        raise TypeError(f"{where}: parameter {name} must be real, got {v!r}")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise TypeError(f"{where}: parameter {name} must be a real number, got {v!r}")
    if arr.ndim > 1:
        raise ValueError(f"{where}: parameter {name} must be a scalar or a (batch,) array of "
                         f"per-sample values, got shape {arr.shape}")
    if arr.ndim == 1 and arr.shape[0] == 0:
        raise ValueError(f"{where}: parameter {name} is an empty array")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: parameter {name} must be finite, got {v!r}")
    return v


def format_value(v: Any) -> str:
    """SF-style text of one parameter: ``.4g`` numbers, a Param's name, an array's shape."""
    if isinstance(v, Param):
        return str(v)
    if is_traced(v):
        return f"<traced {v.shape}>"
    arr = np.asarray(v)
    if arr.ndim == 0:
        x = arr.item()
        if isinstance(x, complex):
            return f"{x:.4g}"
        if float(x) == int(float(x)) and abs(float(x)) < 1e15:
            return str(int(float(x)))
        return f"{float(x):.4g}"
    return f"<array {arr.shape}>"


def _freeze(v: Any) -> Any:
    """A hashable, comparable stand-in for a parameter value (for circuit equality)."""
    if isinstance(v, Param):
        return v
    if is_traced(v):
        return ("traced", id(v))
    arr = np.asarray(v)
    if arr.ndim == 0:
        return arr.item()
    return ("array", arr.shape, tuple(arr.ravel().tolist()))


class Operation:
    """Base of every operation: ``params`` (SF's order, defaults filled in) and ``modes``
    (``None`` until the operation is placed on a circuit: ``op | q[0]``,
    ``circuit.append(op, 0)`` or :meth:`on`).

    Class attributes: ``name`` (SF's class name), ``param_names``, ``n_modes`` (1, 2, or
    ``None`` for any number), ``category`` (``gate``, ``channel``, ``preparation``), ``mixed``
    (a preparation that makes the state a density matrix)."""

    name: ClassVar[str] = "Operation"
    param_names: ClassVar[tuple[str, ...]] = ()
    n_modes: ClassVar[int | None] = 1
    category: ClassVar[str] = "gate"
    mixed: ClassVar[bool] = False

    def __init__(self, *params: Any, modes: Sequence[int] | None = None) -> None:
        if len(params) != len(self.param_names):
            raise TypeError(f"{self.name} takes {len(self.param_names)} parameter(s) "
                            f"{self.param_names}, got {len(params)}")
        self.params: tuple[Any, ...] = tuple(self._check_params(params))
        self.modes: tuple[int, ...] | None = None if modes is None else tuple(modes)

    def _check_params(self, params: Sequence[Any]) -> list[Any]:
        return [check_real(self.name, n, v) for n, v in zip(self.param_names, params,
                                                             strict=True)]

    # ---- placing on modes
    def on(self, *modes: int) -> Operation:
        """A copy placed on ``modes`` (for ``circuit >> op.on(0, 1)``)."""
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out.modes = tuple(modes)
        return out

    def __or__(self, regs: Any) -> Operation:
        """SF's ``op | q[0]`` / ``op | (q[0], q[1])``: append to the circuit of the register
        references (or, inside ``with circuit.context``, of plain mode numbers)."""
        return append_to_registers(self, regs)

    # ---- circuit-time checks (overridden where an op needs the cutoff)
    def check(self, cutoff: int) -> None:
        """Checks that need the circuit's cutoff (Fock level, Vgate convergence, state shapes);
        ValueError naming the operation."""

    # ---- text
    def free_parameters(self) -> set[str]:
        return {p.name for p in self.params if isinstance(p, Param)}

    def param_text(self) -> str:
        return ", ".join(format_value(p) for p in self.params)

    def __str__(self) -> str:
        head = f"{self.name}({self.param_text()})" if self.params else self.name
        if self.modes is None:
            return head
        return f"{head} | ({', '.join(f'q[{m}]' for m in self.modes)})"

    def __repr__(self) -> str:
        return f"<{self}>"

    def key(self) -> tuple:
        """What makes two operations equal: name, modes and parameter values."""
        return (self.name, self.modes, tuple(_freeze(p) for p in self.params))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Operation) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())


# ---------------------------------------------------------------- single-mode gates


class Dgate(Operation):
    """SF ``Dgate(r, phi=0)``: ``D(r e^{i phi}) = exp(alpha a^dag - alpha^* a)``
    (:func:`hybridcv.fock.gates.displacement`)."""

    name = "Dgate"
    param_names = ("r", "phi")

    def __init__(self, r: Any, phi: Any = 0.0) -> None:
        super().__init__(r, phi)


class Sgate(Operation):
    """SF ``Sgate(r, phi=0)``: ``S(z) = exp((z^* a^2 - z a^dag^2) / 2)``, ``z = r e^{i phi}``
    (:func:`hybridcv.fock.gates.squeezing`)."""

    name = "Sgate"
    param_names = ("r", "phi")

    def __init__(self, r: Any, phi: Any = 0.0) -> None:
        super().__init__(r, phi)


class Rgate(Operation):
    """SF ``Rgate(theta)``: ``R(theta) = exp(i theta n)`` (exact diagonal)."""

    name = "Rgate"
    param_names = ("theta",)

    def __init__(self, theta: Any) -> None:
        super().__init__(theta)


class Kgate(Operation):
    """SF ``Kgate(kappa)``: ``K(kappa) = exp(i kappa n^2)`` (exact diagonal)."""

    name = "Kgate"
    param_names = ("kappa",)

    def __init__(self, kappa: Any) -> None:
        super().__init__(kappa)


class Pgate(Operation):
    """SF ``Pgate(s)``: ``P(s) = exp(i s x^2 / (2 hbar))``, ``P^dag p P = p + s x``
    (:func:`hybridcv.fock.gates_sf.quadratic_phase`, exact operator including the global phase
    ``e^{i arctan(s/2)/2}`` that SF's decomposition drops)."""

    name = "Pgate"
    param_names = ("s",)

    def __init__(self, s: Any) -> None:
        super().__init__(s)


class Vgate(Operation):
    """SF ``Vgate(gamma)``: ``V(gamma) = exp(i gamma x^3 / (3 hbar))``, ``V^dag p V = p + gamma
    x^2`` (:func:`hybridcv.fock.gates_sf.cubic_phase`: exact elements by quadrature on a grid
    sized for ``|gamma| <= gamma_max``). A concrete ``gamma`` whose cutoff block has not converged
    (:func:`hybridcv.fock.gates_sf.cubic_phase_check`) is refused when the gate is added; raise
    ``gamma_max`` to allow larger values (a finer grid)."""

    name = "Vgate"
    param_names = ("gamma",)

    def __init__(self, gamma: Any, gamma_max: float | None = None) -> None:
        from hybridcv.fock.gates_sf import DEFAULT_GAMMA_MAX

        super().__init__(gamma)
        gm = DEFAULT_GAMMA_MAX if gamma_max is None else gamma_max
        if isinstance(gm, bool) or not isinstance(gm, (int, float)) or not (
                math.isfinite(gm) and gm > 0):
            raise ValueError(f"Vgate: gamma_max must be a positive number, got {gamma_max!r}")
        self.gamma_max = float(gm)

    def check(self, cutoff: int) -> None:
        check_cubic_phase(self.params[0], cutoff, self.gamma_max)

    def key(self) -> tuple:
        return super().key() + (self.gamma_max,)


def check_cubic_phase(gamma: Any, cutoff: int, gamma_max: float) -> None:
    """ValueError naming the Vgate when the cutoff block of ``V(gamma)`` has not converged
    (largest ``|gamma|`` of a per-sample array); free or traced values are not checked here."""
    from hybridcv.fock.gates_sf import cubic_phase_check

    if isinstance(gamma, Param) or is_traced(gamma):
        return
    g = float(np.max(np.abs(np.asarray(gamma, dtype=np.float64))))
    chk = cubic_phase_check(g, cutoff, gamma_max)
    if not chk.converged:
        why = (f"|gamma| = {g:g} exceeds gamma_max = {gamma_max:g}" if g > gamma_max else
               f"quadrature error {chk.quadrature_error:.2e}")
        raise ValueError(f"Vgate({g:g}): its matrix elements have not converged at cutoff "
                         f"{cutoff} ({why}); pass Vgate(gamma, gamma_max=...) >= |gamma|")


class Fouriergate(Operation):
    """SF ``Fouriergate()``: ``F = R(pi/2) = exp(i pi n / 2)``, ``F^dag x F = -p`` (exact
    diagonal ``i^n``)."""

    name = "Fouriergate"

    def __init__(self) -> None:
        super().__init__()


# ---------------------------------------------------------------- two-mode gates


class BSgate(Operation):
    """SF ``BSgate(theta=pi/4, phi=0)``:
    ``exp(theta (e^{i phi} a_1 a_2^dag - e^{-i phi} a_1^dag a_2))`` (exact photon-number
    blocks, :func:`hybridcv.fock.gates.beamsplitter_blocks`)."""

    name = "BSgate"
    param_names = ("theta", "phi")
    n_modes = 2

    def __init__(self, theta: Any = math.pi / 4, phi: Any = 0.0) -> None:
        super().__init__(theta, phi)


class MZgate(Operation):
    """SF ``MZgate(phi_in, phi_ex)``: ``BS(pi/4, pi/2) R_1(phi_in) BS(pi/4, pi/2) R_1(phi_ex)``
    (:func:`hybridcv.fock.gates_two_mode.mzgate_blocks`)."""

    name = "MZgate"
    param_names = ("phi_in", "phi_ex")
    n_modes = 2

    def __init__(self, phi_in: Any, phi_ex: Any) -> None:
        super().__init__(phi_in, phi_ex)


class S2gate(Operation):
    """SF ``S2gate(r, phi=0)``: ``exp(z a_1^dag a_2^dag - z^* a_1 a_2)``, ``z = r e^{i phi}``;
    ``S2|00> = sech r sum_n (e^{i phi} tanh r)^n |n, n>``
    (:func:`hybridcv.fock.gates_two_mode.two_mode_squeezing_blocks`)."""

    name = "S2gate"
    param_names = ("r", "phi")
    n_modes = 2

    def __init__(self, r: Any, phi: Any = 0.0) -> None:
        super().__init__(r, phi)


class CKgate(Operation):
    """SF ``CKgate(kappa)``: ``exp(i kappa n_1 n_2)`` (exact, as photon-number blocks)."""

    name = "CKgate"
    param_names = ("kappa",)
    n_modes = 2

    def __init__(self, kappa: Any) -> None:
        super().__init__(kappa)


class CXgate(Operation):
    """SF ``CXgate(s=1)``: ``exp(-i s x_1 p_2 / hbar)``, ``|x_1, x_2> -> |x_1, x_2 + s x_1>``
    (:func:`hybridcv.fock.gates_two_mode.controlled_x`, exact at the cutoff, unlike SF's Fock
    backend)."""

    name = "CXgate"
    param_names = ("s",)
    n_modes = 2

    def __init__(self, s: Any = 1.0) -> None:
        super().__init__(s)


class CZgate(Operation):
    """SF ``CZgate(s=1)``: ``exp(i s x_1 x_2 / hbar)``
    (:func:`hybridcv.fock.gates_two_mode.controlled_z`)."""

    name = "CZgate"
    param_names = ("s",)
    n_modes = 2

    def __init__(self, s: Any = 1.0) -> None:
        super().__init__(s)


# ---------------------------------------------------------------- interferometers


class Interferometer(Operation):
    """SF ``Interferometer(U)`` on ``M`` modes: ``W a_j^dag W^dag = sum_i U[i, j] a_i^dag``,
    decomposed by SF 0.23's rectangular (Clements) mesh into ``BSgate``/``Rgate``
    (:func:`hybridcv.fock.interferometer.interferometer_from_unitary`). ``U`` is a concrete
    unitary matrix (checked to ``tol``; its decomposition is NumPy, not traced). For trainable
    meshes use :meth:`from_pennylane` with free angles."""

    name = "Interferometer"
    param_names = ("U",)
    n_modes = None

    def __init__(self, U: Any, tol: float = 1e-6) -> None:
        from hybridcv.fock.interferometer import check_unitary

        if isinstance(U, Param) or is_traced(U):
            raise TypeError("Interferometer: U must be a concrete unitary matrix (its Clements "
                            "decomposition is not traced); use Interferometer.from_pennylane "
                            "with free angles to train a mesh")
        try:
            u = check_unitary(U, tol)
        except ValueError as exc:
            raise ValueError(f"Interferometer: {exc}") from None
        self.params = (u,)
        self.modes = None
        self.tol = float(tol)

    @property
    def size(self) -> int:
        return int(self.params[0].shape[0])

    def decomposition(self) -> list:
        """The ``BSgate``/``Rgate`` :class:`hybridcv.fock.circuit.Op` list on this operation's
        modes (computed once per placed operation)."""
        from hybridcv.fock.interferometer import interferometer_from_unitary

        cached = self.__dict__.get("_prims")
        if cached is None or cached[0] != self.modes:
            cached = (self.modes, interferometer_from_unitary(self.params[0], self.modes,
                                                              self.tol))
            self.__dict__["_prims"] = cached
        return cached[1]

    def param_text(self) -> str:
        return f"<{self.size}x{self.size} unitary>"

    @staticmethod
    def from_pennylane(theta: Any, phi: Any, varphi: Any) -> PennyLaneInterferometer:
        """PennyLane's ``Interferometer(theta, phi, varphi, mesh='rectangular',
        beamsplitter='pennylane')`` (:class:`PennyLaneInterferometer`)."""
        return PennyLaneInterferometer(theta, phi, varphi)


class PennyLaneInterferometer(Operation):
    """PennyLane's ``Interferometer(theta, phi, varphi)`` (rectangular mesh, ``pennylane``
    beamsplitter) on ``M`` modes: ``BSgate(theta[n], phi[n])`` on the mesh pairs, then
    ``Rgate(varphi[i])`` on every mode (:func:`hybridcv.fock.circuit.interferometer_ops`).
    ``theta``, ``phi``: ``M(M-1)/2`` angles each, ``varphi``: ``M``; each a sequence or array
    of real values, or one free :class:`Param` resolving to such an array."""

    name = "PennyLaneInterferometer"
    param_names = ("theta", "phi", "varphi")
    n_modes = None

    def _check_params(self, params: Sequence[Any]) -> list[Any]:
        out = []
        for n, v in zip(self.param_names, params, strict=True):
            if isinstance(v, Param) or is_traced(v):
                out.append(v)
                continue
            if isinstance(v, (list, tuple)):
                for i, x in enumerate(v):
                    if isinstance(x, Param):  # one Param per angle list, or real values
                        raise TypeError(f"{self.name}: {n}[{i}] is the free parameter {x}; "
                                        f"give {n} as one Param (an array of angles) or as "
                                        "real values")
                out.append(tuple(check_real(self.name, f"{n}[{i}]", x) for i, x in enumerate(v)))
                continue
            arr = np.asarray(v)
            if arr.ndim < 1:
                raise ValueError(f"{self.name}: {n} must be a sequence of angles, got {v!r}")
            for i in range(arr.shape[0]):
                check_real(self.name, f"{n}[{i}]", arr[i])
            out.append(v)
        return out

    def length_check(self, n_modes: int, values: Sequence[Any] | None = None) -> None:
        """``ValueError`` unless ``theta``, ``phi`` have ``M(M-1)/2`` entries and ``varphi``
        ``M``: the operation's own values (a free Param is checked once resolved: ``values``,
        from :func:`hybridcv.circuits.execute.run`, where a short traced vector would otherwise
        be read out of bounds)."""
        want = {"theta": n_modes * (n_modes - 1) // 2, "phi": n_modes * (n_modes - 1) // 2,
                "varphi": n_modes}
        for n, v in zip(self.param_names, self.params if values is None else values,
                        strict=True):
            if isinstance(v, Param):
                continue
            got = len(v) if isinstance(v, tuple) else (np.shape(v) or (None,))[0]
            if got != want[n]:
                raise ValueError(f"{self.name} on {n_modes} modes: {n} needs {want[n]} "
                                 f"angle(s), got {got}")

    def param_text(self) -> str:
        def one(v):
            if isinstance(v, Param):
                return str(v)
            if isinstance(v, tuple):
                return "[" + ", ".join(format_value(x) for x in v) + "]"
            return f"<array {np.shape(v)}>"
        return ", ".join(one(v) for v in self.params)

    def key(self) -> tuple:
        def fr(v):
            return tuple(_freeze(x) for x in v) if isinstance(v, tuple) else _freeze(v)
        return (self.name, self.modes, tuple(fr(v) for v in self.params))


# ---------------------------------------------------------------- channels


class LossChannel(Operation):
    """SF ``LossChannel(T)``: ``a -> sqrt(T) a + sqrt(1 - T) b``, ``b`` in vacuum and traced out
    (:func:`hybridcv.fock.photon_loss.apply_loss`); ``0 <= T <= 1``."""

    name = "LossChannel"
    param_names = ("T",)
    category = "channel"

    def __init__(self, T: Any) -> None:
        super().__init__(T)
        _check_unit_interval(self.name, "T", self.params[0])


class ThermalLossChannel(Operation):
    """SF ``ThermalLossChannel(T, nbar)``: loss into a thermal environment of mean photon number
    ``nbar`` (:func:`hybridcv.fock.channels.apply_thermal_loss`; SF 0.23's Fock backend has no
    implementation of it); ``0 <= T <= 1``, ``nbar >= 0``."""

    name = "ThermalLossChannel"
    param_names = ("T", "nbar")
    category = "channel"

    def __init__(self, T: Any, nbar: Any) -> None:
        super().__init__(T, nbar)
        _check_unit_interval(self.name, "T", self.params[0])
        _check_nonnegative(self.name, "nbar", self.params[1])


def _concrete(v: Any) -> np.ndarray | None:
    return None if isinstance(v, Param) or is_traced(v) else np.asarray(v, dtype=np.float64)


def _check_unit_interval(where: str, name: str, v: Any) -> None:
    a = _concrete(v)
    if a is not None and not np.all((a >= 0.0) & (a <= 1.0)):
        raise ValueError(f"{where}: {name}={v!r} outside [0, 1]")


def _check_nonnegative(where: str, name: str, v: Any) -> None:
    a = _concrete(v)
    if a is not None and not np.all(a >= 0.0):
        raise ValueError(f"{where}: {name}={v!r} is negative")


# ---------------------------------------------------------------- preparations


class Preparation(Operation):
    """Base of the state preparations: placed before any gate on its modes (the circuit starts
    every unprepared mode in the vacuum)."""

    category = "preparation"


class Vacuum(Preparation):
    """SF ``Vacuum()``: ``|0>``."""

    name = "Vacuum"

    def __init__(self) -> None:
        super().__init__()


class Coherent(Preparation):
    """SF ``Coherent(r=0, phi=0)``: ``D(r e^{i phi})|0>``
    (:func:`hybridcv.fock.states.coherent_ket`)."""

    name = "Coherent"
    param_names = ("r", "phi")

    def __init__(self, r: Any = 0.0, phi: Any = 0.0) -> None:
        super().__init__(r, phi)


class Squeezed(Preparation):
    """SF ``Squeezed(r=0, phi=0)``: ``S(r e^{i phi})|0>``
    (:func:`hybridcv.fock.states.squeezed_ket`)."""

    name = "Squeezed"
    param_names = ("r", "phi")

    def __init__(self, r: Any = 0.0, phi: Any = 0.0) -> None:
        super().__init__(r, phi)


class DisplacedSqueezed(Preparation):
    """SF ``DisplacedSqueezed(r_d=0, phi_d=0, r_s=0, phi_s=0)``: ``D(r_d e^{i phi_d})
    S(r_s e^{i phi_s})|0>`` (:func:`hybridcv.fock.states.displaced_squeezed_ket`)."""

    name = "DisplacedSqueezed"
    param_names = ("r_d", "phi_d", "r_s", "phi_s")

    def __init__(self, r_d: Any = 0.0, phi_d: Any = 0.0, r_s: Any = 0.0,
                 phi_s: Any = 0.0) -> None:
        super().__init__(r_d, phi_d, r_s, phi_s)


class Fock(Preparation):
    """SF ``Fock(n=0)``: ``|n>``; ``n`` a non-negative int below the cutoff."""

    name = "Fock"
    param_names = ("n",)

    def __init__(self, n: int = 0) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise TypeError(f"Fock: n must be a non-negative int, got {n!r}")
        super().__init__(int(n))

    def check(self, cutoff: int) -> None:
        n = self.params[0]
        if n >= cutoff:
            raise ValueError(f"Fock({n}): the cutoff {cutoff} keeps levels 0..{cutoff - 1} only; "
                             f"use a cutoff above {n}")


class Catstate(Preparation):
    """SF ``Catstate(a=0, phi=0, p=0)``: ``N (|alpha> + e^{i pi p}|-alpha>)``,
    ``alpha = a e^{i phi}`` (:func:`hybridcv.fock.states.cat_ket`)."""

    name = "Catstate"
    param_names = ("a", "phi", "p")

    def __init__(self, a: Any = 0.0, phi: Any = 0.0, p: Any = 0.0) -> None:
        super().__init__(a, phi, p)


class Thermal(Preparation):
    """SF ``Thermal(n=0)``: ``rho = sum_k n^k / (1 + n)^{k+1} |k><k|`` (mixed;
    :func:`hybridcv.fock.states.thermal_dm`); ``n >= 0``."""

    name = "Thermal"
    param_names = ("n",)
    mixed = True

    def __init__(self, n: Any = 0.0) -> None:
        super().__init__(n)
        _check_nonnegative(self.name, "n", self.params[0])


class _StatePreparation(Preparation):
    """``Ket``/``DensityMatrix``: one array parameter, the state of the modes it is placed on."""

    param_names = ("state",)
    n_modes = None

    def __init__(self, state: Any) -> None:
        if not (isinstance(state, Param) or is_traced(state)):
            arr = np.asarray(state)
            if not (np.issubdtype(arr.dtype, np.number)) or arr.ndim == 0:
                raise TypeError(f"{self.name}: state must be an array of amplitudes, got "
                                f"{state!r}")
        self.params = (state,)
        self.modes = None
        self.batched = False

    def param_text(self) -> str:
        v = self.params[0]
        return str(v) if isinstance(v, Param) else f"<array {np.shape(v)}>"

    def key(self) -> tuple:
        v = self.params[0]
        fr = v if isinstance(v, Param) else (("traced", id(v)) if is_traced(v) else (
            np.shape(v), tuple(np.asarray(v).ravel().tolist())))
        return (self.name, self.modes, (fr,))


class Ket(_StatePreparation):
    """SF ``Ket(state)``: the pure state of the modes it is placed on, shape ``(D,) * k`` (or
    ``(batch, D, ..., D)`` per sample), checked against the cutoff when added
    (:func:`hybridcv.fock.states.prepare_ket`)."""

    name = "Ket"


class DensityMatrix(_StatePreparation):
    """SF ``DensityMatrix(state)``: the mixed state of the modes it is placed on, in SF's
    interleaved layout ``[n0, n0', n1, n1', ...]`` (or with a leading batch axis), checked for
    shape, finiteness and hermiticity when added (:func:`hybridcv.fock.states.prepare_dm`)."""

    name = "DensityMatrix"
    mixed = True


#: every operation class by its SF name
OPERATIONS: dict[str, type[Operation]] = {
    c.name: c for c in (
        Dgate, Sgate, Rgate, Kgate, Pgate, Vgate, Fouriergate,
        BSgate, MZgate, S2gate, CKgate, CXgate, CZgate, Interferometer, PennyLaneInterferometer,
        LossChannel, ThermalLossChannel,
        Vacuum, Coherent, Squeezed, DisplacedSqueezed, Fock, Catstate, Thermal, Ket,
        DensityMatrix,
    )
}
