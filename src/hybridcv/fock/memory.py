"""Size and memory guard: what a simulation, a training ensemble, the a_max search or a noise
analysis will allocate, estimated from its sizes before anything is allocated, and a clear
refusal when it cannot fit.

**Sizes first, in logarithms.** Every size is checked to be an integer in range before any
arithmetic (:func:`count`: a float, a bool or a 400-digit integer is a :class:`SizeError` naming
it), and a state's amplitudes ``batch * D^M`` (``D^(2M)`` for a density matrix) are compared with
:data:`MAX_STATE_ELEMENTS` as ``log(batch) + M log(D)`` before the exact integer is formed
(:func:`check_state_size`), so ``modes=10**30`` or ``cutoff=10**20`` is refused at once: nothing
here can overflow, and nothing iterates over a size or builds a power of one.

**The model** (bytes). Every estimate is an upper bound of the peak resident memory a run adds
to a process that has imported hybridcv, checked against the peaks measured on a grid of sizes
(``bench/memory_calibration.py``; the table is in docs/reliability.md, "Size and memory guard", and
``tests/fock/test_memory.py`` fails if an estimate falls below a committed measurement). It is a
sum of explained terms, not a fit; with ``S`` the bytes of one state (``D^M`` amplitudes of 8
bytes in complex64, 16 in complex128; ``D^(2M)`` for a density matrix):

* **constants**: :data:`RUNTIME_BYTES` for JAX's CPU client and the first compilations, plus the
  compiled programs of the workload and the compiler's peak while building them:
  :data:`TRAIN_PROGRAM_BYTES` (the epoch program: value and gradient, the optimizer, the scan),
  :data:`SEARCH_PROGRAM_BYTES` (the a_max search's loop, a noise grid),
  :data:`CLASSICAL_PROGRAM_BYTES`, each the measured peak of its smallest run; compiled code
  grows with the circuit: :data:`COMPILE_BYTES_PER_LAYER` and :data:`COMPILE_BYTES_PER_LEVEL`
  per CV layer and Fock level squared (the squeezer and displacement recurrences run over the
  levels), :data:`COMPILE_BYTES_PER_GATE` per gate on the XLA path (each gate is its own
  operations), :data:`COMPILE_BYTES_PER_MODE` for ``simulate`` (its gates compile per axis);
* the **native kernel's scratch** (``csrc/fock_native.cc``, docs/kernel.md), thread-local and
  kept for the life of the process: a tile of ``W`` samples (``W = 16`` in complex64, 8 in
  complex128; 4 and 2 for batches of at most that many) is ``D^M * 2W`` reals (4 ``S`` for one
  complex64 state); the forward pass holds one, the backward pass the state, its cotangent, the
  checkpoints and the *tape*: one tile per gate, or ``ceil(sqrt(G)) + ceil(G / ceil(sqrt(G)))``
  tiles when ``G`` tiles exceed ``$HYBRIDCV_NATIVE_TAPE_MB`` (default 256), on every thread
  that may run it (:func:`native_threads`);
* the **states XLA holds**. :func:`simulate_bytes`: :data:`SIMULATE_STATES` (the state, the
  kernel's input and output, the result's copy) and the moments' ``2M`` reduced copies of a ket
  (transposed copies, all live in one compiled program), or a loss channel's
  :data:`LOSS_STATES` copies of a density matrix; the XLA path :data:`XLA_STATES_PER_GATE` more.
  :func:`training_bytes`, per seed of the vmapped ensemble: the minibatch step's states and
  cotangents (:data:`NATIVE_STEP_STATES` per sample; the XLA path's autodiff keeps every gate's
  output and its transposed or skewed copy, :data:`XLA_STATES_PER_GATE` per gate more), the
  validation pass over all ``n_val`` samples at once without gradients (:data:`EVAL_STATES` per
  sample), the per-sample encoding matrices ``(batch, M, D, D)`` with their recurrences'
  residuals (:data:`ENCODING_MATRICES`), the shared gate matrices, a finite-shot readout's
  ``batch x M x shots`` samples and ``2048``-bin homodyne densities, the metric history of
  every epoch. :func:`noise_bytes`: :data:`EVAL_STATES` per sample of every network evaluated at
  once (an ENOB chunk times the draws). :func:`classical_training_bytes`: parameters with their
  gradients and Adam moments, activations, the padded batch indices;
* a **safety factor** :data:`SAFETY` on every term but the constants: XLA's buffer assignment,
  its fusion decisions and the allocator's fragmentation are not modelled buffer by buffer.

:func:`check_memory` compares an estimate with :func:`hybridcv.io.available_memory`
(``MemAvailable``, or ``$HYBRIDCV_MEMORY_LIMIT``: ``8G``, ``512M``, ``off``) and raises
:class:`SizeError` (a ``ValueError``: the CLI prints one line and exits 2) naming the sizes, the
estimate and what is available. A state with more than :data:`MAX_STATE_ELEMENTS` amplitudes is
refused even with the guard off: no machine holds it and index arithmetic would overflow.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from typing import Any

from hybridcv.io import MEMORY_ENV, available_memory, env_int

#: hard bound on the amplitudes of one state (batch included), whatever the memory limit
MAX_STATE_ELEMENTS = 2**40
#: hard bound on any single count (modes, cutoff, batch, seeds, shots, draws, ...): 2^62
MAX_COUNT = 2**62
#: bytes of one complex amplitude per dtype name
ITEMSIZE = {"complex64": 8, "complex128": 16}
#: JAX's CPU client, the compiler and the compiled programs of a small run (bytes)
RUNTIME_BYTES = 128 * 2**20
#: the compiled programs of a training run beyond :data:`RUNTIME_BYTES`: the epoch program
#: (value and gradient, the optimizer, the scan over minibatches) and the compiler's peak while
#: building it, measured for the smallest network (bytes)
TRAIN_PROGRAM_BYTES = 448 * 2**20
#: the same for the a_max search's loop and a noise analysis's grid program
SEARCH_PROGRAM_BYTES = 192 * 2**20
#: the same for a classical network's epoch program
CLASSICAL_PROGRAM_BYTES = 256 * 2**20
#: compiled code per CV layer of a differentiated circuit (its gate builders and their
#: gradients), and per layer and Fock level squared (the recurrences of the squeezers and
#: displacements run over the levels; bytes)
COMPILE_BYTES_PER_LAYER = 24 * 2**20
COMPILE_BYTES_PER_LEVEL = 64 * 2**10
#: programs compiled per mode of a simulated circuit, per kernel (the XLA path compiles each
#: gate kind per axis; bytes)
COMPILE_BYTES_PER_MODE = {"native": 6 * 2**20, "xla": 14 * 2**20}
#: compiled code and compiler memory per gate of a compiled training program (bytes)
COMPILE_BYTES_PER_GATE = 2 * 2**20
#: factor on every modelled term (not on :data:`RUNTIME_BYTES`)
SAFETY = 1.25
#: states a ``simulate`` holds besides the moments' copies: the state, the kernel's input and
#: output, the result's copy
SIMULATE_STATES = 4
#: density matrices a loss channel holds at once: its input, its transposed and ``2D x 2D``
#: padded copies (``4``), the running sum
LOSS_STATES = 6
#: states (per sample) the XLA path keeps per gate of a circuit it differentiates
XLA_STATES_PER_GATE = 3
#: states (per sample) a training step holds with the native kernel (the product state, the
#: kernel's input and output, the readout's real and imaginary planes and their slices, and
#: the cotangents of each)
NATIVE_STEP_STATES = 12
#: states (per sample) a forward pass without gradients holds at once (validation, noise: the
#: product state, the kernel's output, the readout's planes and slices)
EVAL_STATES = 8
#: bins of the homodyne density a finite-shot readout samples from
HOMODYNE_BINS = 2048
#: float32 arrays per shot of a finite-shot readout (uniforms, bin indices, jitter, samples,
#: the search's temporaries)
SHOT_ARRAYS = 8
#: float32 arrays per homodyne bin (the density, its CDF, the Hermite functions' product)
DENSITY_ARRAYS = 4
#: ``(D, D)`` matrices per mode and sample of the encoding (the displacement or squeezer, the
#: recurrences' intermediates and their residuals); without gradients, the matrix and one
#: intermediate
ENCODING_MATRICES = 8
EVAL_ENCODING_MATRICES = 2
#: copies of the shared gate matrices (their builders' intermediates, residuals, cotangents)
GATE_COPIES = 8
#: float32 copies of a classical network's parameters (value, gradient, Adam's two moments,
#: the update, the masked selections)
PARAM_COPIES = 12
#: float32 copies of a classical layer's activations per sample (value, residual, cotangent,
#: the next layer's input)
ACTIVATION_COPIES = 4
#: bytes per seed and epoch of the metric history (arrays, the records' lists, their JSON)
HISTORY_BYTES_PER_EPOCH = 1024
#: the native kernel's default tape budget per thread (MB), ``$HYBRIDCV_NATIVE_TAPE_MB``
DEFAULT_TAPE_MB = 256


class SizeError(ValueError):
    """A size that cannot be simulated here: the message names the sizes, the estimate and the
    memory available (and how to override the limit)."""


# ---- sizes -----------------------------------------------------------------------------------
def show(value: Any) -> str:
    """``value`` for a message, never a 400-digit line nor an exception: a huge integer as
    ``10^400 (a 401-digit integer)``."""
    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        v = int(value)
        if v.bit_length() <= 64:
            return str(v)
        digits = int(math.log10(abs(v))) + 1  # math.log10 takes any int
        return f"{'-' if v < 0 else ''}10^{digits - 1} (a {digits}-digit integer)"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def count(name: str, value: Any, minimum: int = 1, maximum: int = MAX_COUNT) -> int:
    """``value`` as a Python int, or a :class:`SizeError` naming ``name`` and the value: not an
    integer (a float such as ``1e30``, a bool, a string), below ``minimum`` or above
    ``maximum`` (:data:`MAX_COUNT` by default). Never converts a huge integer to a float."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise SizeError(f"{name} must be an integer, got {show(value)} "
                        f"({type(value).__name__})")
    v = int(value)
    if v < minimum:
        raise SizeError(f"{name} must be >= {minimum}, got {show(v)}")
    if v > maximum:
        most = f"2^{maximum.bit_length() - 1}" if maximum == 2 ** (maximum.bit_length() - 1) \
            else show(maximum)
        raise SizeError(f"{name} = {show(v)} is beyond any size that can be run here (at most "
                        f"{most})")
    return v


