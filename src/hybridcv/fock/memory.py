"""Size and memory guard: what a simulation or a training ensemble will allocate, estimated from
its sizes before anything is allocated, and a clear refusal when it cannot fit.

A truncated Fock state of M modes at cutoff D has ``D^M`` amplitudes (a density matrix
``D^(2M)``), each ``itemsize`` bytes (8 for complex64, 16 for complex128), per sample of the
batch and per seed of a vmapped ensemble. The estimates below are deliberately simple upper
bounds of the working set (not exact XLA buffer sizes):

* **simulate** (:func:`simulate_bytes`): a few copies of the state (the state, its next value
  and the contraction's temporaries: ``4 x``), the gate matrices (``D^2`` each, a beamsplitter's
  photon-number blocks ``(2D - 1) D^2`` plus their float64/complex128 eigenbasis).
* **training** (:func:`training_bytes`): reverse-mode autodiff keeps every intermediate state of
  the forward pass, so a step holds ``(n_gates + 4)`` states of the minibatch, and the
  validation pass (no gradient) ``4`` states of the validation set; data-dependent encoding
  gates are one ``(batch, D, D)`` matrix each. Everything times the ensemble size.

:func:`check_memory` compares an estimate with :func:`hybridcv.io.available_memory`
(``MemAvailable``, or ``$HYBRIDCV_MEMORY_LIMIT``: ``8G``, ``512M``, ``off``) and raises
:class:`SizeError` (a ``ValueError``: the CLI prints one line and exits 2) naming the sizes, the
estimate and what is available. A state with more than :data:`MAX_STATE_ELEMENTS` amplitudes is
refused even with the guard off: no machine holds it and index arithmetic would overflow.
"""

from __future__ import annotations

from hybridcv.io import MEMORY_ENV, available_memory

#: hard bound on the amplitudes of one state (batch included), whatever the memory limit
MAX_STATE_ELEMENTS = 2**40
#: bytes of one complex amplitude per dtype name
ITEMSIZE = {"complex64": 8, "complex128": 16}
#: copies of the state a contraction holds at once (state, result, temporaries)
STATE_COPIES = 4


class SizeError(ValueError):
    """A size that cannot be simulated here: the message names the sizes, the estimate and the
    memory available (and how to override the limit)."""


def format_bytes(n: float) -> str:
    """``1536`` -> ``"1.5 KiB"``; binary units up to EiB, then powers of ten."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024 or unit == "EiB":
            break
        n /= 1024
    if n >= 1024:
        return f"{n:.3g} EiB"
    return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"


def itemsize(dtype: object) -> int:
    """Bytes per amplitude of a complex dtype (its name, a numpy/JAX dtype)."""
    name = getattr(dtype, "name", None) or str(getattr(dtype, "__name__", dtype))
    name = name.replace("jnp.", "").replace("numpy.", "")
    return ITEMSIZE.get(name, 16 if "128" in name else 8)


def state_elements(modes: int, cutoff: int, batch: int = 1, mixed: bool = False) -> int:
    """Amplitudes of one batched state: ``batch * D^M`` (``D^(2M)`` for a density matrix);
    exact (Python integers never overflow)."""
    return int(batch) * int(cutoff) ** (int(modes) * (2 if mixed else 1))


def _gate_bytes(cutoff: int, size: int, n_two_mode: int, n_single: int, batch: int = 1) -> int:
    d = int(cutoff)
    single = n_single * batch * d * d * size
    # beamsplitter blocks (2D-1, D, D), and the cached eigenbasis (2D-1, D, 2D-1) complex128
    two = (n_two_mode * batch * (2 * d - 1) * d * d * size
           + (2 * d - 1) ** 2 * d * 16 if n_two_mode else 0)
    return single + two


def simulate_bytes(modes: int, cutoff: int, dtype: object = "complex64", mixed: bool = False,
                   n_single: int = 1, n_two_mode: int = 0) -> int:
    """Working set of :func:`hybridcv.fock.simulate` on ``modes`` modes at ``cutoff`` (bytes):
    ``4`` states (density matrices when ``mixed``) and the gate matrices of ``n_single``
    one-mode and ``n_two_mode`` two-mode gates."""
    size = itemsize(dtype)
    states = STATE_COPIES * state_elements(modes, cutoff, 1, mixed) * size
    return states + _gate_bytes(cutoff, size, n_two_mode, n_single)


def network_gates(modes: int, layers: int) -> tuple[int, int]:
    """``(one-mode, two-mode)`` gate counts of the hybrid network's circuit: the encoding (D, S,
    K per mode) and per CV layer two interferometers (``M(M-1)/2`` beamsplitters and ``M``
    rotations each) and ``M`` squeezers, displacements and Kerr gates."""
    m, pairs = int(modes), int(modes) * (int(modes) - 1) // 2
    return 3 * m + int(layers) * (2 * m + 3 * m), int(layers) * 2 * pairs


def training_bytes(modes: int, layers: int, cutoff: int, batch: int, ensemble: int = 1,
                   n_val: int = 300, dtype: object = "complex64", mixed: bool = False) -> int:
    """Working set of training an ensemble of ``ensemble`` seeds of a hybrid network (bytes):
    per seed, ``n_gates + 4`` states of the minibatch (autodiff keeps every intermediate
    state), ``4`` states of the ``n_val`` validation samples, and the gate matrices (the
    ``3M`` encoding gates are per sample). ``mixed``: density matrices (photon loss)."""
    size = itemsize(dtype)
    n_single, n_two = network_gates(modes, layers)
    step = (n_single + n_two + STATE_COPIES) * state_elements(modes, cutoff, batch, mixed) * size
    val = STATE_COPIES * state_elements(modes, cutoff, n_val, mixed) * size
    gates = _gate_bytes(cutoff, size, n_two, n_single) + 3 * modes * batch * cutoff**2 * size
    return int(ensemble) * (step + val + gates)


def check_state_size(modes: int, cutoff: int, batch: int = 1, mixed: bool = False,
                     what: str = "the state") -> None:
    """:class:`SizeError` when one state would exceed :data:`MAX_STATE_ELEMENTS` amplitudes."""
    n = state_elements(modes, cutoff, batch, mixed)
    if n > MAX_STATE_ELEMENTS:
        kind = "density matrix" if mixed else "state"
        raise SizeError(
            f"{what}: {modes} modes at cutoff {cutoff} is a {kind} of {cutoff}^"
            f"{modes * (2 if mixed else 1)}{f' x {batch}' if batch > 1 else ''} = {n:.3g} "
            f"amplitudes, beyond the {MAX_STATE_ELEMENTS:.3g} any machine can hold; use fewer "
            "modes or a smaller cutoff")


def check_memory(estimate: int, what: str) -> None:
    """:class:`SizeError` when ``estimate`` bytes exceed the memory available
    (:func:`hybridcv.io.available_memory`); nothing is refused where that is unknown or the
    limit is ``off``."""
    available, source = available_memory()
    if available is None or estimate <= available:
        return
    raise SizeError(
        f"{what} needs about {format_bytes(estimate)} of memory, but {format_bytes(available)} "
        f"is available ({source}); use fewer modes, a smaller cutoff, batch or ensemble, or set "
        f"{MEMORY_ENV} (e.g. 64G, or off) to override")
