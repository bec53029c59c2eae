"""The conventions every Fock kernel shares: hbar, the loss-channel op, the complex dtypes, and
the one switch for 64-bit JAX.

* ``HBAR = 2``: ``x = sqrt(hbar/2) (a + a^dag) = a + a^dag``, ``p = -i (a - a^dag)``
  (Strawberry Fields' and PennyLane's default; docs/method.md, conventions).
* ``LOSS_GATE``: the name of the pure-loss channel in the reference op format.
* ``DTYPES``: the complex dtypes a state may have; complex64 is the default, complex128 needs
  64-bit JAX, which hybridcv never switches on at import: callers at the edge (the CLI, a worker
  training a complex128 network, a test) use :func:`x64_for` around the work.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import jax
import jax.numpy as jnp
import numpy as np

HBAR = 2.0
LOSS_GATE = "LossChannel"
DTYPES = ("complex64", "complex128")
DEFAULT_DTYPE = jnp.complex64


def real_dtype(dtype) -> jnp.dtype:
    """The real dtype matching a complex dtype (complex64 -> float32, complex128 -> float64)."""
    return jnp.finfo(jnp.dtype(dtype)).dtype


@contextlib.contextmanager
def x64_for(dtype) -> Iterator[None]:
    """Inside the block, 64-bit JAX is on if ``dtype`` is complex128 (and the previous setting
    comes back afterwards); for complex64 the block changes nothing. The only place hybridcv
    touches ``jax_enable_x64``."""
    if np.dtype(dtype).name != "complex128":
        yield
        return
    old = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    try:
        yield
    finally:
        jax.config.update("jax_enable_x64", old)