def _log_text(log_n: float) -> str:
    """``exp(log_n)`` as ``1.74e+31``, or ``10^400`` beyond floats."""
    if log_n < 700:
        return f"{math.exp(log_n):.3g}"
    return f"10^{log_n / math.log(10):.0f}"


def log_state_elements(modes: int, cutoff: int, batch: int = 1, mixed: bool = False) -> float:
    """``log(batch * D^M)`` (``D^(2M)`` when ``mixed``), from checked sizes, without forming
    the power."""
    modes, cutoff = count("modes", modes), count("cutoff", cutoff)
    batch = count("batch", batch)
    return math.log(batch) + modes * (2 if mixed else 1) * math.log(cutoff)


def check_state_size(modes: int, cutoff: int, batch: int = 1, mixed: bool = False,
                     what: str = "the state") -> int:
    """The amplitudes ``batch * D^M`` of one batched state (``D^(2M)`` when ``mixed``), or a
    :class:`SizeError` when they exceed :data:`MAX_STATE_ELEMENTS` (decided in logarithms, so
    any size returns at once)."""
    try:
        log_n = log_state_elements(modes, cutoff, batch, mixed)
    except SizeError as exc:
        raise SizeError(f"{what}: {exc}") from None
    if log_n > math.log(MAX_STATE_ELEMENTS) + 1e-9:
        kind = "density matrix" if mixed else "state"
        power = int(modes) * (2 if mixed else 1)
        raise SizeError(
            f"{what}: {show(modes)} modes at cutoff {show(cutoff)} is a {kind} of "
            f"{show(cutoff)}^{show(power)}{f' x {show(batch)}' if int(batch) > 1 else ''} = "
            f"{_log_text(log_n)} amplitudes, beyond the {MAX_STATE_ELEMENTS:.3g} any machine "
            "can hold; use fewer modes or a smaller cutoff")
    return state_elements(modes, cutoff, batch, mixed)


