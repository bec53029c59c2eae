"""hybridcv: hybrid quantum-classical photonic neural networks in JAX — Fock-basis kernels
(``fock``), networks (``models``), run records (``records``), training (``train``), the ENOB
noise model (``noise``), studies (``sweep``), analysis, export and the command line (``cli``).

Importing hybridcv is light and never changes global JAX configuration: the subpackages are
imported by name (``from hybridcv.fock import simulate``), each with its public API in its
``__all__``. Kernels default to complex64; run complex128 inside
``hybridcv.fock.x64_for("complex128")``. README.md, "Architecture", says what lives where.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
