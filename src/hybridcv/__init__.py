"""hybridcv: hybrid quantum-classical photonic neural networks in JAX.

Importing hybridcv never changes global JAX configuration. Kernels default to complex64;
pass ``dtype=jnp.complex128`` (with ``jax_enable_x64`` enabled by the caller) for double precision.
"""

__version__ = "0.1.0"