def state_elements(modes: int, cutoff: int, batch: int = 1, mixed: bool = False) -> int:
    """Amplitudes of one batched state: ``batch * D^M`` (``D^(2M)`` for a density matrix),
    exact; a :class:`SizeError` beyond ``10^300`` (decided in logarithms first)."""
    log_n = log_state_elements(modes, cutoff, batch, mixed)
    if log_n > 300 * math.log(10):
        raise SizeError(f"{show(modes)} modes at cutoff {show(cutoff)}: a state of "
                        f"{_log_text(log_n)} amplitudes")
    return int(batch) * int(cutoff) ** (int(modes) * (2 if mixed else 1))


def format_bytes(n: float) -> str:
    """``1536`` -> ``"1.5 KiB"``; binary units up to EiB, then powers of ten."""
    if isinstance(n, numbers.Integral) and int(n).bit_length() > 1000:
        return f"10^{math.log10(int(n)):.0f} B"
    n = float(n)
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


def _safe(modelled: float, program: int = 0) -> int:
    """The runtime constant (and a workload's ``program`` constant) plus :data:`SAFETY` times
    the modelled bytes, as an int."""
    return RUNTIME_BYTES + program + int(math.ceil(SAFETY * modelled))


# ---- the native kernel ---------------------------------------------------------------------
def _env_count(name: str, default: int) -> int:
    """:func:`hybridcv.io.env_int`, as a :class:`SizeError`; 0 (the kernel's "one per CPU")
    counts as ``default``."""
    try:
        value = env_int(name, default)
    except ValueError as exc:
        raise SizeError(str(exc)) from None
    return count(f"${name}", value, minimum=0) or default


