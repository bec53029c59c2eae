"""The native CPU kernel: a whole gate sequence on a batch of kets in one XLA FFI call.

The compiled extension ``hybridcv.fock._fock_native`` (``csrc/``, built by ``pip install .``)
holds two XLA FFI handlers: ``hybridcv_fock_apply`` (the gates, first to last) and
``hybridcv_fock_apply_vjp`` (its backward pass). :func:`apply_gates_native` wraps them in a
``jax.custom_vjp``, so gradients with respect to the input ket and to every gate array come from
the kernel, and gradients with respect to gate *parameters* from JAX autodiff of the builders in
:mod:`hybridcv.fock.gates`. The method and its memory cost are in docs/kernel.md.

Gates are ``(kind, modes, array)`` with ``kind`` one of ``"matrix"`` (``(D, D)``), ``"parity"``
(a ``(D, D)`` matrix coupling only photon numbers of equal parity), ``"diag"`` (``(D,)``) and
``"blocks"`` (``(2D-1, D, D)``, a photon-number-conserving two-mode gate), or ``"rmatrix"``,
``"rparity"``, ``"rblocks"``: the same with a *real* array (half the arithmetic; the gate's
cotangent is then the real part, as JAX defines it for a real input), and ``"phase"``: the
diagonal ``e^{i theta_n}`` given by its real angles ``theta`` (``(D,)``); an array
with one more leading axis of the state's batch size is a per-sample gate. The ket is
``(B, D, ..., D)``, mode k on axis k + 1. Under ``vmap`` (a seed ensemble) every input gains the
same leading axes (``vmap_method="broadcast_all"``) and the whole ensemble is one kernel call.

Before the extension is imported, :func:`_load` checks the CPU features its baseline code was
compiled for (a record in the binary, csrc/build_record.h) against the running CPU, so a build
made with ``-march=native`` and copied to an older CPU falls back to the XLA path instead of
dying of an illegal instruction. The default build needs only x86-64-v2 and picks an AVX2 or
AVX-512 copy of its per-tile code at run time (``HYBRIDCV_NATIVE_ISA`` can pick a lower one;
docs/kernel.md, "Building").
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import mmap
import os
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock.gate_kinds import GATE_KINDS, REAL_KINDS
from hybridcv.io import env_int

_APPLY = "hybridcv_fock_apply"
_VJP = "hybridcv_fock_apply_vjp"
DEFAULT_TAPE_MB = 256
_MODULE = "hybridcv.fock._fock_native"
#: written by setup.py next to the extension when the compiler failed (its output)
BUILD_ERROR_LOG = "_fock_native.build-error.txt"
_RECORD_START = b"hybridcv-native-build-record;"
_RECORD = re.compile(rb"hybridcv-native-build-record;machine=([^;]*);cpu=([^;]*);paths=([^;]*);"
                     rb"flags=(.*);end\Z", re.DOTALL)


@dataclass(frozen=True)
class BuildRecord:
    """What the extension was compiled for (csrc/build_record.h), read from the file itself.

    ``cpu``: the CPU features (Linux's /proc/cpuinfo names) its baseline code may use;
    ``paths``: its code paths (``baseline``, and on x86-64 ``x86-64-v3``, ``x86-64-v4``);
    ``flags``: the optimisation flags of the build."""

    machine: str
    cpu: tuple[str, ...]
    paths: tuple[str, ...]
    flags: str


def read_build_record(path: str | os.PathLike) -> BuildRecord | None:
    """The build record in the compiled extension at ``path``, without loading it (``None`` for
    an extension built before the record existed, or not by hybridcv's csrc/)."""
    try:
        with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
            start = data.find(_RECORD_START)
            end = data.find(b"\0", start) if start >= 0 else -1
            match = _RECORD.match(data[start:end]) if end >= 0 else None
    except (OSError, ValueError):  # unreadable, or empty (mmap of 0 bytes): the import will say
        return None
    if match is None:
        return None
    machine, cpu, paths, flags = (g.decode("utf-8", "replace") for g in match.groups())
    return BuildRecord(machine, tuple(cpu.split()), tuple(paths.split()), flags)


def _cpu_features() -> frozenset[str] | None:
    """The running CPU's features as Linux names them (the first ``flags`` line of
    /proc/cpuinfo on x86, ``Features`` on Arm), or ``None`` where there is no such file."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() in ("flags", "Features"):
                    return frozenset(value.split())
    except OSError:
        pass
    return None


def cpu_mismatch(record: BuildRecord, features: frozenset[str] | None) -> str | None:
    """Why an extension with this build record cannot run on a CPU with ``features``, in one
    line, or ``None`` when it can (or when the CPU's features are unknown: nothing to check)."""
    if features is None:
        return None
    missing = [f for f in record.cpu if f not in features]
    if not missing:
        return None
    return (f"built for CPU features this CPU lacks ({', '.join(missing)}; build flags "
            f"{record.flags!r}): rebuild it on this machine, without HYBRIDCV_NATIVE_FLAGS "
            "for a portable build")


def _not_built(exc: ImportError, log: Path | None = None) -> str:
    """The reason for an extension that cannot be imported: the compiler's first error line when
    setup.py left its log (``log``, default: next to this file), else the import error."""
    log = Path(__file__).with_name(BUILD_ERROR_LOG) if log is None else log
    if log.is_file():
        lines = log.read_text(errors="replace").splitlines()
        first = next((ln.strip() for ln in lines if "error" in ln), lines[0] if lines else "")
        return f"not built (the compiler failed: {first}; whole output in {log})"
    return f"not built ({exc})"


def _select_code_path(module) -> str:
    """Apply ``HYBRIDCV_NATIVE_ISA`` (``auto`` or unset: the best the CPU runs; or a lower code
    path, to compare or test it) and describe the path the kernel runs."""
    want = os.environ.get("HYBRIDCV_NATIVE_ISA", "") or "auto"
    best = module.cpu_code_path()
    module.select_code_path(best if want == "auto" else want)  # ValueError: a bad name
    if want in ("auto", best):
        return f"{best} code path"
    return f"{want} code path, HYBRIDCV_NATIVE_ISA; this CPU runs up to {best}"


def _extension_file() -> str | None:
    """The compiled extension's file, found without importing it (``None``: not built)."""
    try:
        spec = importlib.util.find_spec(_MODULE)
    except (ImportError, ValueError):  # ValueError: a module in sys.modules without a spec
        return None
    if spec is None or not spec.origin or not os.path.isfile(spec.origin):
        return None
    return spec.origin


@functools.cache
def _load() -> tuple[bool, str]:
    """Check the CPU, import the extension and register its handlers once: ``(ok, reason)``.

    The CPU check comes first because importing runs the extension's code: one built for
    features this CPU lacks would crash the process instead of failing."""
    path = _extension_file()
    record = read_build_record(path) if path is not None else None
    why = cpu_mismatch(record, _cpu_features()) if record is not None else None
    if why is not None:
        return False, why
    try:
        module = importlib.import_module(_MODULE)
    except ImportError as exc:
        return False, _not_built(exc)
    if not hasattr(module, "select_code_path"):  # built by an older setup.py: same handlers
        code = "an older build without code paths or a CPU record: rebuild it to check its CPU"
    else:
        try:
            code = _select_code_path(module)
        except ValueError as exc:
            return False, f"not usable (HYBRIDCV_NATIVE_ISA: {exc})"
    if hasattr(module, "gate_kinds"):
        built = {k: tuple(v) for k, v in module.gate_kinds().items()}
        if built != GATE_KINDS:
            return False, (f"built with other gate kinds than hybridcv.fock.gate_kinds "
                           f"({sorted(built)}): rebuild it (pip install .)")
    try:
        for name, capsule in module.registrations().items():
            jax.ffi.register_ffi_target(name, capsule, platform="cpu")
    except Exception as exc:  # noqa: BLE001 - any registration failure means "not available"
        return False, f"built but not registered with XLA ({exc})"
    return True, f"built ({code})"


def native_available() -> bool:
    """True when the compiled kernel is importable, runs on this CPU and is registered with
    XLA:CPU."""
    return _load()[0]


def native_status() -> str:
    """``"built (<code path>)"``, or why the native kernel cannot run here (``"not built
    (why)"``, ``"built for CPU features this CPU lacks (...)"``)."""
    return _load()[1]


def _usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # no sched_getaffinity (macOS)
        return os.cpu_count() or 1


def _in_dask_worker() -> bool:
    """Whether this code runs in a Dask worker (only asked when distributed is imported)."""
    distributed = sys.modules.get("distributed")
    if distributed is None:
        return False
    try:
        distributed.get_worker()
    except (ValueError, AttributeError):
        return False
    return True


def default_threads() -> int:
    """The kernel's threads when ``HYBRIDCV_NATIVE_THREADS`` is unset (0 = one per CPU this
    process may use).

    Processes that share the CPUs with sibling workers get their share, so the kernel's helpers
    do not compete with the siblings (its helpers spin for a while after each call,
    csrc/worker_pool.h): a pytest-xdist worker gets ``usable CPUs // PYTEST_XDIST_WORKER_COUNT``
    (at least 1), a Dask worker 1 (a worker runs one task per thread, the cluster one worker
    process per core). Everything else gets 0."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        try:
            workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", ""))
        except ValueError:
            workers = 0
        return max(1, _usable_cpus() // workers) if workers > 0 else 1
    if _in_dask_worker():
        return 1
    return 0


def _check_gates(state: jax.Array, gates: Sequence[tuple]) -> tuple[int, int, int]:
    """Validate shapes and dtypes before anything reaches the kernel: ``(modes, cutoff, batch)``."""
    if state.dtype not in (jnp.complex64, jnp.complex128):
        raise TypeError(f"the native kernel needs a complex64 or complex128 ket, got {state.dtype}")
    if state.ndim < 2:
        raise ValueError(f"a ket is (batch, D, ..., D); got shape {state.shape}")
    n_modes, cutoff, batch = state.ndim - 1, state.shape[1], state.shape[0]
    if any(s != cutoff for s in state.shape[1:]):
        raise ValueError(f"every mode axis of the ket must have the same cutoff: {state.shape}")
    if batch == 1:  # a batch-1 ket broadcasts against per-sample gates of one common batch
        sizes = {a.shape[0] for k, _, a in gates
                 if k in GATE_KINDS and a.ndim == GATE_KINDS[k][1] + 1 and a.shape[0] != 1}
        batch = sizes.pop() if len(sizes) == 1 else batch
    for i, (kind, modes, arr) in enumerate(gates):
        if kind not in GATE_KINDS:
            raise ValueError(f"gate {i}: kind {kind!r} not in {sorted(GATE_KINDS)}")
        _, core_nd, n_gate_modes = GATE_KINDS[kind]
        modes = tuple(modes)
        if len(modes) != n_gate_modes or any(not 0 <= m < n_modes for m in modes) or \
                len(set(modes)) != len(modes):
            raise ValueError(f"gate {i} ({kind}): modes {modes} invalid for a {n_modes}-mode ket")
        core = {"matrix": (cutoff, cutoff), "diag": (cutoff,), "phase": (cutoff,),
                "blocks": (2 * cutoff - 1, cutoff, cutoff)}[kind.removeprefix("r")
                                                            .replace("parity", "matrix")]
        shape = tuple(arr.shape)
        if shape[arr.ndim - core_nd:] != core or arr.ndim not in (core_nd, core_nd + 1):
            raise ValueError(f"gate {i} ({kind}): shape {shape}, expected {core} or "
                             f"(batch,) + {core} for cutoff {cutoff}")
        if arr.ndim == core_nd + 1 and shape[0] not in (1, batch):
            raise ValueError(f"gate {i} ({kind}): batch {shape[0]} does not match the ket's "
                             f"batch {batch}")
    return n_modes, cutoff, batch


def apply_gates_native(state: jax.Array, gates: Sequence[tuple]) -> jax.Array:
    """Apply ``gates`` (``(kind, modes, array)``, first to last) to the ket ``state`` with the
    native kernel. Same result as applying them one by one with :mod:`hybridcv.fock.apply`.

    A batch-1 ket is broadcast against per-sample gates; gate arrays are cast to the ket's dtype.
    Raises ``RuntimeError`` when the kernel is not built (see :func:`native_status`).
    """
    ok, why = _load()
    if not ok:
        raise RuntimeError(f"the native kernel is not available: {why}")
    state = jnp.asarray(state)
    n_modes, cutoff, batch = _check_gates(state, gates)
    per_sample = []
    arrays = []
    real = jnp.finfo(state.dtype).dtype
    for kind, _, arr in gates:
        core_nd = GATE_KINDS[kind][1]
        if kind in REAL_KINDS:
            if jnp.iscomplexobj(arr):
                raise TypeError(f"a {kind!r} gate takes a real array, got {jnp.asarray(arr).dtype}")
            arr = jnp.asarray(arr, real)
        else:
            arr = jnp.asarray(arr, state.dtype)
        ps = arr.ndim == core_nd + 1 and arr.shape[0] != 1
        if arr.ndim == core_nd + 1 and not ps:
            arr = arr[0]
        per_sample.append(ps)
        arrays.append(arr)
    if state.shape[0] != batch:
        state = jnp.broadcast_to(state, (batch,) + state.shape[1:])
    if not gates:
        return state
    shaped = [a if ps else a[None] for a, ps in zip(arrays, per_sample, strict=True)]
    static = (
        n_modes, cutoff, batch,
        tuple(GATE_KINDS[k][0] for k, _, _ in gates),
        tuple(int(m[0]) for _, m, _ in gates),
        tuple(int(m[1]) if len(m) > 1 else -1 for _, m, _ in gates),
        tuple(int(p) for p in per_sample),
        env_int("HYBRIDCV_NATIVE_THREADS", default_threads()),
        env_int("HYBRIDCV_NATIVE_TAPE_MB", DEFAULT_TAPE_MB),
    )
    out = _apply(static, state, *shaped)
    return out


def _attrs(static: tuple) -> dict:
    n_modes, cutoff, batch, kinds, mode_a, mode_b, per_sample, threads, tape_mb = static
    return dict(n_modes=np.int64(n_modes), cutoff=np.int64(cutoff), batch=np.int64(batch),
                threads=np.int64(threads), tape_mb=np.int64(tape_mb),
                kinds=np.asarray(kinds, np.int64), mode_a=np.asarray(mode_a, np.int64),
                mode_b=np.asarray(mode_b, np.int64), per_sample=np.asarray(per_sample, np.int64))


def _forward(static: tuple, state: jax.Array, *gates: jax.Array) -> jax.Array:
    call = jax.ffi.ffi_call(_APPLY, jax.ShapeDtypeStruct(state.shape, state.dtype),
                            vmap_method="broadcast_all")
    return call(state, *gates, **_attrs(static))


@functools.partial(jax.custom_vjp, nondiff_argnums=(0,))
def _apply(static: tuple, state: jax.Array, *gates: jax.Array) -> jax.Array:
    return _forward(static, state, *gates)


def _apply_fwd(static, state, *gates):
    return _forward(static, state, *gates), (state, gates)


def _apply_bwd(static, res, ct):
    state, gates = res
    shapes = [jax.ShapeDtypeStruct(state.shape, state.dtype)]
    shapes += [jax.ShapeDtypeStruct(g.shape, g.dtype) for g in gates]
    call = jax.ffi.ffi_call(_VJP, shapes, vmap_method="broadcast_all")
    out = call(state, jnp.asarray(ct, state.dtype), *gates, **_attrs(static))
    return tuple(out)


_apply.defvjp(_apply_fwd, _apply_bwd)
