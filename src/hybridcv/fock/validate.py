"""Argument checks shared by the public entry points (clear errors before any JAX tracing)."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock.conventions import DTYPES


def check_positive_int(name: str, value: Any, minimum: int = 1,
                       maximum: int | None = None) -> int:
    """Return ``value`` as int, or raise naming it: TypeError if not an int, ValueError if
    outside ``minimum..maximum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {value!r} ({type(value).__name__})")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be in {minimum}..{maximum}, got {value}")
    return int(value)


def check_cutoff(cutoff: Any) -> int:
    """The per-mode Fock cutoff D (levels 0..D-1): a positive int."""
    return check_positive_int("cutoff", cutoff)


def check_dtype(dtype: Any) -> jnp.dtype:
    """complex64 or complex128; complex128 needs ``jax_enable_x64`` (never switched on here)."""
    try:
        dt = jnp.dtype(dtype)
    except TypeError as exc:
        raise TypeError(f"dtype must be one of {DTYPES}, got {dtype!r}") from exc
    if dt.name not in DTYPES:
        raise TypeError(f"dtype must be one of {DTYPES}, got {dt.name!r}")
    if dt.name == "complex128" and not jax.config.jax_enable_x64:
        raise ValueError(
            "dtype complex128 needs 64-bit JAX: run inside hybridcv.fock.x64_for('complex128') "
            "or call jax.config.update('jax_enable_x64', True) first (hybridcv never changes "
            "global JAX settings on import)"
        )
    return dt