def native_threads() -> int:
    """Threads that may hold the native kernel's scratch (thread-local, kept for the life of
    the process): ``$HYBRIDCV_NATIVE_THREADS`` (or the CPU count) helpers, plus two callers
    (XLA may run the kernel's calls on more than one of its threads)."""
    cpus = os.cpu_count() or 1
    return min(_env_count("HYBRIDCV_NATIVE_THREADS", cpus), cpus) + 2


def tile_lanes(batch: int, dtype: object = "complex64") -> int:
    """``W``: the samples of one tile of the native kernel (docs/kernel.md)."""
    small, big = (4, 16) if itemsize(dtype) == 8 else (2, 8)
    return small if batch <= small else big


def native_scratch_bytes(dim: int, n_gates: int, batch: int, dtype: object = "complex64",
                         backward: bool = True) -> int:
    """Per-thread scratch of the native kernel for a ``dim``-row state (``D^M``; ``D^(2M)`` for
    a density matrix) and a sequence of ``n_gates`` gates: the forward tile, or the backward
    pass's state, cotangent, checkpoints and tape (checkpointed as in ``csrc/``)."""
    real = itemsize(dtype) // 2
    tile = int(dim) * 2 * tile_lanes(batch, dtype) * real
    if not backward:
        return tile
    g = max(int(n_gates), 1)
    budget = _env_count("HYBRIDCV_NATIVE_TAPE_MB", DEFAULT_TAPE_MB) * 2**20
    if g * tile <= budget:
        tiles = g + 1
    else:
        seg = math.isqrt(g - 1) + 1  # ceil(sqrt(g))
        tiles = seg + -(-g // seg)
    return (tiles + 2) * tile


# ---- simulate --------------------------------------------------------------------------------
def _gate_bytes(cutoff: int, size: int, n_two_mode: int, n_single: int, batch: int = 1) -> int:
    """Gate matrices: ``n_single`` one-mode ``(D, D)`` and ``n_two_mode`` beamsplitter blocks
    ``(2D-1, D, D)`` (with the cached eigenbasis ``(2D-1, D, 2D-1)`` in complex128), each
    ``batch`` times."""
    d = int(cutoff)
    single = n_single * batch * d * d * size
    two = (n_two_mode * batch * (2 * d - 1) * d * d * size
           + (2 * d - 1) ** 2 * d * 16 if n_two_mode else 0)
    return single + two


def estimate_kernel(kernel: str | None = None) -> str:
    """The kernel a circuit traced now would use (:func:`hybridcv.fock.kernel.resolve_kernel`
    of ``kernel``), or ``"xla"``, the larger estimate, when that cannot be decided here (the
    run itself will say why)."""
    from hybridcv.fock.kernel import resolve_kernel  # imports JAX: only when estimating

    try:
        return resolve_kernel(kernel)
    except (RuntimeError, ValueError):
        return "xla"


def _kernel(kernel: str) -> str:
    if kernel not in ("native", "xla"):
        raise ValueError(f"kernel must be 'native' or 'xla' (the resolved kernel), got "
                         f"{kernel!r}")
    return kernel


def simulate_bytes(modes: int, cutoff: int, dtype: object = "complex64", mixed: bool = False,
                   n_single: int = 1, n_two_mode: int = 0, kernel: str = "native",
                   batch: int = 1) -> int:
    """Peak memory of :func:`hybridcv.fock.simulate` on ``modes`` modes at ``cutoff`` (bytes;
    module docstring): the runtime and the programs compiled per mode, the state and the
    kernel's input and output (:data:`SIMULATE_STATES`), the native kernel's tile (``kernel``:
    ``"native"``) or the XLA path's per-gate copies (``"xla"``), the moments' ``2M`` reduced
    copies of a ket, a loss channel's padded copies when ``mixed`` (the state is then a density
    matrix), and the gate matrices of ``n_single`` one-mode and ``n_two_mode`` two-mode
    gates; ``batch`` states (and gates, whose parameters may be per sample) at once, the runtime
    and the programs counted once."""
    modes, cutoff = count("modes", modes), count("cutoff", cutoff)
    batch = count("batch", batch)
    n_single = count("n_single", n_single, minimum=0)
    n_two_mode = count("n_two_mode", n_two_mode, minimum=0)
    kernel = _kernel(kernel)
    size = itemsize(dtype)
    dim = check_state_size(modes, cutoff, batch, mixed, "simulate") // batch
    if mixed:  # the density matrix: kernel in/out, the loss channel; reduced states are small
        states = SIMULATE_STATES + LOSS_STATES
    else:
        states = SIMULATE_STATES + 2 * modes
    if kernel == "xla":
        states += XLA_STATES_PER_GATE
        scratch = 0
    else:  # one tile, kept by the thread that ran it
        scratch = native_scratch_bytes(dim, 1, batch, dtype, backward=False)
    modelled = (states * dim * size * batch + scratch
                + _gate_bytes(cutoff, size, n_two_mode, n_single, batch)
                + COMPILE_BYTES_PER_MODE[kernel] * modes)
    return _safe(modelled)


# ---- training ------------------------------------------------------------------------------
def network_gates(modes: int, layers: int) -> tuple[int, int]:
    """``(one-mode, two-mode)`` gate counts of the hybrid network's circuit: the encoding (D, S,
    K per mode) and per CV layer two interferometers (``M(M-1)/2`` beamsplitters and ``M``
    rotations each) and ``M`` squeezers, displacements and Kerr gates."""
    m, layers = count("modes", modes), count("layers", layers)
    pairs = m * (m - 1) // 2
    return 3 * m + layers * (2 * m + 3 * m), layers * 2 * pairs


def kernel_gates(modes: int, layers: int) -> int:
    """Gates of the L CV layers as the kernels apply them (:func:`hybridcv.fock.circuit.
    cv_layer_gates`): per layer ``M(M-1)`` beamsplitter blocks and ``2M`` fused one-mode
    matrices."""
    m, layers = count("modes", modes), count("layers", layers)
    return layers * (m * (m - 1) + 2 * m)


def _history(epochs: int) -> int:
    return HISTORY_BYTES_PER_EPOCH * (epochs + 1)


def training_bytes(modes: int, layers: int, cutoff: int, batch: int, ensemble: int = 1,
                   n_val: int = 300, dtype: object = "complex64", mixed: bool = False, *,
                   kernel: str = "native", n_train: int = 700, epochs: int = 1,
                   shots: int | None = None, shifted: int = 0) -> int:
    """Peak memory of training an ensemble of ``ensemble`` seeds of a hybrid network of
    ``modes`` modes, ``layers`` CV layers at ``cutoff`` with minibatches of ``batch`` (bytes;
    module docstring). ``mixed``: the circuit runs on density matrices (loss between layers);
    ``kernel``: the resolved kernel (``"native"`` or ``"xla"``); ``n_train``, ``n_val``: the
    data set (the validation pass evaluates ``n_val`` samples at once); ``epochs``: the metric
    history; ``shots``: a finite-shot readout; ``shifted``: circuits a parameter-shift
    gradient evaluates at once (:data:`hybridcv.models.param_shift.CHUNK`; 0 for autodiff).

    Per seed: the step's states (:data:`NATIVE_STEP_STATES` per sample, and with the XLA path
    :data:`XLA_STATES_PER_GATE` per gate), the validation pass (:data:`EVAL_STATES` per
    sample), the per-sample encoding gates and their builders' intermediates, the finite-shot
    samples and densities, the shifted circuits, the history; once: the native kernel's
    scratch per thread and the compiled program (:data:`COMPILE_BYTES_PER_GATE` per gate)."""
    modes, layers, cutoff = count("modes", modes), count("layers", layers), count("cutoff", cutoff)
    batch, ensemble = count("batch", batch), count("seeds", ensemble)
    n_val, n_train = count("n_val", n_val), count("n_train", n_train)
    epochs = count("epochs", epochs, minimum=0)
    shifted = count("shifted circuits", shifted, minimum=0)
    kernel = _kernel(kernel)
    size = itemsize(dtype)
    evals = max(n_val, shifted * batch)  # samples of a pass without gradients
    big = max(batch, evals)
    check_state_size(modes, cutoff, big, mixed, "training")
    dim = check_state_size(modes, cutoff, 1, mixed, "training")
    g = kernel_gates(modes, layers) * (2 if mixed else 1)
    per_sample = (XLA_STATES_PER_GATE * g if kernel == "xla" else 0) + NATIVE_STEP_STATES
    step = per_sample * batch * dim * size
    val = (EVAL_STATES + (XLA_STATES_PER_GATE if kernel == "xla" else 0)) * evals * dim * size
    enc = ENCODING_MATRICES * modes * big * cutoff * cutoff * size
    n_two, n_single = layers * modes * (modes - 1), 2 * layers * modes
    gates = GATE_COPIES * _gate_bytes(cutoff, size, n_two, n_single)
    readout = 0
    if shots is not None:
        shots = count("shots", shots)
        readout = big * modes * (SHOT_ARRAYS * shots + DENSITY_ARRAYS * HOMODYNE_BINS) * 4
    per_seed = step + val + enc + gates + readout + _history(epochs)
    scratch = 0
    if kernel == "native":
        scratch = native_threads() * max(
            native_scratch_bytes(dim, g, batch, dtype),
            native_scratch_bytes(dim, g, evals, dtype, backward=False))
    compiled = (COMPILE_BYTES_PER_LAYER + COMPILE_BYTES_PER_LEVEL * cutoff * cutoff) * layers \
        * (2 if mixed else 1)
    if kernel == "xla":
        compiled += COMPILE_BYTES_PER_GATE * g
    return _safe(ensemble * per_seed + scratch + compiled, TRAIN_PROGRAM_BYTES)


def classical_training_bytes(widths: Sequence[int], batch: int, ensemble: int = 1,
                             n_train: int = 700, n_val: int = 300, epochs: int = 1) -> int:
    """Peak memory of training an ensemble of a classical network of layer ``widths`` (bytes):
    per seed the parameters with their gradients and Adam moments (:data:`PARAM_COPIES`
    float32 copies), the minibatch's activations and their cotangents, the epoch's padded
    batch indices (``ceil(n_train / batch) * batch``), the validation pass and the history."""
    widths = [count("width", w) for w in widths]
    batch, ensemble = count("batch", batch), count("seeds", ensemble)
    n_train, n_val = count("n_train", n_train), count("n_val", n_val)
    epochs = count("epochs", epochs, minimum=0)
    n_params = sum((a + 1) * b for a, b in zip(widths[:-1], widths[1:], strict=False))
    padded = -(-n_train // batch) * batch
    act = sum(widths)
    per_seed = (PARAM_COPIES * n_params * 4 + ACTIVATION_COPIES * batch * act * 4
                + 3 * padded * 4 + ACTIVATION_COPIES * n_val * act * 4 + _history(epochs))
    return _safe(ensemble * per_seed, CLASSICAL_PROGRAM_BYTES)


# ---- the a_max search and the noise analysis -------------------------------------------------
def amax_bytes(modes: int, layers: int, cutoff: int, dtype: object = "complex64",
               kernel: str = "native") -> int:
    """Peak memory of the a_max search (:func:`hybridcv.models.amax.search_a_max`): one state
    at a time through the network's quantum pass (:data:`EVAL_STATES` states, the native
    tile), the gate matrices and the compiled loop."""
    modes, layers, cutoff = count("modes", modes), count("layers", layers), count("cutoff", cutoff)
    kernel = _kernel(kernel)
    size = itemsize(dtype)
    dim = check_state_size(modes, cutoff, 1, False, "the a_max search")
    g = kernel_gates(modes, layers)
    scratch = native_scratch_bytes(dim, g, 1, dtype, False) if kernel == "native" else 0
    states = (EVAL_STATES + (XLA_STATES_PER_GATE if kernel == "xla" else 0)) * dim * size
    gates = GATE_COPIES * _gate_bytes(cutoff, size, layers * modes * (modes - 1),
                                      2 * layers * modes + 3 * modes)
    compiled = (COMPILE_BYTES_PER_LAYER + COMPILE_BYTES_PER_LEVEL * cutoff * cutoff) * layers
    return _safe(states + scratch + gates + compiled, SEARCH_PROGRAM_BYTES)


def noise_bytes(modes: int, layers: int, cutoff: int, networks: int, n_samples: int = 1000,
                dtype: object = "complex64", kernel: str = "native", n_bits: int = 1,
                draws: int = 1, shots: int | None = None, mixed: bool = False) -> int:
    """Peak memory of a noise analysis of a hybrid network (:func:`hybridcv.noise.
    robustness_curve`): ``networks`` noisy networks evaluated at once (the ENOB values of one
    chunk times the draws) on ``n_samples`` samples without gradients (:data:`EVAL_STATES`
    states each, their encoding gates and finite-shot readout), the native kernel's tile, and
    the ``n_bits x draws`` keys and results."""
    modes, layers, cutoff = count("modes", modes), count("layers", layers), count("cutoff", cutoff)
    networks, n_samples = count("networks", networks), count("samples", n_samples)
    n_bits, draws = count("ENOB values", n_bits), count("draws", draws)
    kernel = _kernel(kernel)
    size = itemsize(dtype)
    lanes = networks * n_samples
    check_state_size(modes, cutoff, lanes, mixed, "the noise analysis")
    dim = check_state_size(modes, cutoff, 1, mixed, "the noise analysis")
    g = kernel_gates(modes, layers) * (2 if mixed else 1)
    states = (EVAL_STATES + (XLA_STATES_PER_GATE if kernel == "xla" else 0)) * lanes * dim * size
    enc = EVAL_ENCODING_MATRICES * modes * lanes * cutoff * cutoff * size
    readout = 0
    if shots is not None:
        readout = lanes * modes * (SHOT_ARRAYS * count("shots", shots)
                                   + DENSITY_ARRAYS * HOMODYNE_BINS) * 4
    scratch = native_threads() * native_scratch_bytes(dim, g, lanes, dtype, False) \
        if kernel == "native" else 0
    grid = n_bits * draws * 64
    compiled = (COMPILE_BYTES_PER_LAYER + COMPILE_BYTES_PER_LEVEL * cutoff * cutoff) * layers
    return _safe(states + enc + readout + scratch + grid + compiled, SEARCH_PROGRAM_BYTES)


def classical_noise_bytes(widths: Sequence[int], networks: int, n_samples: int = 1000,
                          n_bits: int = 1, draws: int = 1) -> int:
    """Peak memory of a noise analysis of a classical network: ``networks`` noisy copies of
    its parameters evaluated at once on ``n_samples`` samples."""
    widths = [count("width", w) for w in widths]
    networks, n_samples = count("networks", networks), count("samples", n_samples)
    n_bits, draws = count("ENOB values", n_bits), count("draws", draws)
    n_params = sum((a + 1) * b for a, b in zip(widths[:-1], widths[1:], strict=False))
    per_net = PARAM_COPIES * n_params * 4 + ACTIVATION_COPIES * n_samples * sum(widths) * 4
    return _safe(networks * per_net + n_bits * draws * 64, SEARCH_PROGRAM_BYTES)


# ---- the check -----------------------------------------------------------------------------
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
