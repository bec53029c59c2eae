"""Build the optional native CPU kernel (csrc/) as ``hybridcv.fock._fock_native``.

Everything else is in pyproject.toml. What this build does (docs/kernel.md, "Building"):

- **Portable code.** On x86-64 the kernel is compiled for a baseline of ``-march=x86-64-v2``
  (SSE4.2, no AVX: every x86-64 CPU since about 2009) and its per-tile code, where the time goes,
  a second and third time for x86-64-v3 (AVX2, FMA) and x86-64-v4 (AVX-512); the kernel picks
  the best copy the running CPU supports (csrc/fock_native.cc, "instruction sets"). A wheel built
  here therefore runs on an older CPU. On other architectures (aarch64) it is compiled with the
  compiler's defaults, no x86 flags. ``HYBRIDCV_NATIVE_FLAGS`` replaces the optimisation flags
  (for example ``-O3 -march=native``); the CPU features the flags assume are recorded in the
  binary and checked by ``hybridcv.fock.native`` before it imports the module.
- **Headers.** The XLA FFI headers come from ``jax.ffi.include_dir()`` when jax is importable in
  the build environment, else from the build environment's jaxlib (``jaxlib/include``, the same
  directory; pip's isolated build environment holds only what pyproject.toml's
  ``build-system.requires`` lists, which is jaxlib).
- **Honest failures.** ``HYBRIDCV_NATIVE=0`` skips the kernel. Without a C++ compiler, or when
  the compiler fails, the install still succeeds and the XLA path is used: a missing compiler
  says so in one line; a failing compiler's own output is printed (``pip install -v`` shows the
  build's output) and kept in ``hybridcv/fock/_fock_native.build-error.txt``, whose first error
  line ``hybridcv --version`` and the fallback warning then quote. ``HYBRIDCV_NATIVE=1`` makes
  the kernel required: a failed build fails the install (CI). Only the toolchain's errors are
  caught; an error in this file is an error.
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.errors import CCompilerError, CompileError, PlatformError

#: flags every build uses (the C++ dialect, fused multiply-adds, `omp simd` without OpenMP)
COMMON_FLAGS = ["-std=c++17", "-ffp-contract=fast", "-fopenmp-simd", "-fvisibility=hidden"]
#: the x86-64 baseline: the level every x86-64 CPU of the last ~15 years has (SSE4.2, POPCNT)
X86_BASELINE = ["-march=x86-64-v2", "-mtune=generic"]
ERROR_LOG = "_fock_native.build-error.txt"  # next to the extension, read by fock/native.py


def _say(msg: str) -> None:
    print(f"hybridcv: {msg}", file=sys.stderr, flush=True)


def target_machine() -> str:
    """The architecture the extension is built for: the last part of the platform tag
    (``linux-x86_64``, ``linux-aarch64``, ``macosx-11.0-arm64``; honours cross builds through
    ``_PYTHON_HOST_PLATFORM``), lower case."""
    return sysconfig.get_platform().rsplit("-", 1)[-1].lower()


def default_flags(machine: str) -> list[str]:
    """The optimisation flags of a build for ``machine``: ``-O3`` plus the x86-64 baseline on
    x86-64, nothing architecture-specific elsewhere (an aarch64 compiler rejects -march=x86-64-v2;
    a universal2 macOS build spans two architectures)."""
    return ["-O3", *X86_BASELINE] if machine in ("x86_64", "amd64") else ["-O3"]


def ffi_include_dir() -> tuple[str, str]:
    """``(directory, where it came from)`` of the XLA FFI headers (``xla/ffi/api/ffi.h``)."""
    try:
        import jax.ffi

        return jax.ffi.include_dir(), "jax.ffi.include_dir()"
    except ImportError:  # no jax in the build environment: only jaxlib is a build requirement
        how = "jaxlib/include (jax is not installed in the build environment)"
    except AttributeError:  # a jax older than jax.ffi.include_dir()
        how = "jaxlib/include (this jax has no jax.ffi.include_dir())"
    import jaxlib  # ImportError: no jaxlib at all (a build without isolation), see build_extension

    return os.path.join(os.path.dirname(jaxlib.__file__), "include"), how


class NoCompiler(Exception):
    """The compiler (or linker) executable does not exist."""


class OptionalBuildExt(build_ext):
    """Compile the kernel if possible, say plainly what happened, never hide the compiler's
    output; fail the install only where ``HYBRIDCV_NATIVE=1`` asks for the kernel."""

    def run(self) -> None:
        mode = os.environ.get("HYBRIDCV_NATIVE", "")
        if mode not in ("", "0", "1"):
            raise SystemExit(f"HYBRIDCV_NATIVE must be 0, 1 or unset, got {mode!r}")
        if mode == "0":
            _say("HYBRIDCV_NATIVE=0: native kernel not built; the XLA path will be used")
            self._remove_stale()
            return
        self._required = mode == "1"
        try:
            super().run()  # sets up self.compiler, then build_extensions()
        except PlatformError as exc:  # no compiler for this platform (e.g. no MSVC)
            self._not_built(f"no C++ compiler for this platform ({exc})")

    def build_extensions(self) -> None:
        if self.compiler.compiler_type == "msvc":
            self._not_built("the kernel needs GCC or Clang (MSVC is not supported)")
            return
        # every compiler and linker command goes through _run: newer setuptools calls
        # compiler.call(cmd, env=...), older ones compiler.spawn(cmd)
        original = getattr(self.compiler, "call", None)
        if original is not None:
            self.compiler.call = lambda cmd, **kw: self._run(cmd, original, **kw)
        self.compiler.spawn = lambda cmd, **kw: self._run(cmd, None)
        self.compiler.compile = self._parallel(self.compiler.compile)
        super().build_extensions()

    @staticmethod
    def _parallel(compile_sources):
        """``compiler.compile`` that compiles the sources of one extension at once, one thread
        per source up to the CPUs (csrc/fock_native.cc beside csrc/isa_copies.cc: about half
        the build's time), the objects in source order."""
        from concurrent.futures import ThreadPoolExecutor

        def compile_all(sources, *args, **kwargs):
            if len(sources) < 2:
                return compile_sources(sources, *args, **kwargs)
            with ThreadPoolExecutor(min(len(sources), os.cpu_count() or 1)) as pool:
                parts = list(pool.map(lambda s: compile_sources([s], *args, **kwargs), sources))
            return [obj for part in parts for obj in part]

        return compile_all

    def _not_built(self, why: str, log: str | None = None) -> None:
        """One line (the compiler's output was printed as it ran); fail if the kernel is
        required; otherwise leave the error log where fock/native.py finds it."""
        _say(f"native kernel not built: {why}; the XLA path will be used")
        if self._required:
            raise SystemExit("hybridcv: HYBRIDCV_NATIVE=1 requires the native kernel; "
                             "the build failed (above)")
        self._remove_stale()
        if log is not None:
            for ext in self.extensions:
                out = Path(self.get_ext_fullpath(ext.name))
                out.parent.mkdir(parents=True, exist_ok=True)
                out.with_name(ERROR_LOG).write_text(log)

    def _remove_stale(self) -> None:
        """Remove what a previous build left where this one would write (an in-place build,
        pip install -e): its extension, compiled from other sources, would be imported although
        this build did not make it, and its error log would name an old failure."""
        for ext in self.extensions:
            out = Path(self.get_ext_fullpath(ext.name))
            if out.exists():
                out.unlink()
                _say(f"removed {out}, left by an earlier build")
            out.with_name(ERROR_LOG).unlink(missing_ok=True)

    def _run(self, cmd: list[str], call=None, **kwargs: object) -> None:
        """Run a compiler or linker command (through setuptools' own ``call`` where it has one)
        with its output captured: printed to stderr as it is, warnings included, unless probing,
        and kept for the error log. A missing executable raises NoCompiler, a failure
        CompileError carrying the command and its output."""
        if self.dry_run:
            return
        with tempfile.TemporaryFile("w+", errors="replace") as out:
            try:
                if call is not None:
                    call(cmd, stdout=out, stderr=subprocess.STDOUT, **kwargs)
                else:
                    subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, check=True)
                failed = None
            except FileNotFoundError:
                raise NoCompiler(cmd[0]) from None
            except subprocess.CalledProcessError as exc:
                failed = exc.returncode
            out.seek(0)
            self._output = out.read()
        if self._output and not self._quiet:
            sys.stderr.write(self._output)
            sys.stderr.flush()
        if failed is not None:
            raise CompileError(f"{shlex.join(map(str, cmd))}\nexited with status {failed}:\n"
                               f"{self._output}")

    _output = ""
    _quiet = False
    _required = False

    def _accepts(self, flags: list[str]) -> bool:
        """Whether the compiler accepts ``flags`` (compiles an empty C++ file with them)."""
        with tempfile.TemporaryDirectory() as tmp:
            src = Path(tmp, "probe.cc")
            src.write_text("int hybridcv_probe() { return 0; }\n")
            self._quiet = True
            try:
                self.compiler.compile([str(src)], output_dir=tmp,
                                      extra_postargs=[*COMMON_FLAGS, *flags, "-Werror"])
            except CompileError:
                return False
            finally:
                self._quiet = False
        return True

    def build_extension(self, ext: Extension) -> None:
        try:
            include, how = ffi_include_dir()
        except ImportError as exc:
            self._not_built(f"no XLA FFI headers: neither jax nor jaxlib is importable ({exc})")
            return
        ext.include_dirs.append(include)
        custom = os.environ.get("HYBRIDCV_NATIVE_FLAGS")
        machine = target_machine()
        try:
            if custom:
                flags, origin = shlex.split(custom), "HYBRIDCV_NATIVE_FLAGS"
            else:
                flags, origin = default_flags(machine), f"the {machine} default"
                if X86_BASELINE[0] in flags and not self._accepts(flags):
                    flags = ["-O3"]
                    origin = (f"the compiler does not know {X86_BASELINE[0]} (GCC < 11, "
                              "Clang < 12): plain x86-64 baseline, no dispatch")
            ext.extra_compile_args = COMMON_FLAGS + flags
            ext.define_macros.append(("HCV_BUILD_FLAGS", json.dumps(" ".join(flags))))
            _say(f"building the native kernel with {' '.join(flags)} ({origin}); XLA FFI "
                 f"headers from {how}: {include}")
            super().build_extension(ext)
        except NoCompiler as exc:
            self._not_built(f"no C++ compiler ({exc} not found)")
            return
        except CCompilerError as exc:
            first = next((ln.strip() for ln in self._output.splitlines() if "error" in ln),
                         str(exc).splitlines()[0])
            self._not_built(f"the compiler failed: {first}", log=f"{exc}\n")
            return
        stale = Path(self.get_ext_fullpath(ext.name)).with_name(ERROR_LOG)
        stale.unlink(missing_ok=True)
        _say(f"native kernel built with {' '.join(flags)}")


if __name__ == "__main__":  # setuptools' build backend runs this file as __main__
    setup(
        ext_modules=[
            Extension(
                "hybridcv.fock._fock_native",
                sources=["csrc/fock_native.cc", "csrc/isa_copies.cc"],
                depends=["csrc/block.h", "csrc/build_record.h", "csrc/plan.h",
                         "csrc/tile_ops.h", "csrc/tile_pass.h", "csrc/worker_pool.h"],
                language="c++",
                extra_link_args=["-pthread"],
            )
        ],
        cmdclass={"build_ext": OptionalBuildExt},
    )
