"""Which kernel applies gate sequences: the native CPU kernel or the pure-JAX (XLA) path.

``kernel="auto" | "native" | "xla"`` wherever a circuit runs; ``None`` means the process
default, ``$HYBRIDCV_KERNEL`` (``auto`` when unset; the CLI's ``--kernel`` sets it). ``auto``
takes the native kernel when it is built and JAX's default backend is the CPU, the XLA path
otherwise (a GPU). Both compute the same states (tests/fock/test_native.py: equal to 1e-5
relative in complex64, 1e-12 in complex128, gradients included); nothing else depends on which
ran. The choice is read when a function is traced, so set it before the first call.
"""

from __future__ import annotations

import functools
import os
import warnings

import jax

from hybridcv.fock.native import native_available, native_status

KERNELS = ("auto", "native", "xla")
ENV_VAR = "HYBRIDCV_KERNEL"


def check_kernel(kernel: str | None) -> str:
    """The requested kernel name (``None`` -> ``$HYBRIDCV_KERNEL`` or ``auto``), validated."""
    name = kernel if kernel is not None else os.environ.get(ENV_VAR, "") or "auto"
    if name not in KERNELS:
        where = f"${ENV_VAR}" if kernel is None else "kernel"
        raise ValueError(f"{where} must be one of {', '.join(KERNELS)}; got {name!r}")
    return name


def resolve_kernel(kernel: str | None = None) -> str:
    """``"native"`` or ``"xla"``: the kernel that a circuit traced now would use.

    Raises ``RuntimeError`` when ``native`` is asked for but cannot run here (not built, or JAX's
    default backend is not the CPU)."""
    name = check_kernel(kernel)
    if name == "xla":
        return "xla"
    on_cpu = jax.default_backend() == "cpu"
    if name == "native":
        if not native_available():
            raise RuntimeError(f"kernel 'native' was requested but the native kernel is "
                               f"{native_status()}; reinstall with a C++17 compiler or use "
                               "--kernel xla")
        if not on_cpu:
            raise RuntimeError(f"kernel 'native' runs on the CPU only; JAX's default backend is "
                               f"{jax.default_backend()!r} (use --kernel auto or xla)")
        return "native"
    if on_cpu and not native_available():
        _warn_fallback()
    return "native" if on_cpu and native_available() else "xla"


@functools.cache
def _warn_fallback() -> None:
    warnings.warn(f"hybridcv: the native CPU kernel is {native_status()}; the XLA path is used "
                  "(same results, slower on the CPU)", RuntimeWarning, stacklevel=3)


def kernel_summary(kernel: str | None = None) -> str:
    """One line for ``hybridcv --version`` and run records: the active kernel and why."""
    try:
        name = check_kernel(kernel)
        active = resolve_kernel(name)
    except (RuntimeError, ValueError) as exc:
        return f"kernel: unavailable ({exc})"
    return (f"kernel: {active} (requested {name}; native kernel {native_status()}; JAX backend "
            f"{jax.default_backend()})")
