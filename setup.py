"""Build the optional native CPU kernel (csrc/) as ``hybridcv.fock._fock_native``.

Everything else is in pyproject.toml. The kernel is compiled against the XLA FFI headers of the
jaxlib in the build environment (``jaxlib/include``). If there is no C++17 compiler, or the
build fails for any other reason, the install still succeeds: hybridcv then runs the pure-JAX
(XLA) path and says so (``hybridcv --version``). ``HYBRIDCV_NATIVE=0`` skips the build;
``HYBRIDCV_NATIVE_FLAGS`` replaces the optimisation flags (default ``-O3 -march=native``, with a
portable retry without ``-march=native``).
"""

from __future__ import annotations

import os
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

NATIVE_FLAGS = ["-O3", "-march=native", "-mprefer-vector-width=512"]
PORTABLE_FLAGS = ["-O3"]
COMMON_FLAGS = ["-std=c++17", "-ffp-contract=fast", "-fopenmp-simd", "-fvisibility=hidden"]


def _say(msg: str) -> None:
    print(f"hybridcv: {msg}", file=sys.stderr, flush=True)


class OptionalBuildExt(build_ext):
    """Compile the kernel if possible; on any failure, one line and no error."""

    def run(self) -> None:
        if os.environ.get("HYBRIDCV_NATIVE", "1") == "0":
            _say("HYBRIDCV_NATIVE=0: native kernel not built; the XLA path will be used")
            return
        try:
            super().run()
        except Exception as exc:  # noqa: BLE001 - any failure means "no native kernel"
            _say(f"native kernel not built ({type(exc).__name__}: {exc}); "
                 "the XLA path will be used")

    def build_extension(self, ext: Extension) -> None:
        import jaxlib

        ext.include_dirs.append(os.path.join(os.path.dirname(jaxlib.__file__), "include"))
        custom = os.environ.get("HYBRIDCV_NATIVE_FLAGS")
        attempts = [custom.split()] if custom else [NATIVE_FLAGS, PORTABLE_FLAGS]
        error: Exception | None = None
        for flags in attempts:
            ext.extra_compile_args = COMMON_FLAGS + flags
            try:
                super().build_extension(ext)
                _say(f"native kernel built with {' '.join(flags)}")
                return
            except Exception as exc:  # noqa: BLE001 - retry with portable flags, then give up
                error = exc
        raise RuntimeError(str(error))


setup(
    ext_modules=[
        Extension(
            "hybridcv.fock._fock_native",
            sources=["csrc/fock_native.cc"],
            depends=["csrc/tile_ops.h", "csrc/worker_pool.h"],
            language="c++",
            extra_link_args=["-pthread"],
        )
    ],
    cmdclass={"build_ext": OptionalBuildExt},
)
